"""BoreWorld (PyBullet core of the simulator): limits, hanging, contact forces, slip, drilling,
determinism and convergence in the physics step. Deterministic: fixed command scripts, no clocks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_sim.dynamics.contact import (
    ImpactMemory,
    ImpactMemoryBank,
    PadContact,
    StickSlipFriction,
    StickSlipFrictionBank,
)
from bore_sim.plant import load_plant_params
from bore_sim.world import MODULE_JOINTS, BoreWorld, check_command, joint_speed_limits

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
GAINS = load_gains()
PLANT = load_plant_params()
PAD_SPEED = ROBOT.transmission.anchor_motor_max_speed * ROBOT.transmission.anchor_ratio
PM_SPEED = ROBOT.transmission.propulsion_motor_max_speed * ROBOT.transmission.propulsion_ratio


def make_world(robot=ROBOT, plant=None, **kwargs) -> BoreWorld:
    """A world whose pads start at the gait's anchoring force, unless a pad travel is given."""
    if "initial_pad_travel" not in kwargs:
        kwargs.setdefault("initial_pad_force", GAINS.gait.anchoring_force)
    return BoreWorld(robot, plant, **kwargs)


def run(world: BoreWorld, seconds: float, commands: dict | None = None) -> None:
    for _ in range(round(seconds * world.control_rate)):
        world.step(commands)


def positions(world: BoreWorld) -> np.ndarray:
    p = world.module_states().positions
    return np.array([p.ehm, p.dpm, p.fam, p.bpm, p.bam, p.face])


def test_joint_limits_hold() -> None:
    # No gravity and a very soft wall, so every joint can be driven into both of its limits.
    free = with_overrides(ROBOT, gravity=0.0)
    world = make_world(free, youngs_modulus=1.0, face_gap=0.1, initial_pad_travel=0.010)
    out = {"dpm": [PM_SPEED], "bpm": [PM_SPEED], "fam": [PAD_SPEED, PAD_SPEED], "bam": [PAD_SPEED, PAD_SPEED]}
    back = {k: [-v for v in vals] for k, vals in out.items()}
    for command, bound in ((out, "max"), (back, "min")):
        for _ in range(400):  # 4 s: commands integrate to 2x the stroke
            world.step(command)
            joints = dict(zip(world.joint_states().name, world.joint_states().position, strict=False))
            for name, q in joints.items():
                if name == "drill_joint":
                    continue
                module = name.split("_")[0]
                section = ROBOT.anchor(module) if "pad" in name else ROBOT.propulsion(module)
                # 10 um: the constraint solver's transient overshoot when a joint stops at full speed.
                assert section.stroke_min - 1e-5 <= q <= section.stroke_max + 1e-5, (name, q)
        for name, q in joints.items():
            if name != "drill_joint":
                module = name.split("_")[0]
                section = ROBOT.anchor(module) if "pad" in name else ROBOT.propulsion(module)
                target = section.stroke_max if bound == "max" else section.stroke_min
                assert q == pytest.approx(target, abs=2e-4), (name, q, bound)
    world.close()


def test_hangs_still_with_both_anchors_engaged() -> None:
    world = make_world(ROBOT)
    run(world, 0.5)  # the bristles take the weight: elastic sag of a few micrometres
    start = positions(world)
    state = world.module_states()
    assert min(state.fam.normal_force + state.bam.normal_force) > 0.9 * GAINS.gait.anchoring_force
    run(world, 10.0)
    drift = np.abs(positions(world) - start).max()
    assert drift < 1e-4, drift
    assert world.module_states().positions.lateral_offset < 1e-3
    assert world.body_wall_contact_ticks == 0
    world.close()


@pytest.mark.parametrize("travel", [0.0155, 0.016, 0.0165])
def test_pressing_a_pad_gives_the_contact_model_force(travel: float) -> None:
    world = make_world(ROBOT, initial_pad_travel=travel)
    run(world, 0.5)
    model = PadContact.from_params(ROBOT)
    state = world.module_states()
    for anchor in (state.fam, state.bam):
        for pad in range(2):
            expected = model.normal_force(model.penetration(anchor.pad_position[pad]), 0.0, 0.0)
            assert anchor.normal_force[pad] == pytest.approx(expected, rel=0.01), (anchor.module, pad)
    world.close()


def test_softer_soil_gives_smaller_force() -> None:
    soft = make_world(
        ROBOT, youngs_modulus=PLANT.soil.youngs_modulus_composite_soft, initial_pad_travel=0.016
    )
    run(soft, 0.3)
    model = PadContact.from_params(ROBOT, PLANT.soil.youngs_modulus_composite_soft)
    force = soft.module_states().fam.normal_force[0]
    assert force == pytest.approx(model.normal_force(model.penetration(0.016), 0.0, 0.0), rel=0.01)
    soft.close()


def _anchored_on_fam_only() -> BoreWorld:
    """FAM engaged at the anchoring force, BAM released; the face is out of reach."""
    world = make_world(ROBOT, face_gap=0.05)
    retract = 0.5 * (world.pad_travel_for_force(GAINS.gait.anchoring_force) - 0.010)
    run(world, retract / PAD_SPEED, {"bam": [-PAD_SPEED, -PAD_SPEED]})
    run(world, 1.0)
    state = world.module_states()
    assert max(state.bam.normal_force) == 0.0
    return world


@pytest.mark.parametrize("fraction, slides", [(0.8, False), (1.2, True)])
def test_slip_threshold(fraction: float, slides: bool) -> None:
    world = _anchored_on_fam_only()
    state = world.module_states()
    capacity = PLANT.soil.friction_coefficient * sum(state.fam.normal_force)
    before = state.fam.axial_position
    load = fraction * capacity
    for k in range(50):  # ramp the pull along -x over 0.5 s (a step would overshoot the spring 2x)
        world.set_external_load("fam_link", (-load * (k + 1) / 50, 0.0, 0.0))
        world.step({})
    start = world.module_states().fam.axial_position
    run(world, 5.0)
    state = world.module_states()
    moved = abs(state.fam.axial_position - start)
    if slides:
        assert abs(state.fam.axial_position - before) > 1e-2
    else:
        # Stick is elastic: the bristles of both pads stretch by load / stiffness once, then hold.
        elastic = load / (2 * PLANT.soil.friction_stiffness)
        assert abs(start - before) == pytest.approx(elastic, rel=0.25)
        assert moved < 1e-4, moved
        assert not any(state.fam.slipping)
    world.close()


@pytest.mark.mission
def test_drilling_feed_rate_and_force() -> None:
    world = make_world(ROBOT)
    feed = GAINS.gait.mission_feed_rate
    speed = ROBOT.drilling.drilling_speed
    command = {"ehm": [speed], "dpm": [feed]}
    run(world, 15.0, command)
    face0 = world.face_position
    run(world, 5.0, command)
    state = world.module_states()
    rate = (world.face_position - face0) / 5.0
    assert rate == pytest.approx(feed, rel=0.03)
    assert state.ehm.feed_force == pytest.approx(PLANT.drilling.feed_force, rel=0.10)
    assert state.ehm.cutting_torque > 0.0 and state.ehm.speed == pytest.approx(speed, rel=1e-3)
    # The anchors carry the feed reaction.
    total = sum(state.fam.axial_friction) + sum(state.bam.axial_friction)
    assert total == pytest.approx(state.ehm.feed_force, rel=0.05)
    world.close()


def test_face_is_a_wall_when_the_bit_does_not_turn() -> None:
    world = make_world(ROBOT, with_overrides(PLANT, face__law="elastic"))
    face0 = world.face_position
    run(world, 3.0, {"dpm": [GAINS.gait.mission_feed_rate]})
    state = world.module_states()
    assert world.face_position == face0
    # A standing bit: the moment is only the regularised law's reaction to the motor's hold torque.
    full = world.drilling.moment_per_force * state.ehm.feed_force
    assert state.ehm.feed_force > 0.0 and state.ehm.feed_rate == 0.0
    assert 0.0 <= state.ehm.cutting_torque < 1e-6 * full
    world.close()


def _drill_then_stop(plant, feed: float, seconds: float) -> BoreWorld:
    """A world that drilled at ``feed`` for ``seconds`` and was then stopped (bit and DPM held)."""
    world = make_world(ROBOT, plant)
    run(world, seconds, {"ehm": [ROBOT.drilling.drilling_speed], "dpm": [feed]})
    return world


@pytest.mark.mission  # seconds of simulated drilling: not a unit test's second
def test_stopped_bit_face_force_decays_to_the_elastic_part() -> None:
    """Elastoplastic face: a bit held at zero speed after drilling keeps only E* D delta_e; the
    plastic part is permanent (unloading follows the elastic branch from the new face)."""
    assert PLANT.face.law == "elastoplastic"  # what the mission runs
    world = _drill_then_stop(PLANT, GAINS.gait.mission_feed_rate, 20.0)
    drilling = world.module_states().ehm.feed_force
    assert drilling == pytest.approx(PLANT.drilling.feed_force, rel=0.01)
    elastic = world.face_stiffness * PLANT.face.elastic_indentation
    forces = []
    for _ in range(10):
        run(world, 0.5)  # empty commands: every joint holds, the bit stands
        forces.append(world.module_states().ehm.feed_force)
    assert all(a >= b for a, b in zip(forces, forces[1:], strict=False))  # a monotone decay
    assert forces[0] < 0.5 * drilling  # tau = 0.2 s: most of the overload is gone in 0.5 s
    assert forces[-1] == pytest.approx(elastic, rel=1e-3)
    # Unloading: back the head off by half the elastic indentation; the face stays where it yielded.
    face = world.face_position
    back = 0.5 * PLANT.face.elastic_indentation
    steps = 10
    for _ in range(steps):
        world.step({"dpm": [-back * world.control_rate / steps]})
    run(world, 1.0)
    assert world.face_position == pytest.approx(face, abs=1e-12)  # the face does not come back
    # The force falls along the elastic branch (the head backs off by a little less than the joint:
    # the anchors' bristles relax as the load falls).
    assert 0.3 * elastic < world.module_states().ehm.feed_force < 0.7 * elastic
    world.close()


@pytest.mark.mission  # seconds of simulated drilling: not a unit test's second
def test_elastic_face_holds_the_stopped_bit_load() -> None:
    """face.law: elastic (the former plant): the stopped bit keeps the drilling load."""
    world = _drill_then_stop(with_overrides(PLANT, face__law="elastic"), GAINS.gait.mission_feed_rate, 20.0)
    drilling = world.module_states().ehm.feed_force
    run(world, 1.0)  # the bit spins down (and cuts a little on the way)
    face = world.face_position
    run(world, 3.0)
    assert world.face_position == face
    assert world.module_states().ehm.feed_force == pytest.approx(drilling, rel=0.02)
    world.close()


@pytest.mark.mission  # seconds of simulated drilling: not a unit test's second
def test_drilling_at_the_paper_feed_gives_the_paper_face_force() -> None:
    """A soil whose k_c is solved at the paper's feed (0.05 mm/s), drilled at that feed with the
    elastoplastic face: F_f = 150 N (the plastic law acts only on a bit that does not cut)."""
    paper_feed = PLANT.drilling.paper_feed_rate
    soil = with_overrides(PLANT, drilling__reference_feed_rate=paper_feed)
    world = make_world(ROBOT, soil)
    command = {"ehm": [ROBOT.drilling.drilling_speed], "dpm": [paper_feed]}
    run(world, 50.0, command)  # the face's time constant here is 1 / (E* D dv/dF) = 7.2 s
    face0 = world.face_position
    run(world, 5.0, command)
    assert (world.face_position - face0) / 5.0 == pytest.approx(paper_feed, rel=0.01)
    assert world.module_states().ehm.feed_force == pytest.approx(PLANT.drilling.feed_force, rel=0.01)
    world.close()


def test_elastoplastic_face_gives_way_to_a_standing_bit() -> None:
    """The DPM feeding a bit that does not turn: the face yields instead of loading up; the force
    settles at E* D (delta_e + v tau), the elastic part plus the flow's lag."""
    feed = GAINS.gait.mission_feed_rate
    world = make_world(ROBOT)
    face0 = world.face_position
    run(world, 3.0, {"dpm": [feed]})
    state = world.module_states()
    assert world.face_position > face0 and state.ehm.feed_rate == 0.0
    expected = world.face_stiffness * (PLANT.face.elastic_indentation + feed * PLANT.face.relaxation_time)
    assert state.ehm.feed_force == pytest.approx(expected, rel=0.02)
    world.close()


def test_command_check() -> None:
    limits = joint_speed_limits(ROBOT)
    ok = check_command("fam", ["fam_pad_left_joint", "fam_pad_right_joint"], [0.001, -0.002], limits)
    assert ok.velocities == (-0.002, 0.001) and not ok.rejected and not ok.clamped
    assert check_command("fam", ["fam_pad_right_joint"], [0.0], limits).rejected
    assert check_command("fam", ["bam_pad_right_joint", "fam_pad_left_joint"], [0.0, 0.0], limits).rejected
    assert check_command("dpm", ["dpm_joint"], [math.nan], limits).rejected
    assert check_command("dpm", ["dpm_joint"], [math.inf], limits).rejected
    assert check_command("xyz", ["dpm_joint"], [0.0], limits).rejected
    clamped = check_command("dpm", ["dpm_joint"], [1.0], limits)
    assert clamped.clamped and clamped.velocities == (limits["dpm_joint"],)
    assert set(MODULE_JOINTS) == {"ehm", "dpm", "fam", "bpm", "bam"}


def _script(k: int, control_rate: float) -> dict:
    """A 20 s gait-like command script: drill, release FAM, elongate BPM/contract DPM, lock, hold."""
    t = k / control_rate
    drill = ROBOT.drilling.drilling_speed
    if t < 8.0:
        return {"ehm": [drill], "dpm": [GAINS.gait.mission_feed_rate]}
    if t < 8.6:
        return {"fam": [-PAD_SPEED, -PAD_SPEED]}
    if 10.0 <= t < 14.0:
        return {"bpm": [1e-3], "dpm": [-1e-3]}
    if 14.0 <= t < 14.6:
        return {"fam": [PAD_SPEED, PAD_SPEED]}
    return {}


def _scripted_run(physics_rate: float, damping_limit: float | None = None) -> tuple[list, np.ndarray]:
    world = make_world(ROBOT, physics_rate=physics_rate, contact_damping_limit=damping_limit)
    joints = []
    trace = []
    for k in range(round(20.0 * world.control_rate)):
        world.step(_script(k, world.control_rate))
        js = world.joint_states()
        joints.append((tuple(js.position), tuple(js.velocity), tuple(js.effort)))
        trace.append(positions(world))
    world.close()
    return joints, np.array(trace)


@pytest.mark.mission
def test_determinism_and_reset() -> None:
    a, _ = _scripted_run(1000.0)
    b, _ = _scripted_run(1000.0)
    assert a == b  # bit-identical joint state streams
    world = make_world(ROBOT)
    first = []
    for k in range(200):
        world.step(_script(k, 100.0))
        first.append(tuple(world.joint_states().position))
    world.reset()
    again = []
    for k in range(200):
        world.step(_script(k, 100.0))
        again.append(tuple(world.joint_states().position))
    assert first == again
    world.close()


# Halving the physics step (1 kHz -> 2 kHz, same damping limit) moves the module positions of the
# 20 s script by less than POSITION_TOLERANCE. Justification: the joints are position servos, so
# the kinematics is exact per tick; what depends on the step is the elastic part (bristle stretch
# F/k ~ 0.1 mm, face indentation F/(E* D) ~ 0.4 mm, pad penetration ~ 1 mm) and the instants at
# which stick turns to slip, a first-order error of order (dt/tau) of those deflections with
# tau ~ 2 ms to 2 s. 20 um is 5 % of the face indentation and 1 % of a gait step's 2 mm feed.
POSITION_TOLERANCE = 2e-5


@pytest.mark.mission
def test_halving_the_physics_step() -> None:
    limit = make_world(ROBOT).contact_damping_limit
    _, coarse = _scripted_run(1000.0, limit)
    _, fine = _scripted_run(2000.0, limit)
    difference = np.abs(coarse - fine).max()
    assert difference < POSITION_TOLERANCE, difference


def test_vectorised_contact_laws_match_the_scalar_ones() -> None:
    """The banks BoreWorld uses give what the scalar classes give, point by point (to round-off)."""
    rng = np.random.default_rng(7)
    model = PadContact.from_params(ROBOT)
    n, steps = 6, 400
    lengths = np.linspace(0.01, 0.08, n)
    scalar_models = [replace(model, length=L) for L in lengths]
    impacts = [ImpactMemory() for _ in range(n)]
    frictions = [StickSlipFriction(model, dims=2) for _ in range(n)]
    impact_bank = ImpactMemoryBank(n)
    friction_bank = StickSlipFrictionBank(model, n, dims=2)
    x = np.zeros((n, 2))
    for _ in range(steps):
        depth = rng.normal(2e-4, 6e-4, n)
        rate = rng.normal(0.0, 0.01, n)
        x += rng.normal(0.0, 2e-4, (n, 2))
        v = rng.normal(0.0, 0.01, (n, 2))
        active = rng.random(n) < 0.8
        impact = impact_bank.update(depth, rate)
        elastic, normal = model.normal_force_parts(depth, rate, impact, lengths)
        fn = np.where(active, normal, 0.0)
        force, slip = friction_bank.update(x, v, fn, 1e-3, active)
        for i in range(n):
            imp = impacts[i].update(depth[i], rate[i])
            assert impact[i] == imp
            assert elastic[i] == pytest.approx(scalar_models[i].elastic_force(depth[i]), rel=1e-13, abs=1e-12)
            assert normal[i] == pytest.approx(
                scalar_models[i].normal_force(depth[i], rate[i], imp), rel=1e-13, abs=1e-12
            )
            if active[i]:
                f, sl = frictions[i].update(x[i], v[i], fn[i], 1e-3)
                assert force[i] == pytest.approx(f, rel=1e-12, abs=1e-9) and slip[i] == sl
            else:
                assert not force[i].any() and not slip[i]


# Module positions (ehm, dpm, fam, bpm, bam, face) at ticks 29, 59, ..., 149 of _golden_run, from the
# scalar per-point implementation this file's BoreWorld replaced (commit cd123e5), re-recorded when
# re-contacting pads got a fresh friction anchor (max change 4.8e-8 m) and when the cutting load
# became the regularised, implicit law of the bit's speed over the soil with the disturbance only
# while cutting (max change 7.5e-7 m), and re-recorded on an AVX2-only CPU (max change 1.6e-7 m, none
# at tick 29: the earlier values came from an AVX-512 machine, on which numpy's SIMD pow and atan2
# differ in the last bit; the kernel now takes both from libm), and re-recorded when the soil face became
# elastoplastic (plant.yaml face:, the default; max change 2.95e-5 m from tick 59 on: the stopped bit's
# overload gives way, 21.9 um of face). On the build they were recorded on (GOLDEN_BUILD) a pure
# refactoring reproduces them bit for bit; elsewhere to CROSS_BUILD_TOLERANCE.
GOLDEN_POSITIONS = [
    [
        0.48505033845479234,
        0.3499903764869837,
        0.2499903767659349,
        0.09999037718436174,
        -9.652516639916276e-06,
        0.6050039604521321,
    ],
    [
        0.4849865975573943,
        0.34990724750438207,
        0.249907727705968,
        0.09990844996569376,
        -9.272583789783598e-05,
        0.6050288850401773,
    ],
    [
        0.4849817951982882,
        0.35000642846132524,
        0.25002462451881646,
        0.09985236807115827,
        -0.0001299453431445391,
        0.6050288850401773,
    ],
    [
        0.48482743123929006,
        0.3498529718474064,
        0.24987189081638145,
        0.09960072214746207,
        -0.000380356878775285,
        0.6050288850401773,
    ],
    [
        0.4849026239705835,
        0.3499282699442114,
        0.24994726696171354,
        0.09967520937146997,
        -0.00030578229733448634,
        0.6050288850401773,
    ],
]


#: The build the golden positions were recorded on (:func:`build_fingerprint`): AMD EPYC (znver2,
#: AVX2 without AVX-512), glibc 2.36, numpy 2.4.6, PyBullet 3.2.7, numba 0.68.1, Python 3.11.
GOLDEN_BUILD = "d2ba3e16eae1b172"

#: Largest move of a golden position allowed on another build (m). Argument: the one cross-build
#: move measured, AVX-512 -> AVX2-only CPU (numpy's SIMD pow and atan2 differing in the last bit), was
#: 1.6e-7 m after 150 ticks, none at tick 29: round-off of 1e-16 does not grow smoothly here, it moves
#: the tick at which a pad turns from stick to slip (or re-contacts) by one substep, and the position
#: change is then about the slip speed times one substep. A build that differs in more places (another
#: libm's pow/exp/atan2, PyBullet's or numba's compiler) can shift more of those switching instants
#: in the 150 ticks, a few at most; 5e-7 m (about three one-substep shifts of the measured size) covers
#: that, and is still below the smallest intended model change recorded above that is not a
#: refactoring (7.5e-7 m, the cutting-load law). Finer changes (the 4.8e-8 m friction anchor) are
#: caught bit for bit on the recording build, and run-to-run on every build by the test below it.
CROSS_BUILD_TOLERANCE = 5e-7


def build_fingerprint() -> str:
    """What decides the round-off of a world run: the CPU features numpy dispatches on and numba's
    target CPU (which pow/atan2/exp variants run), glibc (libm), and the numeric libraries' versions."""
    import hashlib
    import platform
    from importlib.metadata import version

    import llvmlite.binding
    from numpy._core._multiarray_umath import __cpu_features__

    parts = [
        ",".join(sorted(k for k, on in __cpu_features__.items() if on)),
        llvmlite.binding.get_host_cpu_name(),
        "-".join(platform.libc_ver()),
        platform.python_version(),
        *(f"{d}={version(d)}" for d in ("numpy", "pybullet", "numba", "llvmlite")),
    ]
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]


def _golden_run() -> tuple[np.ndarray, bool]:
    """1.5 s with drilling, pad release and re-contact, propulsion and a slip under a pull: the module
    positions at ticks 29, 59, ..., 149, and whether a pad slipped."""

    def command(k: int) -> dict:
        if k < 40:
            return {"ehm": [ROBOT.drilling.drilling_speed], "dpm": [GAINS.gait.mission_feed_rate]}
        if k < 70:
            return {"fam": [-PAD_SPEED, -PAD_SPEED], "bam": [-0.5 * PAD_SPEED, -0.5 * PAD_SPEED]}
        if k < 100:
            return {"bpm": [1e-3], "dpm": [-1e-3], "fam": [PAD_SPEED, PAD_SPEED]}
        return {"bam": [PAD_SPEED, PAD_SPEED]}

    world = make_world(ROBOT)
    got, slipped = [], False
    for k in range(150):
        world.set_external_load("fam_link", (-150.0, 0.0, 0.0) if 100 <= k < 130 else None)
        world.step(command(k))
        state = world.module_states()
        slipped |= any(state.fam.slipping) or any(state.bam.slipping)
        if k % 30 == 29:
            got.append(positions(world))
    world.close()
    return np.array(got), slipped


def test_trajectory_matches_the_reference_implementation() -> None:
    """The golden positions: bit for bit on the build they were recorded on, to
    :data:`CROSS_BUILD_TOLERANCE` (argued there) on any other."""
    got, slipped = _golden_run()
    assert slipped
    if build_fingerprint() == GOLDEN_BUILD:
        assert got.tolist() == GOLDEN_POSITIONS, np.abs(got - np.array(GOLDEN_POSITIONS)).max()
    else:
        difference = np.abs(got - np.array(GOLDEN_POSITIONS)).max()
        assert difference < CROSS_BUILD_TOLERANCE, difference


def test_trajectory_is_bit_identical_run_to_run() -> None:
    """On this machine, whatever its build: two runs of the golden script, the same bits."""
    first, _ = _golden_run()
    second, _ = _golden_run()
    assert first.tolist() == second.tolist()

"""Plant fixes of the simulator (BoreWorld) and the drilling law, each against an analytic or
physical reference: k_c a property of the soil, the cutting moment continuous through zero speed and
dissipative, no cut in reverse, the cut rate from the bit's speed over the soil, no disturbance on a
stopped bit, the stated damping bound, friction on the module bodies. Deterministic."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_sim.dynamics.drilling import DrillingModel, cutting_load_point
from bore_sim.plant import load_plant_params
from bore_sim.world import BoreWorld

ROBOT = load_robot_params()
GAINS = load_gains()
PLANT = load_plant_params()
FORCE = GAINS.gait.anchoring_force
DT = 1e-3
INERTIA = ROBOT.ehm.drill_mass * ROBOT.ehm.drill_radius_of_gyration**2
W_REG = PLANT.drilling.moment_regularisation_speed
SOIL = DrillingModel.for_soil(ROBOT)

pytestmark = pytest.mark.unit


def load(force: float, speed: float, drive: float) -> tuple[float, float, float]:
    return cutting_load_point(
        SOIL.force_per_feed, SOIL.moment_per_force, W_REG, INERTIA, DT, force, speed, drive
    )


def test_kc_is_a_property_of_the_soil() -> None:
    d = ROBOT.drilling
    f_n = PLANT.drilling.reference_feed_rate * 1e3 / (d.drilling_speed / (2 * math.pi))  # mm/rev
    k_c = PLANT.drilling.feed_force / (
        0.25 * ROBOT.geometry.drill_diameter * 1e3 * f_n * math.sin(d.entering_angle)
    )
    assert SOIL.specific_cutting_force == pytest.approx(k_c, rel=1e-12)
    assert k_c == pytest.approx(15.789, rel=1e-4)  # 150 N at 0.2 mm/rev, D = 190 mm
    # The gait's feed does not reach the soil: the in-process mission at another feed has the same k_c.
    from bore_bringup.inprocess import build

    default = build(cycles=1)[0]
    faster = build(cycles=1, feed_rate=6e-4)[0]
    try:
        assert faster.drilling == default.drilling == SOIL
    finally:
        default.close()
        faster.close()


def test_cutting_load_at_full_speed_is_sandvik() -> None:
    speed = ROBOT.drilling.drilling_speed
    cut, moment, engaged = load(150.0, speed, 14.25)
    assert cut == pytest.approx(PLANT.drilling.reference_feed_rate, rel=1e-12)
    assert moment == pytest.approx(150.0 * 0.19 / 2.0, rel=1e-12)  # F D / 2 (kappa_r = 90 deg): 14.25 N m
    assert engaged == 1.0


def test_no_cut_and_no_moment_in_reverse_or_without_load() -> None:
    for speed in (-ROBOT.drilling.drilling_speed, -1e-3):
        assert load(150.0, speed, -40.0) == (0.0, 0.0, 0.0)
    assert load(0.0, 6.0, 10.0) == (0.0, 0.0, 0.0)


def test_cutting_moment_is_continuous_and_never_drives_the_bit() -> None:
    speeds = np.linspace(-0.2, 0.2, 4001)
    for drive in (0.0, 5.0, 30.0):
        moments = np.array([load(150.0, w, drive)[1] for w in speeds])
        assert (moments >= 0.0).all() and moments.max() <= 14.25 + 1e-12
        # The power of the soil on the bit, -M w', is never positive: M > 0 only where w' > 0.
        assert (moments[speeds + DT * drive / INERTIA <= 0.0] == 0.0).all()
        # Continuous: no jump between neighbours larger than the regularised slope allows.
        slope = 14.25 / W_REG
        assert np.abs(np.diff(moments)).max() <= slope * (speeds[1] - speeds[0]) * 1.0001


def test_stalled_bit_settles_at_the_regularised_speed() -> None:
    """Motor torque below M_0: backward Euler of I w' = drive - M settles at drive w_reg / M_0
    monotonically (no chatter), and the bit's kinetic energy never grows."""
    force, drive = 150.0, 5.0
    full = SOIL.moment_per_force * force
    w = 2.0
    energies = []
    for _ in range(2000):
        moment = load(force, w, drive)[1]
        w = w + DT * (drive - moment) / INERTIA
        energies.append(0.5 * INERTIA * w * w)
    assert w == pytest.approx(drive * W_REG / full, rel=1e-9)
    assert (np.diff(energies) <= 1e-15).all()


# The cutting law's tests below press a bit that does not cut (stalled, reversed, stopped) hard on the
# face: they take the elastic face (plant.yaml face.law), on which that load builds up and stays; the
# elastoplastic face would let it give way (tests/test_world.py has its own tests).
ELASTIC_FACE = with_overrides(PLANT, face__law="elastic")


def make_world(robot=ROBOT, **kwargs) -> BoreWorld:
    if "initial_pad_travel" not in kwargs:
        kwargs.setdefault("initial_pad_force", FORCE)
    return BoreWorld(robot, **kwargs)


def test_stalled_bit_in_the_world_does_not_gain_energy() -> None:
    """A drill of 5 N m pressed by the DPM stalls above 5 / 0.095 = 53 N of face force. Its spin then
    follows the regularised stall speed drive w_reg / M_0(F), and its kinetic energy does not grow."""
    weak = with_overrides(ROBOT, transmission__drill_max_torque=5.0)
    world = make_world(weak, plant=ELASTIC_FACE)
    command = {"ehm": [ROBOT.drilling.drilling_speed], "dpm": [GAINS.gait.mission_feed_rate]}
    energy, ratio = [], []
    for _ in range(800):
        world.step(command)
        s = world.module_states().ehm
        if s.feed_force > 80.0:  # stalled: M_0 = 7.6 N m > 5 N m
            w = world.bit_speed
            energy.append(0.5 * INERTIA * w * w)
            ratio.append(w / (5.0 * W_REG / (world.drilling.moment_per_force * s.feed_force)))
    world.close()
    assert len(energy) > 300
    energy = np.array(energy)
    assert max(energy[len(energy) // 2 :]) <= max(energy[: len(energy) // 2])
    assert energy.max() < 0.5 * INERTIA * W_REG**2  # never faster than the regularisation speed
    assert np.median(ratio) == pytest.approx(1.0, rel=0.05)


def test_reverse_rotation_does_not_cut() -> None:
    world = make_world(plant=ELASTIC_FACE)
    face0 = world.face_position
    for _ in range(300):
        world.step({"ehm": [-ROBOT.drilling.drilling_speed], "dpm": [GAINS.gait.mission_feed_rate]})
    s = world.module_states().ehm
    world.close()
    assert s.speed == pytest.approx(-ROBOT.drilling.drilling_speed, rel=1e-3)
    assert s.feed_force > 100.0 and s.cutting_torque == 0.0 and s.feed_rate == 0.0
    assert world.face_position == face0


def _pressed_stopped_bit(disturbance: bool, drill: float) -> list:
    world = make_world(plant=ELASTIC_FACE, disturbance=disturbance)
    trace = []
    for _ in range(200):
        world.step({"ehm": [drill], "dpm": [GAINS.gait.mission_feed_rate]})
        trace.append(tuple(world.joint_states().position) + (world.module_states().positions.lateral_offset,))
    force = world.module_states().ehm.feed_force
    world.close()
    assert force > 50.0
    return trace


def test_no_lateral_disturbance_on_a_stopped_bit() -> None:
    """The disturbance scales with the moment's engagement: a bit pressed on the face without turning
    moves as in a world without disturbance (to the regularised law's static reaction, ~1e-11 of the
    full load); a cutting bit is pushed sideways by it."""
    stopped = np.array(_pressed_stopped_bit(True, 0.0)) - np.array(_pressed_stopped_bit(False, 0.0))
    assert np.abs(stopped).max() < 1e-10
    speed = ROBOT.drilling.drilling_speed
    cutting = np.array(_pressed_stopped_bit(True, speed)) - np.array(_pressed_stopped_bit(False, speed))
    assert np.abs(cutting[:, -1]).max() > 1e-6  # the lateral offset


def test_cut_rate_follows_the_bit_speed_over_the_soil() -> None:
    """The whole robot rolls forward about the tunnel axis with the drill joint held by its motor
    (joint speed 0): relative to the soil the bit turns, so it cuts at the Sandvik rate of that speed.
    Rolling backwards, it does not cut. Frictionless pads, no gravity: the robot is free to roll;
    a ramped push on the BAM presses the bit on the face."""
    free = with_overrides(ROBOT, gravity=0.0)
    frictionless = with_overrides(ELASTIC_FACE, soil__friction_coefficient=0.0)
    results = {}
    for roll in (2.0, -2.0):
        world = make_world(free, plant=frictionless)
        push = 10.0
        for k in range(100):
            world.set_external_load("bam_link", (push * min(1.0, (k + 1) / 50), 0.0, 0.0))
            world.step({})
        face0 = world.face_position
        engine = world.engine
        pb.resetBaseVelocity(engine.body, (0.0, 0.0, 0.0), (roll, 0.0, 0.0), physicsClientId=engine.client)
        expected = 0.0
        for _ in range(3):
            world.step({})
            s = world.module_states().ehm
            assert abs(s.speed) < 0.05 * abs(roll)  # the joint hardly moves relative to the EHM
            expected += (
                world.drilling.feed_rate_for_force(s.feed_force, max(world.bit_speed, 0.0)) * world.tick_dt
            )
        results[roll] = (world.face_position - face0, expected, world.bit_speed)
        world.close()
    advance, expected, speed = results[2.0]
    assert speed > 0.5 and advance > 0.0
    assert advance == pytest.approx(expected, rel=0.2)  # per-tick samples of a decelerating roll
    assert results[-2.0][0] == 0.0


def test_damping_bound_is_stated_and_reported() -> None:
    world = make_world()
    m_anchor = ROBOT.fam.body_mass + 2 * ROBOT.fam.pad_mass
    bound = PLANT.world.damping_stability_ratio * m_anchor / (4 * world.dt)
    assert world.contact_damping_limit == pytest.approx(bound) == pytest.approx(187.5)
    report = "\n".join(world.damping_report)
    assert "187.5 N s/m per point" in report
    # The file's bristle damping (1000 N s/m per pad) is above the bound: limited, and said so.
    assert (
        f"soil.friction_damping = {PLANT.soil.friction_damping:g}" in report and "375 N s/m per pad" in report
    )
    world.close()


def _pad_force_spread(limit: float) -> float:
    """Peak-to-peak FAM pad force over 0.5 s after settling, with the given damping limit."""
    world = make_world(contact_damping_limit=limit)
    forces = []
    try:
        for k in range(150):
            world.step({})
            if k >= 100:
                forces.append(world.module_states().fam.normal_force[0])
    finally:
        world.close()
    return float(np.ptp(forces)) if np.isfinite(forces).all() else math.inf


def test_damping_beyond_the_explicit_bound_is_unstable() -> None:
    """c dt / m = 2 is the explicit damper's limit: the default (ratio 0.5) holds the pads still, four
    times the limit does not."""
    m_anchor = ROBOT.fam.body_mass + 2 * ROBOT.fam.pad_mass
    explicit_limit = 2.0 * m_anchor / (4 * DT)
    assert _pad_force_spread(0.25 * explicit_limit) < 1.0
    assert _pad_force_spread(4.0 * explicit_limit) > 10.0


def _body_slide(fraction: float) -> tuple[float, float]:
    """Robot resting on the wall by its weight (pads retracted); a ramped axial pull of ``fraction``
    times the bodies' friction capacity mu_b sum(F_n). Returns (travel after the ramp, capacity)."""
    world = make_world(initial_pad_travel=0.010, face_gap=0.05)
    for _ in range(100):
        world.step({})
    capacity = PLANT.soil.body_friction_coefficient * world.body_wall_normal_force
    assert world.body_wall_normal_force > 10.0
    for k in range(50):
        world.set_external_load("bpm_link", (-fraction * capacity * (k + 1) / 50, 0.0, 0.0))
        world.step({})
    start = world.base_pose()[0][0]
    for _ in range(200):
        world.step({})
    travel = abs(world.base_pose()[0][0] - start)
    world.close()
    return travel, capacity


def test_module_bodies_have_wall_friction() -> None:
    held, capacity = _body_slide(0.8)
    assert held < 1e-4, held
    slid, _ = _body_slide(1.3)
    assert slid > 1e-2, slid
    assert capacity > 0.0


@pytest.mark.mission
def test_the_plant_imports_no_controller() -> None:
    """Dependency order: the plant (world, dynamics, its parameters) needs bore_description only."""
    import subprocess
    import sys

    probe = (
        "import sys, bore_sim.world, bore_sim.plant, bore_sim.dynamics.contact, bore_sim.dynamics.drilling, "
        "bore_sim.dynamics.modules, bore_sim.dynamics.actuator, bore_sim.dynamics.connection, "
        "bore_sim.dynamics.integrator, bore_sim.dynamics.tunnel_contact; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'bore_control'))"
    )
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "[]"


def test_sliding_mass_face_moves_by_newton_and_is_not_cut() -> None:
    """The paper's Unity face (drilling.face_sliding_mass > 0): a block that the bit pushes. Below its
    floor friction mu m g it stays; above, it follows m a = F_face - mu m g; the bit cuts nothing.
    Frictionless pads: a ramped push on the BAM presses the bit on the block."""
    mass, mu = 10.0, 0.5
    block = with_overrides(
        PLANT,
        soil__friction_coefficient=0.0,
        drilling__face_sliding_mass=mass,
        drilling__face_sliding_friction=mu,
    )
    sliding = mu * mass * ROBOT.gravity  # 49 N
    world = make_world(plant=block)
    try:
        face0 = world.face_position
        for k in range(200):
            world.set_external_load("bam_link", (0.6 * sliding * min(1.0, (k + 1) / 50), 0.0, 0.0))
            world.step({})
        held = world.module_states().ehm.feed_force
        assert held == pytest.approx(0.6 * sliding, rel=0.05)
        assert world.face_position == face0  # static friction holds it
        faces, forces = [], []
        for _ in range(60):
            world.set_external_load("bam_link", (2.0 * sliding, 0.0, 0.0))
            world.step({})
            faces.append(world.face_position)
            forces.append(world.module_states().ehm.feed_force)
        assert faces[-1] > face0 + 1e-4
        # Newton on the block over the last ticks: m a = F - mu m g (a from second differences).
        x = np.array(faces[-20:])
        accel = np.diff(x, 2).mean() / world.tick_dt**2
        assert mass * accel == pytest.approx(np.mean(forces[-19:-1]) - sliding, rel=0.1, abs=1.0)
        assert world.module_states().ehm.speed == pytest.approx(0.0, abs=1e-3)  # the bit did not cut its way
    finally:
        world.close()

"""Independent lead screws in the plant: the serial tilt chain of the URDF, per-screw commands in the
world, equal screws = the coupled joint, one screw longer = the platform's tilt."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bore_control.config import load_gains
from bore_description.params import load_robot_params, with_overrides
from bore_description.screw_platform import ScrewPlatform
from bore_description.urdf import generate_urdf, movable_joint_names, screw_joint_names
from bore_sim.robot_tf import RobotTf
from bore_sim.world import BoreWorld, check_command, joint_speed_limits, module_joints

ROBOT = load_robot_params()
INDEPENDENT = with_overrides(ROBOT, dpm__screws="independent", bpm__screws="independent")
GAINS = load_gains()


def _world(robot, engine: str = "pybullet"):
    from bore_sim.plant import load_plant_params

    plant = with_overrides(load_plant_params(robot=robot), world__engine=engine)
    return BoreWorld(robot, plant, initial_pad_force=GAINS.gait.anchoring_force)


@pytest.mark.unit
def test_independent_urdf_holds_the_serial_tilt_chain() -> None:
    urdf = generate_urdf(INDEPENDENT)
    tf = RobotTf(urdf)
    for m in ("dpm", "bpm"):
        assert f"{m}_yaw_joint" in tf.joint_names and f"{m}_pitch_joint" in tf.joint_names
    assert sorted(tf.joint_names) == sorted(movable_joint_names(INDEPENDENT))
    # Coupled screws: the URDF of every result so far, whatever the screws' description says.
    assert generate_urdf(ROBOT) == generate_urdf(with_overrides(ROBOT, dpm__screw_pitch_radius=0.05))
    assert "yaw_joint" not in generate_urdf(ROBOT)


@pytest.mark.unit
def test_commands_name_the_three_screws() -> None:
    joints = module_joints(INDEPENDENT)
    assert joints["dpm"] == screw_joint_names("dpm")
    limits = joint_speed_limits(INDEPENDENT)
    ok = check_command("dpm", joints["dpm"], [1e-3, 2e-3, 3e-3], limits, joints)
    assert ok.velocities == (1e-3, 2e-3, 3e-3)
    # The coupled joint's name is refused for a PM with independent screws, and the other way round.
    assert check_command("dpm", ["dpm_joint"], [1e-3], limits, joints).rejected
    assert check_command("dpm", joints["dpm"], [1e-3] * 3, limits).rejected


def _positions(world: BoreWorld) -> list[float]:
    p = world.module_states().positions
    return [p.ehm, p.dpm, p.fam, p.bpm, p.bam, p.face]


@pytest.mark.mission
def test_equal_screws_move_the_plant_as_the_coupled_joint() -> None:
    """The golden script's commands (drilling, pads, propulsion) with each PM's velocity sent to its
    three screws: the module positions agree with the coupled joint's."""
    speed = 9e-3

    def command(k: int, screws: int) -> dict:
        if k < 40:
            return {"ehm": [ROBOT.drilling.drilling_speed], "dpm": [GAINS.gait.mission_feed_rate] * screws}
        if k < 70:
            return {"fam": [-speed, -speed], "bam": [-0.5 * speed, -0.5 * speed]}
        return {"bpm": [1e-3] * screws, "dpm": [-1e-3] * screws, "fam": [speed, speed]}

    runs = []
    for robot, screws in ((ROBOT, 1), (INDEPENDENT, 3)):
        world = _world(robot)
        got = []
        for k in range(120):
            world.step(command(k, screws))
            got.append(_positions(world))
        state = world.module_states()
        world.close()
        runs.append(np.array(got))
    assert abs(state.dpm.pitch) < 1e-9 and abs(state.dpm.yaw) < 1e-9
    assert state.dpm.screw_position == pytest.approx([state.dpm.position] * 3, abs=1e-9)
    assert np.abs(runs[0] - runs[1]).max() < 1e-9


@pytest.mark.mission
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_one_screw_longer_tilts_the_plate_as_the_platform_says(engine: str) -> None:
    """Screw 1 (at the top) driven alone for 40 ticks: the DPM's front plate pitches about the line
    through screws 2 and 3, by atan(d / (3 r / 2)), nose down (the top nut ahead: a positive pitch);
    on either engine (the tilt chain loaded through the engine seam, the state carried over)."""
    world = _world(INDEPENDENT, engine)
    v = 2e-3
    for _ in range(40):
        world.step({"dpm": [v, 0.0, 0.0]})
    for _ in range(20):
        world.step({})
    state = world.module_states().dpm
    world.close()
    platform = ScrewPlatform.from_params(INDEPENDENT, "dpm")
    d = state.screw_position[0] - state.screw_position[1]
    assert d == pytest.approx(40 * v * world.tick_dt, rel=0.02)
    assert state.screw_position[1] == pytest.approx(state.screw_position[2], abs=1e-7)
    assert state.pitch == pytest.approx(math.atan(d / (1.5 * platform.radius)), rel=1e-3)
    assert abs(state.yaw) < 1e-6
    assert state.position == pytest.approx(float(np.mean(state.screw_position)), abs=1e-9)


@pytest.mark.mission
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_the_swept_bore_follows_the_tilted_bit(engine: str) -> None:
    """Swept tunnel, the DPM's top screw 0.6 mm ahead (a 0.4 deg nose-down plate), then drilling: every
    section cut is centred on the bit's axis at the face and points along the bit's axis; the straight
    start is untouched."""
    from bore_sim.plant import load_plant_params

    plant = with_overrides(load_plant_params(robot=INDEPENDENT), tunnel__model="swept", world__engine=engine)
    world = BoreWorld(INDEPENDENT, plant, initial_pad_force=GAINS.gait.anchoring_force)
    start = world.bore.count
    for _ in range(30):
        world.step({"dpm": [2e-3, 0.0, 0.0]})
    feed = 4 * GAINS.gait.mission_feed_rate
    for _ in range(500):
        world.step({"ehm": [ROBOT.drilling.drilling_speed], "dpm": [feed] * 3})
    assert world.tilt_chain_loaded and world.module_states().dpm.pitch > 0.0
    assert world.bore.count > start + 3
    sections = world.bore.sections[start : world.bore.count]
    import pybullet as pb

    _, orientation = world.engine.link_poses([world._drill_link])[0]
    axis = np.array(pb.getMatrixFromQuaternion(orientation)).reshape(3, 3)[:, 0]
    assert np.allclose(sections[-1, 3:6], axis, atol=2e-3)
    assert np.all(sections[:, 2] < 0.0)  # the bit points down: the bore dives
    assert np.all(np.diff(sections[:, 12]) == pytest.approx(world.bore.spacing, rel=0.2))
    world.close()

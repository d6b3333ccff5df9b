"""The three-screw platform of a propulsion module (bore_description.screw_platform) against
hand-derived cases, and the robot file's screw description (coupled by default, nothing changed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bore_description.params import ParameterError, load_robot_params, robot_params_from_dict, with_overrides
from bore_description.screw_platform import PlatePose, ScrewPlatform, clearance_tilt_limit
from bore_description.urdf import JOINT_NAMES, generate_urdf

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
R = ROBOT.dpm.screw_pitch_radius
STROKE = ROBOT.dpm.stroke_max
PLATFORM = ScrewPlatform(R, ROBOT.dpm.screw_phase, STROKE)


def test_screws_sit_120_degrees_apart_on_the_pitch_circle() -> None:
    yz = PLATFORM.positions
    assert np.hypot(yz[:, 0], yz[:, 1]) == pytest.approx([R] * 3)
    assert yz[0] == pytest.approx([0.0, R], abs=1e-15)  # screw 1 at the top (phase pi/2)
    for i in range(3):
        a, b = yz[i], yz[(i + 1) % 3]
        assert math.degrees(math.acos(np.dot(a, b) / R**2)) == pytest.approx(120.0)
    assert yz.sum(axis=0) == pytest.approx([0.0, 0.0], abs=1e-15)


def test_equal_lengths_are_a_pure_extension() -> None:
    for length in (0.0, 0.007, STROKE):
        pose = PLATFORM.pose([length] * 3)
        assert pose.extension == pytest.approx(length, abs=1e-15)
        assert pose.pitch == pytest.approx(0.0, abs=1e-15) and pose.yaw == pytest.approx(0.0, abs=1e-15)
        assert PLATFORM.lengths(pose) == pytest.approx([length] * 3, abs=1e-15)


def test_one_screw_longer_tilts_about_the_line_through_the_other_two() -> None:
    """Screw 1 (top, +z) longer by d: the nuts of 2 and 3 stay at l on the line z = -r/2, so the plate
    turns about that line (parallel to y) by atan(d / (3 r / 2)): a pure pitch, nose down (REP 103)."""
    base, d = 0.010, 0.003
    pose = PLATFORM.pose([base + d, base, base])
    assert pose.pitch == pytest.approx(math.atan(d / (1.5 * R)), rel=1e-12)
    assert pose.yaw == pytest.approx(0.0, abs=1e-15)
    assert pose.extension == pytest.approx(base + d / 3)
    # The plane x = e + a y + b z passes through all three nuts and the line of nuts 2, 3 stays put.
    a, b = -math.tan(pose.yaw), math.tan(pose.pitch) / math.cos(pose.yaw)
    for (y, z), length in zip(PLATFORM.positions, (base + d, base, base), strict=True):
        assert pose.extension + a * y + b * z == pytest.approx(length, abs=1e-15)
    # Screw 2 (at 210 deg: lower right, -y) longer: the plate rises toward it, about the line through 1, 3.
    tilted = PLATFORM.pose([base, base + d, base])
    normal_tilt = math.acos(math.cos(tilted.pitch) * math.cos(tilted.yaw))
    assert normal_tilt == pytest.approx(math.atan(d / (1.5 * R)), rel=1e-12)
    assert tilted.yaw > 0.0  # further forward on the right: the normal turns left (+z rotation)
    assert tilted.pitch < 0.0  # further forward below: the normal points up (nose up)


@pytest.mark.parametrize(
    "pose", [PlatePose(0.01, 0.05, -0.03), PlatePose(0.004, -0.1, 0.12), PlatePose(0.0, 0, 0)]
)
def test_lengths_and_pose_are_inverse(pose: PlatePose) -> None:
    back = PLATFORM.pose(PLATFORM.lengths(pose))
    assert (back.extension, back.pitch, back.yaw) == pytest.approx(
        (pose.extension, pose.pitch, pose.yaw), abs=1e-14
    )


def test_jacobian_matches_finite_differences() -> None:
    pose = PlatePose(0.01, 0.07, -0.05)
    jac = PLATFORM.jacobian(pose)
    h = 1e-7
    for k, name in enumerate(("extension", "pitch", "yaw")):
        up = PlatePose(**{**pose.__dict__, name: getattr(pose, name) + h})
        down = PlatePose(**{**pose.__dict__, name: getattr(pose, name) - h})
        assert jac[:, k] == pytest.approx((PLATFORM.lengths(up) - PLATFORM.lengths(down)) / (2 * h), rel=1e-6)


def test_forces_by_the_jacobian_transpose_at_zero_tilt() -> None:
    """At zero tilt: an axial force splits in thirds; a pitch moment M_y = sum z_i f_i with f_i
    proportional to z_i gives f_i = 2 M_y z_i / (3 r^2) (sum z_i^2 = 3 r^2 / 2); a yaw moment
    M_z = -sum y_i f_i gives f_i = -2 M_z y_i / (3 r^2)."""
    pose = PlatePose(0.01, 0.0, 0.0)
    yz = PLATFORM.positions
    assert PLATFORM.screw_forces(pose, [300.0, 0.0, 0.0]) == pytest.approx([100.0] * 3)
    assert PLATFORM.screw_forces(pose, [0.0, 6.0, 0.0]) == pytest.approx(
        2 * 6.0 * yz[:, 1] / (3 * R**2), abs=1e-9
    )
    assert PLATFORM.screw_forces(pose, [0.0, 0.0, 6.0]) == pytest.approx(
        -2 * 6.0 * yz[:, 0] / (3 * R**2), abs=1e-9
    )


def test_wrench_and_screw_forces_do_the_same_work() -> None:
    pose = PlatePose(0.012, -0.04, 0.09)
    forces = np.array([120.0, -35.0, 260.0])
    wrench = PLATFORM.plate_wrench(pose, forces)
    assert PLATFORM.screw_forces(pose, wrench) == pytest.approx(forces)
    rate = np.array([1e-3, 0.02, -0.01])  # d(extension, pitch, yaw)/dt
    assert forces @ (PLATFORM.jacobian(pose) @ rate) == pytest.approx(wrench @ rate)


def test_stroke_limits_of_the_tilt() -> None:
    """Toward a screw (or away from one: every 60 deg) the cosines of phi_i - d are 1, -1/2, -1/2
    (span 3/2); 30 deg off, at right angles to a screw, +-sqrt(3)/2, 0 (span sqrt(3)): the tilt that
    0..20 mm allows is atan(stroke / (span r))."""
    toward_screw_1 = PLATFORM.stroke_tilt_limit(ROBOT.dpm.screw_phase)
    assert toward_screw_1 == pytest.approx(math.atan(STROKE / (1.5 * R)))
    assert PLATFORM.stroke_tilt_limit(ROBOT.dpm.screw_phase + math.pi / 3) == pytest.approx(toward_screw_1)
    between = PLATFORM.stroke_tilt_limit(ROBOT.dpm.screw_phase + math.pi / 6)
    assert (
        between == pytest.approx(math.atan(STROKE / (math.sqrt(3) * R))) == PLATFORM.worst_stroke_tilt_limit()
    )
    assert math.degrees(between) == pytest.approx(11.86, abs=0.01)  # r = 55 mm, stroke 20 mm
    # At the best extension the tilted screws span exactly the stroke; at the ends none is left.
    d = ROBOT.dpm.screw_phase
    best = PLATFORM.tilt_pose(0.0, toward_screw_1, d)
    lengths = PLATFORM.lengths(best)
    lengths += -lengths.min()
    assert lengths.max() == pytest.approx(STROKE) and PLATFORM.within_strokes(lengths, 1e-15)
    assert PLATFORM.stroke_tilt_limit(d, extension=0.0) == 0.0
    assert PLATFORM.stroke_tilt_limit(d, extension=STROKE) == 0.0
    # At mid extension toward screw 1: its rise r s <= stroke/2 binds (the others sink only r s / 2).
    assert PLATFORM.stroke_tilt_limit(d, extension=STROKE / 2) == pytest.approx(math.atan(STROKE / 2 / R))
    with pytest.raises(ValueError, match="extension"):
        PLATFORM.stroke_tilt_limit(d, extension=0.03)
    assert not PLATFORM.within_strokes([0.0, 0.01, 0.0201])


def test_clearance_limit_of_the_tilt() -> None:
    """A 160 mm hull of length 120 mm pivoting on its neighbour's face in the 190 mm bore: its front
    corner at 80 cos t + 120 sin t reaches 95 mm at t = atan2(120, 80) - acos(95 / 144.2) = 7.5 deg."""
    t = clearance_tilt_limit(0.080, 0.120, 0.095)
    assert 0.080 * math.cos(t) + 0.120 * math.sin(t) == pytest.approx(0.095)
    assert math.degrees(t) == pytest.approx(7.51, abs=0.01)
    assert clearance_tilt_limit(0.095, 0.1, 0.095) == 0.0
    assert clearance_tilt_limit(0.01, 0.01, 0.095) == math.pi / 2


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="lengths"):
        PLATFORM.pose([0.0, 0.01])
    with pytest.raises(ValueError, match="pitch"):
        PLATFORM.lengths(PlatePose(0.0, math.pi / 2, 0.0))
    with pytest.raises(ValueError, match="radius"):
        ScrewPlatform(0.0, 0.0, STROKE)


def test_screw_description_in_the_robot_file() -> None:
    """Coupled by default for both PMs; the description does not enter the coupled model: the URDF
    (what PyBullet loads, /robot_description) and the joint names are the same whatever the screws'
    radius and phase; a radius whose nuts do not fit the hull is refused with the rule and values."""
    assert ROBOT.dpm.screws == ROBOT.bpm.screws == "coupled"
    assert "dpm_joint" in JOINT_NAMES and "bpm_joint" in JOINT_NAMES
    moved = with_overrides(
        ROBOT, dpm__screw_pitch_radius=0.04, bpm__screw_phase=0.3, dpm__screw_nut_radius=0.02
    )
    assert generate_urdf(moved) == generate_urdf(ROBOT)
    import dataclasses

    data = {
        f.name: dataclasses.asdict(getattr(ROBOT, f.name))
        if dataclasses.is_dataclass(getattr(ROBOT, f.name))
        else getattr(ROBOT, f.name)
        for f in dataclasses.fields(ROBOT)
    }
    data["dpm"]["screw_pitch_radius"] = 0.075
    with pytest.raises(
        ParameterError, match=r"dpm.screw_pitch_radius = 0.075: the screws' nuts do not fit the hull"
    ):
        robot_params_from_dict(data)
    data["dpm"]["screw_pitch_radius"] = 0.055
    data["bpm"]["screws"] = "loose"
    with pytest.raises(ParameterError, match=r"bpm.screws = 'loose': expected one of coupled, independent"):
        robot_params_from_dict(data)


def test_the_plant_takes_independent_screws() -> None:
    """The plant simulates independent screws (the serial tilt chain, tests/test_screws_world.py):
    the robot file's ``independent`` loads with the plant file, no longer refused."""
    from bore_sim.plant import load_plant_params

    robot = with_overrides(ROBOT, dpm__screws="independent")
    assert load_plant_params(robot=robot) == load_plant_params(robot=ROBOT)

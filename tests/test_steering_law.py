"""The steering law (bore_control.steering_law): hand-derived pure-pursuit cases, each limit, the end of
the plan, and closed loops with a kinematic stand-in of the bore (the head bores the commanded
curvature over one stroke per cycle)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from bore_control.plan import load_plan
from bore_control.steering_law import SteeringLimits, steer
from scipy.spatial.transform import Rotation

pytestmark = pytest.mark.unit

PLANS = Path(__file__).resolve().parents[1] / "docs" / "plans"
STRAIGHT = load_plan(PLANS / "straight_1m.yaml")
ARC = load_plan(PLANS / "arc_r2m_30deg.yaml")
DEFAULT_LIMITS = SteeringLimits()


def test_on_the_axis_and_aligned_no_tilt() -> None:
    cmd = steer(STRAIGHT, [0.3, 0.0, 0.0], np.eye(3))
    assert (cmd.pitch, cmd.yaw, cmd.curvature, cmd.limited) == (0.0, 0.0, 0.0, "")
    assert cmd.s == pytest.approx(0.3, abs=1e-4) and not cmd.end_reached


def test_right_of_a_straight_plan_it_turns_left_by_the_pursuit_circle() -> None:
    limits = SteeringLimits(lookahead=0.09, max_tilt_step=1.0)
    cmd = steer(STRAIGHT, [0.3, -0.002, 0.0], np.eye(3), limits)
    # target 0.09 m ahead on the axis: v = (0.09, 0.002, 0), kappa = 2 sin(a) / |v| = 2 * 0.002 / |v|^2
    kappa = 2 * 0.002 / (0.09**2 + 0.002**2)
    assert cmd.curvature == pytest.approx(kappa, rel=1e-6)
    assert cmd.yaw == pytest.approx(
        limits.tilt_per_curvature * kappa, rel=1e-6
    ) and cmd.pitch == pytest.approx(0)
    assert cmd.lateral_error == pytest.approx(-0.002, abs=1e-9) and cmd.vertical_error == pytest.approx(
        0, abs=1e-12
    )


def test_below_the_plan_it_pitches_up() -> None:
    cmd = steer(STRAIGHT, [0.3, 0.0, -0.004], np.eye(3))
    assert cmd.pitch < 0 and cmd.yaw == pytest.approx(0, abs=1e-12)  # REP 103: negative pitch climbs
    assert cmd.vertical_error == pytest.approx(-0.004, abs=1e-9)


def test_on_a_plan_arc_it_asks_for_the_arc_curvature() -> None:
    """The head on the circle, tangent to it: the pursuit circle is the plan's, kappa = 1 / R."""
    at = ARC.sample(s=[0.6])
    cmd = steer(ARC, at.position[0], at.frame[0], SteeringLimits(max_tilt_step=1.0))
    assert cmd.curvature == pytest.approx(0.5, rel=1e-3)
    assert cmd.yaw == pytest.approx(0.15 * 0.5, rel=1e-3) and cmd.pitch == pytest.approx(0.0, abs=1e-9)
    assert abs(cmd.lateral_error) < 1e-6


def test_the_head_frame_is_what_counts() -> None:
    """A head rolled by 90 degrees about its axis: a left turn is about its own y, so it is a pitch."""
    rolled = Rotation.from_euler("x", 90, degrees=True).as_matrix()
    at = ARC.sample(s=[0.6])
    cmd = steer(ARC, at.position[0], at.frame[0] @ rolled, SteeringLimits(max_tilt_step=1.0))
    assert abs(cmd.pitch) == pytest.approx(0.075, rel=1e-3) and cmd.yaw == pytest.approx(0.0, abs=1e-9)


def test_each_limit_binds_and_is_named() -> None:
    far = [0.3, -0.05, 0.0]  # 50 mm off: the pursuit circle is far tighter than the plan's radius
    cmd = steer(STRAIGHT, far, np.eye(3), SteeringLimits(max_tilt=1.0, max_tilt_step=1.0))
    assert cmd.limited == "curvature" and cmd.curvature == pytest.approx(1.0)  # 1 / the 1 m radius
    cmd = steer(STRAIGHT, far, np.eye(3), SteeringLimits(max_tilt=math.radians(2), max_tilt_step=1.0))
    assert cmd.limited == "tilt" and math.hypot(cmd.pitch, cmd.yaw) == pytest.approx(math.radians(2))
    cmd = steer(
        STRAIGHT, far, np.eye(3), SteeringLimits(max_tilt_step=math.radians(0.5)), previous_tilt=(0.0, 0.01)
    )
    assert cmd.limited == "tilt step" and cmd.yaw == pytest.approx(0.01 + math.radians(0.5))
    behind = Rotation.from_euler("z", 180, degrees=True).as_matrix()  # facing back: turn as hard as allowed
    cmd = steer(STRAIGHT, [0.3, -0.001, 0.0], behind, SteeringLimits(max_tilt=1.0, max_tilt_step=1.0))
    assert cmd.limited == "curvature"
    with pytest.raises(ValueError, match=r"lookahead = 0: out of range, valid range \(0, inf\)"):
        SteeringLimits(lookahead=0)
    with pytest.raises(ValueError, match="max_tilt = nan"):
        SteeringLimits(max_tilt=float("nan"))


def test_the_end_of_the_plan() -> None:
    assert steer(STRAIGHT, [0.999, 0.0, 0.0], np.eye(3)).end_reached
    cmd = steer(STRAIGHT, [0.95, -0.002, 0.0], np.eye(3))  # the target beyond the end: on the last tangent
    assert not cmd.end_reached and cmd.yaw > 0


def bore(
    plan_name: str,
    start_offset: tuple[float, float, float],
    cycles: int,
    stroke: float = 0.018,
    limits: SteeringLimits = DEFAULT_LIMITS,
) -> tuple[np.ndarray, list]:
    """A kinematic stand-in of the plant: per cycle the head bores an arc of the curvature its tilt
    asks (|tilt| / tilt_per_curvature, about the tilt's axis) over one stroke. Returns the plan's
    distance to the head after each cycle (lateral, vertical errors) and the commands."""
    plan = load_plan(PLANS / f"{plan_name}.yaml")
    p, r = plan.start_position + np.asarray(start_offset), plan.start_frame.copy()
    tilt = (0.0, 0.0)
    errors, commands = [], []
    for _ in range(cycles):
        cmd = steer(plan, p, r, limits, tilt)
        commands.append(cmd)
        if cmd.end_reached:
            break
        tilt = (cmd.pitch, cmd.yaw)
        axis_local = np.array([0.0, tilt[0], tilt[1]])
        magnitude = float(np.linalg.norm(axis_local))
        kappa = magnitude / limits.tilt_per_curvature
        for _ in range(10):  # the stroke in 10 sub-steps, each a chord along the mid heading
            ds = stroke / 10
            turn = Rotation.from_rotvec(axis_local * (kappa * ds / max(magnitude, 1e-300))).as_matrix()
            half = Rotation.from_rotvec(axis_local * (kappa * ds / 2 / max(magnitude, 1e-300))).as_matrix()
            p = p + ds * (r @ half)[:, 0]
            r = r @ turn
        errors.append((cmd.lateral_error, cmd.vertical_error))
    return np.array(errors), commands


def test_closed_loop_on_the_arc_plan_stays_within_a_millimetre() -> None:
    errors, commands = bore("arc_r2m_30deg", (0.0, 0.0, 0.0), cycles=200)
    assert commands[-1].end_reached  # 1.247 m in about 70 strokes of 18 mm
    assert np.max(np.abs(errors)) < 1e-3, np.max(np.abs(errors))


def test_closed_loop_closes_an_offset_and_follows_the_climb() -> None:
    errors, commands = bore("climb_5deg", (0.0, 0.005, -0.004), cycles=200)
    assert commands[-1].end_reached
    assert np.all(np.abs(errors[-20:]) < 5e-4), errors[-20:]  # the last 0.36 m within half a millimetre
    errors, _ = bore("s_bend", (0.0, 0.0, 0.0), cycles=200)
    assert np.max(np.abs(errors)) < 1e-3, np.max(np.abs(errors))

"""The bore plan (bore_control.plan): each segment kind against hand-derived geometry, the shipped
example plans, the tangent's continuity across segments, every refusal, and the nav_msgs/Path."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bore_control.plan import (
    PROVISIONAL_MIN_RADIUS_M,
    PlanError,
    load_plan,
    plan_from_dict,
)

pytestmark = pytest.mark.unit

PLANS = Path(__file__).resolve().parents[1] / "docs" / "plans"
LEVEL = {"position": [0.0, 0.0, 0.0], "azimuth": 0.0, "elevation": 0.0}


def plan(*segments: dict, start: dict | None = None, units: dict | None = None, **kw: Any) -> Any:
    data = {
        "units": units or {"length": "m", "angle": "deg"},
        "start": start or LEVEL,
        "segments": list(segments),
    }
    return plan_from_dict(data, **kw)


def test_a_straight_has_its_length_and_keeps_its_heading() -> None:
    p = plan({"straight": {"length": 0.75}}, start={"position": [1, 2, 3], "azimuth": 90, "elevation": 0})
    assert p.length == pytest.approx(0.75)
    samples = p.sample(0.05)
    np.testing.assert_allclose(samples.position[-1], [1.0, 2.75, 3.0], atol=1e-12)
    np.testing.assert_allclose(samples.tangent, np.tile([0.0, 1.0, 0.0], (len(samples.s), 1)), atol=1e-12)
    assert np.all(samples.curvature == 0.0)
    # the arc length between samples is the distance between them (a straight line)
    np.testing.assert_allclose(np.linalg.norm(np.diff(samples.position, axis=0), axis=1), np.diff(samples.s))


def test_a_millimetre_plan_is_the_same_as_in_metres() -> None:
    mm = plan({"straight": {"length": 500}}, units={"length": "mm", "angle": "rad"})
    assert mm.length == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("axis", "side"),
    [
        ([0, 0, 1], (0.0, 1.0, 0.0)),
        ([0, 0, -1], (0.0, -1.0, 0.0)),
        ([0, -1, 0], (0.0, 0.0, 1.0)),
        ([0, 1, 0], (0.0, 0.0, -1.0)),
    ],
)
def test_an_arc_ends_where_the_circle_says(axis: list[int], side: tuple[float, ...]) -> None:
    """Radius R, angle a, from the origin along +x: end at R sin a ahead and R (1 - cos a) to the side
    (left for +z, up for -y), heading turned by a; curvature 1/R; length R a."""
    radius, angle = 2.0, math.radians(30.0)
    p = plan({"arc": {"radius": radius, "angle": 30.0, "axis": axis}})
    assert p.length == pytest.approx(radius * angle)
    position, frame = p.end_pose()
    expected = radius * math.sin(angle) * np.array([1.0, 0, 0]) + radius * (1 - math.cos(angle)) * np.array(
        side
    )
    np.testing.assert_allclose(position, expected, atol=1e-12)
    np.testing.assert_allclose(
        frame[:, 0], math.cos(angle) * np.array([1.0, 0, 0]) + math.sin(angle) * np.array(side), atol=1e-12
    )
    samples = p.sample(0.01)
    np.testing.assert_allclose(samples.curvature, 1.0 / radius)
    # every sample lies on the circle of radius R about the centre R * side
    centre = radius * np.array(side)
    np.testing.assert_allclose(np.linalg.norm(samples.position - centre, axis=1), radius, atol=1e-12)
    # the frames stay orthonormal and right-handed
    np.testing.assert_allclose(np.linalg.det(samples.frame), 1.0, atol=1e-12)


def test_the_arc_axis_is_in_the_local_frame() -> None:
    """After a 90 degree left turn, a climb (axis -y local) still climbs: z rises, the heading is +y."""
    p = plan(
        {"arc": {"radius": 1.0, "angle": 90, "axis": [0, 0, 1]}},
        {"arc": {"radius": 1.0, "angle": 10, "axis": [0, -1, 0]}},
    )
    _, frame = p.end_pose()
    np.testing.assert_allclose(
        frame[:, 0], [0.0, math.cos(math.radians(10)), math.sin(math.radians(10))], atol=1e-12
    )


def test_start_azimuth_and_elevation() -> None:
    p = plan({"straight": {"length": 1.0}}, start={"position": [0, 0, 0], "azimuth": 90, "elevation": 5})
    position, _ = p.end_pose()
    e = math.radians(5)
    np.testing.assert_allclose(position, [0.0, math.cos(e), math.sin(e)], atol=1e-12)


@pytest.mark.parametrize(
    ("name", "length", "end", "heading"),
    [
        ("straight_1m", 1.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        (
            "arc_r2m_30deg",
            0.2 + 2 * math.pi / 6,
            (0.2 + 1.0, 2 * (1 - math.cos(math.pi / 6)), 0.0),
            (math.cos(math.pi / 6), 0.5, 0.0),
        ),
        (
            "s_bend",
            0.4 + 2 * 2 * math.radians(15),
            (0.4 + 2 * 2 * math.sin(math.radians(15)), 2 * 2 * (1 - math.cos(math.radians(15))), 0.0),
            (1.0, 0.0, 0.0),
        ),
        (
            "climb_5deg",
            0.7 + 2 * math.radians(5),
            (
                0.2 + 2 * math.sin(math.radians(5)) + 0.5 * math.cos(math.radians(5)),
                0.0,
                2 * (1 - math.cos(math.radians(5))) + 0.5 * math.sin(math.radians(5)),
            ),
            (math.cos(math.radians(5)), 0.0, math.sin(math.radians(5))),
        ),
    ],
)
def test_the_example_plans(name: str, length: float, end: tuple, heading: tuple) -> None:
    p = load_plan(PLANS / f"{name}.yaml")
    assert p.length == pytest.approx(length, abs=1e-12)
    position, frame = p.end_pose()
    np.testing.assert_allclose(position, end, atol=1e-12)
    np.testing.assert_allclose(frame[:, 0], heading, atol=1e-12)


@pytest.mark.parametrize("name", ["arc_r2m_30deg", "s_bend", "climb_5deg"])
def test_the_tangent_is_continuous_across_segments(name: str) -> None:
    """Across every joint the tangent turns by no more than the curvature allows over the step, and the
    position has no jump: the path is C1."""
    p = load_plan(PLANS / f"{name}.yaml")
    step = 1e-4
    joints = np.cumsum(p.lengths)[:-1]
    for s in joints:
        samples = p.sample(s=[s - step, s, s + step])
        turn = np.degrees(
            np.arccos(np.clip(np.sum(samples.tangent[:-1] * samples.tangent[1:], axis=1), -1, 1))
        )
        assert np.all(turn <= np.degrees(step / 2.0) + 1e-9), (s, turn)  # R = 2 m: at most step / R
        assert np.all(np.linalg.norm(np.diff(samples.position, axis=0), axis=1) <= step + 1e-12)


def test_waypoints_pass_through_their_points_smoothly() -> None:
    points = [[0.4, 0.02, 0.0], [0.8, 0.06, 0.01], [1.2, 0.08, 0.01]]
    p = plan({"straight": {"length": 0.2}}, {"waypoints": {"points": points}})
    samples = p.sample(0.001)
    for point in points:
        target = np.array(point) + [0.2, 0.0, 0.0]
        assert np.min(np.linalg.norm(samples.position - target, axis=1)) < 1e-3  # within the sampling step
    # the curve leaves along the incoming tangent
    start = p.sample(s=[0.2, 0.2001])
    np.testing.assert_allclose(start.tangent[0], [1.0, 0.0, 0.0], atol=1e-9)
    # arc length: successive samples are ~step apart (a unit-speed parameter)
    np.testing.assert_allclose(np.linalg.norm(np.diff(samples.position, axis=0), axis=1), 0.001, rtol=2e-3)
    # the curvature agrees with the tangent's turning rate
    i = len(samples.s) // 2
    dt = np.linalg.norm(samples.tangent[i + 1] - samples.tangent[i - 1]) / (
        samples.s[i + 1] - samples.s[i - 1]
    )
    assert dt == pytest.approx(samples.curvature[i], rel=1e-2)
    np.testing.assert_allclose(np.linalg.det(samples.frame), 1.0, atol=1e-9)
    # the same frame whichever samples are asked for
    one = p.sample(s=[0.9])
    np.testing.assert_allclose(one.frame[0], p.sample(s=[0.5, 0.9]).frame[1], atol=1e-12)


def test_nearest_finds_the_arc_length_of_a_point() -> None:
    p = load_plan(PLANS / "arc_r2m_30deg.yaml")
    s_true = 0.7
    point = p.sample(s=[s_true]).position[0] + 0.01 * p.sample(s=[s_true]).frame[0][:, 1]  # 10 mm to the side
    assert p.nearest(point) == pytest.approx(s_true, abs=2e-4)


def refusal(data: Any, **kw: Any) -> str:
    with pytest.raises(PlanError) as exc:
        plan_from_dict(data, "test.yaml", **kw)
    return str(exc.value)


def doc(*segments: Any, start: Any = None, units: Any = None) -> dict:
    return {
        "units": units if units is not None else {"length": "m", "angle": "deg"},
        "start": start if start is not None else dict(LEVEL),
        "segments": list(segments),
    }


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            doc({"arc": {"radius": 0.5, "angle": 30, "axis": [0, 0, 1]}}),
            f"segment 0 (arc).radius = 0.5: out of range, valid range [{PROVISIONAL_MIN_RADIUS_M:g}, inf)",
        ),
        (
            doc(
                {"straight": {"length": 0.1}},
                {"arc": {"radius": 500, "angle": 10, "axis": [0, 0, 1]}},
                units={"length": "mm", "angle": "deg"},
            ),
            "segment 1 (arc).radius = 500: out of range, valid range [1000, inf)",
        ),
        (
            doc({"straight": {"length": -1.0}}),
            "segment 0 (straight).length = -1: out of range, valid range (0, inf)",
        ),
        (doc({"straight": {"length": 0}}), "segment 0 (straight).length = 0: out of range"),
        (
            doc({"straight": {"length": "1 m"}}),
            "segment 0 (straight).length = '1 m': expected a finite number",
        ),
        (
            doc({"straight": {"length": float("nan")}}),
            "segment 0 (straight).length = nan: expected a finite number",
        ),
        (
            doc({"straight": {"length": 1, "width": 2}}),
            "segment 0 (straight).width: unknown key, valid keys length",
        ),
        (doc({"arc": {"radius": 2, "angle": 30}}), "segment 0 (arc).axis: missing"),
        (
            doc({"arc": {"radius": 2, "angle": 30, "axis": [0, 0, 0]}}),
            "segment 0 (arc).axis = [0.0, 0.0, 0.0]: a zero vector",
        ),
        (
            doc({"arc": {"radius": 2, "angle": 30, "axis": [1, 0, 1]}}),
            "segment 0 (arc).axis = [1.0, 0.0, 1.0]: x component 1 must be 0",
        ),
        (
            doc({"arc": {"radius": 2, "angle": 30, "axis": [0, 1]}}),
            "segment 0 (arc).axis = [0, 1]: expected a list of 3 numbers",
        ),
        (
            doc({"arc": {"radius": 2, "angle": -30, "axis": [0, 0, 1]}}),
            "segment 0 (arc).angle = -30: out of range, valid range (0, 360]",
        ),
        (
            doc({"arc": {"radius": 2, "angle": 400, "axis": [0, 0, 1]}}),
            "segment 0 (arc).angle = 400: out of range",
        ),
        (
            doc({"spiral": {"length": 1}}),
            "segment 0 (spiral): unknown segment kind, valid kinds straight, arc, waypoints",
        ),
        (doc({"straight": {"length": 1}, "arc": {"radius": 2}}), "segment 0 = "),
        (doc({"straight": 1.0}), "segment 0 (straight) = 1.0: expected a mapping"),
        (doc({"waypoints": {"points": []}}), "segment 0 (waypoints).points = []: expected a non-empty list"),
        (
            doc({"waypoints": {"points": [[0.5, 0, 0], [0.5, 0, 0]]}}),
            "segment 0 (waypoints).points[1] = [0.5, 0.0, 0.0]: coincides with the point before it",
        ),
        (
            doc({"waypoints": {"points": [[0, 0, 0]]}}),
            "segment 0 (waypoints).points[0] = [0.0, 0.0, 0.0]: coincides",
        ),
        (
            doc({"waypoints": {"points": [[0.3, 0.0, 0.0], [0.35, 0.2, 0.0]]}}),
            "segment 0 (waypoints).points: the curve's smallest radius",
        ),
        (doc(), "segments = []: expected a non-empty list of segments"),
        (
            doc({"straight": {"length": 1}}, units={"length": "ft", "angle": "deg"}),
            "units.length = 'ft': unknown, valid values m, mm",
        ),
        (
            doc({"straight": {"length": 1}}, units={"length": "m", "angle": "grad"}),
            "units.angle = 'grad': unknown, valid values deg, rad",
        ),
        (doc({"straight": {"length": 1}}, units={"length": "m"}), "units.angle: missing"),
        (
            doc({"straight": {"length": 1}}, start={"position": [0, 0], "azimuth": 0, "elevation": 0}),
            "start.position = [0, 0]: expected a list of 3 numbers",
        ),
        (
            doc({"straight": {"length": 1}}, start={"position": [0, 0, 0], "azimuth": 0, "elevation": 90}),
            "start.elevation = 90: out of range, valid range (-90, 90)",
        ),
        (
            doc({"straight": {"length": 1}}, start={"position": [0, 0, 0], "azimuth": 0, "roll": 0}),
            "start.roll: unknown key, valid keys position, azimuth, elevation",
        ),
        (
            {**doc({"straight": {"length": 1}}), "name": "x"},
            "plan.name: unknown key, valid keys units, start, segments",
        ),
        ({"segments": []}, "plan.units: missing"),
        ([1, 2], "expected a mapping with keys units, start, segments"),
    ],
)
def test_every_refusal_names_segment_parameter_value_and_range(data: Any, message: str) -> None:
    text = refusal(data)
    assert "invalid plan test.yaml" in text
    assert message in text, text


def test_every_problem_is_named_at_once() -> None:
    text = refusal(
        doc({"straight": {"length": -1}}, {"arc": {"radius": 0.1, "angle": 30, "axis": [0, 0, 0]}})
    )
    assert "segment 0 (straight).length = -1" in text
    assert "segment 1 (arc).radius = 0.1" in text
    assert "segment 1 (arc).axis" in text


def test_the_minimum_radius_is_a_parameter() -> None:
    data = doc({"arc": {"radius": 0.5, "angle": 30, "axis": [0, 0, 1]}})
    assert plan_from_dict(data, min_radius=0.4).length == pytest.approx(0.5 * math.pi / 6)
    assert "valid range [3, inf)" in refusal(
        doc({"arc": {"radius": 2, "angle": 30, "axis": [0, 0, 1]}}), min_radius=3
    )


def test_a_file_that_cannot_be_read_or_parsed(tmp_path: Path) -> None:
    with pytest.raises(PlanError, match="cannot read the file"):
        load_plan(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("segments: [\n")
    with pytest.raises(PlanError, match="not valid YAML"):
        load_plan(bad)


def test_the_plan_as_a_nav_msgs_path() -> None:
    from bore_control.plan_path import plan_to_path

    p = load_plan(PLANS / "arc_r2m_30deg.yaml")
    path = plan_to_path(p, step=0.01)
    assert path.header.frame_id == "tunnel"
    assert len(path.poses) == math.ceil(p.length / 0.01) + 1
    last = path.poses[-1].pose
    assert (last.position.x, last.position.y) == pytest.approx(
        (1.2, 2 * (1 - math.cos(math.pi / 6))), abs=1e-12
    )
    # the orientation's yaw is the heading: 30 degrees at the end
    yaw = 2 * math.atan2(last.orientation.z, last.orientation.w)
    assert math.degrees(yaw) == pytest.approx(30.0, abs=1e-9)


def test_the_plan_node_publishes_the_plan_latched() -> None:
    import time

    import rclpy
    from bore_common.qos import LATCHED_QOS
    from bore_control.plan_node import PlanNode
    from conftest import ros_init
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    if not rclpy.ok():
        ros_init()
    node = PlanNode(parameter_overrides=[Parameter("plan_file", value=str(PLANS / "s_bend.yaml"))])
    late = rclpy.create_node("plan_late_joiner")  # created after the one publication: latched
    got: list[PathMsg] = []
    late.create_subscription(PathMsg, "/bore/plan", got.append, LATCHED_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(late)
    end = time.monotonic() + 20.0
    while not got and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    late.destroy_node()
    assert len(got) == 1
    last = got[0].poses[-1].pose.position
    assert (last.x, last.y) == pytest.approx(
        (0.4 + 4 * math.sin(math.radians(15)), 4 * (1 - math.cos(math.radians(15))))
    )
    with pytest.raises(
        PlanError, match=r"segment 1 \(arc\).radius = 2: out of range, valid range \[3, inf\)"
    ):
        PlanNode(
            parameter_overrides=[
                Parameter("plan_file", value=str(PLANS / "s_bend.yaml")),
                Parameter("min_radius", value=3.0),
            ]
        )
    with pytest.raises(ValueError, match="a plan file is required"):
        PlanNode()

"""End to end, open-loop steering in the graph: ``bringup --screws independent --steer 2,0`` (the quick
cycle, every node in one process over ROS topics) is the in-process loop's computation, and its bag
shows the steered robot: /bore/path, the screws on /joint_states, the curved tunnel on /sim/markers.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bore_bringup.summary import comparable
from bringup_missions import assert_no_tick_timed_out, bringup_mission

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]


@pytest.fixture(scope="module")
def steered_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess, dict]:
    return bringup_mission(tmp_path_factory, "steered_mission")


@pytest.fixture(scope="module")
def steered_inprocess(inprocess_steered_quick_run: dict[str, Any]) -> dict[str, Any]:
    """The in-process command's summary of the same mission (conftest: shared with test_steer.py)."""
    assert inprocess_steered_quick_run["returncode"] == 0, inprocess_steered_quick_run["stderr"]
    return json.loads((Path(inprocess_steered_quick_run["out"]) / "summary.json").read_text())


def _bag(out: Path, topics: tuple[str, ...]) -> dict[str, list[Any]]:
    from bore_sim.mission.bagio import make_typestore
    from rosbags.rosbag2 import Reader

    store = make_typestore()
    msgs: dict[str, list[Any]] = {t: [] for t in topics}
    with Reader(out / "bag") as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            msgs[conn.topic].append(store.deserialize_cdr(raw, conn.msgtype))
    return msgs


def test_steered_graph_equals_the_in_process_loop(steered_run: tuple, steered_inprocess: dict) -> None:
    """The same computation: every figure of the summary, the bored axis and its radius included."""
    out, proc, graph = steered_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_no_tick_timed_out(steered_run)
    assert graph["reached_done"] and graph["cycles_completed"] == 1
    assert graph["advancement_mm"] == steered_inprocess["advancement_mm"]
    assert graph["bore_path"] == steered_inprocess["bore_path"] and len(graph["bore_path"]) > 10
    assert graph["steer"]["pitch_deg"] == 2.0 and graph["curvature_radius_m"] is not None
    assert comparable(graph) == comparable(steered_inprocess)
    assert (out / "bore_path.png").stat().st_size > 0
    # the tilts reached the propulsion controllers as their parameters
    nodes = graph["run"]["nodes"]
    assert nodes["dpm_controller"]["parameters"]["tilt_pitch"] == pytest.approx(math.radians(2.0), abs=1e-15)
    assert nodes["bpm_controller"]["parameters"]["tilt_pitch"] == pytest.approx(
        math.radians(graph["steer"]["bpm_pitch_deg"]), abs=1e-8
    )
    assert nodes["simulator"]["parameters"]["stop_on_jam"] is True


def test_steered_bag_shows_the_bore_and_the_screws(steered_run: tuple) -> None:
    """/bore/path (latched, frame tunnel, only when a section was cut), the three screws of each PM on
    /joint_states beside the tilt chain's joints, the swept bore as a tube on /sim/markers."""
    out, _proc, graph = steered_run
    msgs = _bag(out, ("/bore/path", "/joint_states", "/sim/markers"))
    paths = msgs["/bore/path"]
    assert paths and all(p.header.frame_id == "tunnel" for p in paths)
    counts = [len(p.poses) for p in paths]
    assert counts == sorted(counts) and len(set(counts)) == len(counts), (
        "a message only when a section was cut"
    )
    ticks = graph["run"]["topic_counts"]["/sim/module_positions"]
    assert len(paths) < ticks / 20, (len(paths), ticks)
    dt = 1.0 / graph["run"]["mission"]["control_rate_hz"]
    end = graph["mission_end_tick"] * dt
    last = [p for p in paths if p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec <= end + 1e-9][-1]
    axis = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z] for q in last.poses])
    assert np.round(axis, 7).tolist() == graph["bore_path"]
    js = msgs["/joint_states"][-1]
    names = list(js.name)
    for m in ("dpm", "bpm"):
        screws = [names.index(f"{m}_screw_{i}_joint") for i in (1, 2, 3)]
        chain = [names.index(f"{m}_{j}") for j in ("joint", "yaw_joint", "pitch_joint")]
        assert min(screws) > max(chain)  # beside the URDF's joints, after them
        lengths = np.asarray(js.position)[screws]
        # the plate's extension is the screws' mean (screw_platform), and the DPM's plate is tilted
        assert float(lengths.mean()) == pytest.approx(float(js.position[chain[0]]), abs=1e-9)
        assert float(np.ptp(lengths)) > 1e-3
    # /tf is what robot_state_publisher would make of /joint_states and the URDF: the tilt chain's joints
    # place the links (the screws, no URDF joints, are skipped), the base pose is /tf's own
    from bore_sim.robot_tf import RobotTf

    urdf = _bag(out, ("/robot_description",))["/robot_description"][0].data
    robot_tf = RobotTf(urdf)
    tf = _bag(out, ("/tf",))["/tf"][-1]
    stamp = tf.transforms[0].header.stamp
    same = [
        j
        for j in msgs["/joint_states"]
        if (j.header.stamp.sec, j.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
    ]
    base = tf.transforms[0].transform
    expected = robot_tf.moving(
        robot_tf.positions_in_order(list(same[0].name), list(same[0].position)),
        (base.translation.x, base.translation.y, base.translation.z),
        (base.rotation.x, base.rotation.y, base.rotation.z, base.rotation.w),
    )
    for t, (xyz, rot) in zip(tf.transforms, expected, strict=True):
        a = t.transform
        assert (a.translation.x, a.translation.y, a.translation.z) == pytest.approx(xyz, abs=1e-12)
        assert (a.rotation.x, a.rotation.y, a.rotation.z, a.rotation.w) == pytest.approx(rot, abs=1e-12)
    assert "dpm_pitch_joint" in robot_tf.joint_names and "dpm_screw_1_joint" not in robot_tf.joint_names
    wall = [mk for mk in msgs["/sim/markers"][-1].markers if mk.ns == "tunnel_wall"]
    assert len(wall) == 1 and wall[0].type == 11 and len(wall[0].points) % 3 == 0  # TRIANGLE_LIST
    z = np.array([p.z for p in wall[0].points])
    from bore_description.params import load_robot_params

    radius = 0.5 * load_robot_params().geometry.drill_diameter
    assert z.min() < -radius - 1e-4, "the tube follows the bore below the start's axis"


def test_steered_bag_is_drawn_from_above_and_from_the_side(steered_run: tuple, tmp_path: Path) -> None:
    """robot_view draws each instant from above and from the side (the tilted head, the bored axis),
    and the mission video shows the bore from above and from the side."""
    from bore_sim.mission.bagio import read_bore_path, read_record
    from bore_sim.mission.robot_view import VIEWS, render
    from bore_sim.mission.video import render_video
    from PIL import Image

    out, _proc, graph = steered_run
    view = render(out / "bag", tmp_path / "view.png", instants=2)
    assert [v[1] for v in VIEWS] == [1, 2] and Image.open(view).size[1] > 800  # y and z, 4 panels stacked
    rec = read_record(out / "bag", 1.0 / graph["run"]["mission"]["control_rate_hz"])
    bore = read_bore_path(out / "bag")
    path, frames = render_video(rec, tmp_path, fps=10.0, speed=200.0, force_gif=True, bore=bore)
    assert frames >= 2 and path.stat().st_size > 0

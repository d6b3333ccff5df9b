"""End to end: the bringup runs the whole graph (every node its own process, lockstep): the paper's
default mission, and a graph stopped by SIGTERM or by a killed node.

The default mission (``default_run``: conftest.py, bringup_missions.py) runs once per session and is
the suite's one 3-cycle graph mission: its summary, its bag (every topic, the robot model, the TF
tree, forward kinematics), its video, and its equality with the in-process loop are read from it.
The composed 1-cycle mission's tests are in test_bringup_one_cycle_e2e.py.

Body-wall contacts: the default mission must have none (bound 0): the robot hangs on its pads
and at least one anchor holds at every tick.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bore_bringup.summary import comparable
from bore_sim.mission.bagio import read_record, topic_counts
from bore_sim.mission.recorder import KNOWN_TOPICS
from bringup_missions import BRINGUP, assert_no_tick_timed_out

# A mission's setup (its module fixture) can outlast `make test`'s 600 s per-test timeout on a loaded
# 2-core machine (the default mission is ~300 s sim at ~1x real time there).
pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]

BODY_WALL_CONTACT_BOUND = 0
STATE_TOPICS = ("/ehm/state", "/dpm/state", "/fam/state", "/bpm/state", "/bam/state")


def test_default_mission_reaches_done(default_run: tuple) -> None:
    out, proc, s = default_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["reached_done"] is True
    assert s["cycles_completed"] == 3 == s["cycles_target"]
    assert s["advancement_mm"] > 0
    assert len(s["advancement_per_cycle_mm"]) == 3
    for a in s["advancement_per_cycle_mm"]:
        assert 0 < a <= 20.0
    assert s["anchor_held_every_tick"] is True, s["ticks_without_held_anchor"]
    assert s["holding_force_n"] == 200.0
    assert s["body_wall_contact_ticks"] <= BODY_WALL_CONTACT_BOUND
    assert s["command_timeouts"] == 0
    for key in ("slip_mm", "peak_pad_force_n", "time_in_state_s", "sim_time_s", "wall_time_s"):
        assert key in s
    assert set(s["peak_pad_force_n"]) == {"fam_right", "fam_left", "bam_right", "bam_left"}
    # The table and the folder are printed; the figures are written.
    assert "Mission summary" in proc.stdout and str(out.resolve()) in proc.stdout
    for png in ("module_positions.png", "anchors.png", "propulsion.png", "drill.png"):
        assert (out / png).stat().st_size > 10_000
    # The mission video (GIF where imageio-ffmpeg is not installed), one frame per 2.5 s of sim time.
    videos = [p for p in (out / "mission.mp4", out / "mission.gif") if p.exists()]
    assert videos and videos[0].stat().st_size > 10_000, sorted(p.name for p in out.iterdir())
    if videos[0].suffix == ".gif":
        from PIL import Image

        with Image.open(videos[0]) as gif:
            frames = gif.n_frames
        ticks = s["mission_end_tick"] + 1
        assert abs(frames - (ticks * 0.01 / 2.5 + 1)) <= 2, (frames, ticks)


def test_default_mission_bag(default_run: tuple) -> None:
    out, _proc, s = default_run
    counts = topic_counts(out / "bag")
    for topic in KNOWN_TOPICS:
        assert counts.get(topic, 0) > 0, f"{topic} not recorded"
    assert counts.get("/sim/simulation_state", 0) >= 1  # found by discovery: simulation_interfaces
    # One message per tick on every per-tick topic of the simulator, from tick 0 on, none lost, and
    # one answer to each from every controller: bringup pauses the world and lets the record settle
    # before it stops a node (Bringup.end_world), so no topic's record is cut short.
    rec = read_record(out / "bag", dt=0.01)
    n = counts["/sim/module_positions"]
    assert int(rec.tick[0]) == 0 and rec.n == n
    for topic in (*STATE_TOPICS, "/joint_states", "/sim/status"):
        assert counts[topic] == n, (topic, counts[topic], n)
    for m in ("ehm", "dpm", "fam", "bpm", "bam"):
        assert counts[f"/{m}/command"] == n, (m, counts[f"/{m}/command"], n)
    assert np.isfinite(rec.drill.command_velocity).all()  # /ehm/command in the record, every tick
    # every command the simulator acted on is in the bag
    assert s["faults"]["invariants"]["unrecorded_commands"] == dict.fromkeys(
        ("ehm", "dpm", "fam", "bpm", "bam"), 0
    )
    # The gait steps once per tick (plus nothing else on /gait/activation but a pause).
    assert n - 2 <= counts["/gait/activation"] <= n + 1
    # Best effort by design: a recorder starved by other load loses some (98.7 % kept at a load of 8
    # to 15 on 2 cores); most of it must still be there.
    assert counts["/clock"] >= 0.9 * n
    assert s["ticks"] <= n


def test_graph_equals_in_process_loop(default_run: tuple, inprocess_default_summary: dict) -> None:
    """Lockstep: every node its own process and the core loop without middleware, the same
    computation, 3 cycles to the bit."""
    assert default_run[1].returncode == 0, default_run[1].stderr[-3000:]
    assert_no_tick_timed_out(default_run)
    assert comparable(default_run[2]) == comparable(inprocess_default_summary)


# ---------------------------------------------------------------- the robot model in the bag


def _bag_messages(bag: Path, topics: tuple[str, ...]) -> dict[str, list[tuple[int, Any]]]:
    from bore_sim.mission.bagio import make_typestore
    from rosbags.rosbag2 import Reader

    store = make_typestore()
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, t, raw in reader.messages(connections=conns):
            out[conn.topic].append((t, store.deserialize_cdr(raw, conn.msgtype)))
    return out


def _stamp(header: Any) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


@pytest.fixture(scope="module")
def default_bag_model(default_run: tuple) -> dict[str, list[tuple[int, Any]]]:
    out, proc, _s = default_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    topics = ("/robot_description", "/tf_static", "/tf", "/joint_states", "/sim/markers")
    return _bag_messages(out / "bag", topics)


def test_bag_robot_description_is_the_installed_urdf(default_bag_model: dict) -> None:
    import xml.etree.ElementTree as ET

    from bore_description.urdf import installed_urdf_path

    descriptions = default_bag_model["/robot_description"]
    assert len(descriptions) == 1
    text = descriptions[0][1].data
    assert text == installed_urdf_path().read_text()
    assert ET.fromstring(text).attrib["name"] == "bore_propagator"


def test_bag_tf_covers_every_urdf_link(default_bag_model: dict) -> None:
    import xml.etree.ElementTree as ET

    from bore_description.urdf import installed_urdf_path

    links = {e.attrib["name"] for e in ET.fromstring(installed_urdf_path().read_text()).iter("link")}
    static = default_bag_model["/tf_static"]
    assert len(static) == 1
    dynamic = default_bag_model["/tf"]
    parents: dict[str, str] = {}
    for _t, m in static[:1] + dynamic[:1]:
        for tr in m.transforms:
            parents[tr.child_frame_id] = tr.header.frame_id
    assert links <= set(parents), links - set(parents)
    # One tree rooted at the fixed tunnel frame; REP 105 base_link on the base link.
    for frame in parents:
        f = frame
        for _ in range(len(parents) + 1):
            if f == "tunnel":
                break
            f = parents[f]
        assert f == "tunnel", frame
    assert parents["bam_link"] == "tunnel" and parents["base_link"] == "bam_link"
    # 50 Hz of the 100 Hz ticks, from tick 0, every message with the same frames.
    joint_stamps = [_stamp(m.header) for _t, m in default_bag_model["/joint_states"]]
    tf_stamps = [_stamp(m.transforms[0].header) for _t, m in dynamic]
    assert tf_stamps[0] == joint_stamps[0] == 0
    assert tf_stamps == [k * 20_000_000 for k in range(len(tf_stamps))]
    assert len(tf_stamps) >= len(joint_stamps) // 2 - 1
    assert {len(m.transforms) for _t, m in dynamic} == {len(dynamic[0][1].transforms)}
    assert default_bag_model["/sim/markers"], "no /sim/markers"


def test_bag_link_poses_agree_with_joint_states_by_forward_kinematics(default_bag_model: dict) -> None:
    """Pad and slider poses from chaining the bag's transforms = Pinocchio's FK of the URDF at the
    /joint_states positions and the base pose (an independent kinematics of the same model)."""
    import numpy as np
    import pinocchio as pin
    from bore_description.urdf import installed_urdf_path

    model = pin.buildModelFromXML(installed_urdf_path().read_text(), pin.JointModelFreeFlyer())
    data = model.createData()
    static = {tr.child_frame_id: tr for tr in default_bag_model["/tf_static"][0][1].transforms}
    joints = {_stamp(m.header): m for _t, m in default_bag_model["/joint_states"]}
    dynamic = default_bag_model["/tf"]
    checked = 0
    for _t, m in dynamic[:: max(1, len(dynamic) // 25)]:
        js = joints[_stamp(m.transforms[0].header)]
        edges = dict(static)
        edges.update({tr.child_frame_id: tr for tr in m.transforms})

        def world(frame: str, edges: dict = edges) -> Any:
            if frame == "tunnel":
                return pin.SE3.Identity()
            tr = edges[frame].transform
            q = tr.rotation
            local = pin.SE3(
                pin.Quaternion(q.w, q.x, q.y, q.z).toRotationMatrix(),
                np.array([tr.translation.x, tr.translation.y, tr.translation.z]),
            )
            return world(edges[frame].header.frame_id) * local

        base = edges["bam_link"].transform
        q = pin.neutral(model)
        q[:7] = [
            base.translation.x, base.translation.y, base.translation.z,
            base.rotation.x, base.rotation.y, base.rotation.z, base.rotation.w,
        ]  # fmt: skip
        for name, pos in zip(js.name, js.position, strict=True):
            jm = model.joints[model.getJointId(name)]
            if jm.nq == 2:  # continuous: (cos, sin)
                q[jm.idx_q : jm.idx_q + 2] = [np.cos(pos), np.sin(pos)]
            else:
                q[jm.idx_q] = pos
        pin.framesForwardKinematics(model, data, q)
        for link in ("fam_pad_right_link", "fam_pad_left_link", "bam_pad_right_link", "bam_pad_left_link",
                     "dpm_slider_link", "bpm_slider_link", "drill_link", "ehm_link"):  # fmt: skip
            expected = data.oMf[model.getFrameId(link)]
            got = world(link)
            assert np.allclose(got.translation, expected.translation, atol=1e-9), link
            assert np.allclose(got.rotation, expected.rotation, atol=1e-9), link
        checked += 1
    assert checked >= 20
    # The pads really moved during the cycle (the check is not of a frozen robot).
    pads = [js.position[list(js.name).index("fam_pad_right_joint")] for js in joints.values()]
    assert max(pads) - min(pads) > 1e-3


def test_mission_video_frames_match_the_mission(default_run: tuple, tmp_path: Path) -> None:
    from bore_sim.mission.video import frame_ticks, render_video
    from PIL import Image

    out, _proc, _s = default_run
    rec = read_record(out / "bag", dt=0.01)
    path, frames = render_video(rec, tmp_path, fps=10.0, speed=100.0, force_gif=True)
    ticks = frame_ticks(rec, 10.0, 100.0)
    assert frames == len(ticks) and ticks[0] == 0 and ticks[-1] == rec.n - 1
    with Image.open(path) as gif:
        assert gif.n_frames == frames
        # 10 sim s per frame at 10 frames per s: the video lasts the mission / 100
        assert abs(frames * 0.1 - rec.n * rec.dt / 100.0) <= 0.2


# --------------------------------------------------------------------------- stopping


def _started_pids(output: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started (\S+)\s+pid (\d+)", output)}


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_gone(pids: list[int], timeout: float = 20.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def _wait_stepping(b: Any, timeout: float = 120.0) -> float:
    """Wait until bringup's progress line shows the world stepping (sim time past 0): the mission is
    running, with every node in the lockstep, when the test signals. Returns that sim time."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sim_times = [float(t) for t in re.findall(r"t_sim\s+([0-9.]+) s", b.output())]
        if sim_times and sim_times[-1] > 0.0:
            return sim_times[-1]
        assert b.proc.poll() is None, b.output()[-3000:]
        time.sleep(0.1)
    raise AssertionError("the world did not step within the wait:\n" + b.output()[-3000:])


def test_sigterm_leaves_no_process(spawn: Any, tmp_path: Path) -> None:
    b = spawn(*BRINGUP, "--out", str(tmp_path / "run"), "--cycles", "1", "--no-plots", name="bringup")
    assert b.wait_for_output("running the mission", timeout=180), b.output()[-3000:]
    pids = _started_pids(b.output())
    assert len(pids) == 7, pids
    _wait_stepping(b)
    os.kill(b.pid, signal.SIGTERM)  # the bringup process only: it must stop its nodes itself
    assert b.wait(timeout=60) == 128 + signal.SIGTERM
    assert _wait_gone(list(pids.values())) == []
    assert "interrupted by SIGTERM" in b.output()
    assert (tmp_path / "run" / "bag" / "metadata.yaml").exists()  # the bag was closed properly


def test_killed_node_is_named_and_exit_is_non_zero(spawn: Any, tmp_path: Path) -> None:
    b = spawn(*BRINGUP, "--out", str(tmp_path / "run"), "--cycles", "1", "--no-plots", name="bringup")
    assert b.wait_for_output("running the mission", timeout=180), b.output()[-3000:]
    pids = _started_pids(b.output())
    _wait_stepping(b)
    os.kill(pids["fam_controller"], signal.SIGKILL)
    code = b.wait(timeout=60)
    out = b.output()
    assert code == 3, out[-3000:]
    assert "node fam_controller" in out and "SIGKILL" in out
    assert "/gait/pause" in out  # SAFE_HOLD was requested
    assert _wait_gone(list(pids.values())) == []
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["run"]["died"]["node"] == "fam_controller"

"""End to end, the 1-cycle missions through the bringup (every node its own process, lockstep, and
composed in one process): determinism against the in-process loop, the robot model in the bag, the
mission video.

Determinism: lockstep makes every run the same computation, so the short run, the composed run and
the in-process loop (the same core code without middleware) must give identical summaries. The
missions (``short_run``, ``composed_run``: conftest.py, bringup_missions.py) run once per session.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from bore_sim.mission.bagio import read_record
from bore_sim.mission.summary import comparable

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1800)]


def test_composed_equals_in_process_loop(composed_run: tuple, inprocess_summary: dict) -> None:
    """The graph in one executor and the core loop without middleware: the same computation."""
    _, proc, composed = composed_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert composed["reached_done"] and composed["cycles_completed"] == 1
    assert comparable(composed) == comparable(inprocess_summary)


def test_two_lockstep_runs_identical(short_run: tuple, composed_run: tuple) -> None:
    """Every node its own process vs all in one process: two lockstep runs, identical summaries.

    Needs each controller to use exactly the activation of tick k-1 at tick k (DESIGN.md), also
    when the gait's activation k reaches it before its own state k.
    """
    _, p1, a = short_run
    _, p2, b = composed_run
    assert p1.returncode == 0, p1.stderr[-3000:]
    assert p2.returncode == 0, p2.stderr[-3000:]
    assert a["reached_done"] and a["cycles_completed"] == 1
    assert comparable(a) == comparable(b)


def test_graph_equals_in_process_loop(short_run: tuple, inprocess_summary: dict) -> None:
    assert comparable(inprocess_summary) == comparable(short_run[2])


# ---------------------------------------------------------------- the robot model in the bag (#15)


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
def short_bag_model(short_run: tuple) -> dict[str, list[tuple[int, Any]]]:
    out, proc, _s = short_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    topics = ("/robot_description", "/tf_static", "/tf", "/joint_states", "/sim/markers")
    return _bag_messages(out / "bag", topics)


def test_bag_robot_description_is_the_installed_urdf(short_bag_model: dict) -> None:
    import xml.etree.ElementTree as ET

    from bore_description.urdf import installed_urdf_path

    descriptions = short_bag_model["/robot_description"]
    assert len(descriptions) == 1
    text = descriptions[0][1].data
    assert text == installed_urdf_path().read_text()
    assert ET.fromstring(text).attrib["name"] == "bore_propagator"


def test_bag_tf_covers_every_urdf_link(short_bag_model: dict) -> None:
    import xml.etree.ElementTree as ET

    from bore_description.urdf import installed_urdf_path

    links = {e.attrib["name"] for e in ET.fromstring(installed_urdf_path().read_text()).iter("link")}
    static = short_bag_model["/tf_static"]
    assert len(static) == 1
    dynamic = short_bag_model["/tf"]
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
    joint_stamps = [_stamp(m.header) for _t, m in short_bag_model["/joint_states"]]
    tf_stamps = [_stamp(m.transforms[0].header) for _t, m in dynamic]
    assert tf_stamps[0] == joint_stamps[0] == 0
    assert tf_stamps == [k * 20_000_000 for k in range(len(tf_stamps))]
    assert len(tf_stamps) >= len(joint_stamps) // 2 - 1
    assert {len(m.transforms) for _t, m in dynamic} == {len(dynamic[0][1].transforms)}
    assert short_bag_model["/sim/markers"], "no /sim/markers"


def test_bag_link_poses_agree_with_joint_states_by_forward_kinematics(short_bag_model: dict) -> None:
    """Pad and slider poses from chaining the bag's transforms = Pinocchio's FK of the URDF at the
    /joint_states positions and the base pose (an independent kinematics of the same model)."""
    np = pytest.importorskip("numpy")
    pin = pytest.importorskip("pinocchio")
    from bore_description.urdf import installed_urdf_path

    model = pin.buildModelFromXML(installed_urdf_path().read_text(), pin.JointModelFreeFlyer())
    data = model.createData()
    static = {tr.child_frame_id: tr for tr in short_bag_model["/tf_static"][0][1].transforms}
    joints = {_stamp(m.header): m for _t, m in short_bag_model["/joint_states"]}
    dynamic = short_bag_model["/tf"]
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


def test_mission_video_frames_match_the_mission(short_run: tuple, tmp_path: Path) -> None:
    from bore_sim.mission.video import frame_ticks, render_video
    from PIL import Image

    out, _proc, _s = short_run
    rec = read_record(out / "bag", dt=0.01)
    path, frames = render_video(rec, tmp_path, fps=10.0, speed=100.0, force_gif=True)
    ticks = frame_ticks(rec, 10.0, 100.0)
    assert frames == len(ticks) and ticks[0] == 0 and ticks[-1] == rec.n - 1
    with Image.open(path) as gif:
        assert gif.n_frames == frames
        # 10 sim s per frame at 10 frames per s: the video lasts the mission / 100
        assert abs(frames * 0.1 - rec.n * rec.dt / 100.0) <= 0.2


def test_first_cycle_of_default_mission_equals_short_mission(default_run: tuple, short_run: tuple) -> None:
    """The number of cycles asked for does not change the first one."""
    assert default_run[2]["advancement_per_cycle_mm"][0] == short_run[2]["advancement_per_cycle_mm"][0]

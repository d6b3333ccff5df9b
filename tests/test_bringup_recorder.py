"""The MCAP recorder against synthetic publishers, and reading the bag back into a record."""

from __future__ import annotations

import time
from pathlib import Path

import bore_msgs.msg as bore_msgs
import pytest
import rclpy
from bore_sim.mission.bagio import make_typestore, read_record, topic_counts
from bore_sim.mission.recorder import KNOWN_TOPICS, BagRecorder
from rclpy.executors import SingleThreadedExecutor
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

pytestmark = pytest.mark.unit


def _spin_until(executor: SingleThreadedExecutor, cond, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
        if cond():
            return True
    return False


def test_typestore_has_bore_msgs() -> None:
    store = make_typestore()
    for name in (
        "Activation",
        "AnchorState",
        "DrillState",
        "GaitStatus",
        "ModulePositions",
        "PropulsionState",
        "SimStatus",
        "VelocityCommand",
    ):
        assert f"bore_msgs/msg/{name}" in store.types


@pytest.mark.parametrize("mode", ["executor", "take_loop"])
@pytest.mark.ros
def test_recorder_writes_every_topic(tmp_path: Path, mode: str) -> None:
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        ex = SingleThreadedExecutor(context=ctx)
        rec = BagRecorder(tmp_path / "bag", context=ctx, discover_period=0.2 if mode == "executor" else 0.0)
        pub_node = rclpy.create_node("fake_graph", context=ctx)
        pubs = {
            t: pub_node.create_publisher(
                getattr(__import__(ty.split("/")[0] + ".msg", fromlist=["x"]), ty.split("/")[2]), t, q
            )
            for t, (ty, q) in KNOWN_TOPICS.items()
        }
        extra = pub_node.create_publisher(String, "/extra/topic", 10)
        listened: list[int] = []
        rec.listen("/gait/status", "bore_msgs/msg/GaitStatus", lambda m: listened.append(m.tick))
        if mode == "executor":
            ex.add_node(rec)
        else:
            rec.start_take_loop()
            # Discovery is the caller's job in this mode: a timer on another node does it.
            pub_node.create_timer(0.2, rec.discover)
        ex.add_node(pub_node)
        assert _spin_until(
            ex,
            lambda: (
                all(rec.publisher_count(t) > 0 for t in KNOWN_TOPICS if t != "/clock")
                and "/extra/topic" in rec.counts
            ),
        )
        assert _spin_until(ex, lambda: rec.publisher_count("/clock") > 0)
        n = 20
        for k in range(n):
            c = Clock()
            c.clock.nanosec = k * 10_000_000
            pubs["/clock"].publish(c)
            ex.spin_once(timeout_sec=0.001)
            for topic in ("/fam/state", "/bam/state"):
                m = bore_msgs.AnchorState(tick=k, module=topic[1:4], axial_position=1e-4 * k)
                m.normal_force = [250.0, 240.0 + k]
                pubs[topic].publish(m)
            pubs["/sim/module_positions"].publish(bore_msgs.ModulePositions(tick=k, bam=1e-4 * k, fam=0.3))
            pubs["/gait/activation"].publish(bore_msgs.Activation(tick=k, state=2 if k else 0, fam=1, bam=1))
            pubs["/gait/status"].publish(bore_msgs.GaitStatus(tick=k))
            extra.publish(String(data=str(k)))
            for _ in range(5):
                ex.spin_once(timeout_sec=0.001)
        assert _spin_until(
            ex,
            lambda: (
                rec.counts["/fam/state"] == n
                and rec.counts["/extra/topic"] == n
                and rec.counts["/sim/module_positions"] == n
            ),
        )
        assert listened == list(range(n))
        rec.close()
        ex.shutdown()
        rec.destroy_node()
        pub_node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)

    counts = topic_counts(tmp_path / "bag")
    assert counts["/fam/state"] == n and counts["/bam/state"] == n and counts["/extra/topic"] == n
    assert counts["/gait/activation"] == n
    with Reader(tmp_path / "bag") as reader:
        assert list((tmp_path / "bag").glob("*.mcap"))
        stamps = [t for c, t, _ in reader.messages() if c.topic == "/fam/state"]
    assert stamps == sorted(stamps) and stamps[-1] == (n - 1) * 10_000_000
    rec_data = read_record(tmp_path / "bag", dt=0.01)
    assert rec_data.n == n
    assert rec_data.anchors["fam"].normal_force[-1, 1] == pytest.approx(240.0 + n - 1)
    # State in force at tick k is the activation of tick k-1.
    assert list(rec_data.state[:3]) == [0, 0, 2]

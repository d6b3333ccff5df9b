"""rosbags side of the recording: the typestore with bore_msgs, and reading a bag back.

No rclpy: the typestore is the rosbags Jazzy store plus the bore_msgs ``.msg`` files found through
the ament index, so the MCAP schemas are the real message definitions (Foxglove and PlotJuggler
decode them) and a bag can be read back on a machine without ROS.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from bore_sim.mission.record import ANCHORS, PROPULSION, MissionRecord, RecordBuilder

BORE_MSGS = "bore_msgs"


def bore_msgs_dir() -> Path:
    """Directory of bore_msgs' ``.msg`` files, through the ament index (source tree as fallback)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        d = Path(get_package_share_directory(BORE_MSGS)) / "msg"
        if d.is_dir():
            return d
    except Exception:  # noqa: BLE001, S110 - package not installed: use the source tree
        pass
    return Path(__file__).resolve().parents[3] / BORE_MSGS / "msg"


@lru_cache(maxsize=1)
def make_typestore() -> Typestore:
    """The ROS 2 Jazzy typestore with every bore_msgs message registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for path in sorted(bore_msgs_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{BORE_MSGS}/msg/{path.stem}"))
    store.register(types)
    return store


def topic_counts(bag: str | Path) -> dict[str, int]:
    """Message count per topic of a bag."""
    with Reader(Path(bag)) as reader:
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        return counts


def topic_types(bag: str | Path) -> dict[str, str]:
    with Reader(Path(bag)) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


SUMMARY_TOPICS = (
    "/sim/module_positions",
    "/gait/activation",
    "/sim/status",
    "/ehm/state",
    "/fam/state",
    "/bam/state",
    "/dpm/state",
    "/bpm/state",
    "/fam/command",
    "/bam/command",
    "/dpm/command",
    "/bpm/command",
)


def read_record(bag: str | Path, dt: float) -> MissionRecord:
    """Read the topics the summary and the plots need back into a :class:`MissionRecord`."""
    store = make_typestore()
    b = RecordBuilder(dt)
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic in SUMMARY_TOPICS]
        for conn, _t, raw in reader.messages(connections=conns):
            m = store.deserialize_cdr(raw, conn.msgtype)
            topic = conn.topic
            if topic == "/sim/module_positions":
                b.add_positions_msg(m.tick, m)
            elif topic == "/gait/activation":
                b.add_activation_msg(m.tick, m)
            elif topic == "/sim/status":
                b.add_status(m.tick, m.body_wall_contact_ticks, m.command_timeouts)
            elif topic == "/ehm/state":
                b.add_drill_msg(m.tick, m)
            elif topic.endswith("/state"):
                mod = topic.split("/")[1]
                if mod in ANCHORS:
                    b.add_anchor_msg(mod, m.tick, m)
                elif mod in PROPULSION:
                    b.add_propulsion_msg(mod, m.tick, m)
            elif topic.endswith("/command"):
                b.add_command(topic.split("/")[1], m.tick, m.joint_velocity)
    return b.build()

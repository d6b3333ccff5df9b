"""rosbags side of the recording: the typestore with bore_msgs, and reading a bag back.

No rclpy: the typestore is the rosbags Jazzy store plus the bore_msgs ``.msg`` files found through
the ament index, so the MCAP schemas are the real message definitions (Foxglove and PlotJuggler
decode them) and a bag can be read back on a machine without ROS.
"""

from __future__ import annotations

import struct
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from bore_sim.mission.cdr_columns import UnsupportedLayout, decode_columns
from bore_sim.mission.record import ANCHORS, PROPULSION, MissionRecord, RecordBuilder

BORE_MSGS = "bore_msgs"


#: The interface packages of the project's topics that the Jazzy typestore does not hold: the
#: project's own and the vendored simulation_interfaces (/sim/simulation_state).
INTERFACE_PACKAGES = (BORE_MSGS, "simulation_interfaces")


def msgs_dir(package: str) -> Path:
    """Directory of ``package``'s ``.msg`` files, through the ament index (source tree as fallback)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        d = Path(get_package_share_directory(package)) / "msg"
        if d.is_dir():
            return d
    except Exception:  # noqa: BLE001, S110 - package not installed: use the source tree
        pass
    return Path(__file__).resolve().parents[3] / package / "msg"


@lru_cache(maxsize=1)
def make_typestore() -> Typestore:
    """The ROS 2 Jazzy typestore with every message of :data:`INTERFACE_PACKAGES` registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for package in INTERFACE_PACKAGES:
        for path in sorted(msgs_dir(package).glob("*.msg")):
            types.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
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


BORE_PATH_TOPIC = "/bore/path"


def read_bore_path(bag: str | Path, until_s: float | None = None) -> Any:
    """The bored axis ((n, 3) numpy array, m, tunnel frame) of the last /bore/path message stamped at or
    before ``until_s`` sim seconds (None: the last one); None when the bag holds none. The simulator
    publishes the path when a section was cut (bore_sim.sim_visuals), so at the mission's end tick
    this is the bore the in-process loop reports."""
    import numpy as np

    store = make_typestore()
    limit = None if until_s is None else round(until_s * 1e9)
    last: Any = None
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic == BORE_PATH_TOPIC]
        for conn, _t, raw in reader.messages(connections=conns):
            # the header's stamp leads the message, after the 4-byte CDR encapsulation: read only it
            order = "<" if raw[1] == 1 else ">"
            sec, nsec = struct.unpack_from(f"{order}iI", raw, 4)
            if limit is None or sec * 1_000_000_000 + nsec <= limit:
                last = (raw, conn.msgtype)
    if last is None:
        return None
    msg = store.deserialize_cdr(*last)
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses]).reshape(
        -1, 3
    )


SUMMARY_TOPICS = (
    "/sim/module_positions",
    "/gait/activation",
    "/sim/status",
    "/ehm/state",
    "/fam/state",
    "/bam/state",
    "/dpm/state",
    "/bpm/state",
    "/ehm/command",
    "/fam/command",
    "/bam/command",
    "/dpm/command",
    "/bpm/command",
)


def read_record(bag: str | Path, dt: float) -> MissionRecord:
    """Read the topics the summary and the plots need back into a :class:`MissionRecord`.

    Each topic is read in columns (:mod:`~bore_sim.mission.cdr_columns`); a topic whose arrays
    change length between messages is deserialized message by message. Both give the same record.
    """
    store = make_typestore()
    b = RecordBuilder(dt)
    raws: dict[str, list[bytes]] = {t: [] for t in SUMMARY_TOPICS}
    types: dict[str, str] = {}
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic in SUMMARY_TOPICS]
        for conn in conns:
            types[conn.topic] = conn.msgtype
        for conn, _t, raw in reader.messages(connections=conns):
            raws[conn.topic].append(raw)
    for topic, msgtype in types.items():
        try:
            _add_columns(b, store, topic, msgtype, raws[topic])
        except UnsupportedLayout:
            for raw in raws[topic]:
                _add_message(b, topic, store.deserialize_cdr(raw, msgtype))
    return b.build()


def read_record_by_message(bag: str | Path, dt: float) -> MissionRecord:
    """:func:`read_record` with every message deserialized by rosbags (its reference)."""
    store = make_typestore()
    b = RecordBuilder(dt)
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic in SUMMARY_TOPICS]
        for conn, _t, raw in reader.messages(connections=conns):
            _add_message(b, conn.topic, store.deserialize_cdr(raw, conn.msgtype))
    return b.build()


def _kind(topic: str) -> tuple[str, str]:
    """What a summary topic holds, and its module where it is a module's."""
    fixed = {
        "/sim/module_positions": "positions",
        "/gait/activation": "activation",
        "/sim/status": "status",
        "/ehm/state": "drill",
    }
    if topic in fixed:
        return fixed[topic], ""
    mod = topic.split("/")[1]
    if topic.endswith("/command"):
        return "command", mod
    if mod in ANCHORS:
        return "anchor", mod
    if mod in PROPULSION:
        return "propulsion", mod
    return "", mod


_COLUMNS = {
    "positions": ("ehm", "dpm", "fam", "bpm", "bam", "face", "lateral_offset"),
    "activation": ("state", "cycle", "dpm", "fam", "bpm", "bam", "feed_rate"),
    "status": ("body_wall_contact_ticks", "command_timeouts"),
    "drill": ("speed", "feed_force", "cutting_torque", "face_position"),
    "anchor": (
        "pad_position",
        "pad_velocity",
        "normal_force",
        "axial_friction",
        "slipping",
        "axial_position",
    ),
    "propulsion": ("position", "velocity", "axial_position"),
    "command": ("joint_velocity",),
}


def _add_columns(b: RecordBuilder, store: Typestore, topic: str, msgtype: str, raws: list[bytes]) -> None:
    kind, mod = _kind(topic)
    if not kind:
        return
    names = _COLUMNS[kind]
    cols = decode_columns(store, msgtype, raws, ("tick", *names))
    ticks = cols["tick"]
    columns = [cols[n] for n in names]
    if kind == "positions":
        b.add_positions_columns(ticks, columns)
    elif kind == "activation":
        b.add_activation_columns(ticks, columns)
    elif kind == "status":
        b.add_status_columns(ticks, columns)
    elif kind == "drill":
        b.add_drill_columns(ticks, columns)
    elif kind == "anchor":
        b.add_anchor_columns(mod, ticks, columns)
    elif kind == "propulsion":
        b.add_propulsion_columns(mod, ticks, columns)
    else:
        b.add_command_columns(mod, ticks, columns[0])


def _add_message(b: RecordBuilder, topic: str, m: Any) -> None:
    kind, mod = _kind(topic)
    if kind == "positions":
        b.add_positions_msg(m.tick, m)
    elif kind == "activation":
        b.add_activation_msg(m.tick, m)
    elif kind == "status":
        b.add_status(m.tick, m.body_wall_contact_ticks, m.command_timeouts)
    elif kind == "drill":
        b.add_drill_msg(m.tick, m)
    elif kind == "anchor":
        b.add_anchor_msg(mod, m.tick, m)
    elif kind == "propulsion":
        b.add_propulsion_msg(mod, m.tick, m)
    elif kind == "command":
        b.add_command(mod, m.tick, m.joint_velocity)


#: ParameterValue's type field -> the field holding the value (rcl_interfaces/msg/ParameterType).
_PARAMETER_FIELDS = {
    1: "bool_value",
    2: "integer_value",
    3: "double_value",
    4: "string_value",
    5: "byte_array_value",
    6: "bool_array_value",
    7: "integer_array_value",
    8: "double_array_value",
    9: "string_array_value",
}


def parameter_changes(bag: str | Path, dt: float) -> list[dict[str, Any]]:
    """Every parameter set on a running node, from the bag's /parameter_events, in order.

    Each: ``tick`` (of the latest /clock at the recorder when the event arrived: the node uses the
    value from its next tick on), ``time_s`` (that sim time), ``node``, ``name``, ``value``. The
    declarations at start-up (``new_parameters``) are not changes and are left out.
    """
    store = make_typestore()
    out: list[dict[str, Any]] = []
    with Reader(Path(bag)) as reader:
        conns = [c for c in reader.connections if c.topic == "/parameter_events"]
        if not conns:
            return out
        for conn, log_ns, raw in reader.messages(connections=conns):
            event = store.deserialize_cdr(raw, conn.msgtype)
            for p in event.changed_parameters:
                value = getattr(p.value, _PARAMETER_FIELDS.get(int(p.value.type), "string_value"), None)
                if hasattr(value, "tolist"):
                    value = value.tolist()
                t = log_ns * 1e-9
                out.append(
                    {
                        "tick": int(round(t / dt)),
                        "time_s": round(t, 6),
                        "node": event.node,
                        "name": p.name,
                        "value": value,
                    }
                )
    return out

"""The columnar bag reader (bore_sim.mission.cdr_columns, bagio.read_record) gives what rosbags gives,
message by message, also where messages of a topic differ in layout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from bore_sim.mission.bagio import make_typestore, read_record, read_record_by_message
from bore_sim.mission.cdr_columns import UnsupportedLayout, decode_columns
from rosbags.rosbag2 import StoragePlugin, Writer

pytestmark = pytest.mark.unit

STORE = make_typestore()
T = STORE.types


def _header(tick: int, frame: str = "tunnel") -> object:
    return T["std_msgs/msg/Header"](
        T["builtin_interfaces/msg/Time"](tick // 100, (tick % 100) * 10_000_000), frame
    )


def _status(tick: int, lost: list[str], timed_out: list[str]) -> object:
    return T["bore_msgs/msg/SimStatus"](
        _header(tick), tick, 0, tick // 7, 0, 0, len(timed_out) + tick // 50, timed_out, 3.5, lost, 0, 0, ""
    )


def _anchor(tick: int, module: str = "fam", frame: str = "fam_link") -> object:
    f = float(tick)
    pair = np.array([0.015 + f * 1e-6, 0.016 - f * 1e-6])
    return T["bore_msgs/msg/AnchorState"](
        _header(tick, frame),
        tick,
        module,
        pair,
        pair * 1e-3,
        pair * 1e4,
        -pair * 1e3,
        pair,
        np.array([tick % 3 == 0, tick % 5 == 0]),
        0.1 + f * 1e-5,
    )


def _command(tick: int, joints: int) -> object:
    names = [f"j{i}" for i in range(joints)]
    v = np.array([tick * 1e-3 + i for i in range(joints)])
    return T["bore_msgs/msg/VelocityCommand"](_header(tick), tick, "fam", names, v, v * 10.0)


def _raws(msgs: list) -> list[bytes]:
    return [bytes(STORE.serialize_cdr(m, m.__msgtype__)) for m in msgs]


def test_columns_equal_rosbags_where_strings_and_sequences_change() -> None:
    # Lost and timed-out modules come and go (other lengths, or the same length with other names).
    msgs = [_status(k, ["bam"] if 10 <= k < 13 else [], ["dpm"] if k in (11, 30) else []) for k in range(40)]
    msgs[20] = _status(20, ["fam"], [])  # same length as ["bam"], other bytes
    raws = _raws(msgs)
    fields = ("tick", "header.stamp.sec", "header.stamp.nanosec", "command_timeouts", "real_time_factor")
    cols = decode_columns(STORE, "bore_msgs/msg/SimStatus", raws, fields)
    for f in fields:
        want = [getattr(m.header.stamp, f.split(".")[-1]) if "." in f else getattr(m, f) for m in msgs]
        assert cols[f].tolist() == want, f


def test_fixed_arrays_and_bools_and_an_odd_frame_id() -> None:
    msgs = [_anchor(k) for k in range(25)]
    msgs[7] = _anchor(7, frame="fam_link_renamed")  # a longer string shifts every later field
    raws = _raws(msgs)
    fields = ("tick", "pad_position", "normal_force", "slipping", "axial_position")
    cols = decode_columns(STORE, "bore_msgs/msg/AnchorState", raws, fields)
    assert cols["pad_position"].shape == (25, 2) and cols["slipping"].dtype == bool
    for f in fields:
        want = np.array([np.asarray(getattr(m, f)) for m in msgs])
        assert np.array_equal(cols[f], want), f


def test_sequences_whose_length_changes_are_refused() -> None:
    raws = _raws([_command(k, 2) for k in range(5)] + [_command(5, 3)])
    with pytest.raises(UnsupportedLayout):
        decode_columns(STORE, "bore_msgs/msg/VelocityCommand", raws, ("tick", "joint_velocity"))
    cols = decode_columns(STORE, "bore_msgs/msg/VelocityCommand", raws[:5], ("tick", "joint_velocity"))
    assert cols["joint_velocity"].shape == (5, 2) and cols["tick"].tolist() == [0, 1, 2, 3, 4]


def _record_equal(a: object, b: object, path: str = "record") -> None:
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _record_equal(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _record_equal(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        assert np.array_equal(a, b, equal_nan=True), path
    else:
        assert a == b, path


def test_read_record_equals_the_message_by_message_read(tmp_path) -> None:
    bag = tmp_path / "bag"
    topics = {
        "/sim/module_positions": "bore_msgs/msg/ModulePositions",
        "/sim/status": "bore_msgs/msg/SimStatus",
        "/fam/state": "bore_msgs/msg/AnchorState",
        "/fam/command": "bore_msgs/msg/VelocityCommand",
        "/ehm/command": "bore_msgs/msg/VelocityCommand",
    }
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, ty, typestore=STORE) for t, ty in topics.items()}
        for k in range(60):
            stamp = k * 10_000_000
            pos = T["bore_msgs/msg/ModulePositions"](
                _header(k), k, 0.5, 0.4, 0.3, 0.2, 0.1 + k * 1e-4, 0.6, 1e-5
            )
            msgs = {
                "/sim/module_positions": pos,
                "/sim/status": _status(k, ["fam"] if k % 17 == 3 else [], []),
                "/fam/state": _anchor(k),
                # a repeated tick (a restarted controller's answer) and one command of the wrong width
                "/fam/command": _command(k - 1 if k == 30 else k, 3 if k == 44 else 2),
                "/ehm/command": _command(k, 1),
            }
            for t, m in msgs.items():
                writer.write(conns[t], stamp, bytes(STORE.serialize_cdr(m, topics[t])))
    rec = read_record(bag, 0.01)
    _record_equal(rec, read_record_by_message(bag, 0.01))
    assert np.array_equal(rec.drill.command_velocity, np.arange(60) * 1e-3)  # the drill's command


def test_typestore_holds_the_simulation_interfaces_of_the_graph() -> None:
    """/sim/simulation_state (simulation_interfaces/msg/SimulationState) is decodable from a bag, with
    the states the simulator publishes."""
    state = T["simulation_interfaces/msg/SimulationState"](2)
    raw = STORE.serialize_cdr(state, "simulation_interfaces/msg/SimulationState")
    assert STORE.deserialize_cdr(raw, "simulation_interfaces/msg/SimulationState").state == 2
    assert T["simulation_interfaces/msg/SimulationState"].STATE_PAUSED == 2

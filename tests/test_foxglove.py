"""`bringup --foxglove`: a Foxglove WebSocket client subscribes to the live view and decodes messages.

The client speaks the Foxglove WebSocket protocol with the `websockets` package. It offers both
names of the protocol: foxglove.sdk.v1 (what foxglove-sdk 0.30 accepts) and foxglove.websocket.v1
(the older name, ros-foxglove-bridge's). The server advertises its channels in JSON, the client
subscribes, and message data frames arrive as opcode 0x01, subscription id (uint32 LE), log time
(uint64 LE), payload (CDR).
"""

from __future__ import annotations

import json
import re
import signal
import struct
import sys
import time
from pathlib import Path
from typing import Any

import foxglove  # noqa: F401  (pinned: a missing one is an error, not a skip)
import pytest
from websockets.sync.client import connect

pytestmark = pytest.mark.e2e

BRINGUP = [sys.executable, "-m", "bore_bringup.bringup"]
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def _advertised(ws: Any, topics: set[str], timeout: float) -> dict[str, dict]:
    """Channels by topic, from the server's advertise messages, until every topic of ``topics`` is seen."""
    channels: dict[str, dict] = {}
    deadline = time.monotonic() + timeout
    while not topics <= channels.keys():
        msg = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(msg, str):
            body = json.loads(msg)
            if body.get("op") == "advertise":
                channels.update({c["topic"]: c for c in body["channels"]})
    return channels


def test_live_view_serves_decodable_cdr(spawn: Any, tmp_path: Path) -> None:
    from bore_msgs.msg import GaitStatus
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    b = spawn(
        *BRINGUP,
        "--out", str(tmp_path / "run"),
        "--cycles", "1",
        "--no-plots",
        "--no-video",
        "--foxglove", "0",  # any free port: the URL is printed
        "--max-wall-time", "120",
        name="bringup",
    )  # fmt: skip
    assert b.wait_for_output("Foxglove live view: ws://127.0.0.1:", timeout=60), b.output()
    port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", b.output()).group(1))

    with connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, open_timeout=10) as ws:
        assert ws.subprotocol in SUBPROTOCOLS
        channels = _advertised(ws, {"/gait/status", "/robot_description", "/tf", "/fam/state"}, 20)
        status_ch = channels["/gait/status"]
        assert status_ch["encoding"] == "cdr" and status_ch["schemaEncoding"] == "ros2msg"
        assert status_ch["schemaName"] == "bore_msgs/msg/GaitStatus"
        assert "string state_name" in status_ch["schema"]
        subs = {1: "/gait/status", 2: "/robot_description"}
        wanted = [{"id": i, "channelId": channels[t]["id"]} for i, t in subs.items()]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
        got: dict[str, Any] = {}
        deadline = time.monotonic() + 30
        while len(got) < len(subs) and time.monotonic() < deadline:
            frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(frame, str) or frame[0] != 0x01:
                continue
            sub_id, _log_time = struct.unpack_from("<IQ", frame, 1)
            payload = frame[13:]
            topic = subs[sub_id]
            got[topic] = deserialize_message(payload, GaitStatus if topic == "/gait/status" else String)
    assert set(got) == set(subs.values()), (got, b.output())
    status = got["/gait/status"]
    assert status.cycles_target == 1 and status.state_name  # a real gait status, decoded from CDR
    # The latched robot model was published before the client came: the view sent it again.
    assert "bore_propagator" in got["/robot_description"].data

    b.signal(signal.SIGINT)
    code = b.wait(60)
    assert code in (0, 130), b.output()
    assert "Traceback" not in b.output()

"""The live view (bore_sim.mission.liveview) accepts both names of the Foxglove WebSocket protocol.

A client offering only ``foxglove.sdk.v1`` (foxglove-sdk's, current Foxglove) and one offering only
``foxglove.websocket.v1`` (Lichtblick, older Foxglove releases, ros-foxglove-bridge 0.x clients)
each get the channel list, subscribe, and receive the latched message the view keeps: the same
bytes that were logged. No ROS graph: the view is fed directly, as the recorder feeds it.
"""

from __future__ import annotations

import json
import struct
import time

import foxglove  # noqa: E402, F401  (pinned: a missing foxglove-sdk is an error)
import pytest
from websockets.exceptions import InvalidStatus  # noqa: E402
from websockets.sync.client import connect  # noqa: E402

pytestmark = pytest.mark.unit


@pytest.fixture
def view():
    from bore_sim.mission.liveview import LIVE_TOPICS, LiveView

    live = LiveView(port=0, topics={"/robot_description": LIVE_TOPICS["/robot_description"]})
    yield live
    live.stop()


def _urdf_message(text: str) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    return serialize_message(String(data=text))


@pytest.mark.parametrize("subprotocol", ["foxglove.sdk.v1", "foxglove.websocket.v1"])
def test_client_of_either_subprotocol_gets_channels_and_messages(view, subprotocol: str) -> None:
    data = _urdf_message(f"<robot name='bore_propagator'/> for {subprotocol}")
    view.log("/robot_description", data, 123)
    with connect(f"ws://127.0.0.1:{view.port}", subprotocols=[subprotocol], open_timeout=10) as ws:
        assert ws.subprotocol == subprotocol
        channels: dict[str, dict] = {}
        deadline = time.monotonic() + 20
        while "/robot_description" not in channels and time.monotonic() < deadline:
            msg = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(msg, str) and json.loads(msg).get("op") == "advertise":
                channels.update({c["topic"]: c for c in json.loads(msg)["channels"]})
        channel = channels["/robot_description"]
        assert channel["encoding"] == "cdr" and channel["schemaName"] == "std_msgs/msg/String"
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
        while time.monotonic() < deadline:
            frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(frame, bytes) and frame[0] == 0x01:
                break
        else:
            pytest.fail("no message data frame")
    sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
    assert (sub_id, log_time, frame[13:]) == (7, 123, data)


def test_client_without_a_foxglove_subprotocol_is_refused(view) -> None:
    with pytest.raises(InvalidStatus) as refused:
        connect(f"ws://127.0.0.1:{view.port}", subprotocols=["chat"], open_timeout=10)
    assert refused.value.response.status_code == 400

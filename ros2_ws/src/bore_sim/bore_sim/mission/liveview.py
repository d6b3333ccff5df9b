"""Live view of a running mission in Foxglove: ``bringup --foxglove [PORT]``.

The bringup recorder already takes every message of the graph as raw CDR bytes. The live view hangs
on that stream (:meth:`BagRecorder.tap`) and hands the same bytes to a foxglove-sdk WebSocket server,
one channel per topic with message encoding ``cdr`` and the ROS 2 message definition as a
``ros2msg`` schema (the one the bag's MCAP carries). Foxglove decodes the messages itself: there is
no per-message conversion in Python, and no second set of ROS subscriptions.

Cost on the recorder's thread when no client is connected: a dict look-up and one call into the
SDK's native channel log, which returns at once when no client subscribed to the channel (about
0.3 us per message in all, measured by :func:`log_cost_us`; some ten messages of these topics per tick).

Latched topics (``/robot_description``, ``/tf_static``) are published once, before a client connects:
their newest bytes are kept and sent again whenever a client subscribes to them.

Both names of the Foxglove WebSocket protocol are accepted: ``foxglove.sdk.v1`` (what foxglove-sdk
speaks) and ``foxglove.websocket.v1`` (the older name of the same protocol: Lichtblick, older
Foxglove releases, ros-foxglove-bridge 0.x clients). The SDK's handshake takes only the new name, so
the SDK server listens on a free loopback port of its own and :class:`SubprotocolBridge` (the
``websockets`` library) serves the public port: it accepts either name and relays every frame
unchanged to the SDK server, which it reaches as ``foxglove.sdk.v1``. It costs nothing per message
while no client is connected.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import foxglove
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.sync.server import Server, ServerConnection, serve

from bore_sim.mission.bagio import make_typestore

# Topic -> ROS 2 type served to Foxglove: the robot model, the transforms, the module states, the
# joint states, the gait status, the tunnel's markers and the bored axis.
LIVE_TOPICS: dict[str, str] = {
    "/robot_description": "std_msgs/msg/String",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/ehm/state": "bore_msgs/msg/DrillState",
    "/dpm/state": "bore_msgs/msg/PropulsionState",
    "/bpm/state": "bore_msgs/msg/PropulsionState",
    "/fam/state": "bore_msgs/msg/AnchorState",
    "/bam/state": "bore_msgs/msg/AnchorState",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/gait/status": "bore_msgs/msg/GaitStatus",
    "/sim/markers": "visualization_msgs/msg/MarkerArray",
    "/bore/path": "nav_msgs/msg/Path",
}
LATCHED = ("/robot_description", "/tf_static", "/gait/status", "/sim/markers", "/bore/path")
DEFAULT_PORT = 8765
#: What foxglove-sdk's server accepts, and the names a client may offer (the same protocol).
SDK_SUBPROTOCOL = "foxglove.sdk.v1"
SUBPROTOCOLS = (SDK_SUBPROTOCOL, "foxglove.websocket.v1")


def ros2msg_definition(type_name: str) -> str:
    """The concatenated ``.msg`` definition of a type and its dependencies (MCAP ``ros2msg`` form)."""
    text, _md5 = make_typestore().generate_msgdef(type_name, ros_version=2)
    return text


class LiveView:
    """A foxglove-sdk WebSocket server on 127.0.0.1 fed with the recorder's raw CDR messages."""

    def __init__(
        self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", topics: dict[str, str] | None = None
    ) -> None:
        self.topics = dict(LIVE_TOPICS if topics is None else topics)
        self._latest: dict[str, tuple[bytes, int]] = {}
        self._lock = threading.Lock()
        self.channels: dict[str, Any] = {}
        for topic, type_name in self.topics.items():
            schema = foxglove.Schema(
                name=type_name, encoding="ros2msg", data=ros2msg_definition(type_name).encode()
            )
            self.channels[topic] = foxglove.Channel(topic, message_encoding="cdr", schema=schema)
        self._by_id = {ch.id(): topic for topic, ch in self.channels.items()}
        # The native channel's log, without the Python wrapper's type dispatch (our payload is always
        # bytes): about 0.1 us instead of 1 us per message when no client subscribed.
        self._log = {topic: ch.base.log for topic, ch in self.channels.items()}
        self.server = foxglove.start_server(
            name="bore_propagator bringup", host="127.0.0.1", port=0, server_listener=_Listener(self)
        )
        self.bridge = SubprotocolBridge(host, port, f"ws://127.0.0.1:{self.server.port}")
        self.port: int = self.bridge.port

    def log(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """One raw CDR message (the recorder's thread). ``stamp_ns``: sim time, the bag's log time."""
        log = self._log.get(topic)
        if log is None:
            return
        if topic in LATCHED:
            with self._lock:
                self._latest[topic] = (data, stamp_ns)
        log(data, stamp_ns, None)

    def _resend_latched(self, channel_id: int) -> None:
        topic = self._by_id.get(channel_id)
        if topic is None or topic not in LATCHED:
            return

        # From a short timer, not from the SDK's callback: the subscription is then in place and the
        # message reaches the new client (the others get a harmless repeat of a latched message).
        def send() -> None:
            with self._lock:  # under the lock: stop() cannot close the channel in between
                latest = self._latest.get(topic) if self.server is not None else None
                if latest is not None:
                    self._log[topic](latest[0], latest[1], None)

        timer = threading.Timer(0.05, send)
        timer.daemon = True
        timer.start()

    def stop(self) -> None:
        """Stop the server (clients are disconnected) and close the channels. Idempotent."""
        with self._lock:
            server, self.server = self.server, None
        if server is None:
            return
        self.bridge.stop()
        server.stop()
        for ch in self.channels.values():
            ch.close()


class SubprotocolBridge:
    """A WebSocket server on ``host:port`` that accepts both names of the Foxglove protocol and
    relays each client's frames, as they are, to and from ``upstream`` (the SDK's server).

    One thread per direction and client (a viewer or two, not a fan-out); the frames keep their
    kind (text: JSON control messages, binary: message data) and are never decoded."""

    def __init__(self, host: str, port: int, upstream: str) -> None:
        self.upstream = upstream
        self._server: Server = serve(
            self._relay, host, port, subprotocols=list(SUBPROTOCOLS), compression=None, max_size=None
        )
        self.port: int = self._server.socket.getsockname()[1]
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="liveview-bridge", daemon=True
        )
        self._thread.start()

    def _relay(self, client: ServerConnection) -> None:
        try:
            upstream = connect(
                self.upstream,
                subprotocols=[SDK_SUBPROTOCOL],
                compression=None,
                max_size=None,
                open_timeout=10,
            )
        except (OSError, TimeoutError, ConnectionClosed):
            client.close(1011, "live view server not reachable")
            return
        with upstream:
            back = threading.Thread(target=_pump, args=(upstream, client), daemon=True)
            back.start()
            _pump(client, upstream)
            upstream.close()
            back.join(timeout=5.0)

    def stop(self) -> None:
        self._server.shutdown()
        self._thread.join(timeout=5.0)


def _pump(source: Any, sink: Any) -> None:
    """Frames from ``source`` to ``sink`` until either side closes; then closes the other."""
    try:
        for frame in source:
            sink.send(frame)
    except (ConnectionClosed, OSError):
        pass
    finally:
        sink.close()


class _Listener(foxglove.ServerListener):
    """foxglove ServerListener: re-sends latched topics to a client that subscribes to them."""

    def __init__(self, view: LiveView) -> None:
        self._view = view

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._view._resend_latched(channel.id)


def log_cost_us(n: int = 20000) -> float:
    """Microseconds per :meth:`LiveView.log` of a GaitStatus-sized message with no client connected."""
    view = LiveView(port=0, topics={"/gait/status": LIVE_TOPICS["/gait/status"]})
    try:
        data = bytes(120)
        t0 = time.perf_counter()
        for i in range(n):
            view.log("/gait/status", data, i)
        return (time.perf_counter() - t0) / n * 1e6
    finally:
        view.stop()

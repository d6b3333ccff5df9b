"""A recorder node: every topic of the graph into a rosbag2 MCAP bag, written with rosbags.

Subscriptions are raw (``raw=True``): rclpy hands over the CDR bytes the publisher sent, which are
exactly what a rosbag2 MCAP stores, so the recorder never deserializes the stream (a cheap
callback per message; it sits beside the lockstep loop on a 2-core machine). The schema of each
connection comes from the rosbags typestore with bore_msgs registered from its ``.msg`` files
(:func:`bore_sim.mission.bagio.make_typestore`), so other tools can decode the bag.

The topics of the design card are subscribed up front with their QoS (so nothing of tick 0 is
lost to discovery); any other topic that appears (``/rosout``, ``/parameter_events``, topics of
later fault-injection tools) is picked up by a periodic graph scan, with a QoS compatible with
all of its publishers. Log time of every message: the latest sim time seen on ``/clock``
(like ``ros2 bag record --use-sim-time``), so the bag replays at the mission's pace.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bore_common.qos import ACTIVATION_QOS, CLOCK_QOS, LATCHED_QOS, STATE_QOS
from bore_common.stamps import stamp_ns
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_parameter_events,
)
from rclpy.serialization import deserialize_message
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer

from bore_sim.mission.bagio import make_typestore

# The topics of docs/DESIGN.md, with the QoS the table gives (the subscriptions take RECORD_DEPTH).
KNOWN_TOPICS: dict[str, tuple[str, QoSProfile]] = {
    "/clock": ("rosgraph_msgs/msg/Clock", CLOCK_QOS),
    "/joint_states": ("sensor_msgs/msg/JointState", STATE_QOS),
    "/ehm/state": ("bore_msgs/msg/DrillState", STATE_QOS),
    "/dpm/state": ("bore_msgs/msg/PropulsionState", STATE_QOS),
    "/bpm/state": ("bore_msgs/msg/PropulsionState", STATE_QOS),
    "/fam/state": ("bore_msgs/msg/AnchorState", STATE_QOS),
    "/bam/state": ("bore_msgs/msg/AnchorState", STATE_QOS),
    "/sim/module_positions": ("bore_msgs/msg/ModulePositions", STATE_QOS),
    "/sim/status": ("bore_msgs/msg/SimStatus", STATE_QOS),
    "/ehm/command": ("bore_msgs/msg/VelocityCommand", STATE_QOS),
    "/dpm/command": ("bore_msgs/msg/VelocityCommand", STATE_QOS),
    "/fam/command": ("bore_msgs/msg/VelocityCommand", STATE_QOS),
    "/bpm/command": ("bore_msgs/msg/VelocityCommand", STATE_QOS),
    "/bam/command": ("bore_msgs/msg/VelocityCommand", STATE_QOS),
    "/gait/activation": ("bore_msgs/msg/Activation", ACTIVATION_QOS),
    "/gait/status": ("bore_msgs/msg/GaitStatus", LATCHED_QOS),
    # The robot model, so a bag opened in Foxglove shows the robot in its tunnel.
    "/robot_description": ("std_msgs/msg/String", LATCHED_QOS),
    "/tf_static": ("tf2_msgs/msg/TFMessage", LATCHED_QOS),
    "/tf": ("tf2_msgs/msg/TFMessage", STATE_QOS),
    "/sim/markers": ("visualization_msgs/msg/MarkerArray", LATCHED_QOS),
    # The bored axis (latched, a message per cut section at most: bore_sim.sim_visuals).
    "/bore/path": ("nav_msgs/msg/Path", LATCHED_QOS),
    # Every parameter set on a running node (live gains), with rclpy's QoS of the topic.
    "/parameter_events": ("rcl_interfaces/msg/ParameterEvent", qos_profile_parameter_events),
}
RECORD_DEPTH = 1000


def msg_class(type_name: str) -> Any:
    """The Python class of ``pkg/msg/Name``."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _rosbags_qos(q: QoSProfile) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory.KEEP_LAST if q.history != HistoryPolicy.KEEP_ALL else QosHistory.KEEP_ALL,
        depth=int(q.depth),
        reliability=QosReliability.RELIABLE
        if q.reliability == ReliabilityPolicy.RELIABLE
        else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL
        if q.durability == DurabilityPolicy.TRANSIENT_LOCAL
        else QosDurability.VOLATILE,
        deadline=zero,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


def subscriber_qos(publisher_profiles: list[QoSProfile]) -> QoSProfile:
    """A QoS that matches every publisher: reliable only if all are, transient local only if all are."""
    reliable = bool(publisher_profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in publisher_profiles
    )
    latched = bool(publisher_profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publisher_profiles
    )
    return QoSProfile(
        depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class BagRecorder(Node):
    """Records every topic into ``bag_dir`` (must not exist). Call :meth:`close` to finish the bag."""

    def __init__(
        self,
        bag_dir: str | Path,
        *,
        node_name: str = "bringup_recorder",
        known_topics: dict[str, tuple[str, QoSProfile]] | None = None,
        discover_period: float = 1.0,
        exclude: tuple[str, ...] = (),
        **kwargs: Any,
    ) -> None:
        kwargs.setdefault("start_parameter_services", False)
        super().__init__(node_name, **kwargs)
        from bore_common.node_common import lean_node

        lean_node(self)
        self.bag_dir = Path(bag_dir)
        self._store = make_typestore()
        self._lock = threading.Lock()
        self._writer: Writer | None = Writer(self.bag_dir, version=8, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._subs: dict[str, Any] = {}
        self._conns: dict[str, Any] = {}
        self._listeners: dict[str, list[tuple[Any, Callable[[Any], None]]]] = {}
        self._exclude = set(exclude)
        self.counts: dict[str, int] = {}
        self.stamp_ns = 0
        self.skipped_types: set[str] = set()
        self._clock_cls = msg_class("rosgraph_msgs/msg/Clock")
        self._latest: dict[str, bytes | None] = {}
        self._taps: dict[str, Callable[[str, bytes, int], None]] = {}
        for topic, (type_name, qos) in (known_topics if known_topics is not None else KNOWN_TOPICS).items():
            self._subscribe(topic, type_name, qos, qos)
        self._timer = self.create_timer(discover_period, self.discover) if discover_period > 0 else None

    # ------------------------------------------------------------------ listeners
    def listen(self, topic: str, type_name: str, fn: Callable[[Any], None]) -> None:
        """Call ``fn`` with the deserialized message of every recorded message on ``topic``."""
        self._listeners.setdefault(topic, []).append((msg_class(type_name), fn))

    def keep_latest(self, topic: str) -> None:
        """Keep the raw bytes of the newest message on ``topic`` (deserialized only on :meth:`latest`)."""
        self._latest.setdefault(topic, None)

    def tap(self, topic: str, fn: Callable[[str, bytes, int], None]) -> None:
        """Call ``fn(topic, cdr_bytes, stamp_ns)`` with every raw message recorded on ``topic`` (the live
        view forwards these bytes as they are; nothing is deserialized for it)."""
        self._taps[topic] = fn

    def latest(self, topic: str, cls: Any) -> Any:
        """The newest message recorded on a topic passed to :meth:`keep_latest` (None before the first)."""
        data = self._latest.get(topic)
        return None if data is None else deserialize_message(data, cls)

    # ------------------------------------------------------------------ subscriptions
    def _subscribe(self, topic: str, type_name: str, sub_qos: QoSProfile, offered: QoSProfile) -> bool:
        if topic in self._subs or topic in self._exclude:
            return False
        if type_name not in self._store.types:
            if type_name not in self.skipped_types:
                self.skipped_types.add(type_name)
                self.get_logger().warning(f"not recording {topic}: type {type_name} unknown to the typestore")
            return False
        try:
            cls = msg_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self.skipped_types.add(type_name)
            return False
        qos = QoSProfile(
            depth=max(RECORD_DEPTH, sub_qos.depth),
            reliability=sub_qos.reliability,
            durability=sub_qos.durability,
        )
        with self._lock:
            assert self._writer is not None
            self._conns[topic] = self._writer.add_connection(
                topic, type_name, typestore=self._store, offered_qos_profiles=[_rosbags_qos(offered)]
            )
        self.counts[topic] = 0
        is_clock = topic == "/clock"
        sub = self.create_subscription(
            cls,
            topic,
            lambda data, t=topic, c=is_clock: self._on_raw(t, data, c),
            qos,
            raw=True,
            event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
        )
        with self._lock:
            self._subs[topic] = sub
            self._dirty = True
        if getattr(self, "_loop_thread", None) is not None:
            self._gc.trigger()
        return True

    def discover(self) -> None:
        """Subscribe to topics that appeared since the last scan."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._exclude or not types:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            infos = [i for i in infos if i.node_name != self.get_name()]
            if not infos:
                continue
            profiles = [i.qos_profile for i in infos]
            qos = subscriber_qos(profiles)
            self._subscribe(topic, types[0], qos, profiles[0])

    def publisher_count(self, topic: str) -> int:
        sub = self._subs.get(topic)
        return sub.get_publisher_count() if sub is not None else 0

    # ------------------------------------------------------------------ writing
    def _on_raw(self, topic: str, data: bytes, is_clock: bool) -> None:
        listeners = self._listeners.get(topic)
        if is_clock:
            msg = deserialize_message(data, self._clock_cls)
            self.stamp_ns = stamp_ns(msg.clock)
        elif listeners:
            msg = deserialize_message(data, listeners[0][0])
        if listeners:
            for _cls, fn in listeners:
                fn(msg)
        if topic in self._latest:
            self._latest[topic] = data
        tap = self._taps.get(topic)
        if tap is not None:
            tap(topic, data, self.stamp_ns)
        with self._lock:
            if self._writer is None:
                return
            self._writer.write(self._conns[topic], self.stamp_ns, data)
        self.counts[topic] += 1

    # ------------------------------------------------------------------ own take loop
    def start_take_loop(self) -> None:
        """Serve the subscriptions from a thread of their own instead of an executor.

        One wait set over the recorder's subscriptions (rebuilt only when a topic is added), and
        every ready subscription drained with non-blocking takes: per message a take and a write,
        without the executor's per-callback machinery (rclpy's executors rebuild their wait set
        over every entity of every node at each wake-up). The node must then not be added to an
        executor; call :meth:`discover` from elsewhere to pick up new topics.
        """
        from rclpy.guard_condition import GuardCondition

        self._gc = GuardCondition(None, None, context=self.context)
        self._stop_loop = threading.Event()
        self._dirty = False
        self._loop_thread = threading.Thread(target=self._take_loop, name="recorder-take-loop", daemon=True)
        self._loop_thread.start()

    def stop_take_loop(self, timeout: float = 5.0) -> None:
        thread = getattr(self, "_loop_thread", None)
        if thread is None:
            return
        self._stop_loop.set()
        self._gc.trigger()
        thread.join(timeout)
        self._loop_thread = None

    def _take_loop(self) -> None:
        from contextlib import ExitStack

        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        ctx = self.context
        while not self._stop_loop.is_set() and ctx.ok():
            with self._lock:
                subs = [(t, sub, t == "/clock") for t, sub in self._subs.items()]
                self._dirty = False
            with ExitStack() as stack:
                for _t, sub, _c in subs:
                    stack.enter_context(sub.handle)
                stack.enter_context(self._gc.handle)
                stack.enter_context(ctx.handle)
                ws = _rclpy.WaitSet(len(subs), 1, 0, 0, 0, 0, ctx.handle)
                while not self._stop_loop.is_set() and not self._dirty:
                    ws.clear_entities()
                    for _t, sub, _c in subs:
                        ws.add_subscription(sub.handle)
                    ws.add_guard_condition(self._gc.handle)
                    ws.wait(200_000_000)
                    ready = ws.get_ready_entities("subscription")
                    if not ready:
                        continue
                    for topic, sub, is_clock in subs:
                        if sub.handle.pointer not in ready:
                            continue
                        while True:
                            taken = sub.handle.take_message(sub.msg_type, True)
                            if taken is None:
                                break
                            self._on_raw(topic, taken[0], is_clock)

    def close(self) -> None:
        """Finish the bag (metadata.yaml, MCAP summary). Idempotent."""
        with self._lock:
            if self._writer is not None:
                self._writer.close()
                self._writer = None

    def destroy_node(self) -> None:
        self.stop_take_loop()
        self.close()
        super().destroy_node()

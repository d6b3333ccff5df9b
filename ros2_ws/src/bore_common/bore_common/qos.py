"""The QoS profiles of the graph's topics (docs/DESIGN.md, "Topics and QoS"): the one place they are
defined, for the nodes, the recorder, the live view and the benchmarks."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: /<module>/state, /<module>/command, /joint_states: reliable, keep last 1000 (DESIGN.md). The writer's
#: history is what a slow reader can still get: with 100, a recorder starved under a load of 8 on 2
#: cores lost 43 ticks of /sim/module_positions; 1000 covers a stall of several wall seconds.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: /gait/activation: reliable, transient local, keep last 1000. A late joiner gets the current activation
#: (and the ones before it, up to its reader's depth); the writer's history is what a slow reader (the
#: recorder) can still get: with keep-last-1 a recorder starved for a moment lost activations.
ACTIVATION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: /gait/status: reliable, transient local, keep last 1 (a late joiner gets the current status only).
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: bringup's /gait/status reader for the kill faults: best effort, volatile, keep last 1: only the
#: newest status, whatever backlog the recorder's reader of the same topic has (a kill judged on a
#: status read late lands tens of ticks after its phase offset on a loaded machine). Matches the
#: writer's LATCHED_QOS (a best-effort volatile reader matches a reliable transient-local writer).
NEWEST_STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: The controllers' /gait/activation subscription: the topic's QoS (reliable, transient local: a late
#: joiner gets the current activation) with a reader queue of 10. With keep-last-1 on the reader,
#: activations k-1 and k arriving before the controller takes either leave only k, and state k would
#: then be answered with k-2. Reader depth is not part of QoS matching.
ACTIVATION_SUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: /clock: best effort, keep last 1 (what rclpy's TimeSource expects).
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

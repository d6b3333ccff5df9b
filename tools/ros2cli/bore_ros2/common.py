"""What the verbs share: graph access through a hidden node, topic names, and the common options.

rclpy is imported only when a verb opens the graph, so ``ros2 run`` and ``ros2 interface show`` start fast.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

# There is no ros2 daemon here: every call discovers the graph itself. Lists spin this long (s) ...
DEFAULT_SPIN_TIME = 1.0
# ... and a look-up of one topic's type or publishers waits up to this long, returning as soon as it is seen.
LOOKUP_TIME = 2.0


# ---------------------------------------------------------------- graph access


class Graph:
    """A hidden node and an executor, spun in short slices so Ctrl-C is handled promptly."""

    def __init__(self) -> None:
        _keep_stdout_for_output()
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        rclpy.init(args=[])
        self.node = rclpy.create_node(
            f"_ros2cli_{os.getpid()}", start_parameter_services=False, enable_rosout=False
        )
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Spin up to ``seconds`` (forever if inf); True as soon as ``until()`` holds."""
        deadline = time.monotonic() + seconds
        while True:
            if until is not None and until():
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, remaining))

    def topic_types(self, topic: str) -> list[str]:
        for name, types in self.node.get_topic_names_and_types():
            if name == topic:
                return list(types)
        return []

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=0.5)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown()


def _keep_stdout_for_output() -> None:
    """Send native writes to fd 1 (Fast DDS logs its transport errors there, from its own thread) to
    stderr, so that stdout carries only the command's output (YAML of `topic echo` stays parseable)."""
    if getattr(_keep_stdout_for_output, "done", False):
        return
    _keep_stdout_for_output.done = True  # type: ignore[attr-defined]
    sys.stdout.flush()
    out_fd = os.dup(1)
    os.dup2(2, 1)
    sys.stdout = os.fdopen(out_fd, "w", buffering=1, encoding=sys.stdout.encoding, errors="replace")


@contextmanager
def graph() -> Iterator[Graph]:
    g = Graph()
    try:
        yield g
    finally:
        g.close()


def is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def print_names_and_types(
    names_and_types: list[tuple[str, list[str]]], *, include_hidden: bool, count: bool, show_types: bool
) -> int:
    """What ``topic list`` and ``service list`` print: the sorted names (hidden ones only with
    ``include_hidden``), as their number (``count``) or one a line, their types too with ``show_types``."""
    entries = sorted(names_and_types)
    if not include_hidden:
        entries = [(n, t) for n, t in entries if not is_hidden(n)]
    if count:
        print(len(entries))
        return 0
    for name, types in entries:
        print(f"{name} [{', '.join(types)}]" if show_types else name)
    return 0


def expand_topic(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def qos_from_args(args: argparse.Namespace, publishers: list[Any]) -> Any:
    """Subscription QoS: the user's choice, else matching what every discovered publisher offers."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if publishers:
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    else:  # best effort + volatile matches any publisher that shows up later
        reliable, latched = False, False
    reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    if args.qos_reliability:
        reliability = ReliabilityPolicy[args.qos_reliability.upper().replace("-", "_")]
    if args.qos_durability:
        durability = DurabilityPolicy[args.qos_durability.upper().replace("-", "_")]
    history = HistoryPolicy[(args.qos_history or "keep_last").upper()]
    return QoSProfile(history=history, depth=args.qos_depth, reliability=reliability, durability=durability)


def add_qos_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--qos-depth", type=int, default=10, help="Queue size setting to subscribe with")
    p.add_argument("--qos-history", choices=["keep_last", "keep_all", "system_default"], default=None)
    p.add_argument(
        "--qos-reliability",
        choices=["best_effort", "reliable", "system_default"],
        default=None,
        help="Quality of service reliability setting (default: match the publishers)",
    )
    p.add_argument(
        "--qos-durability",
        choices=["transient_local", "volatile", "system_default"],
        default=None,
        help="Quality of service durability setting (default: match the publishers)",
    )


def add_strategy_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--spin-time",
        type=float,
        default=None,
        help=f"Spin time in seconds to wait for discovery (default: {DEFAULT_SPIN_TIME} for lists, "
        f"up to {LOOKUP_TIME} for the look-up of one topic)",
    )
    p.add_argument(
        "--no-daemon", action="store_true", help="Accepted for ros2cli compatibility (no daemon here)"
    )
    p.add_argument("-s", "--use-sim-time", action="store_true", help="Accepted for ros2cli compatibility")

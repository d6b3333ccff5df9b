"""Sim time <-> ROS stamps (``builtin_interfaces/Time``): the one conversion each way.

Pure Python: works on rclpy messages and on rosbags' decoded ones alike (anything with ``sec`` and
``nanosec``). The in-process loop uses :func:`rounded_seconds` so that it sees the stamp's rounded
time exactly as the nodes do.
"""

from __future__ import annotations

from typing import Any

NS_PER_S = 1_000_000_000


def to_stamp(time_s: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds, nanoseconds rounded to the nearest."""
    sec = int(time_s)
    nsec = int(round((time_s - sec) * 1e9))
    if nsec >= NS_PER_S:
        sec, nsec = sec + 1, nsec - NS_PER_S
    return sec, nsec


def stamp_seconds(stamp: Any) -> float:
    """Seconds of a stamp (``sec + nanosec * 1e-9``)."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns(stamp: Any) -> int:
    """Integer nanoseconds of a stamp."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def rounded_seconds(time_s: float) -> float:
    """A time as a node reads it back from the stamp the simulator gives it."""
    sec, nsec = to_stamp(time_s)
    return sec + nsec * 1e-9

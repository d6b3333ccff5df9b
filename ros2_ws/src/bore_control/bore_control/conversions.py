"""Conversions between the core's dataclasses and bore_msgs/Activation, one place for the field list.

Pure Python: the functions take any object with the message's fields (an rclpy message, a rosbags
message, :class:`~bore_control.module_controller.ActivationView`, the gait's ``GaitOutput``). The
gait node fills its message with :func:`fill_activation`, the controllers' SAFE_HOLD fallback too,
and the in-process loop passes :func:`activation_view` where the nodes pass the message.
"""

from __future__ import annotations

from typing import Any, TypeVar

from bore_control.module_controller import ActivationView

T = TypeVar("T")


def fill_activation(msg: T, src: Any, tick: int) -> T:
    """Set ``msg``'s Activation fields (all but the header) from ``src``; returns ``msg``."""
    msg.tick = tick
    msg.state = int(src.state)
    msg.cycle = int(src.cycle)
    msg.dpm = int(src.dpm)
    msg.fam = int(src.fam)
    msg.bpm = int(src.bpm)
    msg.bam = int(src.bam)
    msg.drill_on = bool(src.drill_on)
    msg.propulsion_enabled = bool(src.propulsion_enabled)
    msg.feed_rate = float(src.feed_rate)
    msg.fam_force = float(src.fam_force)
    msg.bam_force = float(src.bam_force)
    return msg


def activation_view(tick: int, src: Any) -> ActivationView:
    """The activation ``src`` (e.g. a gait step's output) as the controllers read it, with ``tick``."""
    return fill_activation(ActivationView(0, 0, 0, 0, 0, 0, 0, False, False, 0.0), src, tick)

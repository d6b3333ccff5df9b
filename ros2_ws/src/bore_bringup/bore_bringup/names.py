"""The graph's node names (a leaf: :mod:`~bore_bringup.options` and :mod:`~bore_bringup.graph` both
use them, and graph imports options)."""

from __future__ import annotations

SIMULATOR = "simulator"
GAIT = "gait_state_machine"


def controller_name(module: str) -> str:
    return f"{module}_controller"

"""The graph's node names (a leaf: :mod:`~bore_bringup.options` and :mod:`~bore_bringup.graph` both
use them, and graph imports options)."""

from __future__ import annotations

from bore_description.params import MODULES

SIMULATOR = "simulator"
GAIT = "gait_state_machine"


def controller_name(module: str) -> str:
    return f"{module}_controller"


#: The node names of the graph (what ``--node-command`` and ``-p NODE:...`` take), in start order.
NODE_NAMES = (SIMULATOR, GAIT, *(controller_name(m) for m in MODULES))

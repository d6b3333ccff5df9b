"""The gait's states: the values of ``bore_msgs/Activation.STATE_*`` as an enum.

Shared by the gait state machine (:mod:`bore_control.gait`, which re-exports it), the fault grammar
(:mod:`bore_common.faults`: ``kill:NODE@STATE``) and the records. Pure Python, no rclpy.
"""

from __future__ import annotations

from enum import IntEnum


class GaitState(IntEnum):
    """Gait states; values equal ``bore_msgs/Activation.STATE_*``."""

    IDLE = 0
    ENGAGING = 1
    DRILLING = 2
    ELONGATING_BPM = 3
    LOCKING_FAM = 4
    CONTRACTING_BPM = 5
    LOCKING_BAM = 6
    DONE = 7
    SAFE_HOLD = 8

"""The gait's states and hold causes: the values of ``bore_msgs/Activation.STATE_*`` and
``bore_msgs/GaitStatus.HOLD_*`` as enums.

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


class HoldCause(IntEnum):
    """Why the gait is in SAFE_HOLD; values equal ``bore_msgs/GaitStatus.HOLD_*``."""

    NONE = 0  # not in SAFE_HOLD
    REQUESTED = 1  # /gait/pause (an operator, or a supervisor restarting a node)
    STALE_INPUT = 2  # a module state older than stale_timeout: the gait resumes itself once fresh
    RESTARTED = 3  # a gait started in place of one that died (resume_state)
    INPUT_SILENT = 4  # no module state at all for the node's wall-time watchdog
    TIME_LIMIT = 5  # a state's exit condition stayed false for its time limit: final
    STALE_LIMIT = (
        6  # stale inputs beyond the gait's resume policy (stale_resume_max, stale_hold_limit): final
    )

"""bringup's policy for a gait that paused itself on a stale input: resume once the inputs are fresh,
stop (exit 6) with a named reason if they stay stale past the limit; other holds are not its business."""

from __future__ import annotations

import pytest
from bore_bringup.runner import STALE_HOLD_LIMIT_S, stale_hold_action
from bore_sim.mission.record import STATE_NAMES

pytestmark = pytest.mark.unit

SAFE_HOLD = next(k for k, v in STATE_NAMES.items() if v == "SAFE_HOLD")
DRILLING = next(k for k, v in STATE_NAMES.items() if v == "DRILLING")
DT = 0.01


def test_stale_hold_is_resumed_then_stopped_after_the_limit() -> None:
    reason = "stale input: /dpm/state"
    action, since = stale_hold_action(SAFE_HOLD, reason, 1320, None, DT)
    assert (action, since) == ("resume", 1320)
    last_resume_tick = 1320 + int(STALE_HOLD_LIMIT_S / DT)
    assert stale_hold_action(SAFE_HOLD, reason, last_resume_tick, since, DT) == ("resume", 1320)
    assert stale_hold_action(SAFE_HOLD, reason, last_resume_tick + 1, since, DT) == ("stop", 1320)


def test_other_states_and_holds_are_left_alone() -> None:
    assert stale_hold_action(DRILLING, "", 5, 3, DT) == ("none", None)
    for reason in ("requested: restart of dpm_controller", "restarted: resume returns to DRILLING (cycle 0)"):
        assert stale_hold_action(SAFE_HOLD, reason, 5, None, DT) == ("none", None)

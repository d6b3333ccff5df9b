"""The control rate justified by a convergence test (issue 6, part 4).

The in-process mission (:mod:`bore_bringup.inprocess`: the same core code and per-tick order as
the lockstep graph, without middleware) is run for one gait cycle at the configured control rate
(gains.yaml) and at twice that rate, physics at 1 kHz in both. The cycle is the suite's quick one
(bringup_missions.QUICK_CYCLE: twice the mission's feed, so faster transients than the mission's;
measured: 17.557 mm at 100 Hz, 17.531 mm at 200 Hz, 17.629 mm at 50 Hz). The outcome must agree within the
tolerances below, so the configured rate is not what decides the mission's result. Deterministic:
no clocks, no middleware.
"""

from __future__ import annotations

from typing import Any

import pytest
from bore_bringup.inprocess import run_mission
from bore_bringup.summary import compute_summary
from bore_control.config import load_gains
from bringup_missions import QUICK_FEED_RATE

pytestmark = pytest.mark.mission

ADVANCEMENT_TOL_MM = 0.5  # per cycle, absolute ...
ADVANCEMENT_TOL_REL = 0.02  # ... or 2 %, whichever is larger
SLIP_TOL_MM = 0.3  # total anchor slip of the cycle (both anchors, every state)
PEAK_FORCE_TOL_REL = 0.05  # peak normal force of each pad


def _summary(rate: float) -> dict[str, Any]:
    gains = load_gains()
    res = run_mission(cycles=1, feed_rate=QUICK_FEED_RATE, control_rate=rate)
    assert res.reached_done, f"{rate:g} Hz: no DONE"
    return compute_summary(res.record, holding_force=gains.gait.holding_force, cycles_target=1)


def _total_slip(s: dict[str, Any]) -> float:
    return sum(abs(v) for per_state in s["slip_abs_mm"].values() for v in per_state.values())


@pytest.mark.timeout(900)
def test_control_rate_converged(inprocess_quick_summary: dict[str, Any]) -> None:
    rate = load_gains().control_rate
    # the configured rate's mission is the suite's shared quick cycle of the in-process loop
    assert inprocess_quick_summary["reached_done"], f"{rate:g} Hz: no DONE"
    base, fine = inprocess_quick_summary, _summary(2.0 * rate)
    for s in (base, fine):
        assert s["cycles_completed"] == 1
        assert s["anchor_held_every_tick"] is True
        assert s["body_wall_contact_ticks"] == 0
    a, b = base["advancement_per_cycle_mm"][0], fine["advancement_per_cycle_mm"][0]
    assert abs(a - b) <= max(ADVANCEMENT_TOL_MM, ADVANCEMENT_TOL_REL * abs(b)), (a, b)
    assert abs(_total_slip(base) - _total_slip(fine)) <= SLIP_TOL_MM, (
        base["slip_abs_mm"],
        fine["slip_abs_mm"],
    )
    for pad, force in fine["peak_pad_force_n"].items():
        assert base["peak_pad_force_n"][pad] == pytest.approx(force, rel=PEAK_FORCE_TOL_REL), pad

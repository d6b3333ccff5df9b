"""The load-aware gait's goal (issue 14) on the in-process mission with the paper's soil, feed and
friction. One cycle keeps it fast: the first cycle is the shortest of the three (it starts from
stroke_min, the later ones from the 0.1 mm margin), so 57 of 60 mm in 3 cycles needs >= 19 mm in it."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.mission


@pytest.fixture(scope="module")
def load_aware_cycle(inprocess_load_aware_summary: dict) -> dict:
    """The session's 1-cycle in-process mission with the load-aware gait (conftest.py)."""
    s = inprocess_load_aware_summary
    assert s["reached_done"], s["stopped_reason"]
    assert s["gait"] == "load-aware"
    return s


def test_load_aware_cycle_advances_19_of_20_mm(load_aware_cycle: dict) -> None:
    assert load_aware_cycle["advancement_mm"] >= 19.0
    # The BPM's stroke reaches to within 0.2 mm of its 20 mm limit (the first starts at 0).
    assert load_aware_cycle["bpm_stroke_per_cycle_mm"][0] >= 19.6


def test_load_aware_cycle_slips_under_0_1_mm_per_phase(load_aware_cycle: dict) -> None:
    slip = load_aware_cycle["budget"]["slip_loss_mm"]
    worst = max(abs(v) for per in slip.values() for v in per.values())
    assert worst < 0.1, slip


def test_load_aware_cycle_spends_no_more_anchoring_force_than_the_paper(load_aware_cycle: dict) -> None:
    force = load_aware_cycle["anchoring_force_n"]
    assert force["mean"] <= 250.0
    assert force["peak"] <= 400.0 + 25.0  # the gait's pad force limit, and the force loop's overshoot


def test_load_aware_cycle_holds_the_anchorage_invariant(load_aware_cycle: dict) -> None:
    assert load_aware_cycle["anchor_held_every_tick"]
    assert load_aware_cycle["ticks_without_held_anchor"] == 0

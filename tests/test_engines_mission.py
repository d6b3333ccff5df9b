"""The quick one-cycle mission (bringup_missions.QUICK_CYCLE) in-process on MuJoCo against the same
mission on PyBullet (conftest's ``inprocess_quick_summary``): the same mission on two integrators.
The 3-cycle cross-check and its table are in docs/results.md."""

from __future__ import annotations

import pytest
from bringup_missions import QUICK_FEED_RATE

pytestmark = pytest.mark.mission


@pytest.fixture(scope="module")
def mujoco_quick_summary(tmp_path_factory: pytest.TempPathFactory) -> dict:
    from conftest import _inprocess_summary

    return _inprocess_summary(
        tmp_path_factory, "inprocess-quick-cycle-mujoco", cycles=1, feed_rate=QUICK_FEED_RATE, engine="mujoco"
    )


def test_quick_cycle_on_mujoco_agrees_with_pybullet(
    mujoco_quick_summary: dict, inprocess_quick_summary: dict
) -> None:
    mj, pb = mujoco_quick_summary, inprocess_quick_summary
    assert mj["reached_done"] and mj["cycles_completed"] == 1
    assert mj["anchor_held_every_tick"] and mj["ticks_without_held_anchor"] == 0
    assert mj["body_wall_contact_ticks"] == 0
    assert mj["advancement_mm"] == pytest.approx(pb["advancement_mm"], rel=0.01)
    # Every term of the advancement budget within 5 %, or within 2 um where the term itself is a few
    # um (the irreversible slip: stick-slip onsets in the servos' transients, where the engines part).
    for term in (
        "stroke_thresholds_mm",
        "contraction_shortfall_mm",
        "slip_loss_total_mm",
        "elastic_loss_total_mm",
    ):
        got, want = mj["budget"][term], pb["budget"][term]
        assert abs(got - want) <= max(0.05 * abs(want), 0.002), (term, got, want)
    for pad, force in pb["peak_pad_force_n"].items():
        assert mj["peak_pad_force_n"][pad] == pytest.approx(force, rel=0.01), pad
    assert mj["sim_time_s"] == pytest.approx(pb["sim_time_s"], abs=0.05)

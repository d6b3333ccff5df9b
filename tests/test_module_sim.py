"""The paper's AM module simulation: both pads anchor, stiffer first, CoM still, noise tens of N."""

from __future__ import annotations

import numpy as np
import pytest
from bore_control.config import load_gains, load_robot_params
from bore_tools.module_sim import simulate_am

pytestmark = pytest.mark.mission


@pytest.fixture(scope="module")
def am_result():
    return simulate_am(load_robot_params(), load_gains())


def test_both_pads_anchor_stiffer_first(am_result):
    s = am_result.summary
    print(f"\nAM summary: {s}")
    for key in (
        "right_reaches_anchoring_s",
        "left_reaches_anchoring_s",
        "right_reaches_anchoring_again_s",
        "left_reaches_anchoring_again_s",
    ):
        assert np.isfinite(s[key]), key
    assert s["right_reaches_anchoring_s"] < s["left_reaches_anchoring_s"]  # right pad: stiffer soil
    assert s["right_reaches_anchoring_again_s"] < s["left_reaches_anchoring_again_s"]
    assert s["released_force_max_N"] == 0.0  # released pads are off the wall


def test_com_does_not_move(am_result):
    assert am_result.summary["com_max_displacement_m"] < 1e-4


def test_noise_gives_tens_of_newtons(am_result):
    peak = am_result.summary["noise_peak_force_deviation_N"]
    print(f"\nAM noise: peak force deviation {peak:.1f} N (paper: almost 50 N)")
    assert 10.0 < peak < 100.0


def test_deterministic(am_result):
    again = simulate_am(load_robot_params(), load_gains(), duration=4.0)
    np.testing.assert_array_equal(again.data, am_result.data[: again.data.shape[0]])

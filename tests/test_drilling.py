"""Drilling model: Sandvik feed force and cutting moment at the paper's values."""

from __future__ import annotations

import math

import pytest
from bore_control.config import load_robot_params
from bore_sim.dynamics.drilling import DrillingModel
from bore_sim.plant import load_plant_params

PLANT = load_plant_params()

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def params():
    return load_robot_params()


def test_paper_reference_point(params):
    model = DrillingModel.from_params(params)
    feed, speed = PLANT.drilling.paper_feed_rate, params.drilling.drilling_speed
    assert model.feed_force(feed, speed) == pytest.approx(150.0)
    assert model.cutting_moment(feed, speed) == pytest.approx(14.25)
    # f_n = v_f / n = 0.05 mm/s / (1 rev/s) at 60 rpm.
    assert model.feed_per_revolution(feed, speed) == pytest.approx(0.05 * 2 * math.pi / speed)


def test_moment_independent_of_reference_speed(params):
    for feed in (5e-5, 2e-4):
        model = DrillingModel.from_params(params, feed_rate=feed)
        assert model.cutting_moment(feed, params.drilling.drilling_speed) == pytest.approx(14.25)


def test_no_load_unless_turning_and_advancing(params):
    model = DrillingModel.from_params(params)
    assert model.feed_force(5e-5, 0.0) == 0.0
    assert model.cutting_moment(5e-5, 0.0) == 0.0
    assert model.feed_force(0.0, 6.0) == 0.0
    assert model.feed_rate_for_force(150.0, 0.0) == 0.0


def test_feed_rate_for_force_inverts(params):
    model = DrillingModel.from_params(params)
    for speed in (1.0, 6.28, 15.0):
        for force in (10.0, 150.0, 400.0):
            rate = model.feed_rate_for_force(force, speed)
            assert model.feed_force(rate, speed) == pytest.approx(force)

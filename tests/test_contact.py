"""Pad contact: Pereira normal force and stick/slip friction (SPEC section 3)."""

from __future__ import annotations

import numpy as np
import pytest
from bore_control.config import load_robot_params
from bore_sim.dynamics.contact import ImpactMemory, PadContact, StickSlipFriction
from bore_sim.plant import load_plant_params

PLANT = load_plant_params()

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def params():
    return load_robot_params()


def test_zero_before_contact_travel(params):
    contact = PadContact.from_params(params)
    for travel in np.linspace(0.0, PLANT.soil.radial_clearance, 50):
        delta = contact.penetration(travel)
        assert delta == 0.0
        assert contact.normal_force(delta, 0.01, 0.01) == 0.0
    assert contact.penetration(0.016) == pytest.approx(0.001)


def test_paper_magnitude_at_one_millimetre(params):
    # SPEC: about 240 N at 1 mm penetration with L = 0.05 m and E* = 2.188e6 Pa.
    contact = PadContact.from_params(params)
    assert contact.normal_force(1e-3, 0.0, 0.0) == pytest.approx(240.5, rel=1e-3)


def test_monotonic_in_penetration_and_stiffer_soil_higher(params):
    stiff = PadContact.from_params(params)
    soft = PadContact.from_params(params, youngs_modulus=PLANT.soil.youngs_modulus_composite_soft)
    deltas = np.linspace(1e-6, 0.01, 200)
    f_stiff = np.array([stiff.normal_force(d, 0.0, 0.0) for d in deltas])
    f_soft = np.array([soft.normal_force(d, 0.0, 0.0) for d in deltas])
    assert np.all(np.diff(f_stiff) > 0) and np.all(np.diff(f_soft) > 0)
    assert np.all(f_stiff > f_soft)


def test_never_negative_and_impact_floor(params):
    contact = PadContact.from_params(params)
    rng = np.random.default_rng(3)
    for _ in range(500):
        delta = rng.uniform(-0.005, 0.01)
        rate = rng.uniform(-1.0, 1.0)
        impact = rng.choice([0.0, rng.uniform(0.0, 0.1)])
        force = contact.normal_force(delta, rate, impact)
        assert np.isfinite(force) and force >= 0.0
    # Zero impact velocity does not divide by zero: the floor applies.
    assert np.isfinite(contact.normal_force(1e-3, 1e-3, 0.0))


def test_invalid_parameters_named(params):
    with pytest.raises(ValueError, match="youngs_modulus = -1.0.*valid range"):
        PadContact.from_params(params, youngs_modulus=-1.0)


def test_impact_memory_records_first_contact_rate():
    memory = ImpactMemory()
    assert memory.update(0.0, 0.004) == 0.0
    assert memory.update(1e-5, 0.004) == pytest.approx(0.004)
    assert memory.update(2e-5, 0.001) == pytest.approx(0.004)
    assert memory.update(-1e-6, -0.002) == 0.0


def test_friction_sticks_below_limit(params):
    contact = PadContact.from_params(params)
    friction = StickSlipFriction(contact)
    friction.reset([0.0, 0.0])
    normal = 250.0
    limit = contact.friction_coefficient * normal
    stretch = 0.9 * limit / contact.friction_stiffness
    for _ in range(100):  # held displacement below the limit: stays stuck, no anchor drift
        force, slipping = friction.update(np.array([stretch, 0.0]), np.zeros(2), normal, 1e-3)
        assert not slipping
    assert force[0] == pytest.approx(-0.9 * limit)
    np.testing.assert_allclose(friction.anchor, [0.0, 0.0])


def test_friction_slips_above_limit(params):
    contact = PadContact.from_params(params)
    friction = StickSlipFriction(contact)
    friction.reset([0.0, 0.0])
    normal = 100.0
    limit = contact.friction_coefficient * normal
    position = np.zeros(2)
    velocity = np.array([0.0, 0.01])
    slips = []
    for _ in range(200):
        position = position + velocity * 1e-3
        force, slipping = friction.update(position, velocity, normal, 1e-3)
        assert np.linalg.norm(force) <= limit * (1 + 1e-12)
        slips.append(slipping)
    assert slips[-1] and np.linalg.norm(force) == pytest.approx(limit)
    assert force[1] < 0  # opposes the motion
    # Unloading back below the limit sticks again at the dragged anchor.
    force, slipping = friction.update(position, np.zeros(2), 10 * normal, 1e-3)
    assert not slipping


def test_friction_out_of_contact_is_zero(params):
    friction = StickSlipFriction(PadContact.from_params(params), dims=2)
    force, slipping = friction.update(np.array([0.1, 0.2]), np.array([1.0, 0.0]), 0.0, 1e-3)
    assert np.all(force == 0.0) and slipping

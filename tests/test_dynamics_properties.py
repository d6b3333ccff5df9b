"""Structural properties of the module models: M SPD, Mdot - 2C skew, energy and momentum."""

from __future__ import annotations

import numpy as np
import pytest
from bore_control.config import load_robot_params, with_overrides
from bore_sim.dynamics.modules import build_model
from scipy.integrate import solve_ivp

pytestmark = pytest.mark.unit

MODULES = ("am", "pm", "ehm")


@pytest.fixture(scope="module")
def params():
    return load_robot_params()


def random_joint_positions(model, rng):
    lower = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    upper = np.where(np.isfinite(model.upper), model.upper, np.pi)
    return rng.uniform(lower, upper)


@pytest.mark.parametrize("module", MODULES)
def test_mass_matrix_symmetric_positive_definite(params, module):
    model = build_model(params, module)
    rng = np.random.default_rng(1)
    for _ in range(100):
        mass = model.mass_matrix(random_joint_positions(model, rng))
        np.testing.assert_allclose(mass, mass.T, atol=1e-14)
        assert np.linalg.eigvalsh(mass).min() > 0.0


@pytest.mark.parametrize("module", MODULES)
def test_coriolis_factorisation(params, module):
    model = build_model(params, module)
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = random_joint_positions(model, rng)
        nu = rng.normal(size=model.nv)
        coriolis = model.coriolis_matrix(q, nu)
        np.testing.assert_allclose(coriolis @ nu, model.bias(q, nu), atol=1e-12)
        mdot = model.mass_matrix_derivative(q, nu)
        # Mdot against a finite difference along the joint rates (M depends on q only).
        eps = 1e-6
        numeric = (model.mass_matrix(q + eps * nu[6:]) - model.mass_matrix(q - eps * nu[6:])) / (2 * eps)
        np.testing.assert_allclose(mdot, numeric, atol=1e-8)
        skew = mdot - 2.0 * coriolis
        np.testing.assert_allclose(skew, -skew.T, atol=1e-12)


def _integrate(model, y0, duration, bias_form="default", rtol=1e-11, atol=1e-13):
    return solve_ivp(
        lambda t, y: model.state_derivative(t, y, bias_form=bias_form),
        (0.0, duration),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=False,
        t_eval=np.linspace(0.0, duration, 21),
    )


def _energy(model, y):
    position, quat, q, nu = model.unpack(y)
    quat = quat / np.linalg.norm(quat)
    return model.kinetic_energy(q, nu) + model.potential_energy(position, quat, q)


@pytest.mark.mission
@pytest.mark.parametrize("module", MODULES)
def test_energy_conserved_without_actuation(params, module):
    # Tumbling base under gravity. The ODE right-hand side has no joint-limit handling (limits are
    # the fixed-step integrator's job), so the joints may leave their strokes: irrelevant here.
    model = build_model(params, module)
    q0 = np.zeros(model.nj)
    nu0 = np.array([0.4, -0.3, 0.7, 0.05, 0.02, -0.03] + [2e-4] * model.nj)
    if module == "ehm":
        nu0[6] = 5.0  # the drill spins
    y0 = model.pack([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], q0, nu0)
    # The drift is the integrator's: it falls with the tolerance (pm: 2.2e-5, 1.4e-6, 4.2e-7, 2.7e-8
    # at rtol 1e-9, 1e-11, 1e-12, 1e-13), where a non-conservative term would leave a floor.
    sol = _integrate(model, y0, 10.0, rtol=1e-12, atol=1e-14)
    assert sol.success
    energies = np.array([_energy(model, y) for y in sol.y.T])
    kinetic0 = model.kinetic_energy(q0, nu0)
    drift = np.max(np.abs(energies - energies[0])) / kinetic0
    print(f"\n{module}: relative energy drift over 10 s = {drift:.2e}")
    assert drift < 1e-6


@pytest.mark.parametrize("module", MODULES)
def test_momentum_conserved_free_floating(params, module):
    weightless = with_overrides(params, gravity=0.0)
    model = build_model(weightless, module)
    rng = np.random.default_rng(4)
    q0 = random_joint_positions(model, rng)
    nu0 = rng.normal(scale=0.5, size=model.nv)
    nu0[6:] *= 1e-3 if module != "ehm" else 10.0
    y0 = model.pack([0.1, -0.2, 0.3], [0.1, 0.2, 0.3, 0.927], q0, nu0)
    y0[3:7] /= np.linalg.norm(y0[3:7])
    sol = _integrate(model, y0, 2.0)
    momenta = []
    for y in sol.y.T:
        position, quat, q, nu = model.unpack(y)
        momenta.append(model.momentum_world(position, quat / np.linalg.norm(quat), q, nu))
    momenta = np.array(momenta)
    np.testing.assert_allclose(momenta, np.repeat(momenta[:1], len(momenta), axis=0), atol=1e-9)

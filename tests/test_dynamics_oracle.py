"""M, bias and gravity of the module models against Pinocchio (free-flyer crba and rnea).

The same geometry is built programmatically in Pinocchio from the model's own joint and body
description, so the test checks the algorithm (Jacobians, spatial inertias, bias terms), not a
second copy of the parameters. Pinocchio's free-flyer velocity is body-frame [v; w]; ours is
the paper's [w; v]: a permutation converts.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from bore_control.config import load_robot_params
from bore_sim.dynamics.modules import build_model
from bore_sim.dynamics.spatial import quat_to_rotation

pytestmark = pytest.mark.unit

MODULES = ("am", "pm", "ehm")


def pinocchio_model(model):
    pmodel = pin.Model()
    root = pmodel.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    base_inertia = model.inertias[0]
    mass = model.masses[0]
    com = model.coms[0]
    # Back from the spatial inertia at the frame origin to the rotational inertia about the CoM.
    inertia_com = base_inertia[:3, :3] + mass * _skew(com) @ _skew(com)
    pmodel.appendBodyToJoint(root, pin.Inertia(mass, com, inertia_com), pin.SE3.Identity())
    for joint in model.joints:
        if joint.kind == "prismatic":
            jmodel = pin.JointModelPrismaticUnaligned(joint.axis)
        else:
            jmodel = pin.JointModelRevoluteUnaligned(joint.axis)
        jid = pmodel.addJoint(root, jmodel, pin.SE3(joint.rotation, joint.translation), joint.name)
        pmodel.appendBodyToJoint(
            jid, pin.Inertia(joint.mass, joint.com, joint.inertia_com), pin.SE3.Identity()
        )
    pmodel.gravity = pin.Motion(np.array([0.0, -model.gravity, 0.0]), np.zeros(3))
    return pmodel


def _skew(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def permutation(nv: int) -> np.ndarray:
    """P with v_pin = P nu_ours: [w; v; qdot] -> [v; w; qdot]."""
    perm = np.zeros((nv, nv))
    perm[0:3, 3:6] = np.eye(3)
    perm[3:6, 0:3] = np.eye(3)
    perm[6:, 6:] = np.eye(nv - 6)
    return perm


def random_state(model, rng):
    position = rng.normal(scale=0.3, size=3)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    finite_lower = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    finite_upper = np.where(np.isfinite(model.upper), model.upper, np.pi)
    q = rng.uniform(finite_lower, finite_upper)
    nu = rng.normal(size=model.nv)
    nu[:3] *= 3.0  # a clearly rotating base
    return position, quat, q, nu


@pytest.fixture(scope="module")
def params():
    return load_robot_params()


@pytest.mark.parametrize("module", MODULES)
def test_against_pinocchio(params, module):
    model = build_model(params, module)
    pmodel = pinocchio_model(model)
    data = pmodel.createData()
    perm = permutation(model.nv)
    rng = np.random.default_rng(11)
    worst_paper = 0.0
    for _ in range(20):
        position, quat, q, nu = random_state(model, rng)
        q_pin = np.concatenate((position, quat, q))
        v_pin = perm @ nu
        mass_pin = pin.crba(pmodel, data, q_pin).copy()
        mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
        np.testing.assert_allclose(perm.T @ mass_pin @ perm, model.mass_matrix(q), atol=1e-8, rtol=0)
        gravity_pin = pin.computeGeneralizedGravity(pmodel, data, q_pin).copy()
        gravity = model.gravity_force(q, quat)
        np.testing.assert_allclose(perm.T @ gravity_pin, -gravity, atol=1e-8, rtol=0)
        nle_pin = pin.rnea(pmodel, data, q_pin, v_pin, np.zeros(model.nv)).copy()
        bias_pin = perm.T @ nle_pin + gravity
        np.testing.assert_allclose(model.bias(q, nu), bias_pin, atol=1e-8, rtol=0)
        # Forward dynamics agrees too (aba), through the same permutation.
        nudot = model.forward_dynamics(q, nu, quat)
        a_pin = pin.aba(pmodel, data, q_pin, v_pin, np.zeros(model.nv)).copy()
        np.testing.assert_allclose(perm @ nudot, a_pin, atol=1e-7, rtol=1e-9)
        paper = model.paper_bias(q, nu)
        worst_paper = max(worst_paper, float(np.linalg.norm(paper - bias_pin) / np.linalg.norm(bias_pin)))
        assert quat_to_rotation(quat) == pytest.approx(pin.Quaternion(quat[3], *quat[:3]).matrix())
    # The paper's printed 1/2 Mdot form misses the gyroscopic/transport terms of the base.
    print(f"\n{module}: paper's printed C differs from the Pinocchio bias by up to {100 * worst_paper:.1f} %")
    assert worst_paper > 0.05

"""Spatial vector algebra of bore_sim.dynamics.spatial, checked against its defining identities."""

from __future__ import annotations

import numpy as np
import pytest
from bore_sim.dynamics.spatial import (
    crf,
    crf_bar,
    crm,
    force_transform,
    force_transform_to_parent,
    motion_transform,
    rot_x,
    rot_y,
    rot_z,
    skew,
    spatial_inertia,
)

pytestmark = pytest.mark.unit

RNG = np.random.default_rng(7)


def random_rotation() -> np.ndarray:
    a, b, c = RNG.uniform(-np.pi, np.pi, 3)
    return rot_z(a) @ rot_y(b) @ rot_x(c)


def test_skew_is_the_cross_product() -> None:
    for _ in range(10):
        p, x = RNG.normal(size=3), RNG.normal(size=3)
        np.testing.assert_allclose(skew(p) @ x, np.cross(p, x), atol=1e-15)
        np.testing.assert_array_equal(skew(p).T, -skew(p))


def test_crm_is_the_motion_cross_product() -> None:
    v, m = RNG.normal(size=6), RNG.normal(size=6)
    w, lin = v[:3], v[3:]
    expected = np.concatenate((np.cross(w, m[:3]), np.cross(w, m[3:]) + np.cross(lin, m[:3])))
    np.testing.assert_allclose(crm(v) @ m, expected, atol=1e-15)


def test_crf_is_minus_crm_transposed() -> None:
    for _ in range(10):
        v, f, m = RNG.normal(size=6), RNG.normal(size=6), RNG.normal(size=6)
        np.testing.assert_array_equal(crf(v), -crm(v).T)
        # power duality: (v x m) . f = -m . (v x* f)
        assert (crm(v) @ m) @ f == pytest.approx(-(m @ (crf(v) @ f)), abs=1e-12)
        np.testing.assert_allclose(crf_bar(f) @ v, crf(v) @ f, atol=1e-14)
        np.testing.assert_allclose(crf_bar(f).T, -crf_bar(f), atol=0)


def test_force_transform_is_inverse_transpose_of_motion_transform() -> None:
    for _ in range(10):
        rot, p = random_rotation(), RNG.normal(size=3)
        x_motion = motion_transform(rot, p)
        x_force = force_transform(rot, p)
        np.testing.assert_allclose(x_force, np.linalg.inv(x_motion).T, atol=1e-12)
        # power is frame independent: (X v) . (X* f) = v . f
        v, f = RNG.normal(size=6), RNG.normal(size=6)
        assert (x_motion @ v) @ (x_force @ f) == pytest.approx(v @ f, abs=1e-12)
        # the paper's X*_{B->A} undoes X*_{A->B}
        np.testing.assert_allclose(force_transform_to_parent(rot, p) @ x_force, np.eye(6), atol=1e-12)


def test_motion_transform_moves_a_point_velocity() -> None:
    rot, p = random_rotation(), RNG.normal(size=3)
    w, v_origin = RNG.normal(size=3), RNG.normal(size=3)
    twist_b = motion_transform(rot, p) @ np.concatenate((w, v_origin))
    # the velocity of B's origin is v_A + w x p, expressed in B's axes
    np.testing.assert_allclose(twist_b[:3], rot.T @ w, atol=1e-14)
    np.testing.assert_allclose(twist_b[3:], rot.T @ (v_origin + np.cross(w, p)), atol=1e-14)


def test_spatial_inertia_of_a_shifted_body_is_the_parallel_axis_theorem() -> None:
    mass = 2.5
    com = np.array([0.1, -0.2, 0.3])
    inertia_com = np.diag([0.04, 0.05, 0.06]) + 0.001 * np.ones((3, 3))
    inertia = spatial_inertia(mass, com, inertia_com)
    # rotational block about the origin: I_c + m (|c|^2 1 - c c^T) (Steiner)
    steiner = inertia_com + mass * (com @ com * np.eye(3) - np.outer(com, com))
    np.testing.assert_allclose(inertia[:3, :3], steiner, atol=1e-15)
    np.testing.assert_allclose(inertia[3:, 3:], mass * np.eye(3), atol=0)
    np.testing.assert_allclose(inertia[:3, 3:], mass * skew(com), atol=0)
    np.testing.assert_allclose(inertia, inertia.T, atol=0)
    # the same as transforming the CoM inertia: I_O = X_{O->C}^T I_C X_{O->C}
    x_to_com = motion_transform(np.eye(3), com)
    np.testing.assert_allclose(
        x_to_com.T @ spatial_inertia(mass, np.zeros(3), inertia_com) @ x_to_com, inertia, atol=1e-14
    )
    # kinetic energy of a pure translation is m |v|^2 / 2 wherever the origin is
    v = np.concatenate((np.zeros(3), RNG.normal(size=3)))
    assert 0.5 * v @ inertia @ v == pytest.approx(0.5 * mass * v[3:] @ v[3:], rel=1e-14)

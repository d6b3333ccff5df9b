"""Spatial vector algebra (Featherstone order: motion [w; v], force [n; f]).

Names follow spatial_v2 / Pinocchio usage: ``skew``, ``crm`` (motion cross product),
``crf`` (force cross product), ``motion_transform`` (Xtrans/plux), ``force_transform``,
``spatial_inertia`` (mcI). A transform "A -> B" maps coordinates in frame A to frame B, where
frame B sits at ``p`` (in A coordinates) with orientation ``R`` (B's axes as columns in A).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

Array = np.ndarray


def skew(p: Array) -> Array:
    """[p]x, so that skew(p) @ x = p x x."""
    x, y, z = p
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rot_x(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def motion_transform(rotation: Array, translation: Array) -> Array:
    """X_{A->B} for motion vectors: [[R^T, 0], [-R^T [p]x, R^T]]."""
    rt = np.asarray(rotation, dtype=float).T
    out = np.zeros((6, 6))
    out[:3, :3] = rt
    out[3:, 3:] = rt
    out[3:, :3] = -rt @ skew(translation)
    return out


Xtrans = motion_transform


def force_transform(rotation: Array, translation: Array) -> Array:
    """X*_{A->B} for force vectors, the inverse transpose of the motion transform."""
    rt = np.asarray(rotation, dtype=float).T
    out = np.zeros((6, 6))
    out[:3, :3] = rt
    out[3:, 3:] = rt
    out[:3, 3:] = -rt @ skew(translation)
    return out


def force_transform_to_parent(rotation: Array, translation: Array) -> Array:
    """X*_{B->A}: the paper's X*_{i->1} = [[R, [p]x R], [0, R]] (a wrench at B expressed at A)."""
    r = np.asarray(rotation, dtype=float)
    out = np.zeros((6, 6))
    out[:3, :3] = r
    out[3:, 3:] = r
    out[:3, 3:] = skew(translation) @ r
    return out


def crm(v: Array) -> Array:
    """Motion cross product matrix: crm(v) @ m = v x m."""
    out = np.zeros((6, 6))
    w = skew(v[:3])
    out[:3, :3] = w
    out[3:, 3:] = w
    out[3:, :3] = skew(v[3:])
    return out


def crf(v: Array) -> Array:
    """Force cross product matrix: crf(v) @ f = v x* f = -crm(v)^T @ f."""
    return -crm(v).T


def crf_bar(h: Array) -> Array:
    """The matrix h-bar with crf_bar(h) @ v = crf(v) @ h; it is skew-symmetric."""
    out = np.zeros((6, 6))
    out[:3, :3] = -skew(h[:3])
    out[:3, 3:] = -skew(h[3:])
    out[3:, :3] = -skew(h[3:])
    return out


def spatial_inertia(mass: float, com: Array, inertia_com: Array) -> Array:
    """mcI: spatial inertia of a body of ``mass`` with CoM at ``com`` and rotational inertia about the CoM."""
    c = skew(com)
    out = np.zeros((6, 6))
    out[:3, :3] = np.asarray(inertia_com, dtype=float) + mass * c @ c.T
    out[:3, 3:] = mass * c
    out[3:, :3] = mass * c.T
    out[3:, 3:] = mass * np.eye(3)
    return out


mcI = spatial_inertia


def cylinder_inertia(mass: float, radius: float, length: float) -> Array:
    """Rotational inertia about the CoM of a uniform solid cylinder with its axis along x."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    return np.diag([axial, transverse, transverse])


def box_inertia(mass: float, size_x: float, size_y: float, size_z: float) -> Array:
    return (mass / 12.0) * np.diag([size_y**2 + size_z**2, size_x**2 + size_z**2, size_x**2 + size_y**2])


# ---------------------------------------------------------------------------- quaternions (x, y, z, w)


def _floats(values: Array) -> list[float]:
    # Once per physics step on the hot path: tolist() is several times cheaper than float() per item.
    return values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]


def quat_to_rotation(quat: Array) -> Array:
    """Rotation matrix of a unit quaternion in scalar-last order (x, y, z, w), as scipy and Pinocchio."""
    x, y, z, w = _floats(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_derivative(quat: Array, omega_body: Array) -> Array:
    """dq/dt = 1/2 q * (omega, 0) for a body-frame angular velocity."""
    x, y, z, w = quat
    wx, wy, wz = omega_body
    return 0.5 * np.array(
        [
            w * wx + y * wz - z * wy,
            w * wy + z * wx - x * wz,
            w * wz + x * wy - y * wx,
            -x * wx - y * wy - z * wz,
        ]
    )


@njit(cache=True)
def quat_integrate_values(
    x1: float, y1: float, z1: float, w1: float, wx: float, wy: float, wz: float, dt: float
) -> tuple[float, float, float, float]:
    """:func:`quat_integrate` on plain floats, compiled (the module integrator's step calls it)."""
    rate = math.sqrt(wx * wx + wy * wy + wz * wz)
    angle = rate * dt
    if angle < 1e-12:
        h = 0.5 * dt  # first order: q + dt * quat_derivative(q, omega)
        x = x1 + h * (w1 * wx + y1 * wz - z1 * wy)
        y = y1 + h * (w1 * wy + z1 * wx - x1 * wz)
        z = z1 + h * (w1 * wz + x1 * wy - y1 * wx)
        w = w1 + h * (-x1 * wx - y1 * wy - z1 * wz)
    else:
        s = math.sin(0.5 * angle) / rate
        x2, y2, z2, w2 = wx * s, wy * s, wz * s, math.cos(0.5 * angle)
        x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
        y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
        z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
        w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    return x / norm, y / norm, z / norm, w / norm


def quat_integrate(quat: Array, omega_body: Array, dt: float) -> Array:
    """Exact update for a body-frame angular velocity held over ``dt``, renormalised."""
    return np.array(quat_integrate_values(*_floats(quat), *_floats(omega_body), float(dt)))

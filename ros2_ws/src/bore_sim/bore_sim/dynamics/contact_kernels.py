"""Compiled point laws of :mod:`contact` (numba, cached on disk): the one implementation.

The Pereira normal force, the impact memory and the bristle stick/slip friction, one contact
point per call, plus the bank loops over many points. ``PadContact``, ``ImpactMemoryBank``,
``StickSlipFrictionBank`` (and through them ``TunnelWallContacts``) call these, and BoreWorld's
substep kernel calls the point functions directly, so the law exists once.

No fastmath: every operation is the IEEE operation the numpy formulation does, in the same
order (``_max``/``_min`` are numpy's maximum/minimum, NaN-propagating and keeping ``a`` on a
tie). hypot is libm's, as numpy's. The powers delta^n (and BoreWorld's arc tangents) stay with
the callers' numpy: numpy's SIMD builds of power and arctan2 differ from libm's in the last bit,
and the trajectories must not change.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _max(a: float, b: float) -> float:
    return a if (a >= b or a != a) else b


@njit(cache=True)
def _min(a: float, b: float) -> float:
    return a if (a <= b or a != a) else b


@njit(cache=True)
def normal_force_point(
    stiffness: float,
    powered_penetration: float,
    damping_factor: float,
    impact_floor: float,
    penetration_rate: float,
    impact_velocity: float,
) -> tuple[float, float]:
    """(elastic part K max(delta, 0)^n, normal force >= 0) of one point.

    ``powered_penetration`` = max(delta, 0)^n, computed by the caller (numpy's power on arrays,
    Python's on floats: kept from the former implementation, bit for bit; numpy's SIMD power
    can differ from libm's in the last bit). ``damping_factor`` = 3 (1 - c_e^2) / 4; the impact
    velocity is floored at ``impact_floor``.
    """
    elastic = stiffness * powered_penetration
    impact = _max(abs(impact_velocity), impact_floor)
    damping = damping_factor * penetration_rate / impact
    return elastic, _max(elastic * (1.0 + damping), 0.0)


@njit(cache=True)
def normal_force_bank(
    stiffness: np.ndarray,
    powered_penetration: np.ndarray,
    damping_factor: float,
    impact_floor: float,
    penetration_rate: np.ndarray,
    impact_velocity: np.ndarray,
    elastic_out: np.ndarray,
    force_out: np.ndarray,
) -> None:
    """:func:`normal_force_point` of every point (1-D arrays of one length)."""
    for i in range(powered_penetration.shape[0]):
        e, f = normal_force_point(
            stiffness[i],
            powered_penetration[i],
            damping_factor,
            impact_floor,
            penetration_rate[i],
            impact_velocity[i],
        )
        elastic_out[i] = e
        force_out[i] = f


@njit(cache=True)
def impact_point(
    in_contact: bool, impact_velocity: float, penetration: float, rate: float
) -> tuple[bool, float]:
    """(in contact, impact velocity): the penetration rate at first contact, 0 out of contact."""
    touching = penetration > 0.0
    if touching and not in_contact:
        return True, abs(rate)
    return touching, impact_velocity * (1.0 if touching else 0.0)


@njit(cache=True)
def impact_bank(
    in_contact: np.ndarray, impact_velocity: np.ndarray, penetration: np.ndarray, rate: np.ndarray
) -> None:
    """:func:`impact_point` of every point, updating ``in_contact`` and ``impact_velocity`` in place."""
    for i in range(penetration.shape[0]):
        in_contact[i], impact_velocity[i] = impact_point(
            in_contact[i], impact_velocity[i], penetration[i], rate[i]
        )


@njit(cache=True)
def friction_point(
    stiffness: float,
    damping: float,
    coefficient: float,
    x0: float,
    x1: float,
    v0: float,
    v1: float,
    normal_force: float,
    anchor: np.ndarray,
    has_anchor: bool,
    active: bool,
) -> tuple[float, float, bool, bool]:
    """2-D bristle friction of one point: (force0, force1, slipping, has_anchor).

    Within mu F_n the anchor stays (stick); beyond, the force is clipped to mu F_n and the anchor
    dragged so that the spring alone carries it (slip); unloaded, the force is zero and the anchor
    follows the point (reported as slipping). An inactive point is not updated (zero force).
    ``anchor`` (2 values) is updated in place.
    """
    t0 = (x0 - anchor[0]) * -stiffness - damping * v0
    t1 = (x1 - anchor[1]) * -stiffness - damping * v1
    loaded = normal_force > 0.0
    engaged = loaded and has_anchor and active
    limit = coefficient * normal_force
    magnitude = math.hypot(t0, t1)
    slipping = engaged and magnitude > limit
    if slipping:
        scale = limit / magnitude
    else:
        scale = 1.0 if engaged else 0.0
    f0 = t0 * scale
    f1 = t1 * scale
    if slipping:
        anchor[0] = x0 + f0 / stiffness
        anchor[1] = x1 + f1 / stiffness
    elif active and not engaged:
        anchor[0] = x0
        anchor[1] = x1
    return f0, f1, slipping or (active and not loaded), has_anchor or active


@njit(cache=True)
def friction_bank(
    stiffness: float,
    damping: float,
    coefficient: float,
    position: np.ndarray,
    velocity: np.ndarray,
    normal_force: np.ndarray,
    anchor: np.ndarray,
    has_anchor: np.ndarray,
    active: np.ndarray,
    force_out: np.ndarray,
    slipping_out: np.ndarray,
) -> None:
    """:func:`friction_point` of every point ((n, 2) positions, velocities, anchors, forces)."""
    for i in range(position.shape[0]):
        f0, f1, slip, has = friction_point(
            stiffness,
            damping,
            coefficient,
            position[i, 0],
            position[i, 1],
            velocity[i, 0],
            velocity[i, 1],
            normal_force[i],
            anchor[i],
            has_anchor[i],
            active[i],
        )
        force_out[i, 0] = f0
        force_out[i, 1] = f1
        slipping_out[i] = slip
        has_anchor[i] = has

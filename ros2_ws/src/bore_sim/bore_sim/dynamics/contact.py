"""Pad-on-tunnel-wall contact: Pereira et al. (2015) internal cylindrical normal force and a
stick/slip Coulomb friction law of bristle (elasto-plastic) type.

One implementation for the whole project: the dynamics models, the module simulations and the
PyBullet simulator all use these classes unchanged (the point laws are compiled once, in
``contact_kernels``, and shared with the simulator's substep kernel). SI units (SPEC section 3).

Normal force (paper Eq. "contact model", SPEC section 3)::

    F_n = a L E* / dR * delta^n * [1 + 3 (1 - c_e^2) / 4 * delta_dot / delta_dot_impact]
    a = 0.965 dR + 0.0965,   n = (0.0151 dR + 1.151) dR^(-0.005),   delta = max(0, q - dR)

with the clearance dR in metres (0.015 m gives about 240 N at 1 mm penetration for L = 0.05 m,
E* = 2.188e6 Pa). The impact velocity is floored (it divides) and F_n is clipped at zero (the
damping term would otherwise pull the pad onto the wall while it separates).

Friction: a tangential spring-damper (``friction_stiffness``, ``friction_damping``) from the
pad's contact point to an anchor point on the wall. While the spring-damper force stays within
mu F_n the anchor is fixed (stick: the only tangential displacement is the elastic bristle
stretch F_t / k, no drift); beyond it the force is clipped to mu F_n and the anchor is dragged
along so that the spring alone carries the clipped force (slip).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from bore_description.params import RobotParams

from ..plant import PlantParams, load_plant_params
from .contact_kernels import friction_bank, impact_bank, normal_force_bank, normal_force_point


def _check(name: str, value: float, ok: bool, valid: str) -> None:
    if not (math.isfinite(value) and ok):
        raise ValueError(f"{name} = {value!r}: out of range, valid range {valid}")


@dataclass(frozen=True)
class PadContact:
    """Normal-force model of one pad on the tunnel wall (Pereira internal cylindrical contact)."""

    length: float  # m, pad length L along the tunnel axis
    youngs_modulus: float  # Pa, composite Young's modulus E*
    clearance: float  # m, radial clearance dR: pad travel at first contact
    restitution: float  # coefficient of restitution c_e of the damping term
    impact_velocity_floor: float  # m/s, lower bound of the impact velocity in the damping term
    friction_coefficient: float  # Coulomb mu
    friction_stiffness: float  # N/m, tangential bristle stiffness (stick phase)
    friction_damping: float  # N s/m, tangential bristle damping (stick phase)

    def __post_init__(self) -> None:
        _check("length", self.length, self.length > 0, "(0, inf)")
        _check("youngs_modulus", self.youngs_modulus, self.youngs_modulus > 0, "(0, inf)")
        _check("clearance", self.clearance, self.clearance > 0, "(0, inf)")
        _check("restitution", self.restitution, 0.0 <= self.restitution <= 1.0, "[0, 1]")
        _check(
            "impact_velocity_floor", self.impact_velocity_floor, self.impact_velocity_floor > 0, "(0, inf)"
        )
        _check("friction_coefficient", self.friction_coefficient, self.friction_coefficient >= 0, "[0, inf)")
        _check("friction_stiffness", self.friction_stiffness, self.friction_stiffness > 0, "(0, inf)")
        _check("friction_damping", self.friction_damping, self.friction_damping >= 0, "[0, inf)")

    @classmethod
    def from_params(
        cls, params: RobotParams, youngs_modulus: float | None = None, plant: PlantParams | None = None
    ) -> PadContact:
        """Contact of a pad of the robot with the soil of plant.yaml (``plant``, default
        :func:`~bore_sim.plant.load_plant_params`; ``youngs_modulus`` overrides E*)."""
        soil = (plant if plant is not None else load_plant_params(robot=params)).soil
        return cls(
            length=params.geometry.pad_length,
            youngs_modulus=soil.youngs_modulus_composite if youngs_modulus is None else float(youngs_modulus),
            clearance=soil.radial_clearance,
            restitution=soil.restitution,
            impact_velocity_floor=soil.impact_velocity_floor,
            friction_coefficient=soil.friction_coefficient,
            friction_stiffness=soil.friction_stiffness,
            friction_damping=soil.friction_damping,
        )

    @property
    def coefficient_a(self) -> float:
        return 0.965 * self.clearance + 0.0965

    @property
    def exponent(self) -> float:
        """Pereira's exponent n (dimensionless, about 1.18 for dR = 0.015 m)."""
        return (0.0151 * self.clearance + 1.151) * self.clearance ** (-5e-3)

    @property
    def stiffness(self) -> float:
        """K = a L E* / dR, so that the elastic force is K delta^n."""
        return self.coefficient_a * self.length * self.youngs_modulus / self.clearance

    def penetration(self, pad_travel: float) -> float:
        """delta = max(0, q - dR) for an outward pad travel q (m)."""
        return max(0.0, pad_travel - self.clearance)

    @property
    def damping_factor(self) -> float:
        """3 (1 - c_e^2) / 4: the damping term is this times delta_dot / delta_dot_impact."""
        return 0.75 * (1.0 - self.restitution**2)

    def point_stiffness(self, length) -> np.ndarray:
        """K = a L E* / dR for every length in ``length`` (m, one per point)."""
        stiffness = self.coefficient_a * np.asarray(length, dtype=float) * self.youngs_modulus
        stiffness /= self.clearance
        return stiffness

    def elastic_force(self, penetration: float, length=None) -> float:
        """The undamped part K delta^n (N), 0 without penetration.

        Vectorised (numpy arrays or ``length`` given): elementwise, with ``length`` (m, float or
        one per point; default ``self.length``) in place of L, so one model serves contact points
        of different lengths (all else equal).
        """
        if length is not None or isinstance(penetration, np.ndarray):
            return self.normal_force_parts(penetration, 0.0, 0.0, length)[0]
        if penetration <= 0.0:
            return 0.0
        return self.stiffness * penetration**self.exponent

    def normal_force_parts(self, penetration, penetration_rate, impact_velocity, length=None):
        """(elastic part, normal force) of :meth:`normal_force`, elementwise on numpy arrays.

        ``length``: as in :meth:`elastic_force`. The same compiled law as the scalar methods.
        """
        powered = np.maximum(penetration, 0.0) ** self.exponent  # 0 where delta <= 0
        shape = np.broadcast_shapes(
            powered.shape, np.shape(penetration_rate), np.shape(impact_velocity), np.shape(length)
        )
        powered = np.ascontiguousarray(np.broadcast_to(powered, shape)).ravel()
        rate = np.ascontiguousarray(np.broadcast_to(np.asarray(penetration_rate, float), shape)).ravel()
        impact = np.ascontiguousarray(np.broadcast_to(np.asarray(impact_velocity, float), shape)).ravel()
        stiffness = self.point_stiffness(self.length if length is None else length)
        stiffness = np.ascontiguousarray(np.broadcast_to(stiffness, shape)).ravel()
        elastic = np.empty(powered.shape)
        force = np.empty(powered.shape)
        normal_force_bank(
            stiffness,
            powered,
            self.damping_factor,
            self.impact_velocity_floor,
            rate,
            impact,
            elastic,
            force,
        )
        return elastic.reshape(shape), force.reshape(shape)

    def normal_force(
        self, penetration: float, penetration_rate: float, impact_velocity: float, length=None
    ) -> float:
        """Normal force (N, >= 0) at ``penetration`` (m), its rate (m/s) and the impact velocity (m/s).

        Vectorised like :meth:`elastic_force` (arrays broadcast elementwise, ``length`` per point).
        """
        if length is not None or isinstance(penetration, np.ndarray):
            return self.normal_force_parts(penetration, penetration_rate, impact_velocity, length)[1]
        if penetration <= 0.0:
            return 0.0
        force = normal_force_point(
            self.stiffness,
            float(penetration) ** self.exponent,
            self.damping_factor,
            self.impact_velocity_floor,
            float(penetration_rate),
            float(impact_velocity),
        )[1]
        return max(0.0, force)  # Python's max: 0.0, not -0.0, as before

    def normal_stiffness(self, penetration: float) -> float:
        """dF_el/d delta (N/m), used by integrators to choose a stable step."""
        if penetration <= 0.0:
            return 0.0
        return self.exponent * self.stiffness * penetration ** (self.exponent - 1.0)


class ImpactMemory:
    """Remembers the penetration velocity at first contact (delta_dot^(-) of the damping term)."""

    def __init__(self) -> None:
        self.in_contact = False
        self.impact_velocity = 0.0

    def reset(self) -> None:
        self.in_contact = False
        self.impact_velocity = 0.0

    def update(self, penetration: float, penetration_rate: float) -> float:
        """Return the impact velocity valid for this penetration (0 while out of contact)."""
        if penetration > 0.0:
            if not self.in_contact:
                self.in_contact = True
                self.impact_velocity = abs(penetration_rate)
        else:
            self.in_contact = False
            self.impact_velocity = 0.0
        return self.impact_velocity


class StickSlipFriction:
    """Coulomb friction with stick and slip for one contact point (bristle spring to an anchor).

    ``tangential_position``/``velocity`` are the contact point's tangential coordinates (m, m/s)
    in any frame fixed to the wall; the returned force acts on the pad in the same frame.
    """

    def __init__(self, contact: PadContact, dims: int = 2) -> None:
        if dims not in (1, 2, 3):
            raise ValueError(f"dims = {dims!r}: out of range, valid range 1..3")
        self.contact = contact
        self.dims = dims
        self.anchor: np.ndarray | None = None

    def reset(self, tangential_position) -> None:
        """Put the anchor at ``tangential_position`` (no bristle stretch)."""
        self.anchor = np.array(tangential_position, dtype=float).reshape(self.dims)

    def update(
        self, tangential_position: np.ndarray, tangential_velocity: np.ndarray, normal_force: float, dt: float
    ) -> tuple[np.ndarray, bool]:
        """Friction force on the pad and whether it slips.

        Out of contact (``normal_force`` <= 0) the force is zero, the anchor follows the pad and
        the contact counts as slipping. ``dt`` is accepted for integrators that want it; the law
        is algebraic in the current state (the anchor is moved, not integrated).
        """
        x = np.asarray(tangential_position, dtype=float).reshape(self.dims)
        v = np.asarray(tangential_velocity, dtype=float).reshape(self.dims)
        if self.anchor is None or normal_force <= 0.0:
            self.anchor = x.copy()
            return np.zeros(self.dims), normal_force <= 0.0
        k = self.contact.friction_stiffness
        trial = -k * (x - self.anchor) - self.contact.friction_damping * v
        limit = self.contact.friction_coefficient * normal_force
        magnitude = float(np.sqrt(trial @ trial))
        if magnitude <= limit:
            return trial, False
        force = trial * (limit / magnitude) if magnitude > 0.0 else trial
        # Slip: drag the anchor so that the spring alone carries the limited force next time.
        self.anchor = x + force / k
        return force, True


class ImpactMemoryBank:
    """:class:`ImpactMemory` for ``n`` contact points at once (same semantics per point, compiled)."""

    def __init__(self, n: int) -> None:
        self.in_contact = np.zeros(n, dtype=bool)
        self.impact_velocity = np.zeros(n)

    def reset(self) -> None:
        self.in_contact[:] = False
        self.impact_velocity[:] = 0.0

    def update(self, penetration: np.ndarray, penetration_rate: np.ndarray) -> np.ndarray:
        """Impact velocities of all ``n`` points, as :meth:`ImpactMemory.update` of each."""
        impact_bank(
            self.in_contact,
            self.impact_velocity,
            np.ascontiguousarray(penetration, dtype=float),
            np.ascontiguousarray(penetration_rate, dtype=float),
        )
        return self.impact_velocity.copy()


class StickSlipFrictionBank:
    """:class:`StickSlipFriction` for ``n`` contact points of one contact model at once.

    Same law and semantics per point (bristle spring to an anchor, stick within mu F_n, slip drags
    the anchor; unloaded, the anchor follows the point and the force is zero), on (n, 2) arrays
    (the wall's tangent plane). Points outside ``active`` are not updated at all (as if ``update``
    were not called for them): they keep their anchors and get zero force.
    """

    def __init__(self, contact: PadContact, n: int, dims: int = 2) -> None:
        if dims != 2:
            raise ValueError(f"dims = {dims!r}: out of range, valid range 2 (the wall's tangent plane)")
        self.contact = contact
        self.n = n
        self.dims = dims
        self.anchor = np.zeros((n, dims))
        self.has_anchor = np.zeros(n, dtype=bool)
        self._all = np.ones(n, dtype=bool)

    def reset(self, tangential_position=None) -> None:
        """Put the anchors at ``tangential_position`` ((n, dims); None: no anchors yet)."""
        if tangential_position is None:
            self.anchor = np.zeros((self.n, self.dims))
            self.has_anchor = np.zeros(self.n, dtype=bool)
        else:
            self.anchor = np.array(tangential_position, dtype=float).reshape(self.n, self.dims)
            self.has_anchor = np.ones(self.n, dtype=bool)

    def update(
        self,
        tangential_position: np.ndarray,
        tangential_velocity: np.ndarray,
        normal_force: np.ndarray,
        dt: float,
        active: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Friction forces ((n, dims)) on the points and whether each slips (False where inactive)."""
        force = np.empty((self.n, 2))
        slipping = np.empty(self.n, dtype=bool)
        c = self.contact
        friction_bank(
            c.friction_stiffness,
            c.friction_damping,
            c.friction_coefficient,
            np.ascontiguousarray(tangential_position, dtype=float),
            np.ascontiguousarray(tangential_velocity, dtype=float),
            np.ascontiguousarray(normal_force, dtype=float),
            self.anchor,
            self.has_anchor,
            self._all if active is None else np.ascontiguousarray(active, dtype=bool),
            force,
            slipping,
        )
        return force, slipping

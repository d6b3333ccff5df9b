"""Contacts of an anchoring module's pads with the tunnel wall, as generalized forces.

The tunnel is a cylinder of radius drill_diameter / 2 about the world x axis (paper axes). A
pad's contact point (frame ``<pad>_contact``, r_p beyond the pad's CoM) penetrates the wall by
its radial distance minus the wall radius, i.e. ``PadContact.penetration`` of the equivalent
pad travel (radial distance - module radius): with a centred module this is the paper's
delta = q - dR, and it also sees the body's own motion, so the wall is fixed in the world.
Normal force by ``PadContact``, friction in the wall's tangent plane (axial, circumferential)
by ``StickSlipFrictionBank`` (all pads at once; impact velocities by ``ImpactMemoryBank``), the
laws of ``contact`` unchanged. The force acts at the contact point, so J^T f carries the moment
of the offset r_p about the pad's CoM (paper Eq. "wrench contact", with the transpose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .contact import ImpactMemoryBank, PadContact, StickSlipFrictionBank
from .contact_kernels import friction_point, impact_point, normal_force_point
from .model import ModuleModel, Terms

# Columns of the per-contact law parameters passed to the kernel.
_K, _EXPONENT, _DAMPING_FACTOR, _FLOOR, _CLEARANCE = range(5)


@njit(cache=True)
def _evaluate_contacts(
    position: np.ndarray,
    rotation: np.ndarray,
    pos_ref: np.ndarray,
    proj: np.ndarray,
    jacobian: np.ndarray,
    body_rows: np.ndarray,
    nu: np.ndarray,
    disturbance: np.ndarray,
    wall_radius: float,
    module_radius: float,
    law: np.ndarray,
    friction: np.ndarray,
    impact_in: np.ndarray,
    impact_v: np.ndarray,
    anchor: np.ndarray,
    has_anchor: np.ndarray,
    rows: np.ndarray,
    coeff_force: np.ndarray,
    coeff_k: np.ndarray,
    coeff_c: np.ndarray,
    normal_out: np.ndarray,
    penetration_out: np.ndarray,
    slipping_out: np.ndarray,
    force_world_out: np.ndarray,
) -> tuple:
    """Per contact: wall normal, Jacobian rows (n, axis, circumference), penetration, the laws of
    ``contact_kernels`` and their linearisation (see :meth:`TunnelWallContacts.evaluate`).

    Returns the generalized force J^T f and its stiffness and damping J^T diag(k) J, J^T diag(c) J
    over all contacts' rows."""
    n = pos_ref.shape[0]
    nv = nu.shape[0]
    pts = np.empty((n, 3))  # px, ny, nz
    tangential = np.empty((n, 2))
    tangential_rate = np.empty((n, 2))
    rate = np.empty(n)
    for i in range(n):
        pw = np.empty(3)
        for r in range(3):
            pw[r] = rotation[r, 0] * pos_ref[i, 0] + rotation[r, 1] * pos_ref[i, 1]
            pw[r] += rotation[r, 2] * pos_ref[i, 2]
            pw[r] += position[r]
        px, py, pz = pw[0], pw[1], pw[2]
        radial = math.hypot(py, pz)
        ny, nz = py / radial, pz / radial
        # Rows: the wall normal n, the tunnel axis and the circumferential direction c (world
        # axes); projected onto them, the contact point's linear Jacobian (frame coordinates,
        # rotated to the world) gives the penetration rate and the tangential velocities.
        basis = np.zeros((3, 3))
        basis[0, 1], basis[0, 2] = ny, nz
        basis[1, 0] = 1.0
        basis[2, 1], basis[2, 2] = -nz, ny
        br = basis @ rotation
        pr = br @ proj[i]
        jac = pr @ jacobian[body_rows[i] : body_rows[i] + 6]
        for r in range(3):
            for c in range(nv):
                rows[3 * i + r, c] = jac[r, c]
        v = jac @ nu
        travel = radial - module_radius + disturbance[i]
        penetration_out[i] = max(0.0, travel - law[i, _CLEARANCE])
        rate[i] = v[0]
        tangential[i, 0] = px
        tangential[i, 1] = wall_radius * math.atan2(pz, py)
        tangential_rate[i, 0] = v[1]
        tangential_rate[i, 1] = v[2]
        pts[i, 0], pts[i, 1], pts[i, 2] = px, ny, nz
    for i in range(n):
        impact_in[i], impact_v[i] = impact_point(impact_in[i], impact_v[i], penetration_out[i], rate[i])
        delta = penetration_out[i]
        f_n = 0.0
        if delta > 0.0:
            f_n = normal_force_point(
                law[i, _K],
                delta ** law[i, _EXPONENT],
                law[i, _DAMPING_FACTOR],
                law[i, _FLOOR],
                rate[i],
                impact_v[i],
            )[1]
            f_n = max(0.0, f_n)
        normal_out[i] = f_n
    for i in range(n):
        f0, f1, slip, has = friction_point(
            friction[0],
            friction[1],
            friction[2],
            tangential[i, 0],
            tangential[i, 1],
            tangential_rate[i, 0],
            tangential_rate[i, 1],
            normal_out[i],
            anchor[i],
            has_anchor[i],
            True,
        )
        has_anchor[i] = has
        slipping_out[i] = slip
        f_n, delta, r_i, impact = normal_out[i], penetration_out[i], rate[i], impact_v[i]
        coeff_force[3 * i] = -f_n
        coeff_force[3 * i + 1] = f0
        coeff_force[3 * i + 2] = f1
        k_n = c_n = k_t = c_t = 0.0
        if f_n > 0.0:
            # Linearisation of the normal force in delta and its rate (implicit step).
            exponent, stiffness = law[i, _EXPONENT], law[i, _K]
            impact_floor = max(impact, law[i, _FLOOR])
            damping_factor = law[i, _DAMPING_FACTOR]
            normal_stiffness = exponent * stiffness * delta ** (exponent - 1.0) if delta > 0.0 else 0.0
            elastic = stiffness * delta**exponent if delta > 0.0 else 0.0
            k_n = max(normal_stiffness * (1.0 + damping_factor * r_i / impact_floor), 0.0)
            c_n = elastic * damping_factor / impact_floor
            if not slip:
                k_t = friction[0]
                c_t = friction[1]
        coeff_k[3 * i] = k_n
        coeff_k[3 * i + 1] = k_t
        coeff_k[3 * i + 2] = k_t
        coeff_c[3 * i] = c_n
        coeff_c[3 * i + 1] = c_t
        coeff_c[3 * i + 2] = c_t
        ny, nz = pts[i, 1], pts[i, 2]
        force_world_out[i, 0] = f0
        force_world_out[i, 1] = -f_n * ny - f1 * nz
        force_world_out[i, 2] = -f_n * nz + f1 * ny
    tau = np.zeros(nv)
    stiffness = np.zeros((nv, nv))
    damping = np.zeros((nv, nv))
    for k in range(3 * n):
        f, kk, cc = coeff_force[k], coeff_k[k], coeff_c[k]
        for a in range(nv):
            row_a = rows[k, a]
            tau[a] += row_a * f
            if kk != 0.0 or cc != 0.0:
                for b in range(nv):
                    stiffness[a, b] += row_a * kk * rows[k, b]
                    damping[a, b] += row_a * cc * rows[k, b]
    return tau, stiffness, damping


@dataclass
class ContactReport:
    normal_force: np.ndarray  # N per pad
    penetration: np.ndarray  # m per pad
    slipping: np.ndarray  # bool per pad
    force_world: np.ndarray  # (pads, 3) force of the wall on each pad, world axes


class TunnelWallContacts:
    def __init__(
        self,
        model: ModuleModel,
        contacts: list[PadContact],
        frame_names: list[str],
        wall_radius: float,
        module_radius: float,
    ) -> None:
        if len(contacts) != len(frame_names):
            raise ValueError("one PadContact per contact frame is needed")
        self.model = model
        self.contacts = list(contacts)
        self.frame_names = list(frame_names)
        self.wall_radius = float(wall_radius)
        self.module_radius = float(module_radius)
        n = len(contacts)
        friction_law = {(c.friction_coefficient, c.friction_stiffness, c.friction_damping) for c in contacts}
        if len(friction_law) != 1:
            raise ValueError(
                f"friction (coefficient, stiffness, damping) = {sorted(friction_law)}: the pads must "
                "share one friction law (only E*, L may differ)"
            )
        self.impacts = ImpactMemoryBank(n)
        self.friction = StickSlipFrictionBank(contacts[0], n, dims=2)
        self.report = ContactReport(np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool), np.zeros((n, 3)))
        # Constant per contact frame: its body and the linear rows of its motion transform.
        self._bodies = [model.frames[name].body for name in self.frame_names]
        self._frame_lin = [model._frame_x[name][3:] for name in self.frame_names]
        # Frames whose orientation in the reference frame is constant (on the base or on a
        # prismatic child): their rot_ref @ X_lin is cached (None: computed each evaluation).
        self._proj_const = []
        for name, lin in zip(self.frame_names, self._frame_lin, strict=True):
            fixed = model._frame_affine.get(name) is not None
            self._proj_const.append(
                model.frame_placement(name, np.zeros(model.nj))[0] @ lin if fixed else None
            )
        self._rows = np.zeros((3 * n, model.nv))
        self._pos_ref = np.zeros((n, 3))
        self._proj = np.zeros((n, 3, 6))
        for i, const in enumerate(self._proj_const):
            if const is not None:
                self._proj[i] = const
        self._body_rows = np.array([6 * body for body in self._bodies], dtype=np.int64)
        self._no_disturbance = np.zeros(n)
        self._law = np.array(
            [
                (c.stiffness, c.exponent, c.damping_factor, c.impact_velocity_floor, c.clearance)
                for c in self.contacts
            ]
        )
        c0 = contacts[0]
        self._friction_law = np.array([c0.friction_stiffness, c0.friction_damping, c0.friction_coefficient])
        self._coeff_force = np.zeros(3 * n)
        self._coeff_k = np.zeros(3 * n)
        self._coeff_c = np.zeros(3 * n)

    def reset(self) -> None:
        self.impacts.reset()
        self.friction.reset()

    def evaluate(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        terms: Terms,
        dt: float,
        disturbance: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Generalized contact force and its stiffness and damping matrices (nv x nv).

        ``disturbance`` (m per pad) shifts each pad's penetration (a wall or pad displacement
        disturbance); it does not enter the penetration rate.
        """
        model = self.model
        report = self.report
        q = terms.q
        pos_ref = self._pos_ref
        proj = self._proj
        for i, name in enumerate(self.frame_names):
            rot_ref, pos_ref[i] = model.frame_placement(name, q)
            if self._proj_const[i] is None:
                proj[i] = rot_ref @ self._frame_lin[i]
        tau, stiffness, damping = _evaluate_contacts(
            np.ascontiguousarray(position, dtype=float),
            np.ascontiguousarray(rotation, dtype=float),
            pos_ref,
            proj,
            terms.jacobian,
            self._body_rows,
            np.ascontiguousarray(terms.nu, dtype=float),
            self._no_disturbance if disturbance is None else np.ascontiguousarray(disturbance, dtype=float),
            self.wall_radius,
            self.module_radius,
            self._law,
            self._friction_law,
            self.impacts.in_contact,
            self.impacts.impact_velocity,
            self.friction.anchor,
            self.friction.has_anchor,
            self._rows,
            self._coeff_force,
            self._coeff_k,
            self._coeff_c,
            report.normal_force,
            report.penetration,
            report.slipping,
            report.force_world,
        )
        return tau, stiffness, damping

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

from .contact import ImpactMemoryBank, PadContact, StickSlipFrictionBank
from .model import ModuleModel, Terms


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
        self._tangential = np.zeros((n, 2))
        self._tangential_rate = np.zeros((n, 2))
        self._penetration = np.zeros(n)
        self._penetration_rate = np.zeros(n)
        self._normal = np.zeros(n)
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
        nu = terms.nu
        rows = self._rows
        coeff_force = self._coeff_force
        coeff_k = self._coeff_k
        coeff_c = self._coeff_c
        pos_w = position.tolist()
        tangential = self._tangential
        tangential_rate = self._tangential_rate
        penetration = self._penetration
        penetration_rate = self._penetration_rate
        normals = []
        for i, contact in enumerate(self.contacts):
            name = self.frame_names[i]
            rot_ref, pos_ref = model.frame_placement(name, q)
            px, py, pz = (rotation @ pos_ref).tolist()
            px += pos_w[0]
            py += pos_w[1]
            pz += pos_w[2]
            radial = math.hypot(py, pz)
            ny, nz = py / radial, pz / radial
            normals.append((ny, nz))
            # Rows: the wall normal n, the tunnel axis and the circumferential direction c (world
            # axes); projected onto them, the contact point's linear Jacobian (frame coordinates,
            # rotated to the world) gives the penetration rate and the tangential velocities.
            basis = np.array(((0.0, ny, nz), (1.0, 0.0, 0.0), (0.0, -nz, ny)))
            proj_const = self._proj_const[i]
            if proj_const is None:
                proj_const = rot_ref @ self._frame_lin[i]
            proj = (basis @ rotation) @ proj_const
            jac = proj @ terms.jacobians[self._bodies[i]]
            rows[3 * i : 3 * i + 3] = jac
            rate, v_axial, v_circ = (jac @ nu).tolist()
            travel = radial - self.module_radius + (0.0 if disturbance is None else float(disturbance[i]))
            penetration[i] = contact.penetration(travel)
            penetration_rate[i] = rate
            tangential[i] = (px, self.wall_radius * math.atan2(pz, py))
            tangential_rate[i] = (v_axial, v_circ)
        impacts = self.impacts.update(penetration, penetration_rate).tolist()
        deltas = penetration.tolist()
        rates = penetration_rate.tolist()
        f_ns = self._normal
        for i, contact in enumerate(self.contacts):
            f_ns[i] = contact.normal_force(deltas[i], rates[i], impacts[i])
        frictions, slipping = self.friction.update(tangential, tangential_rate, f_ns, dt)
        report.normal_force[:] = f_ns
        report.penetration[:] = penetration
        report.slipping[:] = slipping
        for i, contact in enumerate(self.contacts):
            f_n, delta, rate, impact = float(f_ns[i]), deltas[i], rates[i], impacts[i]
            f_axial, f_circ = frictions[i].tolist()
            coeff_force[3 * i : 3 * i + 3] = (-f_n, f_axial, f_circ)
            k_n = c_n = k_t = c_t = 0.0
            if f_n > 0.0:
                # Linearisation of PadContact.normal_force in delta and its rate (implicit step).
                impact_floor = max(impact, contact.impact_velocity_floor)
                damping_factor = 0.75 * (1.0 - contact.restitution**2)
                k_n = max(contact.normal_stiffness(delta) * (1.0 + damping_factor * rate / impact_floor), 0.0)
                c_n = contact.elastic_force(delta) * damping_factor / impact_floor
                if not slipping[i]:
                    k_t = contact.friction_stiffness
                    c_t = contact.friction_damping
            coeff_k[3 * i : 3 * i + 3] = (k_n, k_t, k_t)
            coeff_c[3 * i : 3 * i + 3] = (c_n, c_t, c_t)
            ny, nz = normals[i]
            report.force_world[i] = (f_axial, -f_n * ny - f_circ * nz, -f_n * nz + f_circ * ny)
        # Forces, stiffness and damping of all contacts at once: J^T f, J^T diag(k) J, J^T diag(c) J.
        rows_t = rows.T
        tau = rows_t @ coeff_force
        stiffness = (rows_t * coeff_k) @ rows
        damping = (rows_t * coeff_c) @ rows
        return tau, stiffness, damping

"""Contacts of an anchoring module's pads with the tunnel wall, as generalized forces.

The tunnel is a cylinder of radius drill_diameter / 2 about the world x axis (paper axes). A
pad's contact point (frame ``<pad>_contact``, r_p beyond the pad's CoM) penetrates the wall by
its radial distance minus the wall radius, i.e. ``PadContact.penetration`` of the equivalent
pad travel (radial distance - module radius): with a centred module this is the paper's
delta = q - dR, and it also sees the body's own motion, so the wall is fixed in the world.
Normal force by ``PadContact``, friction in the wall's tangent plane (axial, circumferential)
by ``StickSlipFriction``. The force acts at the contact point, so J^T f carries the moment of
the offset r_p about the pad's CoM (paper Eq. "wrench contact", with the transpose).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact import ImpactMemory, PadContact, StickSlipFriction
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
        self.impacts = [ImpactMemory() for _ in contacts]
        self.frictions = [StickSlipFriction(c, dims=2) for c in contacts]
        n = len(contacts)
        self.report = ContactReport(np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool), np.zeros((n, 3)))

    def reset(self) -> None:
        for impact in self.impacts:
            impact.reset()
        for friction in self.frictions:
            friction.anchor = None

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
        nv = model.nv
        tau = np.zeros(nv)
        stiffness = np.zeros((nv, nv))
        damping = np.zeros((nv, nv))
        report = self.report
        for i, (contact, name) in enumerate(zip(self.contacts, self.frame_names, strict=True)):
            rot_ref, pos_ref = model.frame_placement(name, terms.q)
            rot_world = rotation @ rot_ref
            point = position + rotation @ pos_ref
            # Linear velocity of the contact point, world axes, and its Jacobian.
            jac_point = rot_world @ model.frame_jacobian(name, terms)[3:]
            velocity = jac_point @ terms.nu
            radial = np.hypot(point[1], point[2])
            normal = np.array([0.0, point[1] / radial, point[2] / radial])
            circumferential = np.array([0.0, -normal[2], normal[1]])
            travel = radial - self.module_radius + (0.0 if disturbance is None else float(disturbance[i]))
            delta = contact.penetration(travel)
            rate = float(normal @ velocity)
            impact = self.impacts[i].update(delta, rate)
            f_n = contact.normal_force(delta, rate, impact)
            tangential_position = np.array([point[0], self.wall_radius * np.arctan2(point[2], point[1])])
            tangential_velocity = np.array([velocity[0], circumferential @ velocity])
            f_t, slipping = self.frictions[i].update(tangential_position, tangential_velocity, f_n, dt)
            force = -f_n * normal + f_t[0] * np.array([1.0, 0.0, 0.0]) + f_t[1] * circumferential
            tau += jac_point.T @ force
            k_w = np.zeros((3, 3))
            c_w = np.zeros((3, 3))
            if f_n > 0.0:
                impact_floor = max(impact, contact.impact_velocity_floor)
                damping_factor = 0.75 * (1.0 - contact.restitution**2)
                k_n = contact.normal_stiffness(delta) * (1.0 + damping_factor * rate / impact_floor)
                c_n = contact.elastic_force(delta) * damping_factor / impact_floor
                nn = np.outer(normal, normal)
                k_w += max(k_n, 0.0) * nn
                c_w += c_n * nn
                if not slipping:
                    tt = np.outer([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]) + np.outer(
                        circumferential, circumferential
                    )
                    k_w += contact.friction_stiffness * tt
                    c_w += contact.friction_damping * tt
                stiffness += jac_point.T @ k_w @ jac_point
                damping += jac_point.T @ c_w @ jac_point
            report.normal_force[i] = f_n
            report.penetration[i] = delta
            report.slipping[i] = slipping
            report.force_world[i] = force
        return tau, stiffness, damping

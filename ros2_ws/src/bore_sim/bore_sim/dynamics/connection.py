"""Connecting wrenches f0, f4 from neighbouring modules, modelled as stiff spring-dampers.

In the robot an anchoring module hangs between its propulsion modules, and the robot is held by
its other anchor. For a module simulation the neighbours are a 6-dof spring-damper that holds
each connecting frame (O0, O4) at its initial pose in the world; the wrench it applies is the
paper's f0 / f4. Stiffness and damping are not in robot.yaml (the paper gives no connection
compliance); the defaults are those of a stiff mechanical joint.
"""

from __future__ import annotations

import numpy as np

from .model import ModuleModel, Terms

CONNECTION_STIFFNESS = 1.0e7  # N/m per connecting frame
CONNECTION_DAMPING = 5.0e3  # N s/m
CONNECTION_ROTATIONAL_STIFFNESS = 1.0e5  # N m/rad
CONNECTION_ROTATIONAL_DAMPING = 50.0  # N m s/rad


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Small-angle rotation vector of a rotation matrix (exact enough for micro-radians)."""
    return 0.5 * np.array(
        [rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]]
    )


class ConnectionSupport:
    def __init__(self, model: ModuleModel, frame_names: list[str]) -> None:
        self.model = model
        self.frame_names = list(frame_names)
        self.anchors: list[tuple[np.ndarray, np.ndarray]] = []
        self.wrenches_world = np.zeros((len(frame_names), 6))  # [moment; force] at each frame, world axes

    def reset(self, position: np.ndarray, rotation: np.ndarray, q: np.ndarray) -> None:
        self.anchors = []
        for name in self.frame_names:
            rot_ref, pos_ref = self.model.frame_placement(name, q)
            self.anchors.append((rotation @ rot_ref, position + rotation @ pos_ref))

    def evaluate(
        self, position: np.ndarray, rotation: np.ndarray, terms: Terms
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Generalized force of the connecting wrenches and their stiffness and damping."""
        model = self.model
        nv = model.nv
        tau = np.zeros(nv)
        stiffness = np.zeros((nv, nv))
        damping = np.zeros((nv, nv))
        for i, name in enumerate(self.frame_names):
            rot_ref, pos_ref = model.frame_placement(name, terms.q)
            rot_world = rotation @ rot_ref
            point = position + rotation @ pos_ref
            jac = model.frame_jacobian(name, terms)
            jac_lin = rot_world @ jac[3:]
            jac_ang = rot_world @ jac[:3]
            anchor_rot, anchor_pos = self.anchors[i]
            force = -CONNECTION_STIFFNESS * (point - anchor_pos) - CONNECTION_DAMPING * (jac_lin @ terms.nu)
            moment = -CONNECTION_ROTATIONAL_STIFFNESS * _rotation_vector(
                rot_world @ anchor_rot.T
            ) - CONNECTION_ROTATIONAL_DAMPING * (jac_ang @ terms.nu)
            tau += jac_lin.T @ force + jac_ang.T @ moment
            stiffness += CONNECTION_STIFFNESS * jac_lin.T @ jac_lin
            stiffness += CONNECTION_ROTATIONAL_STIFFNESS * jac_ang.T @ jac_ang
            damping += (
                CONNECTION_DAMPING * jac_lin.T @ jac_lin + CONNECTION_ROTATIONAL_DAMPING * jac_ang.T @ jac_ang
            )
            self.wrenches_world[i, :3] = moment
            self.wrenches_world[i, 3:] = force
        return tau, stiffness, damping

"""Connecting wrenches f0, f4 from neighbouring modules, modelled as stiff spring-dampers.

In the robot an anchoring module hangs between its propulsion modules, and the robot is held by
its other anchor. For a module simulation the neighbours are a 6-dof spring-damper that holds
each connecting frame (O0, O4) at its initial pose in the world; the wrench it applies is the
paper's f0 / f4. Stiffness and damping come from plant.yaml's ``model`` section (the paper gives
no connection compliance; there they are those of a stiff mechanical joint).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant import ModelParams
from .model import ModuleModel, Terms


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Small-angle rotation vector of a rotation matrix (exact enough for micro-radians)."""
    return 0.5 * np.array(
        [rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]]
    )


@njit(cache=True)
def _on_base(
    jac_body: np.ndarray,
    nu: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    anchor_points: np.ndarray,
    offsets0: np.ndarray,
    base_rotation0: np.ndarray,
    gains: np.ndarray,
    wrenches_world: np.ndarray,
) -> np.ndarray:
    """:meth:`ConnectionSupport._evaluate_on_base` in one call (the same array operations)."""
    nf = offsets0.shape[0]
    twists = (jac_body @ nu).reshape(nf, 2, 3)
    offsets = (position - anchor_points) @ rotation + offsets0
    forces = -gains[0] * offsets - gains[1] * twists[:, 1]
    err = rotation @ base_rotation0.T
    error = np.empty(3)
    error[0] = 0.5 * (err[2, 1] - err[1, 2])
    error[1] = 0.5 * (err[0, 2] - err[2, 0])
    error[2] = 0.5 * (err[1, 0] - err[0, 1])
    moments = -gains[2] * (error @ rotation) - gains[3] * twists[:, 0]
    wrenches = np.empty((nf, 6))
    wrenches[:, :3] = moments
    wrenches[:, 3:] = forces
    tau = jac_body.T @ wrenches.reshape(-1)
    wrenches_world[:, :3] = moments @ rotation.T
    wrenches_world[:, 3:] = forces @ rotation.T
    return tau


class ConnectionSupport:
    def __init__(self, model: ModuleModel, frame_names: list[str], params: ModelParams) -> None:
        """``params``: plant.yaml's ``model`` section (connection stiffness and damping)."""
        self.model = model
        self.stiffness = params.connection_stiffness
        self.damping = params.connection_damping
        self.rotational_stiffness = params.connection_rotational_stiffness
        self.rotational_damping = params.connection_rotational_damping
        k_lin, c_lin = self.stiffness, self.damping
        k_rot, c_rot = self.rotational_stiffness, self.rotational_damping
        self.frame_names = list(frame_names)
        self.anchors: list[tuple[np.ndarray, np.ndarray]] = []
        self.wrenches_world = np.zeros((len(frame_names), 6))  # [moment; force] at each frame, world axes

        # Frames on the reference body (all the module simulations use): their Jacobians are
        # constant, [X_f | 0], and so are J^T k J and J^T c J (the world rotation drops out of
        # J_lin^T J_lin for isotropic k). Rotated to body axes (B = diag(R_f, R_f) X_f), the
        # frame twists and the wrenches are evaluated for all frames at once.
        self._on_base = all(model.frames[n].body == 0 for n in self.frame_names)
        if self._on_base:
            nf = len(self.frame_names)
            jac = np.zeros((6 * nf, model.nv))
            stiffness = np.zeros((model.nv, model.nv))
            damping = np.zeros((model.nv, model.nv))
            self._offsets = np.zeros((nf, 3))
            for i, name in enumerate(self.frame_names):
                frame = model.frames[name]
                rows = np.zeros((6, model.nv))
                rows[:, :6] = model._frame_x[name]
                lin, ang = rows[3:], rows[:3]
                stiffness += k_lin * lin.T @ lin + k_rot * ang.T @ ang
                damping += c_lin * lin.T @ lin + c_rot * ang.T @ ang
                jac[6 * i : 6 * i + 3] = frame.rotation @ ang
                jac[6 * i + 3 : 6 * i + 6] = frame.rotation @ lin
                self._offsets[i] = frame.translation
            self._jac_body = jac
            # Constant: returned as they are by every evaluate (read-only, callers add them).
            stiffness.flags.writeable = False
            damping.flags.writeable = False
            self._stiffness = stiffness
            self._damping = damping

    def reset(self, position: np.ndarray, rotation: np.ndarray, q: np.ndarray) -> None:
        self.anchors = []
        for name in self.frame_names:
            rot_ref, pos_ref = self.model.frame_placement(name, q)
            self.anchors.append((rotation @ rot_ref, position + rotation @ pos_ref))
        self._anchor_points = np.array([a[1] for a in self.anchors])
        self._base_rotation0 = np.array(rotation, dtype=float)
        self._gains = np.array(
            [self.stiffness, self.damping, self.rotational_stiffness, self.rotational_damping], dtype=float
        )

    def evaluate(
        self, position: np.ndarray, rotation: np.ndarray, terms: Terms
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Generalized force of the connecting wrenches and their stiffness and damping.

        For frames on the reference body the stiffness and damping are constant and returned as
        read-only arrays (add them, do not modify them in place).
        """
        if self._on_base:
            return self._evaluate_on_base(position, rotation, terms)
        model = self.model
        nv = model.nv
        k_lin, c_lin = self.stiffness, self.damping
        k_rot, c_rot = self.rotational_stiffness, self.rotational_damping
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
            force = -k_lin * (point - anchor_pos) - c_lin * (jac_lin @ terms.nu)
            moment = -k_rot * _rotation_vector(rot_world @ anchor_rot.T) - c_rot * (jac_ang @ terms.nu)
            tau += jac_lin.T @ force + jac_ang.T @ moment
            stiffness += k_lin * jac_lin.T @ jac_lin + k_rot * jac_ang.T @ jac_ang
            damping += c_lin * jac_lin.T @ jac_lin + c_rot * jac_ang.T @ jac_ang
            self.wrenches_world[i, :3] = moment
            self.wrenches_world[i, 3:] = force
        return tau, stiffness, damping

    def _evaluate_on_base(
        self, position: np.ndarray, rotation: np.ndarray, terms: Terms
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``evaluate`` for frames on the reference body, in body axes for all frames at once.

        Each frame is held at its initial pose, so its orientation error R_f R_f0^T = R R_0^T is
        the base's, one rotation vector for all frames.
        """
        tau = _on_base(
            self._jac_body,
            np.ascontiguousarray(terms.nu, dtype=float),
            np.ascontiguousarray(position, dtype=float),
            np.ascontiguousarray(rotation, dtype=float),
            self._anchor_points,
            self._offsets,
            self._base_rotation0,
            self._gains,
            self.wrenches_world,
        )
        return tau, self._stiffness, self._damping

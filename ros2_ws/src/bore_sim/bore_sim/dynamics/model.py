"""Free-floating module model: a reference body with child bodies on one joint each.

Every module of the paper has this shape: the AM's two pads (prismatic), the PM's slider
(prismatic) and the EHM's drill (revolute) hang directly on the module's reference body.
Generalized velocity nu = [w0; v0; qdot]: the body-frame twist of the reference frame (paper
order, Featherstone [w; v]) and the joint rates. Each body's velocity is expressed in its own
frame, v_i = J_i(q) nu, so the spatial inertias I_i are constant and

    M(q)      = sum_i J_i^T I_i J_i
    h(q, nu)  = sum_i J_i^T (I_i Jdot_i nu + v_i x* I_i v_i)        (what RNEA computes)
    C(q, nu)  = sum_i J_i^T (I_i Jdot_i + B(v_i) J_i),   B(v) = 1/2 (v x* I + I v x + (I v) x-bar)

B is skew-symmetric with B(v) v = v x* I v, so C nu = h and Mdot - 2C is skew-symmetric. The
paper's printed Coriolis term is 1/2 Mdot (``paper_bias``): it drops the gyroscopic/transport
terms and the -1/2 d(nu^T M nu)/dq part (SPEC section 3, errata).

Equation of motion (paper Eq. "EoM", forces on the right): M nudot + h = G + tau.
State of the base: position in the world and a unit quaternion (x, y, z, w), integrated from
the body twist. World axes are the paper's: gravity along -y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .spatial import crf, crf_bar, crm, motion_transform, quat_derivative, quat_to_rotation, skew


class SimulationError(RuntimeError):
    """The integration met a non-finite value; the message gives the time and the state."""


@dataclass(frozen=True)
class Joint:
    """One joint between the reference body and a child body."""

    name: str
    kind: str  # "prismatic" or "revolute"
    axis: np.ndarray  # unit axis in the joint frame (and the child frame)
    rotation: np.ndarray  # joint frame orientation in the reference frame, at q = 0
    translation: np.ndarray  # joint frame origin in the reference frame, at q = 0
    mass: float
    com: np.ndarray  # child CoM in the child frame
    inertia_com: np.ndarray  # 3x3 about the CoM, child frame
    lower: float
    upper: float

    def __post_init__(self) -> None:
        if self.kind not in ("prismatic", "revolute"):
            raise ValueError(f"joint {self.name}: kind = {self.kind!r}, valid are 'prismatic', 'revolute'")
        if not self.mass > 0:
            raise ValueError(f"joint {self.name}: mass = {self.mass!r}: out of range, valid range (0, inf)")
        if not self.lower < self.upper:
            raise ValueError(
                f"joint {self.name}: lower = {self.lower!r} must be below upper = {self.upper!r}"
            )


@dataclass(frozen=True)
class Frame:
    """A named frame fixed to a body (0 = reference body, i + 1 = child of joint i)."""

    name: str
    body: int
    rotation: np.ndarray
    translation: np.ndarray


_EYE3 = np.eye(3)
_ZERO3 = np.zeros(3)
_EYE3.flags.writeable = False
_ZERO3.flags.writeable = False


@njit(cache=True)
def _bias_parts(vel: np.ndarray, momentum: np.ndarray, qdot: np.ndarray, subspaces: np.ndarray) -> tuple:
    """Per body (flattened, 6 nb each): Jdot nu = v x (S qdot) and v x* (I v), from the body
    twists ``vel`` and momenta ``momentum`` (6 nb), 3-vector cross products written out (the
    same elementwise products and sums as the former batched numpy form)."""
    nb = qdot.shape[0]
    acc = np.empty(6 * nb)
    force = np.empty(6 * nb)
    for b in range(nb):
        o = 6 * b
        w0, w1, w2 = vel[o], vel[o + 1], vel[o + 2]
        l0, l1, l2 = vel[o + 3], vel[o + 4], vel[o + 5]
        qd = qdot[b]
        s0, s1, s2 = subspaces[b, 0] * qd, subspaces[b, 1] * qd, subspaces[b, 2] * qd
        t0, t1, t2 = subspaces[b, 3] * qd, subspaces[b, 4] * qd, subspaces[b, 5] * qd
        n0, n1, n2 = momentum[o], momentum[o + 1], momentum[o + 2]
        f0, f1, f2 = momentum[o + 3], momentum[o + 4], momentum[o + 5]
        # motion v x m = [w x m_w; w x m_v + lin x m_w]
        acc[o] = w1 * s2 - w2 * s1
        acc[o + 1] = w2 * s0 - w0 * s2
        acc[o + 2] = w0 * s1 - w1 * s0
        acc[o + 3] = (w1 * t2 - w2 * t1) + (l1 * s2 - l2 * s1)
        acc[o + 4] = (w2 * t0 - w0 * t2) + (l2 * s0 - l0 * s2)
        acc[o + 5] = (w0 * t1 - w1 * t0) + (l0 * s1 - l1 * s0)
        # force v x* f = [w x n + lin x f; w x f]
        force[o] = (w1 * n2 - w2 * n1) + (l1 * f2 - l2 * f1)
        force[o + 1] = (w2 * n0 - w0 * n2) + (l2 * f0 - l0 * f2)
        force[o + 2] = (w0 * n1 - w1 * n0) + (l0 * f1 - l1 * f0)
        force[o + 3] = w1 * f2 - w2 * f1
        force[o + 4] = w2 * f0 - w0 * f2
        force[o + 5] = w0 * f1 - w1 * f0
    return acc, force


@njit(cache=True)
def _terms_kernel(
    q: np.ndarray,
    nu: np.ndarray,
    jac_template: np.ndarray,
    prismatic: np.ndarray,
    blocks: np.ndarray,
    inertias: np.ndarray,
    subspaces: np.ndarray,
    with_bias: bool,
) -> tuple:
    """Stacked body Jacobian J, twists v = J nu, M = J^T I J and (``with_bias``) h, see
    :meth:`ModuleModel.terms`. ``blocks[i]``: a prismatic joint's (A, B) with the rows 3:6, 0:3
    block of its transform A + q_i B; a revolute one's (R0, R1, R2, S0, S1, S2) with the R^T
    blocks R0 + s R1 + c R2 and the lower-left block S0 + s S1 + c S2 (s = sin q_i, c = 1 - cos q_i).
    The inertia is block diagonal, so I J and J^T (I J) are summed block by block."""
    nb = inertias.shape[0]
    nv = nu.shape[0]
    jac = jac_template.copy()
    for i in range(q.shape[0]):
        row = 6 * (i + 1)
        qi = q[i]
        if prismatic[i]:
            for r in range(3):
                for c in range(3):
                    jac[row + 3 + r, c] = blocks[i, 0, r, c] + qi * blocks[i, 1, r, c]
        else:
            s, co = math.sin(qi), 1.0 - math.cos(qi)
            for r in range(3):
                for c in range(3):
                    rt = blocks[i, 0, r, c] + s * blocks[i, 1, r, c] + co * blocks[i, 2, r, c]
                    jac[row + r, c] = rt
                    jac[row + 3 + r, 3 + c] = rt
                    lower_left = blocks[i, 3, r, c] + s * blocks[i, 4, r, c] + co * blocks[i, 5, r, c]
                    jac[row + 3 + r, c] = lower_left
    vel = np.zeros(6 * nb)
    inertia_jac = np.zeros((6 * nb, nv))
    for b in range(nb):
        o = 6 * b
        for r in range(6):
            acc = 0.0
            for c in range(nv):
                acc += jac[o + r, c] * nu[c]
            vel[o + r] = acc
        for r in range(6):
            for c in range(nv):
                acc = 0.0
                for k in range(6):
                    acc += inertias[b, r, k] * jac[o + k, c]
                inertia_jac[o + r, c] = acc
    mass = np.empty((nv, nv))
    for r in range(nv):
        for c in range(r, nv):
            acc = 0.0
            for k in range(6 * nb):
                acc += jac[k, r] * inertia_jac[k, c]
            mass[r, c] = acc
            mass[c, r] = acc
    bias = np.zeros(0)
    if with_bias:
        momentum = np.zeros(6 * nb)
        for k in range(6 * nb):
            acc = 0.0
            for c in range(nv):
                acc += inertia_jac[k, c] * nu[c]
            momentum[k] = acc
        qdot = np.zeros(nb)
        qdot[1:] = nu[6:]
        body_acc, body_force = _bias_parts(vel, momentum, qdot, subspaces)
        per_body = np.empty(6 * nb)
        for b in range(nb):
            o = 6 * b
            for r in range(6):
                acc = body_force[o + r]
                for k in range(6):
                    acc += inertias[b, r, k] * body_acc[o + k]
                per_body[o + r] = acc
        bias = np.empty(nv)
        for c in range(nv):
            acc = 0.0
            for k in range(6 * nb):
                acc += jac[k, c] * per_body[k]
            bias[c] = acc
    return jac, vel, mass, bias


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = skew(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


@dataclass
class Terms:
    """Everything one evaluation of the model at (q, nu) produces, reused by forces and integrators."""

    q: np.ndarray
    nu: np.ndarray
    jacobian: np.ndarray  # stacked body Jacobians [J_0; J_1; ...], 6 nb x nv, body coordinates
    velocity: np.ndarray  # stacked body twists J nu, body coordinates
    mass_matrix: np.ndarray
    bias: np.ndarray = field(default=None)

    @property
    def jacobians(self) -> list[np.ndarray]:
        """6 x nv Jacobian of each body (views into ``jacobian``)."""
        return [self.jacobian[row : row + 6] for row in range(0, self.jacobian.shape[0], 6)]

    @property
    def velocities(self) -> list[np.ndarray]:
        return [self.velocity[row : row + 6] for row in range(0, self.velocity.shape[0], 6)]


class ModuleModel:
    """Euler-Lagrange model of one module with a free-floating reference body."""

    def __init__(
        self,
        name: str,
        base_mass: float,
        base_com: np.ndarray,
        base_inertia_com: np.ndarray,
        joints: list[Joint],
        frames: list[Frame],
        gravity: float,
    ) -> None:
        from .spatial import spatial_inertia

        if not base_mass > 0:
            raise ValueError(f"{name}: base mass = {base_mass!r}: out of range, valid range (0, inf)")
        if not gravity >= 0:
            raise ValueError(f"gravity = {gravity!r}: out of range, valid range [0, inf)")
        self.name = name
        self.joints = list(joints)
        self.frames = {f.name: f for f in frames}
        self.nj = len(self.joints)
        self.nv = 6 + self.nj
        self.gravity = float(gravity)
        self.masses = [float(base_mass)] + [j.mass for j in self.joints]
        self.coms = [np.asarray(base_com, float)] + [np.asarray(j.com, float) for j in self.joints]
        self.inertias = [spatial_inertia(base_mass, base_com, base_inertia_com)] + [
            spatial_inertia(j.mass, j.com, j.inertia_com) for j in self.joints
        ]
        self.motion_subspaces = []
        for j in self.joints:
            s = np.zeros(6)
            if j.kind == "prismatic":
                s[3:] = j.axis
            else:
                s[:3] = j.axis
            self.motion_subspaces.append(s)
        self.lower = np.array([j.lower for j in self.joints])
        self.upper = np.array([j.upper for j in self.joints])
        self.total_mass = float(sum(self.masses))
        self._build_caches()

    def _build_caches(self) -> None:
        """Constant parts of the kinematics, computed once (the models have a fixed structure).

        The stacked body Jacobian J = [J_0; J_1; ...] (6 nb x nv) has the reference body's
        identity block and each child's motion subspace fixed; only a child's motion transform
        X_i(q_i) = [[R_i^T, 0], [-R_i^T [p_i]x, R_i^T]] changes, and it is affine in q_i
        (prismatic: R_i constant, p_i = t + R a q_i) or in (sin q_i, 1 - cos q_i) (revolute,
        Rodrigues: R_i^T = (I - s K + (1 - c) K^2) R_0^T with K = [a]x, p_i = t). The spatial
        inertias form one constant block-diagonal matrix, so M = J^T (I J).
        """
        nb = 1 + self.nj
        self.nb = nb
        jac = np.zeros((6 * nb, self.nv))
        jac[:6, :6] = np.eye(6)
        # Per joint, the blocks of its child's transform for _terms_kernel (see its docstring).
        self._prismatic = np.array([j.kind == "prismatic" for j in self.joints], dtype=np.bool_)
        blocks = np.zeros((self.nj, 6, 3, 3))
        for i, joint in enumerate(self.joints):
            row = 6 * (i + 1)
            jac[row : row + 6, 6 + i] = self.motion_subspaces[i]
            rt = joint.rotation.T
            if joint.kind == "prismatic":
                jac[row : row + 3, :3] = rt
                jac[row + 3 : row + 6, 3:6] = rt
                blocks[i, 0] = -rt @ skew(joint.translation)
                blocks[i, 1] = -rt @ skew(joint.rotation @ joint.axis)
            else:
                k = skew(joint.axis)
                rots = (rt, -k @ rt, k @ k @ rt)
                shift = -skew(joint.translation)
                blocks[i, :3] = rots
                blocks[i, 3:] = [r @ shift for r in rots]
        self._jac_template = jac
        self._joint_blocks = blocks
        self._body_inertias = np.array(self.inertias)
        subspaces = np.zeros((nb, 6))
        for i, s in enumerate(self.motion_subspaces):
            subspaces[i + 1] = s
        self._subspaces = subspaces
        # Frame transforms (constant in their body) and their motion transforms.
        self._frame_x = {name: motion_transform(f.rotation, f.translation) for name, f in self.frames.items()}
        # Placements of frames on the base or on a prismatic child: rotation constant, origin
        # affine in the joint position (None: a revolute child, computed in frame_placement).
        self._frame_affine: dict[str, tuple | None] = {}
        for name, f in self.frames.items():
            if f.body == 0:
                self._frame_affine[name] = (f.rotation, f.translation, None, 0)
                continue
            joint = self.joints[f.body - 1]
            if joint.kind != "prismatic":
                self._frame_affine[name] = None
                continue
            self._frame_affine[name] = (
                joint.rotation @ f.rotation,
                joint.translation + joint.rotation @ f.translation,
                joint.rotation @ joint.axis,
                f.body - 1,
            )
        # CoM in the reference frame: base and prismatic bodies contribute affinely in q.
        com_const = self.masses[0] * self.coms[0]
        com_lin = np.zeros((3, self.nj))
        self._revolute_bodies = []
        for i, joint in enumerate(self.joints):
            if joint.kind == "prismatic":
                com_const = com_const + joint.mass * (joint.translation + joint.rotation @ self.coms[i + 1])
                com_lin[:, i] = joint.mass * (joint.rotation @ joint.axis)
            else:
                self._revolute_bodies.append(i + 1)
        self._com_const = com_const
        self._com_lin = com_lin

    # ------------------------------------------------------------------ kinematics

    def body_placement(self, index: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Orientation and origin of body ``index`` in the reference frame."""
        if index == 0:
            return np.eye(3), np.zeros(3)
        joint = self.joints[index - 1]
        qi = float(q[index - 1])
        if joint.kind == "prismatic":
            return joint.rotation, joint.translation + joint.rotation @ (joint.axis * qi)
        return joint.rotation @ _axis_rotation(joint.axis, qi), joint.translation

    def terms(self, q: np.ndarray, nu: np.ndarray, with_bias: bool = True) -> Terms:
        """Jacobians, body velocities, M and (optionally) the bias h at (q, nu).

        On the cached structure (``_build_caches``), in one compiled call::

            J = [J_0; ...; J_n],  v = J nu,  M = J^T (I J),
            h = J^T (I (v x (S qdot)) + v x* (I v))    (per body: Jdot nu = v x (S qdot), 0 for the base)
        """
        q = np.ascontiguousarray(q, dtype=float)
        nu = np.ascontiguousarray(nu, dtype=float)
        jac, vel, mass, bias = _terms_kernel(
            q,
            nu,
            self._jac_template,
            self._prismatic,
            self._joint_blocks,
            self._body_inertias,
            self._subspaces,
            with_bias,
        )
        return Terms(q, nu, jac, vel, mass, bias if with_bias else None)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self.terms(q, np.zeros(self.nv), with_bias=False).mass_matrix

    def jacobian_derivatives(self, terms: Terms) -> list[np.ndarray]:
        """Jdot_i (6 x nv) per body: d/dt X_i = -(S_i qdot_i) x X_i."""
        out = [np.zeros((6, self.nv))]
        for b in range(1, 1 + self.nj):
            jdot = np.zeros((6, self.nv))
            jdot[:, :6] = -crm(self.motion_subspaces[b - 1] * terms.nu[5 + b]) @ terms.jacobians[b][:, :6]
            out.append(jdot)
        return out

    def bias(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """C(q, nu) nu with the gyroscopic and transport terms of the free-floating base (default)."""
        return self.terms(q, nu).bias

    def coriolis_matrix(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """A C(q, nu) with C nu = bias and Mdot - 2C skew-symmetric."""
        t = self.terms(q, nu, with_bias=False)
        jdots = self.jacobian_derivatives(t)
        out = np.zeros((self.nv, self.nv))
        for b in range(1 + self.nj):
            inertia, jac, vel = self.inertias[b], t.jacobians[b], t.velocities[b]
            skew_part = 0.5 * (crf(vel) @ inertia + inertia @ crm(vel) + crf_bar(inertia @ vel))
            out += jac.T @ (inertia @ jdots[b] + skew_part @ jac)
        return out

    def mass_matrix_derivative(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """Mdot along the motion: sum_i Jdot_i^T I_i J_i + J_i^T I_i Jdot_i."""
        t = self.terms(q, nu, with_bias=False)
        jdots = self.jacobian_derivatives(t)
        out = np.zeros((self.nv, self.nv))
        for b in range(1 + self.nj):
            part = jdots[b].T @ self.inertias[b] @ t.jacobians[b]
            out += part + part.T
        return out

    def paper_bias(self, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """The paper's printed C nu = 1/2 sum_k dM/dq_k qdot_k nu = 1/2 Mdot nu (option, to reproduce it)."""
        return 0.5 * self.mass_matrix_derivative(q, nu) @ nu

    def gravity_body(self, quat: np.ndarray) -> np.ndarray:
        """The gravity acceleration in reference-body coordinates, rotated by the base orientation."""
        x, y, z, w = (float(v) for v in quat)  # -g times row 1 of R(quat): R^T [0, -g, 0]
        g = -self.gravity
        return np.array(
            [g * 2.0 * (x * y + z * w), g * (1.0 - 2.0 * (x * x + z * z)), g * 2.0 * (y * z - x * w)]
        )

    def gravity_force(self, q: np.ndarray, quat: np.ndarray, terms: Terms | None = None) -> np.ndarray:
        """G(q): generalized gravity force (right-hand side of the paper's EoM)."""
        # sum_i J_i^T I_i (J_i [a; 0]) = M [a; 0] for the uniform field a = [0; g_body] of the base.
        t = terms if terms is not None else self.terms(q, np.zeros(self.nv), with_bias=False)
        return t.mass_matrix[:, 3:6] @ self.gravity_body(quat)

    # ------------------------------------------------------------------ frames and wrenches

    def frame_placement(self, name: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Orientation and origin of a named frame in the reference frame."""
        affine = self._frame_affine[name]
        if affine is not None:
            rot, pos, moving, index = affine
            return rot, pos if moving is None else pos + float(q[index]) * moving
        frame = self.frames[name]
        rot, pos = self.body_placement(frame.body, q)
        return rot @ frame.rotation, pos + rot @ frame.translation

    def frame_jacobian(self, name: str, terms: Terms) -> np.ndarray:
        """6 x nv Jacobian of a named frame's twist in its own coordinates."""
        row = 6 * self.frames[name].body
        return self._frame_x[name] @ terms.jacobian[row : row + 6]

    def wrench_force(self, name: str, wrench: np.ndarray, terms: Terms) -> np.ndarray:
        """Generalized force of a spatial force [n; f] applied at a named frame (frame coordinates)."""
        return self.frame_jacobian(name, terms).T @ np.asarray(wrench, float)

    # ------------------------------------------------------------------ energy and momentum

    def kinetic_energy(self, q: np.ndarray, nu: np.ndarray) -> float:
        return 0.5 * float(nu @ self.mass_matrix(q) @ nu)

    def com_reference(self, q: np.ndarray) -> np.ndarray:
        """The module's centre of mass in the reference frame."""
        total = self._com_const + self._com_lin @ np.asarray(q, float)
        for b in self._revolute_bodies:
            rot, pos = self.body_placement(b, q)
            total = total + self.masses[b] * (pos + rot @ self.coms[b])
        return total / self.total_mass

    def com_world(self, position: np.ndarray, quat: np.ndarray, q: np.ndarray) -> np.ndarray:
        return np.asarray(position, float) + quat_to_rotation(quat) @ self.com_reference(q)

    def com_world_many(self, positions: np.ndarray, quats: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """:meth:`com_world` for n states at once: positions (n, 3), quats (n, 4), qs (n, nj)."""
        qs = np.asarray(qs, float)
        if self._revolute_bodies:
            reference = np.array([self.com_reference(q) for q in qs])
        else:
            reference = (self._com_const + qs @ self._com_lin.T) / self.total_mass
        x, y, z, w = np.asarray(quats, float).T
        rotations = np.stack(
            [
                np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
                np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
                np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
            ],
            axis=1,
        )
        return np.asarray(positions, float) + np.einsum("nij,nj->ni", rotations, reference)

    def potential_energy(self, position: np.ndarray, quat: np.ndarray, q: np.ndarray) -> float:
        return self.total_mass * self.gravity * float(self.com_world(position, quat, q)[1])

    def momentum_world(
        self, position: np.ndarray, quat: np.ndarray, q: np.ndarray, nu: np.ndarray
    ) -> np.ndarray:
        """Spatial momentum [angular about the world origin; linear] in world coordinates."""
        h_ref = self.mass_matrix(q)[:6] @ nu  # momentum at the reference origin, reference coordinates
        rot = quat_to_rotation(quat)
        linear = rot @ h_ref[3:]
        angular = rot @ h_ref[:3] + np.cross(np.asarray(position, float), linear)
        return np.concatenate((angular, linear))

    # ------------------------------------------------------------------ dynamics

    def forward_dynamics(
        self,
        q: np.ndarray,
        nu: np.ndarray,
        quat: np.ndarray,
        tau: np.ndarray | None = None,
        bias_form: str = "default",
    ) -> np.ndarray:
        """nudot = M^-1 (G + tau - h); ``bias_form`` "default" (RNEA) or "paper" (1/2 Mdot nu)."""
        t = self.terms(q, nu, with_bias=bias_form == "default")
        if bias_form == "default":
            h = t.bias
        elif bias_form == "paper":
            h = self.paper_bias(q, nu)
        else:
            raise ValueError(f"bias_form = {bias_form!r}: valid are 'default', 'paper'")
        rhs = self.gravity_force(q, quat, t) - h
        if tau is not None:
            rhs = rhs + tau
        return np.linalg.solve(t.mass_matrix, rhs)

    # State vector for ODE solvers: [position(3), quat(4), q(nj), nu(6 + nj)].

    def pack(self, position, quat, q, nu) -> np.ndarray:
        return np.concatenate(
            (np.asarray(position, float), np.asarray(quat, float), np.asarray(q, float), nu)
        )

    def unpack(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return y[:3], y[3:7], y[7 : 7 + self.nj], y[7 + self.nj :]

    def state_derivative(self, t: float, y: np.ndarray, tau=None, bias_form: str = "default") -> np.ndarray:
        """dy/dt for scipy's solve_ivp; ``tau`` is None, an array or a function tau(t, y)."""
        position, quat, q, nu = self.unpack(y)
        if not np.all(np.isfinite(y)):
            raise SimulationError(f"{self.name}: non-finite state at t = {t:.6f} s: {y.tolist()}")
        quat_n = quat / np.linalg.norm(quat)
        force = tau(t, y) if callable(tau) else tau
        nudot = self.forward_dynamics(q, nu, quat_n, force, bias_form)
        rot = quat_to_rotation(quat_n)
        return np.concatenate((rot @ nu[3:6], quat_derivative(quat_n, nu[:3]), nu[6:], nudot))

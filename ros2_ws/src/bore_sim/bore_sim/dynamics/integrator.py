"""Fixed-step, linearly implicit Euler integrator for the module models.

The pad contacts are stiff and, at the slow impact velocities of anchoring, very strongly damped
(Pereira's damping term scales with 1/impact velocity), and the joint servos are stiffer still.
An explicit step would need ~1e-5 s. Here the forces' position and velocity Jacobians
(generalized stiffness K and damping D, supplied by the force models) are taken implicitly:

    (M + dt D + dt^2 K) dnu = dt (tau + G - h - dt K nu),   nu' = nu + dnu,

then the pose is advanced with nu' (semi-implicit Euler; the quaternion by the exact exponential
of the body angular velocity). This is stable for any stiffness at 1 ms. Joint limits are hard
stops (position clamped, the rate into the stop removed). A non-finite value stops the run with
a SimulationError giving the time and the state. For high-accuracy work (energy tests) use
``ModuleModel.state_derivative`` with scipy's solve_ivp instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.linalg import lapack

from .model import ModuleModel, SimulationError, Terms
from .spatial import quat_integrate_values, quat_to_rotation


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = a^-1 b by LAPACK's gesv (LU with pivoting) without numpy.linalg's per-call overhead."""
    _, _, x, info = lapack.dgesv(a, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular implicit-step matrix (LAPACK gesv info = {info})")
    return x


@njit(cache=True)
def _implicit_system(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    tau: np.ndarray,
    bias: np.ndarray,
    nu0: np.ndarray,
    rotation: np.ndarray,
    gravity: float,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """M + dt D + dt^2 K and tau + G - h - dt K nu in one pass (G = M [0; g_body; 0]), the
    module sim's hot path: about ten numpy calls of a few hundred ns overhead each otherwise."""
    n = mass.shape[0]
    g_body = -gravity * rotation[1]
    lhs = np.empty((n, n))
    rhs = np.empty(n)
    dt2 = dt * dt
    for i in range(n):
        grav = mass[i, 3] * g_body[0] + mass[i, 4] * g_body[1] + mass[i, 5] * g_body[2]
        acc = tau[i] + grav - bias[i]
        k_nu = 0.0
        for j in range(n):
            lhs[i, j] = mass[i, j] + dt * damping[i, j] + dt2 * stiffness[i, j]
            k_nu += stiffness[i, j] * nu0[j]
        rhs[i] = acc - dt * k_nu
    return lhs, rhs


@njit(cache=True)
def _advance(
    position: np.ndarray,
    quat: np.ndarray,
    q: np.ndarray,
    nu: np.ndarray,
    rotation: np.ndarray,
    dt: float,
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple:
    """The pose and joints advanced with the step's new velocity ``nu`` (semi-implicit Euler, the
    quaternion by the exact exponential), joint stops applied to ``nu`` in place. Returns
    (position, quat, q, nu, finite)."""
    new_position = np.empty(3)
    for r in range(3):
        new_position[r] = position[r] + dt * (
            rotation[r, 0] * nu[3] + rotation[r, 1] * nu[4] + rotation[r, 2] * nu[5]
        )
    x, y, z, w = quat_integrate_values(quat[0], quat[1], quat[2], quat[3], nu[0], nu[1], nu[2], dt)
    new_quat = np.array([x, y, z, w])
    new_q = q + dt * nu[6:]
    total = 0.0
    for i in range(new_q.shape[0]):
        value = new_q[i]
        total += value
        if value < lower[i]:
            new_q[i] = lower[i]
            nu[6 + i] = max(nu[6 + i], 0.0)
        elif value > upper[i]:
            new_q[i] = upper[i]
            nu[6 + i] = min(nu[6 + i], 0.0)
    # nu . nu is inf or nan for any non-finite velocity (a sum of squares never cancels); a
    # non-finite q shows in the sum of its values; the position only integrates those.
    finite = math.isfinite(np.dot(nu, nu) + total + new_position[0] + new_position[1] + new_position[2])
    return new_position, new_quat, new_q, nu, finite


@njit(cache=True)
def _free_step(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    tau: np.ndarray,
    bias: np.ndarray,
    nu0: np.ndarray,
    rotation: np.ndarray,
    gravity: float,
    dt: float,
    position: np.ndarray,
    quat: np.ndarray,
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple:
    """A free base's step with K and D in one call: the implicit system, its solve (LAPACK gesv,
    as ``_solve``) and :func:`_advance`."""
    lhs, rhs = _implicit_system(mass, damping, stiffness, tau, bias, nu0, rotation, gravity, dt)
    nu = nu0 + np.linalg.solve(lhs, dt * rhs)
    return _advance(position, quat, q, nu, rotation, dt, lower, upper)


@dataclass
class ModuleState:
    """Base pose in the world (paper axes), joint positions, generalized velocity, time."""

    position: np.ndarray
    quat: np.ndarray  # (x, y, z, w)
    q: np.ndarray
    nu: np.ndarray
    time: float = 0.0

    @classmethod
    def at_rest(cls, model: ModuleModel, q: np.ndarray | None = None) -> ModuleState:
        return cls(
            np.zeros(3),
            np.array([0.0, 0.0, 0.0, 1.0]),
            np.zeros(model.nj) if q is None else np.asarray(q, float).copy(),
            np.zeros(model.nv),
        )

    @property
    def rotation(self) -> np.ndarray:
        return quat_to_rotation(self.quat)

    def as_vector(self) -> np.ndarray:
        return np.concatenate(([self.time], self.position, self.quat, self.q, self.nu))


class ImplicitEulerStepper:
    """One step of the module model; ``fixed_base`` holds the reference body still (a support)."""

    def __init__(self, model: ModuleModel, fixed_base: bool = False, bias_form: str = "default") -> None:
        if bias_form not in ("default", "paper"):
            raise ValueError(f"bias_form = {bias_form!r}: valid are 'default', 'paper'")
        self.model = model
        self.fixed_base = fixed_base
        self.bias_form = bias_form
        self.free = np.arange(6 if fixed_base else 0, model.nv)
        self._lower = np.ascontiguousarray(model.lower, dtype=float)
        self._upper = np.ascontiguousarray(model.upper, dtype=float)
        self.support_wrench = np.zeros(6)  # reference-body wrench the support applies (fixed base)

    def terms(self, state: ModuleState) -> Terms:
        return self.model.terms(state.q, state.nu, with_bias=self.bias_form == "default")

    def step(
        self,
        state: ModuleState,
        terms: Terms,
        dt: float,
        tau: np.ndarray,
        stiffness: np.ndarray | None = None,
        damping: np.ndarray | None = None,
        rotation: np.ndarray | None = None,
    ) -> ModuleState:
        """Advance ``state`` in place by ``dt`` with generalized force ``tau`` (and its K, D).

        ``rotation``: the base's rotation matrix at ``state`` if the caller has it already.
        """
        model = self.model
        nu0 = state.nu
        bias = terms.bias if self.bias_form == "default" else model.paper_bias(state.q, nu0)
        if rotation is None:
            rotation = quat_to_rotation(state.quat)
        if stiffness is not None and damping is not None and not self.fixed_base:
            return self._finish(state, dt, *_free_step(
                terms.mass_matrix, damping, stiffness, tau, bias, nu0, rotation, model.gravity, dt,
                state.position, state.quat, state.q, self._lower, self._upper,
            ))  # fmt: skip
        # G = M [0; g_body; 0] (model.gravity_force), with the rotation computed once per step.
        if stiffness is not None and damping is not None:
            lhs, rhs = _implicit_system(
                terms.mass_matrix, damping, stiffness, tau, bias, nu0, rotation, model.gravity, dt
            )
        else:
            gravity = terms.mass_matrix[:, 3:6] @ (-model.gravity * rotation[1])
            rhs = tau + gravity - bias
            lhs = terms.mass_matrix
            if damping is not None:
                lhs = lhs + dt * damping
            if stiffness is not None:
                lhs = lhs + (dt * dt) * stiffness
                rhs = rhs - dt * (stiffness @ nu0)
            elif damping is None:
                lhs = lhs.copy()
        dnu = np.zeros(model.nv)
        if self.fixed_base:
            nfree = model.nv - 6
            if nfree == 1:
                dnu[6] = dt * rhs[6] / lhs[6, 6]
            elif nfree:
                dnu[6:] = _solve(lhs[6:, 6:], dt * rhs[6:])
            # The support supplies whatever keeps the base still: its wrench closes the base rows.
            self.support_wrench = (lhs[:6] @ dnu) / dt - rhs[:6]
            nu = nu0 + dnu
            nu[:6] = 0.0
        else:
            nu = nu0 + _solve(lhs, dt * rhs)
        return self._finish(state, dt, *_advance(
            state.position, state.quat, state.q, nu, rotation, dt, self._lower, self._upper
        ))  # fmt: skip

    def _finish(
        self, state: ModuleState, dt: float, position: np.ndarray, quat: np.ndarray, q: np.ndarray,
        nu: np.ndarray, finite: bool,
    ) -> ModuleState:  # fmt: skip
        state.position, state.quat, state.q, state.nu = position, quat, q, nu
        state.time += dt
        if not finite:
            self._non_finite(state)
        return state

    def _non_finite(self, state: ModuleState) -> None:
        raise SimulationError(
            f"{self.model.name}: non-finite state at t = {state.time:.6f} s: "
            f"position {state.position.tolist()}, "
            f"quat {state.quat.tolist()}, q {state.q.tolist()}, nu {state.nu.tolist()}"
        )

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

from dataclasses import dataclass

import numpy as np

from .model import ModuleModel, SimulationError, Terms
from .spatial import quat_integrate, quat_to_rotation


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
    ) -> ModuleState:
        """Advance ``state`` in place by ``dt`` with generalized force ``tau`` (and its K, D)."""
        model = self.model
        bias = terms.bias if self.bias_form == "default" else model.paper_bias(state.q, state.nu)
        rhs = tau + model.gravity_force(state.q, state.quat, terms) - bias
        lhs = terms.mass_matrix.copy()
        if damping is not None:
            lhs += dt * damping
        if stiffness is not None:
            lhs += dt * dt * stiffness
            rhs = rhs - dt * (stiffness @ state.nu)
        free = self.free
        dnu = np.zeros(model.nv)
        dnu[free] = np.linalg.solve(lhs[np.ix_(free, free)], dt * rhs[free])
        if self.fixed_base:
            # The support supplies whatever keeps the base still: its wrench closes the base rows.
            self.support_wrench = (lhs[:6] @ dnu) / dt - rhs[:6]
        nu = state.nu + dnu
        if self.fixed_base:
            nu[:6] = 0.0
        state.position = state.position + dt * (state.rotation @ nu[3:6])
        state.quat = quat_integrate(state.quat, nu[:3], dt)
        q = state.q + dt * nu[6:]
        low, high = q < model.lower, q > model.upper
        if np.any(low) or np.any(high):
            q = np.clip(q, model.lower, model.upper)
            rates = nu[6:]
            rates[low] = np.maximum(rates[low], 0.0)
            rates[high] = np.minimum(rates[high], 0.0)
        state.q = q
        state.nu = nu
        state.time += dt
        if not (np.all(np.isfinite(nu)) and np.all(np.isfinite(q)) and np.all(np.isfinite(state.position))):
            raise SimulationError(
                f"{model.name}: non-finite state at t = {state.time:.6f} s: "
                f"position {state.position.tolist()}, "
                f"quat {state.quat.tolist()}, q {state.q.tolist()}, nu {state.nu.tolist()}"
            )
        return state

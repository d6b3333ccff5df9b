"""Joint actuators: a motor behind a lead screw (or gearbox) driven by a velocity command.

The paper's controllers command joint velocities. The drive is modelled as a stiff velocity
servo: the commanded velocity is integrated into a reference position (a lead screw is not
back-drivable, so the nut holds its position), and the actuator force is a stiff spring-damper
to it, ``F_m = k (q_ref + offset - q) + b (qdot_cmd - qdot)``, limited to the actuator's force.
``offset`` displaces the joint (the module simulations inject their displacement disturbance
there). On saturation the reference is pulled back so it does not wind up. The force's
stiffness and damping go to the implicit integrator.

Servo stiffness and damping come from plant.yaml's ``model`` section (the paper treats the
joints as ideal velocity sources; the values there and why are commented in the file).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant import ModelParams
from .model import ModuleModel


@njit(cache=True)
def _servo_update(
    reference: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    command: np.ndarray,
    shift: np.ndarray,
    dt: float,
    stiffness: np.ndarray,
    damping: np.ndarray,
    limit: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple:
    """One servo update elementwise (see :meth:`VelocityServo.update`); ``reference`` in place.

    Returns (force, stiffness, effort, saturated); the operations are the former numpy ones.
    """
    n = q.shape[0]
    force = np.empty(n)
    k_out = np.empty(n)
    effort = np.empty(n)
    saturated = np.empty(n, dtype=np.bool_)
    for i in range(n):
        r = reference[i] + dt * command[i]
        r = r if (r >= lower[i] or r != r) else lower[i]  # np.maximum, then np.minimum
        r = r if (r <= upper[i] or r != r) else upper[i]
        rate_error = command[i] - qdot[i]
        explicit = stiffness[i] * (r + shift[i] - q[i]) + damping[i] * rate_error
        predicted = explicit - dt * stiffness[i] * command[i]
        sat = abs(predicted) > limit[i]
        saturated[i] = sat
        if sat:
            e = predicted if (predicted >= -limit[i] or predicted != predicted) else -limit[i]
            e = e if (e <= limit[i] or e != e) else limit[i]
            force[i] = e
            k_out[i] = 0.0
            effort[i] = e
            # Pull the reference back so that the predicted force is at the limit (no wind-up).
            r = q[i] - shift[i] + dt * command[i] + (e - damping[i] * rate_error) / stiffness[i]
        else:
            force[i] = explicit
            k_out[i] = stiffness[i]
            effort[i] = predicted
        reference[i] = r
    return force, k_out, effort, saturated


class VelocityServo:
    """Stiff velocity servos on every joint of a module model."""

    def __init__(self, model: ModuleModel, max_effort: np.ndarray, params: ModelParams) -> None:
        """``params``: plant.yaml's ``model`` section (servo stiffness and damping)."""
        self.model = model
        prismatic = np.array([j.kind == "prismatic" for j in model.joints])
        self.stiffness = np.where(
            prismatic, params.prismatic_servo_stiffness, params.revolute_servo_stiffness
        )
        self.damping = np.where(prismatic, params.prismatic_servo_damping, params.revolute_servo_damping)
        self.max_effort = np.broadcast_to(np.asarray(max_effort, float), (model.nj,)).copy()
        if np.any(self.max_effort <= 0):
            raise ValueError(f"max_effort = {self.max_effort.tolist()}: out of range, valid range (0, inf)")
        self.reference = np.zeros(model.nj)
        self.effort = np.zeros(model.nj)
        self.saturated = np.zeros(model.nj, dtype=bool)
        self._lower = np.ascontiguousarray(model.lower, dtype=float)
        self._upper = np.ascontiguousarray(model.upper, dtype=float)
        self._no_offset = np.zeros(model.nj)

    def reset(self, q: np.ndarray) -> None:
        self.reference = np.array(q, dtype=float)
        self.effort[:] = 0.0

    def update(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        qdot_command: np.ndarray,
        dt: float,
        offset: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Generalized force for ``tau`` and the servo's stiffness and damping (diagonals).

        ``self.effort`` is the actuator force F_m to report (the predicted end-of-step force).

        The integrator applies ``tau - dt K qdot' - D (qdot' - qdot)`` with the step's new rate
        ``qdot'``, i.e. the spring-damper at the end of the step,
        ``F' = k (q_ref' + offset - q - dt qdot') + b (qdot_cmd - qdot')``. Saturation is judged on
        its prediction for a servo that tracks, ``qdot' = qdot_cmd`` (``self.effort``, the spring at
        the current deflection plus the rate damping), not on the explicit
        ``k (q_ref' + offset - q) + ...``, which carries an extra ``k dt qdot_cmd`` (63 N m at the
        drill's 60 rpm against a 40 N m limit: a spuriously saturated, limit-cycling servo). For a
        servo at rest the two agree (the PM's displacement noise saturates it the same way).
        """
        command = np.ascontiguousarray(qdot_command, dtype=float)
        shift = self._no_offset if offset is None else np.ascontiguousarray(offset, dtype=float)
        force, stiffness, self.effort, self.saturated = _servo_update(
            self.reference,
            np.ascontiguousarray(q, dtype=float),
            np.ascontiguousarray(qdot, dtype=float),
            command,
            np.broadcast_to(shift, command.shape).copy() if shift.shape != command.shape else shift,
            dt,
            self.stiffness,
            self.damping,
            self.max_effort,
            self._lower,
            self._upper,
        )
        if not self.saturated.any():
            # A limited force no longer grows with the position error (stiffness out of the
            # implicit step, else it would act as a drag k dt qdot), but its damping stays in:
            # without it a saturated servo bangs between its limits from one step to the next.
            stiffness = self.stiffness
        return force, stiffness, self.damping

"""Joint actuators: a motor behind a lead screw (or gearbox) driven by a velocity command.

The paper's controllers command joint velocities. The drive is modelled as a stiff velocity
servo: the commanded velocity is integrated into a reference position (a lead screw is not
back-drivable, so the nut holds its position), and the actuator force is a stiff spring-damper
to it, ``F_m = k (q_ref + offset - q) + b (qdot_cmd - qdot)``, limited to the actuator's force.
``offset`` displaces the joint (the module simulations inject their displacement disturbance
there). On saturation the reference is pulled back so it does not wind up. The force's
stiffness and damping go to the implicit integrator.

Servo stiffness and damping come from robot.yaml's ``model`` section (the paper treats the
joints as ideal velocity sources; the values there and why are commented in the file).
"""

from __future__ import annotations

import numpy as np
from bore_control.config import ModelParams

from .model import ModuleModel


class VelocityServo:
    """Stiff velocity servos on every joint of a module model."""

    def __init__(self, model: ModuleModel, max_effort: np.ndarray, params: ModelParams) -> None:
        """``params``: robot.yaml's ``model`` section (servo stiffness and damping)."""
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
        self._lower = model.lower
        self._upper = model.upper

    def reset(self, q: np.ndarray) -> None:
        self.reference = np.asarray(q, float).copy()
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
        command = np.asarray(qdot_command, float)
        qdot = np.asarray(qdot, float)
        shift = 0.0 if offset is None else np.asarray(offset, float)
        self.reference = np.minimum(np.maximum(self.reference + dt * command, self._lower), self._upper)
        rate_error = command - qdot
        explicit = self.stiffness * (self.reference + shift - q) + self.damping * rate_error
        predicted = explicit - dt * self.stiffness * command
        limit = self.max_effort
        self.saturated = np.abs(predicted) > limit
        if not self.saturated.any():
            self.effort = predicted
            return explicit, self.stiffness, self.damping
        # A limited force no longer grows with the position error (stiffness out of the implicit
        # step, else it would act as a drag k dt qdot), but its damping stays in: without it a
        # saturated servo bangs between its limits from one step to the next.
        sat = self.saturated
        effort = np.where(sat, np.clip(predicted, -limit, limit), explicit)
        stiffness = np.where(sat, 0.0, self.stiffness)
        # Pull the reference back so that the predicted force is at the limit (no wind-up).
        shift_sat = shift[sat] if np.ndim(shift) else shift
        self.reference[sat] = (
            q[sat]
            - shift_sat
            + dt * command[sat]
            + (effort[sat] - self.damping[sat] * rate_error[sat]) / self.stiffness[sat]
        )
        self.effort = np.where(sat, effort, predicted)
        return effort, stiffness, self.damping

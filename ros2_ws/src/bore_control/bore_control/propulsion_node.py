"""``propulsion_controller``: position control of one propulsion module (``module:=dpm|bpm``).

Subscribes ``/<module>/state`` (bore_msgs/PropulsionState) and ``/gait/activation``; publishes
``/<module>/command`` (bore_msgs/VelocityCommand, joint ``<module>_joint``) once per state,
stamped with the state's tick (lockstep protocol of docs/DESIGN.md). In DRILLING the DPM's speed
is limited to ``Activation.feed_rate``; with ``propulsion_enabled`` false the module holds.
Parameters: ``module``, the propulsion gains (``kp``, ``ki``, ``kd``, ``derivative_filter_tau``),
``pm_safety_threshold``, ``control_rate``, ``activation_wait``, ``lockstep``; defaults from gains.yaml.
"""

from __future__ import annotations

import math
from typing import Any

from bore_msgs.msg import Activation, PropulsionState

from bore_control._node_common import LockstepController, declare, declare_section, node_name_for, run
from bore_control.config import GaitParams, with_overrides
from bore_control.control_laws import PropulsionControl

PROPULSION_MODULES = ("dpm", "bpm")


class PropulsionControllerNode(LockstepController):
    """One propulsion module's controller (see the module docstring)."""

    MODULES = PROPULSION_MODULES
    STATE_TYPE = PropulsionState
    KIND = "propulsion controller"

    def __init__(self, node_name: str = "propulsion_controller", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)

    def configure(self) -> None:
        changes = {f"propulsion__{k}": v for k, v in declare_section(self, self.gains.propulsion).items()}
        meta = next(
            dict(f.metadata)
            for f in GaitParams.__dataclass_fields__.values()
            if f.name == "pm_safety_threshold"
        )
        threshold = declare(
            self,
            "pm_safety_threshold",
            self.gains.gait.pm_safety_threshold,
            "PM targets stop this short of the stroke limits (m)",
            meta=meta,
        )
        if threshold != self.gains.gait.pm_safety_threshold:
            changes["gait__pm_safety_threshold"] = float(threshold)
        self.gains = with_overrides(self.gains, **changes) if changes else self.gains
        self.law = PropulsionControl(self.robot, self.gains, self.module)
        self._attr = self.module
        self._limit_feed = self.module == "dpm"
        self._drilling = Activation.STATE_DRILLING

    def joint_names(self) -> tuple[str, ...]:
        return (f"{self.module}_joint",)

    def state_finite(self, msg: PropulsionState) -> bool:
        return math.isfinite(msg.position)

    def state_signature(self, msg: PropulsionState) -> tuple[float, ...]:
        return (msg.position, msg.velocity, msg.actuator_force)

    def compute(self, msg: PropulsionState, activation: Any) -> None:
        law = self.law
        if activation is None:
            law.update(0, False, msg.position, self.dt)
        else:
            limit = (
                activation.feed_rate if (self._limit_feed and activation.state == self._drilling) else None
            )
            law.update(
                getattr(activation, self._attr), activation.propulsion_enabled, msg.position, self.dt, limit
            )
        self._cmd.joint_velocity = [law.joint_velocity]
        self._cmd.motor_velocity = [law.motor_velocity]


def main(args: list[str] | None = None) -> int:
    name = node_name_for(args, "propulsion_controller", "propulsion_controller", PROPULSION_MODULES)
    return run(lambda: PropulsionControllerNode(name), name, args)


if __name__ == "__main__":
    raise SystemExit(main())

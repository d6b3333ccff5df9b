"""``propulsion_controller``: position control of one propulsion module (``module:=dpm|bpm``).

Subscribes ``/<module>/state`` (bore_msgs/PropulsionState) and ``/gait/activation``; publishes
``/<module>/command`` (bore_msgs/VelocityCommand, joint ``<module>_joint``) once per state,
stamped with the state's tick (lockstep protocol of docs/DESIGN.md). In DRILLING the DPM's speed
is limited to ``Activation.feed_rate``; with ``propulsion_enabled`` false the module holds.
Parameters: ``module``, the propulsion gains (``kp``, ``ki``, ``kd``, ``derivative_filter_tau``),
``pm_safety_threshold``, ``control_rate``, ``activation_wait``, ``lockstep``; defaults from gains.yaml;
``tilt_pitch``, ``tilt_yaw`` (rad, 0: level): the plate tilt that independent screws hold (joints
``<module>_screw_1..3_joint``), set by ``bringup --steer``. With independent screws it also subscribes
``/<module>/tilt`` (the steering controller's tilt, once per cycle).
"""

from __future__ import annotations

from typing import Any

from bore_common.node_common import declare, declare_section, node_name_for, run
from bore_msgs.msg import PropulsionState

from bore_control.config import Gains, GaitParams, with_overrides
from bore_control.lockstep_controller import LockstepController
from bore_control.module_controller import PROPULSION_MODULES, PropulsionController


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
        self.tilt = self._declare_tilt()
        self.controller = self.build_controller(self.gains)
        self.law = self.controller.law
        if self.controller.screws:
            self._listen_for_tilts()

    LIVE_SECTION = "propulsion"
    LIVE_EXTRA = {"pm_safety_threshold": "gait__pm_safety_threshold"}

    def _listen_for_tilts(self) -> None:
        """``/<module>/tilt`` (geometry_msgs/Vector3Stamped, y = pitch, z = yaw, rad; the steering
        controller's, once per cycle): the tilt the screws hold from then on. A tilt that is not finite
        or beyond what the screws' stroke allows in its direction is dropped and logged."""
        import math

        from bore_common.node_common import no_sub_events
        from bore_description.screw_platform import ScrewPlatform
        from geometry_msgs.msg import Vector3Stamped

        from bore_control.steering_node import TILT_QOS

        platform = ScrewPlatform.from_params(self.robot, self.module)

        def on_tilt(msg: Vector3Stamped) -> None:
            pitch, yaw = msg.vector.y, msg.vector.z
            tilt = math.hypot(pitch, yaw)
            limit = platform.stroke_tilt_limit(math.atan2(pitch, -yaw)) if tilt > 0 else math.inf
            if not (math.isfinite(tilt) and tilt <= limit):
                self.get_logger().warn(
                    f"dropped /{self.module}/tilt ({pitch!r}, {yaw!r}) rad: beyond the stroke"
                )
                return
            self.controller.set_tilt(pitch, yaw)

        self.create_subscription(
            Vector3Stamped, f"/{self.module}/tilt", on_tilt, TILT_QOS, event_callbacks=no_sub_events()
        )

    def _declare_tilt(self) -> tuple[float, float] | None:
        """``tilt_pitch``, ``tilt_yaw`` (rad): the plate tilt the independent screws hold (``bringup
        --steer``; bore_control.steering), within the largest tilt the screws' stroke allows (toward a
        screw, at mid-stroke; bringup refuses a tilt beyond the limit of its own direction)."""
        from bore_description.params import value_range
        from bore_description.screw_platform import ScrewPlatform

        platform = ScrewPlatform.from_params(self.robot, self.module)
        limit = platform.stroke_tilt_limit(float(platform.angles[0]))
        tilt = tuple(
            float(
                declare(
                    self,
                    f"tilt_{name}",
                    0.0,
                    f"rad: the front plate's {name} the three screws hold (REP 103; 0: level; needs "
                    "independent screws)",
                    meta=value_range(-limit, limit),
                    read_only=True,
                )
            )
            for name in ("pitch", "yaw")
        )
        return tilt if any(tilt) else None

    def build_controller(self, gains: Gains) -> PropulsionController:
        return PropulsionController(self.robot, gains, self.module, self.dt, self.tilt)


def main(args: list[str] | None = None) -> int:
    name = node_name_for(args, "propulsion_controller", "propulsion_controller", PROPULSION_MODULES)
    return run(lambda: PropulsionControllerNode(name), name, args)


if __name__ == "__main__":
    raise SystemExit(main())

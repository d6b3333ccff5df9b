"""``anchor_controller``: force control of one anchoring module (``module:=fam|bam``).

Subscribes ``/<module>/state`` (bore_msgs/AnchorState) and ``/gait/activation``; publishes
``/<module>/command`` (bore_msgs/VelocityCommand, joints ``<module>_pad_right_joint``,
``<module>_pad_left_joint``) once per state, stamped with the state's tick (lockstep protocol of
docs/DESIGN.md). Parameters: ``module``, the anchor gains (``kp``, ``ki``, ``kd``,
``derivative_filter_tau``, ``retract_position``, ``retract_gain``), ``anchoring_force``,
``control_rate``, ``activation_wait``, ``lockstep``; defaults from gains.yaml.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from bore_common.node_common import declare, declare_section, node_name_for, run
from bore_msgs.msg import AnchorState

from bore_control.config import Gains, GaitParams, with_overrides
from bore_control.lockstep_controller import LockstepController
from bore_control.module_controller import ANCHOR_MODULES, AnchorController


class AnchorControllerNode(LockstepController):
    """One anchoring module's controller (see the module docstring)."""

    MODULES = ANCHOR_MODULES
    STATE_TYPE = AnchorState
    KIND = "anchor controller"

    def __init__(self, node_name: str = "anchor_controller", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)

    LIVE_SECTION = "anchor"
    LIVE_EXTRA = {"anchoring_force": "gait__anchoring_force"}

    def configure(self) -> None:
        changes = declare_section(self, self.gains.anchor)
        gains = with_overrides(self.gains, **{f"anchor__{k}": v for k, v in changes.items()})
        meta = next(
            dict(f.metadata) for f in GaitParams.__dataclass_fields__.values() if f.name == "anchoring_force"
        )
        force = declare(
            self, "anchoring_force", gains.gait.anchoring_force, "pad normal force target (N)", meta=meta
        )
        # The node's force in the gains it runs with (unchecked against the gait's entries, as at
        # start-up: a live change is checked with them).
        self.gains = dataclasses.replace(gains, gait=dataclasses.replace(gains.gait, anchoring_force=force))
        self.controller = self.build_controller(self.gains)
        self.law = self.controller.law

    def build_controller(self, gains: Gains) -> AnchorController:
        force = gains.gait.anchoring_force
        return AnchorController(self.robot, gains, self.module, self.dt, anchoring_force=force)


def main(args: list[str] | None = None) -> int:
    name = node_name_for(args, "anchor_controller", "anchor_controller", ANCHOR_MODULES)
    return run(lambda: AnchorControllerNode(name), name, args)


if __name__ == "__main__":
    raise SystemExit(main())

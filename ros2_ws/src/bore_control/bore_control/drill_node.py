"""``drill_controller``: speed control of the drill (EHM).

Subscribes ``/ehm/state`` (bore_msgs/DrillState) and ``/gait/activation``; publishes
``/ehm/command`` (bore_msgs/VelocityCommand, joint ``drill_joint``) once per state, stamped with
the state's tick (lockstep protocol of docs/DESIGN.md). ``drill_on``: a PID to the drilling speed
whose motor command goes through the paper's 0.2 s first-order lag (slow spin-up); off: down to
zero the same way (``DrillControl``). Parameters: ``module`` (only ``ehm``), the drill gains
(``kp``, ``ki``, ``kd``, ``reference_filter_tau``, ``command_filter_tau``; each declared with its
valid range from config.py), ``control_rate``, ``activation_wait``, ``lockstep``; defaults from
gains.yaml.
"""

from __future__ import annotations

from typing import Any

from bore_common.node_common import declare_section, run
from bore_msgs.msg import DrillState

from bore_control.config import Gains, with_overrides
from bore_control.lockstep_controller import LockstepController
from bore_control.module_controller import DrillController


class DrillControllerNode(LockstepController):
    """The drill's controller (see the module docstring)."""

    MODULES = ("ehm",)
    STATE_TYPE = DrillState
    KIND = "drill controller"

    def __init__(self, node_name: str = "drill_controller", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)

    def configure(self) -> None:
        changes = declare_section(self, self.gains.drill)
        if changes:
            self.gains = with_overrides(self.gains, **{f"drill__{k}": v for k, v in changes.items()})
        self.controller = self.build_controller(self.gains)
        self.law = self.controller.law

    LIVE_SECTION = "drill"

    def build_controller(self, gains: Gains) -> DrillController:
        return DrillController(self.robot, gains, self.dt)


def main(args: list[str] | None = None) -> int:
    return run(lambda: DrillControllerNode(), "drill_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())

"""``bore_plan``: load a bore plan file, check it, and publish it latched on /bore/plan.

Publishes ``/bore/plan`` (nav_msgs/Path, frame ``tunnel``, one pose per ``step`` of arc length and at
the end) once, reliable and transient local with depth 1, so late subscribers (the viewer, the bag,
a steering node) get it; then spins until Ctrl-C. A plan that fails its checks (docs/steering.md: every
problem named with the segment, the parameter, its value and the valid range) ends the node with
exit code 2 before anything is published.
"""

from __future__ import annotations

import sys
from typing import Any

from bore_common.node_common import declare, help_requested, run
from bore_common.qos import LATCHED_QOS
from bore_description.params import value_range
from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from bore_control.plan import PROVISIONAL_MIN_RADIUS_M, load_plan
from bore_control.plan_path import plan_to_path


class PlanNode(Node):
    """Publishes one plan, latched (see the module docstring)."""

    def __init__(self, node_name: str = "bore_plan", publish: bool = True, **kwargs: Any) -> None:
        """``publish=False``: declare the parameters only (``--help``)."""
        super().__init__(node_name, **kwargs)
        plan_file = self.declare_parameter(
            "plan_file",
            "",
            ParameterDescriptor(description="path of the plan file (YAML, docs/steering.md)", read_only=True),
        ).value
        min_radius = declare(
            self,
            "min_radius",
            PROVISIONAL_MIN_RADIUS_M,
            "m: the smallest arc radius accepted (provisional until steering part 1 measures it)",
            value_range(0.0, 1e3, lo_open=True),
            read_only=True,
        )
        step = declare(
            self,
            "step",
            0.01,
            "m: arc length between the path's poses",
            value_range(1e-4, 1.0),
            read_only=True,
        )
        if not publish:
            return
        if not plan_file:
            raise ValueError("parameter plan_file = '': a plan file is required (-p plan_file:=PATH)")
        self.plan = load_plan(plan_file, min_radius)  # PlanError (a ValueError): exit code 2 in run()
        self.path = plan_to_path(self.plan, step, self.get_clock().now().to_msg())
        self.publisher = self.create_publisher(Path, "/bore/plan", LATCHED_QOS)
        self.publisher.publish(self.path)
        self.get_logger().info(
            f"plan {plan_file}: {self.plan.length:.4f} m, {len(self.plan.segments)} segments,"
            f" {len(self.path.poses)} poses on /bore/plan"
        )


def main(args: list[str] | None = None) -> int:
    listing = help_requested(sys.argv[1:] if args is None else args)
    return run(lambda: PlanNode(publish=not listing), "bore_plan", args)


if __name__ == "__main__":
    raise SystemExit(main())

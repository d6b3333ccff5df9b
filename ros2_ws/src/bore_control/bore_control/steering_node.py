"""``steering_controller``: follows a bore plan once per gait cycle from the pose estimate (the thin
shell of :class:`bore_control.plan_steering.PlanFollower`).

Why a node of its own and not part of the gait node: the gait is the robot's safety logic (its
interlocks, time limits, holds) and must not depend on a plan, an estimate or a law that a study
swaps; the steering only sets the screws' tilt offsets about the extension the gait commands, so it
can never make the gait drop an anchor. It talks to the gait through one request (finish).

Subscribes ``/bore/estimate`` (geometry_msgs/PoseWithCovarianceStamped, frame ``tunnel``: the head's
tip) and ``/gait/activation`` (bore_msgs/Activation: each state's entry). On entering DRILLING it
publishes the head tilt on ``/dpm/tilt``, on entering ELONGATING_BPM the BPM's on ``/bpm/tilt``
(geometry_msgs/Vector3Stamped: the plate's tilt as a rotation vector in its own frame, x = 0, y =
pitch, z = yaw, rad, REP 103); on entering LOCKING_FAM with the head within half a stroke of the
plan's end it calls ``/gait/finish_after_cycle`` (std_srvs/Trigger). Reliable, keep last 10 (one
message per state entry; a lost tilt would leave the last one held).

Parameters (read-only): ``plan_file``, ``max_tilt`` (rad), ``drilling_stroke`` (m, one cycle's
advance: the end is reached within half of it), ``bore_start_x/y/z`` (m: the bore's start, the bit's
tip at tick 0, in the tunnel frame: the plan's origin). A plan the robot cannot follow ends the node
with exit 2, every problem named (``plan_problems``).
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from bore_common.node_common import declare, help_requested, run
from bore_common.qos import ACTIVATION_SUB_QOS, STATE_QOS
from bore_description.params import load_robot_params, value_range
from bore_msgs.msg import Activation
from geometry_msgs.msg import PoseWithCovarianceStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from scipy.spatial.transform import Rotation
from std_srvs.srv import Trigger

from bore_control.plan import load_plan
from bore_control.plan_steering import DEFAULT_MAX_TILT, PlanFollower, plan_problems, robot_limits

TILT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class SteeringNode(Node):
    """The plan follower between the estimate and the PMs' tilts (see the module docstring)."""

    def __init__(self, node_name: str = "steering_controller", active: bool = True, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        plan_file = self.declare_parameter(
            "plan_file",
            "",
            ParameterDescriptor(description="path of the plan file (YAML, docs/steering.md)", read_only=True),
        ).value
        max_tilt = declare(
            self,
            "max_tilt",
            DEFAULT_MAX_TILT,
            "rad: the largest head tilt asked (bore_control.plan_steering.DEFAULT_MAX_TILT)",
            value_range(0.0, 0.2, lo_open=True),
            read_only=True,
        )
        stroke = declare(
            self,
            "drilling_stroke",
            0.0137,
            "m: one cycle's advance, the DPM's stroke between the gait's stroke ends",
            value_range(0.0, 0.1, lo_open=True),
            read_only=True,
        )
        self.bore_start = np.array(
            [
                declare(
                    self,
                    f"bore_start_{a}",
                    0.0,
                    f"m: the bore's start (the bit's tip at tick 0), tunnel {a}",
                    value_range(-1e4, 1e4),
                    read_only=True,
                )
                for a in ("x", "y", "z")
            ]
        )
        if not active:
            return
        if not plan_file:
            raise ValueError("parameter plan_file = '': a plan file is required (-p plan_file:=PATH)")
        robot = load_robot_params()
        plan = load_plan(plan_file)
        limits = robot_limits(robot, max_tilt)
        problems = plan_problems(plan, robot, limits)
        if problems:
            raise ValueError(f"plan {plan_file}: " + "; ".join(problems))
        self.follower = PlanFollower(robot, plan, limits)
        self.follower.set_stroke(stroke)
        self.pose: tuple[np.ndarray, np.ndarray] | None = None
        self.state = -1
        self.tilt_pubs = {
            m: self.create_publisher(Vector3Stamped, f"/{m}/tilt", TILT_QOS) for m in ("dpm", "bpm")
        }
        self.finish_client = self.create_client(Trigger, "/gait/finish_after_cycle")
        self.create_subscription(PoseWithCovarianceStamped, "/bore/estimate", self.on_estimate, STATE_QOS)
        self.create_subscription(Activation, "/gait/activation", self.on_activation, ACTIVATION_SUB_QOS)
        self.get_logger().info(f"steering_controller ready: plan {plan_file}, {plan.length:.3f} m")

    def on_estimate(self, msg: PoseWithCovarianceStamped) -> None:
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        frame = Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix()
        self.pose = (np.array([p.x, p.y, p.z]) - self.bore_start, frame)

    def on_activation(self, msg: Activation) -> None:
        if msg.state == self.state:
            return
        self.state = msg.state
        if self.pose is None:
            return  # no estimate yet: the tilts stay as they are (level at the start)
        decision = self.follower.on_state(msg.state, *self.pose)
        for module, tilt in (("dpm", decision.dpm_tilt), ("bpm", decision.bpm_tilt)):
            if tilt is not None:
                out = Vector3Stamped()
                out.header.stamp = msg.header.stamp
                out.header.frame_id = f"{module}_link"
                out.vector.y, out.vector.z = float(tilt[0]), float(tilt[1])
                self.tilt_pubs[module].publish(out)
        if decision.finish:
            self.finish_client.call_async(Trigger.Request())
            self.get_logger().info(f"plan's end within reach at cycle {msg.cycle}: finishing after it")


def main(args: list[str] | None = None) -> int:
    listing = help_requested(sys.argv[1:] if args is None else args)
    return run(lambda: SteeringNode(active=not listing), "steering_controller", args)


if __name__ == "__main__":
    raise SystemExit(main())

"""A bore plan as a nav_msgs/Path: the thin ROS-side of :mod:`bore_control.plan` (message types only,
no rclpy node), for the latched /bore/plan and the bag."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from bore_control.plan import BorePlan

#: the frame the plan is given in: the bore's start frame (REP 103)
PLAN_FRAME = "tunnel"


def plan_to_path(
    plan: BorePlan, step: float = 0.01, stamp: Time | None = None, frame_id: str = PLAN_FRAME
) -> Path:
    """The plan sampled every ``step`` m (and at its end), one pose per sample: position and the frame's
    orientation (x along the plan's tangent)."""
    samples = plan.sample(step)
    stamp = stamp if stamp is not None else Time()
    path = Path()
    path.header.frame_id = frame_id
    path.header.stamp = stamp
    for position, quat in zip(samples.position, samples.quaternions(), strict=True):
        pose = PoseStamped()
        pose.header.frame_id = frame_id
        pose.header.stamp = stamp
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in position)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        path.poses.append(pose)
    return path

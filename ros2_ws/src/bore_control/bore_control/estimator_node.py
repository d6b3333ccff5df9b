"""``bore_estimator``: dead reckoning of the drill head's pose from the head's IMU and the screw
encoders, published with its covariance.

Subscribes ``/ehm/imu`` (sensor_msgs/Imu: its angular velocity; with ``use_accelerometer`` its linear
acceleration corrects the tilt; its orientation is not used), ``/dpm/state`` and ``/bpm/state``
(bore_msgs/PropulsionState: the screws' elongation), ``/fam/state`` and ``/bam/state``
(bore_msgs/AnchorState: which anchor holds, both pads at or above ``holding_force``). Publishes
``/bore/estimate`` (geometry_msgs/PoseWithCovarianceStamped, frame ``tunnel``) once per IMU sample,
stamped with it. Reset-free: the covariance only grows (but for the tilt with ``use_accelerometer``).
The model is :mod:`bore_control.estimator`'s (docs/steering.md); the head's advance per PM state is
:func:`~bore_control.estimator.head_advance` of the elongation change. All topics reliable, keep
last 1000 (the lockstep topics' QoS: every sample counts, a lost one is a lost rotation). Inputs with
NaN/inf or an IMU stamp not after the last one are dropped and counted (``dropped_inputs``).
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

from bore_common.imu_noise import DEFAULT_IMU_NOISE, ImuNoise
from bore_common.node_common import declare, run
from bore_common.qos import STATE_QOS
from bore_common.stamps import stamp_seconds
from bore_description.params import value_range
from bore_msgs.msg import AnchorState, PropulsionState
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu

from bore_control.config import load_gains
from bore_control.estimator import DeadReckoning, EstimatorNoise, SensorFeed

#: m/sqrt(m): the advance's error per sqrt(metre). Reason: the gripping anchor's pads yield
#: elastically by about 0.05 mm per 17.8 mm gait cycle in the default mission (docs/results.md),
#: sigma^2 = (5e-5 m)^2 / 0.0178 m, i.e. 3.7e-4 m/sqrt(m); rounded up.
DEFAULT_ADVANCE_NOISE_DENSITY = 5e-4
ESTIMATE_FRAME = "tunnel"
IMU_UNITS = {
    "gyro_noise_density": "rad/s/sqrt(Hz)",
    "gyro_bias_random_walk": "rad/s/sqrt(s)",
    "gyro_initial_bias": "rad/s, 1 sigma",
    "accel_noise_density": "m/s^2/sqrt(Hz) (unused: specific_force_sigma is the update's)",
    "accel_bias_random_walk": "m/s^2/sqrt(s) (unused)",
}


class EstimatorNode(Node):
    """The head's pose estimate (see the module docstring)."""

    def __init__(self, node_name: str = "bore_estimator", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        imu = {
            f.name: declare(
                self,
                f.name,
                float(getattr(DEFAULT_IMU_NOISE, f.name)),
                f"the IMU error the estimator assumes, {IMU_UNITS[f.name]} (bore_common.imu_noise.ImuNoise)",
                f.metadata,
                read_only=True,
            )
            for f in fields(ImuNoise)
        }
        advance = declare(
            self,
            "advance_noise_density",
            DEFAULT_ADVANCE_NOISE_DENSITY,
            "assumed error of the encoders' advance, m/sqrt(m)",
            value_range(0.0, 1.0),
            read_only=True,
        )
        self.holding_force = declare(
            self,
            "holding_force",
            float(load_gains().gait.holding_force),
            "N: an anchor holds (and fixes the robot to the wall) when both pads press at least this",
            value_range(0.0, 1e4, lo_open=True),
            read_only=True,
        )
        start = [
            declare(
                self,
                f"initial_{a}",
                0.0,
                f"m: the head's start position, tunnel {a}",
                value_range(-1e4, 1e4),
                read_only=True,
            )
            for a in ("x", "y", "z")
        ]
        azimuth = declare(
            self,
            "initial_azimuth",
            0.0,
            "rad: the head's start heading about +z from +x",
            value_range(-math.pi, math.pi),
            read_only=True,
        )
        elevation = declare(
            self,
            "initial_elevation",
            0.0,
            "rad: the head's start heading above the horizontal",
            value_range(-math.pi / 2, math.pi / 2, lo_open=True, hi_open=True),
            read_only=True,
        )
        position_sigma = declare(
            self,
            "initial_position_sigma",
            0.0,
            "m, 1 sigma: the start position's uncertainty",
            value_range(0.0, 10.0),
            read_only=True,
        )
        attitude_sigma = declare(
            self,
            "initial_attitude_sigma",
            0.0,
            "rad, 1 sigma: the start attitude's uncertainty",
            value_range(0.0, 1.0),
            read_only=True,
        )
        self.use_accelerometer = declare(
            self,
            "use_accelerometer",
            False,
            "correct the tilt (and the gyro's x, y bias) with the accelerometer read as gravity (REP 145:"
            " linear_acceleration includes gravity); off: pure dead reckoning",
            read_only=True,
        )
        self.specific_force_sigma = declare(
            self,
            "specific_force_sigma",
            0.05,
            "m/s^2 per axis, 1 sigma: the accelerometer's error as a gravity reading (noise, vibration,"
            " the head's own acceleration), used with use_accelerometer",
            value_range(0.0, 100.0, lo_open=True),
            read_only=True,
        )
        pivot_lever = declare(
            self,
            "pivot_lever",
            0.0,
            "m: the estimated point lies this far ahead of the point the head turns about (the DPM's front"
            " plate) on the head's axis (bringup --plan: plate to the bit's tip; 0: it turns in place)",
            value_range(0.0, 10.0),
            read_only=True,
        )
        frame = Rotation.from_euler("ZY", [azimuth, -elevation]).as_matrix()
        self.estimator = DeadReckoning(
            EstimatorNoise(ImuNoise(**imu), advance),
            position=start,
            frame=frame,
            position_sigma=position_sigma,
            attitude_sigma=attitude_sigma,
            pivot_lever=pivot_lever,
        )
        self.feed = SensorFeed(
            self.estimator,
            self.holding_force,
            self.specific_force_sigma if self.use_accelerometer else None,
        )
        self.dropped_inputs = 0
        self.publisher = self.create_publisher(PoseWithCovarianceStamped, "/bore/estimate", STATE_QOS)
        self.create_subscription(Imu, "/ehm/imu", self.on_imu, STATE_QOS)
        for module in ("dpm", "bpm"):
            self.create_subscription(PropulsionState, f"/{module}/state", self.on_propulsion, STATE_QOS)
        for module in ("fam", "bam"):
            self.create_subscription(AnchorState, f"/{module}/state", self.on_anchor, STATE_QOS)
        self.get_logger().info("bore_estimator ready")

    @property
    def holds(self) -> dict[str, bool]:
        """Which anchor holds, as the feed last saw it."""
        return self.feed.holds

    @property
    def elongation(self) -> dict[str, float]:
        """Each PM's last elongation, m."""
        return self.feed.elongation

    def _drop(self, what: str) -> None:
        self.dropped_inputs += 1
        self.get_logger().warning(
            f"dropped {what} ({self.dropped_inputs} dropped inputs)", throttle_duration_sec=5.0
        )

    def on_anchor(self, msg: AnchorState) -> None:
        dropped = self.feed.anchor(msg.module, msg.normal_force)
        if dropped:
            self._drop(dropped)

    def on_propulsion(self, msg: PropulsionState) -> None:
        dropped = self.feed.propulsion(msg.module, msg.position, (msg.pitch, msg.yaw))
        if dropped:
            self._drop(dropped)

    def on_imu(self, msg: Imu) -> None:
        w, a = msg.angular_velocity, msg.linear_acceleration
        dropped = self.feed.imu(stamp_seconds(msg.header.stamp), (w.x, w.y, w.z), (a.x, a.y, a.z))
        if dropped:
            self._drop(dropped)
            if not dropped.startswith("/ehm/imu linear"):
                return
        self.publish(msg.header.stamp)

    def publish(self, stamp: Any) -> None:
        out = PoseWithCovarianceStamped()
        out.header.stamp = stamp
        out.header.frame_id = ESTIMATE_FRAME
        pose = out.pose.pose
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in self.estimator.position)
        o = pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in self.estimator.quaternion)
        out.pose.covariance = [float(v) for v in self.estimator.pose_covariance().ravel()]
        self.publisher.publish(out)


def main(args: list[str] | None = None) -> int:
    return run(lambda: EstimatorNode(), "bore_estimator", args)


if __name__ == "__main__":
    raise SystemExit(main())

"""The simulator's /ehm/imu: the head's IMU (:mod:`bore_sim.imu`) sampled from the world and published
as sensor_msgs/Imu, a collaborator of the simulator node (message types only, no node of its own).

Frame ``ehm_link`` (the EHM body, where the IMU sits); angular velocity and linear acceleration in it,
their covariances the white noise's variance per sample (diagonal); the orientation is not measured
(``orientation_covariance[0] = -1``, REP 145): the estimator integrates the gyro. Reliable, keep last
1000 (``STATE_QOS``): a lost sample is a lost rotation to the estimator.
"""

from __future__ import annotations

from typing import Any

from bore_common.node_common import no_pub_events
from bore_common.qos import STATE_QOS
from sensor_msgs.msg import Imu

from bore_sim.imu import HeadImu, sample_every

IMU_TOPIC = "/ehm/imu"
IMU_FRAME = "ehm_link"


class ImuPublisher:
    """Samples the world's head every ``sample_every`` ticks and publishes the reading."""

    def __init__(self, node: Any, world: Any, control_rate: float) -> None:
        self.world = world
        self.params = world.plant.imu
        self.every = sample_every(self.params, control_rate)
        self.dt = self.every / control_rate
        self.publisher = node.create_publisher(Imu, IMU_TOPIC, STATE_QOS, event_callbacks=no_pub_events())
        self.msg = Imu()
        self.msg.header.frame_id = IMU_FRAME
        self.msg.orientation_covariance[0] = -1.0
        gyro_var = self.params.gyro_noise_density**2 / self.dt
        accel_var = self.params.accel_noise_density**2 / self.dt
        for i in range(3):
            self.msg.angular_velocity_covariance[4 * i] = gyro_var
            self.msg.linear_acceleration_covariance[4 * i] = accel_var
        self.reset()

    def reset(self) -> None:
        """Back to tick 0: the same seed, the same readings again."""
        self.imu = HeadImu(self.params, self.dt, self.world.robot.gravity)

    def publish(self, tick: int, sec: int, nsec: int) -> None:
        if tick % self.every:
            return
        position, frame, _ = self.world.head_pose()
        reading = self.imu.sample(position, frame)
        m = self.msg
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        w, a = m.angular_velocity, m.linear_acceleration
        w.x, w.y, w.z = (float(v) for v in reading.gyro)
        a.x, a.y, a.z = (float(v) for v in reading.accel)
        self.publisher.publish(m)

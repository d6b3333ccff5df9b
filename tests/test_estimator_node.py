"""The bore_estimator node (bore_control.estimator_node) fed hand-made messages through rclpy: the
head's advance from the screw encoders under the held anchor, the turn from the gyro, the covariance
on /bore/estimate, bad inputs dropped, a bad parameter refused."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import rclpy
from bore_common.node_common import ConfigurationError
from bore_common.qos import STATE_QOS
from bore_common.stamps import to_stamp
from bore_msgs.msg import AnchorState, PropulsionState
from conftest import ros_init
from geometry_msgs.msg import PoseWithCovarianceStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu

pytestmark = pytest.mark.unit

DEADLINE = 20.0


class Feed:
    """The estimator node and a test node publishing its inputs, spun by one executor in this thread."""

    def __init__(self, **parameters: Any) -> None:
        from bore_control.estimator_node import EstimatorNode

        if not rclpy.ok():
            ros_init()
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        self.node = EstimatorNode(parameter_overrides=overrides)
        self.test = rclpy.create_node(f"estimator_feed_{id(self)}")
        self.imu = self.test.create_publisher(Imu, "/ehm/imu", STATE_QOS)
        self.pm = {
            m: self.test.create_publisher(PropulsionState, f"/{m}/state", STATE_QOS) for m in ("dpm", "bpm")
        }
        self.am = {
            m: self.test.create_publisher(AnchorState, f"/{m}/state", STATE_QOS) for m in ("fam", "bam")
        }
        self.estimates: list[PoseWithCovarianceStamped] = []
        self.test.create_subscription(
            PoseWithCovarianceStamped, "/bore/estimate", self.estimates.append, STATE_QOS
        )
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.executor.add_node(self.test)
        publishers = [self.imu, *self.pm.values(), *self.am.values()]
        self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in publishers))
        self.spin_until(lambda: self.node.publisher.get_subscription_count() > 0)

    def spin_until(self, cond: Callable[[], Any]) -> None:
        end = time.monotonic() + DEADLINE
        while not cond() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        assert cond(), "the condition never held"

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.test.destroy_node()

    def anchors(self, fam: float, bam: float) -> None:
        for module, force in (("fam", fam), ("bam", bam)):
            self.am[module].publish(AnchorState(module=module, normal_force=[force, force]))
        want = {"fam": fam >= self.node.holding_force, "bam": bam >= self.node.holding_force}
        self.spin_until(lambda: self.node.holds == want)

    def elongation(self, module: str, position: float) -> None:
        self.pm[module].publish(PropulsionState(module=module, position=position))
        self.spin_until(lambda: self.node.elongation.get(module) == position)

    def gyro(self, t: float, rate: tuple[float, float, float]) -> PoseWithCovarianceStamped:
        msg = Imu()
        msg.header.stamp.sec, msg.header.stamp.nanosec = to_stamp(t)
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = rate
        count = len(self.estimates)
        self.imu.publish(msg)
        self.spin_until(lambda: len(self.estimates) > count)
        return self.estimates[-1]


@pytest.fixture
def feed() -> Any:
    f = Feed(
        gyro_noise_density=1e-3,
        gyro_bias_random_walk=0.0,
        gyro_initial_bias=0.0,
        advance_noise_density=1e-3,
        initial_x=0.5,
    )
    yield f
    f.close()


def position(msg: PoseWithCovarianceStamped) -> np.ndarray:
    p = msg.pose.pose.position
    return np.array([p.x, p.y, p.z])


def test_a_gait_cycle_of_encoder_states_advances_the_head(feed: Feed) -> None:
    feed.gyro(0.0, (0.0, 0.0, 0.0))
    feed.elongation("dpm", 0.0)
    feed.elongation("bpm", 0.02)
    feed.anchors(fam=250.0, bam=0.0)  # drilling: the DPM pushes the head 15 mm
    feed.elongation("dpm", 0.015)
    feed.elongation("bpm", 0.0)  # BPM contracts, pulling the BAM up: the head stays
    feed.anchors(fam=0.0, bam=250.0)  # BAM holds: the BPM elongates 18 mm, the DPM retracts 3 mm
    feed.elongation("bpm", 0.018)
    feed.elongation("dpm", 0.012)
    est = feed.gyro(0.01, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(position(est), [0.5 + 0.015 + 0.018 - 0.003, 0.0, 0.0], atol=1e-12)
    assert est.header.frame_id == "tunnel"
    cov = np.array(est.pose.covariance).reshape(6, 6)
    assert cov[0, 0] == pytest.approx(
        1e-6 * (0.015 + 0.018 + 0.003)
    )  # the advance's density, per metre moved
    assert cov[5, 5] == pytest.approx(1e-6 * 0.01)  # the gyro's white noise over 0.01 s


def test_a_yaw_rate_turns_the_estimate_and_its_uncertainty_grows(feed: Feed) -> None:
    feed.anchors(fam=250.0, bam=0.0)
    feed.elongation("dpm", 0.0)
    rate = 0.1
    last = None
    for k in range(11):
        last = feed.gyro(0.1 * k, (0.0, 0.0, rate))
    o = last.pose.pose.orientation
    assert 2 * math.atan2(o.z, o.w) == pytest.approx(rate * 1.0, rel=1e-9)
    feed.elongation("dpm", 0.01)  # 10 mm along the turned axis
    est = feed.gyro(1.1, (0.0, 0.0, rate))
    heading = rate * 1.0  # the advance came before the last sample's turn
    np.testing.assert_allclose(
        position(est), [0.5 + 0.01 * math.cos(heading), 0.01 * math.sin(heading), 0.0], atol=1e-12
    )
    cov = np.array(est.pose.covariance).reshape(6, 6)
    assert cov[5, 5] == pytest.approx(1e-6 * 1.1)  # heading: N^2 t
    assert cov[1, 1] > 1e-6 * 0.01 * math.sin(heading) ** 2  # heading uncertainty became lateral


def test_bad_inputs_are_dropped_and_counted(feed: Feed) -> None:
    feed.gyro(1.0, (0.0, 0.0, 0.0))
    msg = Imu()
    msg.header.stamp.sec = 1  # the same stamp again
    feed.imu.publish(msg)
    nan = Imu()
    nan.header.stamp.sec = 2
    nan.angular_velocity.z = float("nan")
    feed.imu.publish(nan)
    feed.pm["dpm"].publish(PropulsionState(module="dpm", position=float("inf")))
    feed.spin_until(lambda: feed.node.dropped_inputs == 3)
    assert len(feed.estimates) == 1 and "dpm" not in feed.node.elongation


def test_a_parameter_out_of_range_is_refused() -> None:
    from bore_control.estimator_node import EstimatorNode

    if not rclpy.ok():
        ros_init()
    with pytest.raises(
        ConfigurationError, match=r"parameter gyro_noise_density = -1.0: .*valid range \[0, 1\]"
    ):
        EstimatorNode(parameter_overrides=[Parameter("gyro_noise_density", value=-1.0)])


def test_the_accelerometer_corrects_the_tilt_when_asked() -> None:
    from bore_control.estimator import GRAVITY

    f = Feed(use_accelerometer=True, specific_force_sigma=0.01, initial_attitude_sigma=0.01)
    try:
        msg = Imu()
        # the head pitched up by 0.005 rad (about -y): gravity reads R^T (0, 0, g) in the head frame
        pitch = -0.005
        msg.linear_acceleration.x, msg.linear_acceleration.z = (
            -GRAVITY * math.sin(pitch),
            GRAVITY * math.cos(pitch),
        )
        count = len(f.estimates)
        f.imu.publish(msg)
        f.spin_until(lambda: len(f.estimates) > count)
        o = f.estimates[-1].pose.pose.orientation
        estimated_pitch = 2 * math.atan2(o.y, o.w)
        # prior sigma 0.01 rad, the measurement's 0.01 / g rad: a scalar Kalman gain of 0.99
        gain = 0.01**2 / (0.01**2 + (0.01 / GRAVITY) ** 2)
        assert estimated_pitch == pytest.approx(gain * pitch, rel=1e-3)
        cov = np.array(f.estimates[-1].pose.covariance).reshape(6, 6)
        assert cov[4, 4] == pytest.approx((1 - gain) * 0.01**2, rel=1e-6)
        assert cov[5, 5] == pytest.approx(0.01**2)  # the heading is not observed
    finally:
        f.close()

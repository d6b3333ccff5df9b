"""The head's simulated IMU (bore_sim.imu, plant.yaml imu:): its true readings from poses, its seeded
errors, its statistics, the plant file's section and the world's read-only head pose."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from bore_common.imu_noise import DEFAULT_IMU_NOISE
from bore_description.params import ParameterError, with_overrides
from bore_sim.imu import HeadImu, imu_noise, sample_every
from bore_sim.plant import load_plant_params
from scipy.spatial.transform import Rotation

PLANT = load_plant_params()
G = 9.80665
PERFECT = with_overrides(
    PLANT,
    imu__gyro_noise_density=0.0,
    imu__gyro_bias_random_walk=0.0,
    imu__gyro_initial_bias=0.0,
    imu__accel_noise_density=0.0,
    imu__accel_bias_random_walk=0.0,
).imu


@pytest.mark.unit
def test_the_plant_file_holds_the_error_models_defaults() -> None:
    """plant.yaml's imu: section states the values of bore_common.imu_noise's defaults (rounded to 7
    digits), a seed and a rate of one sample per control tick."""
    noise = imu_noise(PLANT.imu)
    for f in dataclasses.fields(noise):
        assert getattr(noise, f.name) == pytest.approx(getattr(DEFAULT_IMU_NOISE, f.name), rel=1e-6), f.name
    assert PLANT.imu.rate == 100.0 and isinstance(PLANT.imu.seed, int)
    assert sample_every(PLANT.imu, 100.0) == 1
    assert sample_every(with_overrides(PLANT, imu__rate=50.0).imu, 100.0) == 2


@pytest.mark.unit
def test_bad_imu_values_are_refused_with_their_range() -> None:
    with pytest.raises(ParameterError, match=r"imu.rate = 0.0.*\(0, 10000\)"):
        with_overrides(PLANT, imu__rate=0.0)
    with pytest.raises(ParameterError, match=r"imu.gyro_noise_density = -1"):
        with_overrides(PLANT, imu__gyro_noise_density=-1.0)
    with pytest.raises(ParameterError, match=r"imu.seed"):
        with_overrides(PLANT, imu__seed=1.5)
    with pytest.raises(
        ValueError, match=r"imu.rate = 30.0 Hz: the control rate 100 Hz must be a whole multiple"
    ):
        sample_every(with_overrides(PLANT, imu__rate=30.0).imu, 100.0)


@pytest.mark.unit
def test_a_perfect_imu_reads_the_true_rate_and_gravity() -> None:
    """A head turning at a constant rate about its own z (yaw) and y: the gyro reads the rate exactly;
    a head at rest reads +g up in its own frame (REP 145), also when pitched."""
    dt = 0.01
    imu = HeadImu(PERFECT, dt, G)
    rate = np.array([0.0, 0.002, -0.003])
    readings = []
    for k in range(5):
        frame = Rotation.from_rotvec(rate * dt * k).as_matrix()
        readings.append(imu.sample([0.1, 0.0, 0.0], frame))
    assert np.allclose(readings[0].gyro, 0.0)  # no pose before the first sample
    for r in readings[1:]:
        assert np.allclose(r.gyro, rate, atol=1e-12)
    # At rest (a constant position), pitched nose down by 10 deg: gravity seen in the head frame.
    imu = HeadImu(PERFECT, dt, G)
    frame = Rotation.from_euler("y", math.radians(10.0)).as_matrix()
    for _ in range(3):
        r = imu.sample([0.2, 0.0, -0.01], frame)
    assert np.allclose(r.accel, frame.T @ [0.0, 0.0, G], atol=1e-9)
    assert r.accel[0] == pytest.approx(-G * math.sin(math.radians(10.0)))


@pytest.mark.unit
def test_a_perfect_imu_reads_the_heads_acceleration() -> None:
    """Position x = a t^2 / 2 along the head's axis: the accelerometer reads a + gravity's share."""
    dt, a = 0.01, 0.5
    imu = HeadImu(PERFECT, dt, G)
    for k in range(4):
        r = imu.sample([0.5 * a * (k * dt) ** 2, 0.0, 0.0], np.eye(3))
    assert np.allclose(r.accel, [a, 0.0, G], atol=1e-9)


@pytest.mark.unit
def test_the_same_seed_gives_the_same_readings() -> None:
    def run(params: object) -> np.ndarray:
        imu = HeadImu(params, 0.01, G)
        return np.array([imu.sample([0.0, 0.0, 0.0], np.eye(3)).gyro for _ in range(50)])

    first, again = run(PLANT.imu), run(PLANT.imu)
    other = run(with_overrides(PLANT, imu__seed=PLANT.imu.seed + 1).imu)
    assert np.array_equal(first, again)
    assert not np.allclose(first, other)


@pytest.mark.unit
def test_the_gyro_errors_have_the_plant_files_statistics() -> None:
    """At rest: the gyro's sample spread is the white noise's density / sqrt(dt) (4000 samples x 3 axes:
    the sample std within 5 %), its mean the turn-on bias (within 4 standard errors); over 40 seeds the
    turn-on bias has the file's 1 sigma within 25 %."""
    dt = 0.01
    params = with_overrides(PLANT, imu__gyro_bias_random_walk=0.0).imu
    imu = HeadImu(params, dt, G)
    bias = imu.errors.gyro_bias.copy()
    gyro = np.array([imu.sample([0.0, 0.0, 0.0], np.eye(3)).gyro for _ in range(4000)])
    sigma = params.gyro_noise_density / math.sqrt(dt)
    assert np.std(gyro - bias, axis=0) == pytest.approx([sigma] * 3, rel=0.05)
    assert np.all(np.abs(gyro.mean(axis=0) - bias) < 4 * sigma / math.sqrt(4000))
    biases = np.array(
        [HeadImu(with_overrides(PLANT, imu__seed=s).imu, dt, G).errors.gyro_bias for s in range(40)]
    )
    assert np.std(biases) == pytest.approx(params.gyro_initial_bias, rel=0.25)


@pytest.mark.unit
def test_the_worlds_head_pose_is_the_ehm_and_the_bits_tip() -> None:
    """At tick 0 the head stands level on the tunnel's axis (its sag well under a degree) and the bit's
    tip touches the face (no face gap)."""
    from bore_description.params import load_robot_params
    from bore_sim.world import BoreWorld

    world = BoreWorld(load_robot_params(), PLANT, initial_pad_force=250.0)
    try:
        position, frame, tip = world.head_pose()
        assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-9)
        assert frame[0, 0] > math.cos(math.radians(1.0))
        assert tip[0] > position[0]
        assert tip[0] == pytest.approx(world.face_position, abs=1e-3)
        assert abs(tip[1]) < 1e-3 and abs(tip[2]) < 1e-3
    finally:
        world.close()


@pytest.mark.unit
def test_the_simulator_publishes_the_reading_as_sensor_msgs_imu() -> None:
    """The simulator's /ehm/imu (bore_sim.imu_publisher): frame ehm_link, the reading of the tick with
    its stamp, the white noise's variance per sample on the diagonals, no orientation (REP 145's -1);
    every sample_every-th tick only; after a reset the same seed gives the same readings again."""
    from bore_description.params import load_robot_params
    from bore_sim.imu_publisher import IMU_TOPIC, ImuPublisher
    from bore_sim.world import BoreWorld

    class FakeNode:
        def __init__(self) -> None:
            self.sent: list = []
            self.topics: list[str] = []

        def create_publisher(self, _type: object, topic: str, _qos: object, **_kw: object) -> FakeNode:
            self.topics.append(topic)
            return self

        def publish(self, msg: object) -> None:
            from copy import deepcopy

            self.sent.append(deepcopy(msg))

    node = FakeNode()
    world = BoreWorld(load_robot_params(), with_overrides(PLANT, imu__rate=50.0), initial_pad_force=250.0)
    try:
        imu = ImuPublisher(node, world, 100.0)
        assert node.topics == [IMU_TOPIC] and imu.every == 2
        for tick in range(4):
            imu.publish(tick, 0, tick * 10_000_000)
        assert len(node.sent) == 2 and node.sent[1].header.stamp.nanosec == 20_000_000
        msg = node.sent[0]
        assert msg.header.frame_id == "ehm_link" and msg.orientation_covariance[0] == -1.0
        dt = 0.02
        assert msg.angular_velocity_covariance[0] == pytest.approx(PLANT.imu.gyro_noise_density**2 / dt)
        assert msg.linear_acceleration_covariance[8] == pytest.approx(PLANT.imu.accel_noise_density**2 / dt)
        first = [(m.angular_velocity.x, m.linear_acceleration.z) for m in node.sent]
        imu.reset()
        node.sent.clear()
        for tick in range(4):
            imu.publish(tick, 0, tick * 10_000_000)
        assert [(m.angular_velocity.x, m.linear_acceleration.z) for m in node.sent] == first
    finally:
        world.close()

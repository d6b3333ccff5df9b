"""The estimator core (bore_control.estimator) and the IMU's error model (bore_common.imu_noise)
against hand-made gyro and encoder sequences: exact paths from a perfect IMU, the error growth of a
gyro bias, and the covariance against seeded Monte Carlo runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bore_common.imu_noise import (
    DEFAULT_IMU_NOISE,
    NO_IMU_NOISE,
    ImuErrorSource,
    ImuNoise,
    imu_measurements,
    imu_noise_from_dict,
)
from bore_control.estimator import DeadReckoning, EstimatorNoise, anchor_holds, head_advance
from bore_description.params import ParameterError
from scipy.spatial.transform import Rotation

pytestmark = pytest.mark.unit

PERFECT = EstimatorNoise(NO_IMU_NOISE, 0.0)


def test_a_straight_advance_with_a_perfect_imu_gives_the_exact_path() -> None:
    frame = Rotation.from_euler("ZY", [math.radians(20), math.radians(-5)]).as_matrix()
    est = DeadReckoning(PERFECT, position=(0.1, 0.2, 0.3), frame=frame)
    for _ in range(1000):
        est.propagate([0.0, 0.0, 0.0], 0.01)
        est.advance(0.001)
    expected = np.array([0.1, 0.2, 0.3]) + 1.0 * frame[:, 0]
    np.testing.assert_allclose(est.position, expected, atol=1e-12)
    np.testing.assert_allclose(est.frame, frame, atol=1e-12)
    np.testing.assert_allclose(est.covariance, 0.0, atol=1e-30)  # nothing uncertain, nothing grows
    assert est.distance == pytest.approx(1.0)


@pytest.mark.parametrize("axis", [2, 1])
def test_a_constant_turn_rate_gives_the_arc(axis: int) -> None:
    """Yaw rate w (about z) or pitch rate (about y) at advance speed v: a circle of radius v / w."""
    rate, speed, dt, steps = 0.01, 0.002, 0.05, 10000  # 500 s, 1 m, 5 rad / ... radius 0.2 m, 5 rad
    est = DeadReckoning(PERFECT)
    omega = np.zeros(3)
    omega[axis] = rate
    for _ in range(steps):
        est.propagate(omega, dt)
        est.advance(speed * dt)
    radius, angle = speed / rate, rate * dt * steps
    side = np.array([0.0, 1.0, 0.0]) if axis == 2 else np.array([0.0, 0.0, -1.0])  # +pitch dives (REP 103)
    expected = radius * math.sin(angle) * np.array([1.0, 0, 0]) + radius * (1 - math.cos(angle)) * side
    # the chord of each step is taken along the heading at its end: an error of order radius * (w dt)
    np.testing.assert_allclose(est.position, expected, atol=radius * rate * dt * 2)
    np.testing.assert_allclose(
        est.frame[:, 0], math.cos(angle) * np.array([1.0, 0, 0]) + math.sin(angle) * side, atol=1e-9
    )


def test_a_constant_gyro_bias_gives_a_linear_heading_and_a_quadratic_position_error() -> None:
    """The true head goes straight along x; its gyro reads a constant bias b about z. The estimate
    turns at b: heading error b t, lateral error v b t^2 / 2 (to first order in b t)."""
    bias, speed, dt = 1e-4, 0.001, 0.1
    est = DeadReckoning(PERFECT)
    errors = {}
    for k in range(1, 4001):
        est.propagate([0.0, 0.0, bias], dt)
        est.advance(speed * dt)
        if k in (1000, 2000, 4000):
            t = k * dt
            heading = math.atan2(est.frame[1, 0], est.frame[0, 0])
            errors[t] = (heading, est.position[1])
            assert heading == pytest.approx(bias * t, rel=1e-9)
            assert est.position[1] == pytest.approx(speed * bias * t**2 / 2, rel=1e-2)
    (h1, y1), (h2, y2), (h4, y4) = errors[100.0], errors[200.0], errors[400.0]
    assert h2 / h1 == pytest.approx(2.0, rel=1e-6) and h4 / h1 == pytest.approx(4.0, rel=1e-6)
    assert y2 / y1 == pytest.approx(4.0, rel=1e-2) and y4 / y1 == pytest.approx(16.0, rel=1e-2)


def _monte_carlo(
    noise: ImuNoise, advance_density: float, runs: int, steps: int, dt: float, speed: float, seed: int
) -> tuple[np.ndarray, np.ndarray, list[DeadReckoning]]:
    """Errors (true minus estimate) of heading about z and position along y at the end of each run of a
    true straight advance along x, and the estimators (their covariances are all the same)."""
    heading_err, lateral_err, estimators = np.empty(runs), np.empty(runs), []
    for run in range(runs):
        imu = ImuErrorSource(noise, dt, seed=seed + run)
        enc = np.random.default_rng(10_000 + seed + run)
        est = DeadReckoning(EstimatorNoise(noise, advance_density))
        for _ in range(steps):
            gyro, _ = imu.measure(np.zeros(3), np.zeros(3))
            est.propagate(gyro, dt)
            est.advance(speed * dt + enc.normal(0.0, advance_density * math.sqrt(speed * dt)))
        # true frame = identity, true = Exp(dtheta) est  ->  dtheta = -rotvec(est)
        heading_err[run] = -Rotation.from_matrix(est.frame).as_rotvec()[2]
        lateral_err[run] = 0.0 - est.position[1]
        estimators.append(est)
    return heading_err, lateral_err, estimators


@pytest.mark.mission  # a seeded Monte Carlo of seconds: not a unit test's second
def test_a_random_constant_bias_stays_inside_two_sigma_and_grows_as_the_model_says() -> None:
    """200 runs, each with its own turn-on bias (sigma 1e-3 rad/s) and nothing else: the covariance's
    heading sigma is sigma_b t (linear), its lateral sigma sigma_b v t^2 / 2 (quadratic); ~95 % of the
    runs' errors lie within 2 sigma."""
    sigma_b, speed, dt, steps = 1e-3, 0.002, 0.2, 250
    noise = ImuNoise(0.0, 0.0, sigma_b, 0.0, 0.0)
    heading, lateral, ests = _monte_carlo(noise, 0.0, runs=200, steps=steps, dt=dt, speed=speed, seed=1)
    t = steps * dt
    p = ests[0].pose_covariance()
    assert math.sqrt(p[5, 5]) == pytest.approx(sigma_b * t, rel=1e-3)  # the estimated frame tilts a little
    assert math.sqrt(p[1, 1]) == pytest.approx(sigma_b * speed * t**2 / 2, rel=2e-2)
    inside_h = np.mean(np.abs(heading) <= 2 * math.sqrt(p[5, 5]))
    inside_y = np.mean(np.abs(lateral) <= 2 * math.sqrt(p[1, 1]))
    assert 0.91 <= inside_h <= 0.99 and 0.91 <= inside_y <= 0.99, (inside_h, inside_y)
    # the spread, not only the bound: sample variance within the chi-square band of 200 runs (+-25 %)
    assert np.var(heading) / p[5, 5] == pytest.approx(1.0, abs=0.25)
    assert np.var(lateral) / p[1, 1] == pytest.approx(1.0, abs=0.25)


@pytest.mark.mission  # a seeded Monte Carlo of seconds: not a unit test's second
def test_the_covariance_matches_the_spread_with_white_noise_bias_walk_and_encoder_noise() -> None:
    """The same with every error source on, each strong enough to count."""
    noise = ImuNoise(
        gyro_noise_density=2e-3,
        gyro_bias_random_walk=2e-4,
        gyro_initial_bias=3e-4,
        accel_noise_density=0.0,
        accel_bias_random_walk=0.0,
    )
    speed, dt, steps = 0.002, 0.2, 250
    heading, lateral, ests = _monte_carlo(noise, 2e-3, runs=200, steps=steps, dt=dt, speed=speed, seed=500)
    p = ests[0].pose_covariance()
    for err, var in ((heading, p[5, 5]), (lateral, p[1, 1])):
        inside = np.mean(np.abs(err) <= 2 * math.sqrt(var))
        assert 0.91 <= inside <= 0.99, inside
        assert np.var(err) / var == pytest.approx(1.0, abs=0.25)
    # along the axis only the encoder's noise counts
    assert p[0, 0] == pytest.approx(2e-3**2 * speed * dt * steps, rel=1e-2)  # plus a little of the heading


def test_the_pose_covariance_is_in_ros_order() -> None:
    est = DeadReckoning(PERFECT, position_sigma=0.01, attitude_sigma=0.002)
    cov = est.pose_covariance()
    np.testing.assert_allclose(np.diag(cov), [1e-4] * 3 + [4e-6] * 3)
    est.advance(1.0)  # heading uncertainty turns into lateral position uncertainty
    cov = est.pose_covariance()
    assert cov[1, 1] == pytest.approx(1e-4 + 4e-6) and cov[1, 5] == pytest.approx(4e-6)
    assert cov[0, 0] == pytest.approx(1e-4)


def test_head_advance_counts_what_the_held_anchor_lets_move_the_head() -> None:
    assert head_advance("dpm", 0.002, fam_holds=True, bam_holds=False) == 0.002  # drilling
    assert head_advance("dpm", 0.002, fam_holds=True, bam_holds=True) == 0.002
    assert head_advance("bpm", 0.002, fam_holds=True, bam_holds=False) == 0.0  # the BAM follows
    assert head_advance("bpm", 0.002, fam_holds=False, bam_holds=True) == 0.002  # the front is pushed
    assert head_advance("dpm", -0.002, fam_holds=False, bam_holds=True) == -0.002
    assert head_advance("bpm", 0.002, fam_holds=False, bam_holds=False) == 0.0
    with pytest.raises(ValueError, match="module = 'fam': unknown"):
        head_advance("fam", 0.1, True, True)
    assert anchor_holds([250.0, 200.0], 200.0) and not anchor_holds([250.0, 199.9], 200.0)


@pytest.mark.mission  # a seeded Monte Carlo of seconds: not a unit test's second
def test_the_imu_noise_is_reproducible_and_has_its_densities() -> None:
    noise = ImuNoise(0.01, 1e-3, 0.05, 0.02, 1e-3)
    rates, accels = np.zeros((20000, 3)), np.tile([0.0, 0.0, 9.81], (20000, 1))
    a = imu_measurements(rates, accels, 0.01, noise, seed=7)
    b = imu_measurements(rates, accels, 0.01, noise, seed=7)
    c = imu_measurements(rates, accels, 0.01, noise, seed=8)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    gyro, accel, bias = a
    white = gyro - bias
    assert np.std(white) == pytest.approx(0.01 / math.sqrt(0.01), rel=0.02)  # density / sqrt(dt)
    steps = np.diff(bias, axis=0)
    assert np.std(steps) == pytest.approx(1e-3 * math.sqrt(0.01), rel=0.02)  # walk * sqrt(dt)
    assert np.std(accel[:, 2] - 9.81) == pytest.approx(
        0.02 / math.sqrt(0.01), rel=0.05
    )  # white noise dominates
    quiet = imu_measurements(rates, accels, 0.01, NO_IMU_NOISE, seed=7)
    np.testing.assert_array_equal(quiet[0], rates)
    np.testing.assert_array_equal(quiet[1], accels)


def test_the_imu_noise_values_are_checked() -> None:
    good = {
        "gyro_noise_density": 1e-4,
        "gyro_bias_random_walk": 1e-6,
        "gyro_initial_bias": 1e-5,
        "accel_noise_density": 1e-3,
        "accel_bias_random_walk": 1e-5,
    }
    assert imu_noise_from_dict(good).gyro_noise_density == 1e-4
    with pytest.raises(ParameterError, match=r"gyro_noise_density = -1: .*\[0, 1\]"):
        imu_noise_from_dict({**good, "gyro_noise_density": -1})
    with pytest.raises(ParameterError, match="gyro_drift: unknown key"):
        imu_noise_from_dict({**good, "gyro_drift": 1.0})
    with pytest.raises(ParameterError, match="accel_noise_density: missing"):
        imu_noise_from_dict({k: v for k, v in good.items() if k != "accel_noise_density"})
    with pytest.raises(ValueError, match="advance_noise_density = -0.1: out of range"):
        EstimatorNoise(DEFAULT_IMU_NOISE, -0.1)
    with pytest.raises(ValueError, match="dt = 0"):
        ImuErrorSource(DEFAULT_IMU_NOISE, 0, seed=1)
    assert DEFAULT_IMU_NOISE.gyro_noise_density == pytest.approx(math.radians(0.014))


def test_drift_along_a_straight_follows_the_closed_forms() -> None:
    """A bias alone: lateral sigma = sigma_b v t^2 / 2 (to first order), heading sigma = sigma_b t;
    white noise alone: heading sigma = N sqrt(t), lateral sigma = N v t^(3/2) / sqrt(3)."""
    from bore_control.estimator import drift_along_straight

    v = 1e-4
    s, lateral, heading = drift_along_straight(
        EstimatorNoise(ImuNoise(0.0, 0.0, 1e-5, 0.0, 0.0), 0.0), v, 0.5
    )
    t = s[-1] / v
    assert heading[-1] == pytest.approx(1e-5 * t, rel=1e-9)
    assert lateral[-1] == pytest.approx(1e-5 * v * t**2 / 2, rel=1e-3)
    s, lateral, heading = drift_along_straight(
        EstimatorNoise(ImuNoise(1e-4, 0.0, 0.0, 0.0, 0.0), 0.0), v, 0.5
    )
    t = s[-1] / v
    assert heading[-1] == pytest.approx(1e-4 * math.sqrt(t), rel=1e-9)
    assert lateral[-1] == pytest.approx(1e-4 * v * t**1.5 / math.sqrt(3), rel=1e-3)
    with pytest.raises(ValueError, match="each must be > 0"):
        drift_along_straight(PERFECT, 0.0, 1.0)


def test_gravity_corrects_the_tilt_and_learns_the_tilt_bias_never_the_heading() -> None:
    """A level straight bore; the gyro has a constant bias about y (pitch) and about z (yaw). Without
    the accelerometer both angles drift as b t; with the gravity update the pitch stays within its
    2 sigma (which stays bounded), the y bias is learned, and the yaw drifts as before."""
    from bore_control.estimator import GRAVITY

    bias = np.array([0.0, 2e-4, 2e-4])
    noise = ImuNoise(1e-4, 0.0, 5e-4, 1e-3, 0.0)
    imu = ImuErrorSource(noise, 0.1, seed=3)
    imu.gyro_bias = bias.copy()  # the true bias, fixed by hand
    plain = DeadReckoning(EstimatorNoise(noise, 0.0))
    aided = DeadReckoning(EstimatorNoise(noise, 0.0))
    nis = []
    for _ in range(3000):  # 300 s at 10 Hz
        gyro, accel = imu.measure(np.zeros(3), [0.0, 0.0, GRAVITY])
        for est in (plain, aided):
            est.propagate(gyro, 0.1)
            est.advance(1e-4)
        nis.append(aided.correct_with_gravity(accel, 1e-3 / math.sqrt(0.1)))
    pitch = lambda e: -Rotation.from_matrix(e.frame).as_rotvec()[1]  # noqa: E731 (true minus estimate)
    yaw = lambda e: -Rotation.from_matrix(e.frame).as_rotvec()[2]  # noqa: E731
    assert abs(pitch(plain)) == pytest.approx(2e-4 * 300, rel=0.05)
    cov = aided.pose_covariance()
    assert abs(pitch(aided)) < 2 * math.sqrt(cov[4, 4]) < 1e-3
    assert aided.gyro_bias[1] == pytest.approx(2e-4, rel=0.05)
    # the heading is not observed (the same drift, but for the plain run's 3.4 deg pitch error coupling in)
    assert yaw(aided) == pytest.approx(yaw(plain), rel=0.03)
    assert math.sqrt(cov[5, 5]) > 0.9 * 5e-4 * 300
    assert np.mean(nis) == pytest.approx(3.0, rel=0.15)  # consistent: chi-square with 3 dof
    with pytest.raises(ValueError, match="sigma = 0"):
        aided.correct_with_gravity([0.0, 0.0, GRAVITY], 0)


@pytest.mark.unit
def test_a_head_turning_about_its_plate_swings_the_tip_and_the_screws_push_along_the_fam() -> None:
    """The estimated tip, ``pivot_lever`` ahead of the DPM's plate: a pure yaw of a rad about the plate
    moves it by lever (cos a - 1, sin a); an advance along a direction in the head's frame moves it so;
    the sensor feed pushes a tilted head along the FAM's axis (the plate's tilt undone)."""
    from bore_control.estimator import SensorFeed

    lever, a = 0.25, math.radians(2.0)
    est = DeadReckoning(PERFECT, pivot_lever=lever)
    for _ in range(100):
        est.propagate([0.0, 0.0, a], 0.01)  # 1 s at a rad/s
    assert est.position == pytest.approx([lever * (math.cos(a) - 1.0), lever * math.sin(a), 0.0], abs=1e-12)
    turned = DeadReckoning(PERFECT, frame=Rotation.from_euler("z", a).as_matrix())
    turned.advance(0.01, [math.cos(a), -math.sin(a), 0.0])  # the FAM's axis seen from the turned head
    assert turned.position == pytest.approx([0.01, 0.0, 0.0], abs=1e-12)
    feed = SensorFeed(DeadReckoning(PERFECT, frame=Rotation.from_euler("z", a).as_matrix()), 200.0)
    feed.anchor("fam", [250.0, 250.0])
    feed.anchor("bam", [250.0, 250.0])
    feed.propulsion("dpm", 0.0, (0.0, a))
    feed.propulsion("dpm", 0.01, (0.0, a))
    assert feed.estimator.position == pytest.approx([0.01, 0.0, 0.0], abs=1e-12)
    assert feed.propulsion("dpm", 0.02, (math.nan, 0.0)) == "/dpm/state"

"""Dead reckoning of the drill head's pose along the bore from what the robot carries: the head's gyro
and the propulsion modules' screw encoders, with an error-state covariance. Reset-free: nothing
outside the robot ever corrects it, so its covariance only grows.

A pure core (numpy, scipy; no rclpy) in bore_control because the estimate is the controller's: the
steering law reads it; :mod:`bore_control.estimator_node` only feeds it messages.

Model (docs/steering.md has the derivation). Nominal state: the head's frame R (columns x = the head's
axis, y, z in the tunnel frame), its position p, the gyro bias estimate b (held at its start value;
only the gravity update below changes it). Per gyro sample w over dt and per advance d of the head
along its axis:

    R <- R Exp((w - b) dt)                 p <- p + d R e_x

Error state x = [dtheta, dp, db] (9): true R = Exp(dtheta) R (dtheta in the tunnel frame, as ROS's
pose covariance has it), true p = p + dp, true bias = b + db. Propagated as P <- F P F^T + Q:

    gyro sample:  dtheta <- dtheta - R dt db - R dt n_g,   db <- db + m
                  Q_theta = Ng^2 dt I,   Q_b = Nb^2 dt I          (Ng, Nb: the densities of ImuNoise)
    advance d:    dp <- dp - d [t]x dtheta + t n_d,  t = R e_x
                  Q_p = Nd^2 |d| t t^T                              (Nd: the advance's density, m/sqrt(m))

So a bias error gives a heading error growing as sigma_b t and a position error across the bore as
sigma_b v t^2 / 2 at advance rate v; the white noise a heading random walk sigma = Ng sqrt(t).
Optionally (:meth:`DeadReckoning.correct_with_gravity`) the accelerometer, read as gravity, corrects
the tilt and the gyro's x, y bias by an EKF update; the heading stays dead reckoning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from bore_common.imu_noise import ImuNoise
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

#: m/s^2, standard gravity
GRAVITY = 9.80665
#: error-state blocks
THETA, POS, BIAS = slice(0, 3), slice(3, 6), slice(6, 9)


def _exp(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: the rotation matrix of a rotation vector (faster than scipy per sample)."""
    angle = math.sqrt(float(rotvec @ rotvec))
    k = _skew(rotvec)
    if angle < 1e-8:
        return np.eye(3) + k + 0.5 * k @ k
    return np.eye(3) + math.sin(angle) / angle * k + (1.0 - math.cos(angle)) / angle**2 * k @ k


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class EstimatorNoise:
    """What the estimator assumes: the IMU's densities and the advance's (m/sqrt(m): the variance of
    the encoders' advance grows as advance_noise_density^2 per metre advanced)."""

    imu: ImuNoise
    advance_noise_density: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.advance_noise_density) and self.advance_noise_density >= 0):
            raise ValueError(
                f"advance_noise_density = {self.advance_noise_density!r}: out of range, valid range [0, inf)"
            )


class DeadReckoning:
    """The head's pose from gyro samples and encoder advances, with its error covariance (9 x 9)."""

    def __init__(
        self,
        noise: EstimatorNoise,
        position: ArrayLike = (0.0, 0.0, 0.0),
        frame: ArrayLike | None = None,
        position_sigma: float = 0.0,
        attitude_sigma: float = 0.0,
        gyro_bias: ArrayLike = (0.0, 0.0, 0.0),
        pivot_lever: float = 0.0,
    ) -> None:
        """``pivot_lever`` (m): the estimated point (the bit's tip) lies this far ahead of the point the
        head turns about (the DPM's front plate) on the head's axis, so a turn of the head moves it
        sideways by the rotation of that lever (0: the point turns in place)."""
        self.noise = noise
        self.pivot_lever = float(pivot_lever)
        self.position = np.array(position, dtype=float)
        self.frame = np.eye(3) if frame is None else np.array(frame, dtype=float)
        self.gyro_bias = np.array(gyro_bias, dtype=float)
        self.covariance = np.diag(
            [attitude_sigma**2] * 3 + [position_sigma**2] * 3 + [noise.imu.gyro_initial_bias**2] * 3
        )
        #: metres advanced in all, seconds of gyro integrated in all
        self.distance = 0.0
        self.elapsed = 0.0

    def propagate(self, gyro: ArrayLike, dt: float) -> None:
        """One gyro sample (rad/s, head frame) held over dt seconds."""
        if not dt > 0:
            raise ValueError(f"dt = {dt!r}: out of range, valid range (0, inf)")
        rate = np.asarray(gyro, dtype=float) - self.gyro_bias
        before = self.frame[:, 0].copy()
        self.frame = self.frame @ _exp(rate * dt)
        # P <- F P F^T + Q with F = I + G, G nonzero only in block (theta, bias): F P (rows), then
        # (F P) F^T (columns), in place; the columns step reads the rows already updated, as it must
        g = -self.frame * dt
        p = self.covariance
        p[THETA, :] += g @ p[BIAS, :]
        p[:, THETA] += p[:, BIAS] @ g.T
        n = self.noise.imu
        p[THETA, THETA] += np.eye(3) * n.gyro_noise_density**2 * dt
        p[BIAS, BIAS] += np.eye(3) * n.gyro_bias_random_walk**2 * dt
        self.elapsed += dt
        if self.pivot_lever:
            self._move(self.pivot_lever * (self.frame[:, 0] - before))

    def advance(self, distance: float, direction: ArrayLike | None = None) -> None:
        """The head moved ``distance`` m along ``direction`` (a unit vector in the head's frame; None:
        its own axis; negative distance: back)."""
        tangent = self.frame[:, 0] if direction is None else self.frame @ np.asarray(direction, dtype=float)
        self._move(distance * tangent)
        p = self.covariance
        p[POS, POS] += np.outer(tangent, tangent) * self.noise.advance_noise_density**2 * abs(distance)
        self.distance += abs(distance)

    def _move(self, delta: np.ndarray) -> None:
        """The point moved by ``delta`` (tunnel frame, fixed in the head's frame):
        dp <- dp - [delta]x dtheta."""
        self.position = self.position + delta
        g = -_skew(delta)
        p = self.covariance
        p[POS, :] += g @ p[THETA, :]
        p[:, POS] += p[:, THETA] @ g.T

    def correct_with_gravity(self, specific_force: ArrayLike, sigma: float) -> float:
        """An EKF update from the accelerometer read as gravity alone (the head's own accelerations are
        tiny at a fraction of a mm/s; ``sigma``, m/s^2 per axis, covers the sensor's noise and the
        vibration). It observes the tilt (rotation about the tunnel's x and y) and, through their
        correlation, the gyro's x and y bias; never the heading. Returns the innovation's normalised
        square (chi-square with 3 degrees of freedom when the model holds).

        f = R^T g_up, g_up = (0, 0, GRAVITY); true f = (Exp(dtheta) R)^T g_up = f + R^T [g_up]x dtheta,
        so H = [R^T [g_up]x, 0, 0]; the Joseph form keeps P symmetric and positive.
        """
        if not (math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma = {sigma!r}: out of range, valid range (0, inf)")
        g_up = np.array([0.0, 0.0, GRAVITY])
        innovation = np.asarray(specific_force, dtype=float) - self.frame.T @ g_up
        h = np.zeros((3, 9))
        h[:, THETA] = self.frame.T @ _skew(g_up)
        p = self.covariance
        s = h @ p @ h.T + np.eye(3) * sigma**2
        gain = np.linalg.solve(s, h @ p).T  # P H^T S^-1 (S and P symmetric)
        dx = gain @ innovation
        ikh = np.eye(9) - gain @ h
        self.covariance = ikh @ p @ ikh.T + gain @ gain.T * sigma**2
        self.frame = _exp(dx[THETA]) @ self.frame  # true = Exp(dtheta) estimate
        self.position = self.position + dx[POS]
        self.gyro_bias = self.gyro_bias + dx[BIAS]
        return float(innovation @ np.linalg.solve(s, innovation))

    @property
    def quaternion(self) -> np.ndarray:
        """The head's orientation, ``x, y, z, w``."""
        return Rotation.from_matrix(self.frame).as_quat()

    def pose_covariance(self) -> np.ndarray:
        """6 x 6 in ROS's PoseWithCovariance order: x, y, z, then rotation about the tunnel's X, Y, Z."""
        order = [3, 4, 5, 0, 1, 2]
        return self.covariance[np.ix_(order, order)]


def anchor_holds(normal_forces: ArrayLike, holding_force: float) -> bool:
    """An anchor holds when both its pads press the wall with at least ``holding_force`` N."""
    return bool(np.all(np.asarray(normal_forces, dtype=float) >= holding_force))


def head_advance(module: str, elongation_change: float, fam_holds: bool, bam_holds: bool) -> float:
    """How far the head moves along its axis when a propulsion module's screws change its length by
    ``elongation_change`` m, given which anchors hold.

    The head is the FAM plus the DPM in front of it; the FAM is the BAM plus the BPM. A held anchor is
    fixed to the wall: with the FAM held, only the DPM moves the head (a BPM change moves the BAM);
    with only the BAM held, both do; with neither, the robot floats and no advance can be counted
    (the gait never lets that happen).
    """
    if module == "dpm":
        return elongation_change if (fam_holds or bam_holds) else 0.0
    if module == "bpm":
        return elongation_change if (bam_holds and not fam_holds) else 0.0
    raise ValueError(f"module = {module!r}: unknown, valid values dpm, bpm")


class SensorFeed:
    """The estimator fed as the robot's sensors report, one reading at a time: the anchors' pad forces
    (which anchor holds), the PMs' elongations (the head's advance, :func:`head_advance` of each
    change) and the IMU's samples (the gyro integrated by the trapezoid between stamps; with
    ``specific_force_sigma`` the accelerometer corrects the tilt). The one feed of the estimator node
    and of the in-process mission, so both estimate alike. Each call returns "" or why it dropped
    the reading (not finite, a stamp not after the last)."""

    def __init__(
        self, estimator: DeadReckoning, holding_force: float, specific_force_sigma: float | None = None
    ) -> None:
        self.estimator = estimator
        self.holding_force = float(holding_force)
        self.specific_force_sigma = specific_force_sigma
        self.holds = {"fam": False, "bam": False}
        self.elongation: dict[str, float] = {}
        self.last_imu: tuple[float, np.ndarray] | None = None
        #: the FAM's axis in the head's frame (the direction the screws push the head)
        self.direction = np.array([1.0, 0.0, 0.0])

    def anchor(self, module: str, normal_forces: ArrayLike) -> str:
        forces = np.asarray(normal_forces, dtype=float)
        if module not in self.holds or not np.all(np.isfinite(forces)):
            return f"/{module}/state"
        self.holds[module] = anchor_holds(forces, self.holding_force)
        return ""

    def propulsion(self, module: str, position: float, plate_tilt: tuple[float, float] = (0.0, 0.0)) -> str:
        """A PM's elongation (m) and, for the DPM, its front plate's tilt (pitch, yaw rad, against its
        rear plate: the head's turn against the FAM). The screws push the head along the FAM's axis,
        which a tilted head sees turned by the tilt's inverse; a BPM change is taken along it too
        (the BPM's own tilt is a few degrees at most: its part across is second order)."""
        if module not in ("dpm", "bpm") or not (
            math.isfinite(position) and all(map(math.isfinite, plate_tilt))
        ):
            return f"/{module}/state"
        if module == "dpm":
            self.direction = (
                Rotation.from_rotvec([0.0, plate_tilt[0], plate_tilt[1]]).inv().apply([1.0, 0.0, 0.0])
            )
        previous = self.elongation.get(module)
        self.elongation[module] = float(position)
        if previous is not None:
            step = head_advance(module, position - previous, self.holds["fam"], self.holds["bam"])
            if step:
                self.estimator.advance(step, self.direction)
        return ""

    def imu(self, stamp: float, gyro: ArrayLike, accel: ArrayLike | None = None) -> str:
        rate = np.asarray(gyro, dtype=float)
        if not np.all(np.isfinite(rate)):
            return "/ehm/imu (not finite)"
        if self.last_imu is not None:
            t_prev, rate_prev = self.last_imu
            if stamp <= t_prev:
                return f"/ehm/imu (stamp {stamp:.6f} s not after {t_prev:.6f} s)"
            self.estimator.propagate(0.5 * (rate_prev + rate), stamp - t_prev)  # trapezoid over the interval
        self.last_imu = (float(stamp), rate)
        if self.specific_force_sigma is not None and accel is not None:
            force = np.asarray(accel, dtype=float)
            if not np.all(np.isfinite(force)):
                return "/ehm/imu linear_acceleration (not finite)"
            self.estimator.correct_with_gravity(force, self.specific_force_sigma)
        return ""


def drift_along_straight(
    noise: EstimatorNoise, advance_rate: float, distance: float, dt: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The estimate's growth on a straight bore at a constant advance rate (m/s): at every dt until
    ``distance`` m, the distance bored, the 1-sigma position error across the bore (m) and the
    1-sigma heading error (rad). The covariance does not depend on the readings on a straight, so this
    is the model's answer to "how far until the estimate drifts by X"."""
    if not (advance_rate > 0 and distance > 0 and dt > 0):
        raise ValueError(
            f"advance_rate, distance, dt = {advance_rate!r}, {distance!r}, {dt!r}: each must be > 0"
        )
    est = DeadReckoning(noise)
    n = math.ceil(distance / (advance_rate * dt))
    out = np.empty((n, 3))
    for k in range(n):
        est.propagate(np.zeros(3), dt)
        est.advance(advance_rate * dt)
        cov = est.covariance
        out[k] = est.distance, math.sqrt(cov[4, 4]), math.sqrt(cov[2, 2])
    return out[:, 0], out[:, 1], out[:, 2]

"""The drill head's simulated IMU: the true rate and specific force of the head's body, read from its
pose sample by sample, with the errors of :mod:`bore_common.imu_noise` (plant.yaml ``imu:``, seeded).

A pure core (numpy; no rclpy, no PyBullet): the caller passes the EHM body's pose as stepped
(``BoreWorld.head_pose``) at each sample. What a real strapdown IMU in the EHM measures:

* the gyro, the body's rate in its own frame. Taken as the mean rate over the sample period, the
  rotation between two successive poses, ``w_k = Log(R_{k-1}^T R_k) / dt`` (a delta-angle output, as
  MEMS IMUs give after their internal filter): integrated by ``R <- R Exp(w dt)`` it gives the true
  attitude back exactly (no sampling error added to the sensor's own);
* the accelerometer, the specific force in the body frame, ``f = R^T (a - g)`` with ``g = (0, 0, -g)``
  the world's gravity (REP 145: ``linear_acceleration`` includes gravity, so a head at rest reads
  +g up) and ``a`` the second difference of the body's position over the last two periods (zero until
  three samples exist).

The errors are added by one :class:`~bore_common.imu_noise.ImuErrorSource` from the plant's seed. The
orientation is not an IMU measurement (no magnetometer works in a steel head underground, and an
attitude from the gyro is the estimator's job): the message says so by its covariance (-1, REP 145).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from bore_common.imu_noise import ImuErrorSource, ImuNoise
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

if TYPE_CHECKING:
    from bore_sim.plant import ImuParams


def imu_noise(params: ImuParams) -> ImuNoise:
    """The error densities of plant.yaml's ``imu:`` section as an :class:`ImuNoise`."""
    return ImuNoise(**{f.name: float(getattr(params, f.name)) for f in fields(ImuNoise)})


def sample_every(params: ImuParams, control_rate: float) -> int:
    """Control ticks per IMU sample; ValueError unless the control rate is a whole multiple of the
    IMU's rate (the world steps whole ticks)."""
    ratio = control_rate / params.rate
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise ValueError(
            f"imu.rate = {params.rate!r} Hz: the control rate {control_rate:g} Hz must be a whole multiple "
            f"of it (valid: {control_rate:g} / n Hz, n = 1, 2, ...)"
        )
    return int(n)


@dataclass(frozen=True)
class ImuReading:
    """One sample: the gyro (rad/s) and the accelerometer (m/s^2), in the head's body frame."""

    gyro: np.ndarray
    accel: np.ndarray


class HeadImu:
    """The head's IMU: :meth:`sample` with the body's pose at each sample period ``dt``."""

    def __init__(self, params: ImuParams, dt: float, gravity: float) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}: out of range, valid range (0, inf) s")
        self.dt = float(dt)
        self.gravity = np.array([0.0, 0.0, -float(gravity)])
        self.errors = ImuErrorSource(imu_noise(params), dt, params.seed)
        self._frame: np.ndarray | None = None
        self._positions: list[np.ndarray] = []
        #: the true rate and specific force of the last sample (body frame), for tests and viewing
        self.true_rate = np.zeros(3)
        self.true_specific_force = np.zeros(3)

    def sample(self, position: ArrayLike, frame: ArrayLike) -> ImuReading:
        """The reading at a sample: ``position`` (3,) of the IMU in the tunnel frame, ``frame`` (3x3,
        columns = the body's x, y, z in the tunnel frame)."""
        r = np.asarray(frame, dtype=float)
        p = np.asarray(position, dtype=float)
        if self._frame is None:
            rate = np.zeros(3)
        else:
            rate = Rotation.from_matrix(self._frame.T @ r).as_rotvec() / self.dt
        self._frame = r
        past = self._positions  # the positions of the two samples before, oldest first
        accel = (p - 2.0 * past[1] + past[0]) / self.dt**2 if len(past) == 2 else np.zeros(3)
        self._positions = [*past[-1:], p]
        force = r.T @ (accel - self.gravity)
        self.true_rate, self.true_specific_force = rate, force
        gyro, acc = self.errors.measure(rate, force)
        return ImuReading(gyro, acc)

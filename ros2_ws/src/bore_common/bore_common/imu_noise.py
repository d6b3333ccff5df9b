"""The head IMU's error model, seeded: white noise on the gyro and the accelerometer, a gyro bias
that starts at a random offset and drifts as a random walk, an accelerometer bias random walk.

In bore_common because both sides need the same model: the simulator draws the errors it adds to
the true rates (the plant's IMU, its values for plant.yaml), the estimator propagates its covariance
with the values it assumes (its own parameters). Pure numpy, no rclpy.

Discrete model at sample period dt (the continuous densities of a datasheet):

    gyro_k  = w_k + b_k + n_k,     n_k ~ N(0, gyro_noise_density^2 / dt)
    b_{k+1} = b_k + m_k,           m_k ~ N(0, gyro_bias_random_walk^2 dt),  b_0 ~ N(0, gyro_initial_bias^2)
    accel_k = a_k + c_k + e_k,     e_k ~ N(0, accel_noise_density^2 / dt),  c likewise with its walk

per axis, independent. A white rate noise of density N integrates to an angle random walk of
variance N^2 t; a constant bias b to an angle error b t.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from bore_description.params import nonneg, validated
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class ImuNoise:
    """Per-axis error densities of the IMU in the drill head (SI units).

    The defaults are of the order of a consumer MEMS IMU (the datasheet class of Bosch's BMI088 or
    TDK's ICM-42688: gyro white noise 0.003 to 0.014 deg/s/sqrt(Hz), accelerometer 70 to 190
    ug/sqrt(Hz)); the upper end is taken, because a drill head vibrates. Provisional until a part is
    chosen: the plant's values belong in bore_sim's plant.yaml (an ``imu:`` section), the estimator's
    assumed values in its parameters (gains.yaml's ``estimator:`` section).
    """

    #: rad/s/sqrt(Hz): 0.014 deg/s/sqrt(Hz)
    gyro_noise_density: float = nonneg(1.0)
    #: rad/s/sqrt(s): the bias wanders by 1 sigma = 10 deg/h within an hour (consumer MEMS in-run
    #: bias stability is of the order of 5 to 20 deg/h), 10 deg/h / sqrt(3600 s)
    gyro_bias_random_walk: float = nonneg(1.0)
    #: rad/s, 1 sigma: the bias left after averaging the gyro at rest before the start (60 s of the
    #: white noise above leave 0.014 / sqrt(60) deg/s = 6.5 deg/h; 10 deg/h with temperature)
    gyro_initial_bias: float = nonneg(1.0)
    #: m/s^2/sqrt(Hz): 190 ug/sqrt(Hz)
    accel_noise_density: float = nonneg(10.0)
    #: m/s^2/sqrt(s)
    accel_bias_random_walk: float = nonneg(10.0)


#: the defaults stated in :class:`ImuNoise`'s fields
DEFAULT_IMU_NOISE = ImuNoise(
    gyro_noise_density=np.radians(0.014),
    gyro_bias_random_walk=np.radians(10.0 / 3600.0) / 60.0,
    gyro_initial_bias=np.radians(10.0 / 3600.0),
    accel_noise_density=190e-6 * 9.80665,
    accel_bias_random_walk=1e-5,
)

#: a perfect IMU
NO_IMU_NOISE = ImuNoise(**{f.name: 0.0 for f in fields(ImuNoise)})


def imu_noise_from_dict(data: object, source: str = "") -> ImuNoise:
    """Validate a mapping of :class:`ImuNoise`'s keys (every one, each >= 0); raises ParameterError."""
    return validated(ImuNoise, data, source)


class ImuErrorSource:
    """Draws the IMU's errors sample by sample, reproducibly (one numpy Generator from ``seed``)."""

    def __init__(self, noise: ImuNoise, dt: float, seed: int) -> None:
        if not dt > 0:
            raise ValueError(f"dt = {dt!r}: out of range, valid range (0, inf)")
        self.noise, self.dt = noise, float(dt)
        self._rng = np.random.default_rng(seed)
        self.gyro_bias = self._rng.normal(0.0, noise.gyro_initial_bias, 3)
        self.accel_bias = np.zeros(3)

    def measure(self, rate: ArrayLike, accel: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The gyro's and the accelerometer's readings of one sample (rad/s, m/s^2, head frame) of
        the true angular rate and specific force; the biases then step on."""
        n, dt, rng = self.noise, self.dt, self._rng
        gyro = (
            np.asarray(rate, dtype=float)
            + self.gyro_bias
            + rng.normal(0.0, n.gyro_noise_density / np.sqrt(dt), 3)
        )
        acc = (
            np.asarray(accel, dtype=float)
            + self.accel_bias
            + rng.normal(0.0, n.accel_noise_density / np.sqrt(dt), 3)
        )
        self.gyro_bias = self.gyro_bias + rng.normal(0.0, n.gyro_bias_random_walk * np.sqrt(dt), 3)
        self.accel_bias = self.accel_bias + rng.normal(0.0, n.accel_bias_random_walk * np.sqrt(dt), 3)
        return gyro, acc


def imu_measurements(
    rates: ArrayLike, accels: ArrayLike, dt: float, noise: ImuNoise, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Readings of a whole sequence of true rates and specific forces (N, 3) at period dt: gyro (N, 3),
    accelerometer (N, 3) and the gyro bias in each sample (N, 3). The same seed, the same readings."""
    rates, accels = (
        np.atleast_2d(np.asarray(rates, dtype=float)),
        np.atleast_2d(np.asarray(accels, dtype=float)),
    )
    source = ImuErrorSource(noise, dt, seed)
    gyro, acc, bias = np.empty_like(rates), np.empty_like(accels), np.empty_like(rates)
    for k, (w, a) in enumerate(zip(rates, accels, strict=True)):
        bias[k] = source.gyro_bias
        gyro[k], acc[k] = source.measure(w, a)
    return gyro, acc, bias

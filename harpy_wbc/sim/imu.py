"""The IMU as the thesis saw it: orientation and rates with noise and occasional large spikes, and an accelerometer.

Roll, pitch, yaw (rad) get white noise of ``angle_noise`` and, with probability ``spike_probability``
per sample, a spike of up to ``spike_magnitude``; the gyro gets white noise of ``rate_noise``; the
accelerometer's specific force (m/s^2, base frame: ``R^T (a - g)``, +9.81 up at rest) gets white noise of
``accel_noise`` from its own random stream (so the angles' and rates' noise is the same with or without it). Seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ImuNoise:
    """IMU noise model (rad, rad/s, m/s^2); all zero gives a perfect sensor.

    ``accel_noise`` is assumed (a MEMS accelerometer's 0.004 m/s^2/sqrt(Hz) over a 250 Hz band is 0.06 m/s^2);
    the thesis reports only the angles' noise and spikes.
    """

    angle_noise: float = np.radians(0.3)
    rate_noise: float = 0.02
    spike_probability: float = 0.002
    spike_magnitude: float = np.radians(15.0)
    accel_noise: float = 0.06

    @classmethod
    def perfect(cls) -> "ImuNoise":
        """A sensor without noise or spikes."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)


class ImuSensor:
    def __init__(self, noise: ImuNoise, seed: int = 0):
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        self.accel_rng = np.random.default_rng([seed, 1])

    def read(self, rpy: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.noise
        angles = rpy + self.rng.normal(scale=n.angle_noise, size=3) if n.angle_noise > 0 else rpy.copy()
        if n.spike_probability > 0 and self.rng.random() < n.spike_probability:
            angles = angles + self.rng.uniform(-n.spike_magnitude, n.spike_magnitude, size=3)
        rates = gyro + self.rng.normal(scale=n.rate_noise, size=3) if n.rate_noise > 0 else gyro.copy()
        return angles, rates

    def read_accel(self, specific_force: np.ndarray) -> np.ndarray:
        """The accelerometer's reading (m/s^2, base frame) of the true specific force."""
        n = self.noise.accel_noise
        return specific_force + self.accel_rng.normal(scale=n, size=3) if n > 0 else np.array(specific_force, float)

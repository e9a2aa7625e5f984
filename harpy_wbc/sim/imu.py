"""The IMU as the thesis saw it: orientation and rates with noise and occasional large spikes.

Roll, pitch, yaw (rad) get white noise of ``angle_noise`` and, with probability ``spike_probability``
per sample, a spike of up to ``spike_magnitude``; the gyro gets white noise of ``rate_noise``. Seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ImuNoise:
    """IMU noise model (rad, rad/s); all zero gives a perfect sensor."""

    angle_noise: float = np.radians(0.3)
    rate_noise: float = 0.02
    spike_probability: float = 0.002
    spike_magnitude: float = np.radians(15.0)


class ImuSensor:
    def __init__(self, noise: ImuNoise, seed: int = 0):
        self.noise = noise
        self.rng = np.random.default_rng(seed)

    def read(self, rpy: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.noise
        angles = rpy + self.rng.normal(scale=n.angle_noise, size=3) if n.angle_noise > 0 else rpy.copy()
        if n.spike_probability > 0 and self.rng.random() < n.spike_probability:
            angles = angles + self.rng.uniform(-n.spike_magnitude, n.spike_magnitude, size=3)
        rates = gyro + self.rng.normal(scale=n.rate_noise, size=3) if n.rate_noise > 0 else gyro.copy()
        return angles, rates

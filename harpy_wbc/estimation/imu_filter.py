r"""The thesis's IMU filter: a first-order low-pass, then an exponential moving average (thesis ch. 6).

The IMU's angles were noisy with large spikes before settling, so the robot fed the capture point law
with filtered angles.

* Low-pass (discretised RC filter, cutoff :math:`f_c`):
  :math:`y_k = y_{k-1} + a (x_k - y_{k-1})`, :math:`a = \Delta t / (\Delta t + 1 / (2 \pi f_c))`.
* Exponential moving average: :math:`z_k = \lambda y_k + (1 - \lambda) z_{k-1}`, :math:`\lambda \in (0, 1]`.

Both start at the first sample, so a constant input passes unchanged from the first step.
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.errors import ParameterError


class LowPassFilter:
    """First-order low-pass filter of a vector signal sampled every ``dt`` seconds."""

    def __init__(self, cutoff_hz: float, dt: float):
        if not cutoff_hz > 0:
            raise ParameterError(f"cutoff_hz must be > 0 Hz, got {cutoff_hz!r}")
        if not dt > 0:
            raise ParameterError(f"dt must be > 0 s, got {dt!r}")
        self.alpha = dt / (dt + 1.0 / (2.0 * math.pi * cutoff_hz))
        self.state: np.ndarray | None = None

    def reset(self) -> None:
        self.state = None

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self.state is None:
            self.state = x.copy()
        else:
            self.state = self.state + self.alpha * (x - self.state)
        return self.state.copy()


class ExponentialMovingAverage:
    """``z_k = weight * x_k + (1 - weight) * z_{k-1}``, weight in (0, 1]."""

    def __init__(self, weight: float):
        if not 0.0 < weight <= 1.0:
            raise ParameterError(f"EMA weight must be in (0, 1], got {weight!r}")
        self.weight = weight
        self.state: np.ndarray | None = None

    def reset(self) -> None:
        self.state = None

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        self.state = x.copy() if self.state is None else self.weight * x + (1.0 - self.weight) * self.state
        return self.state.copy()


class ImuFilter:
    """The thesis's chain for IMU angles or rates: low-pass, then exponential moving average.

    Args:
        dt: sample time (s); the thesis's loop ran at 500 Hz.
        cutoff_hz: low-pass cutoff (Hz).
        ema_weight: weight of the newest sample in the moving average.
    """

    def __init__(self, dt: float = 0.002, cutoff_hz: float = 20.0, ema_weight: float = 0.2):
        self.low_pass = LowPassFilter(cutoff_hz, dt)
        self.average = ExponentialMovingAverage(ema_weight)

    def reset(self) -> None:
        self.low_pass.reset()
        self.average.reset()

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(x)):
            raise ParameterError(f"IMU sample is not finite: {x.tolist()}")
        return self.average(self.low_pass(x))

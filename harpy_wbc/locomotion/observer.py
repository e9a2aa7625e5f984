r"""The walker's disturbance observer and speed integral: what the pendulum model does not explain, learnt slowly.

* :class:`DisturbanceObserver`: the residual :math:`d = \ddot c_{measured} - \ddot c_{LIP}` of each tick (heading frame,
  m/s^2), low-passed over ``time_constant``; a one-tick residual above ``impulse`` is a velocity step (a push, an
  impact), not a lasting force, and is not learnt. The MPC takes the estimate as a constant acceleration.
* :class:`SpeedIntegral`: :math:`k_i \int (v_{cmd} - v)\, dt` (m/s), added to the speed the MPC is asked for, bounded
  by ``max_bias`` and by ``fraction`` of the command plus ``floor`` (anti-windup: it may not grow past the bound).
"""

from __future__ import annotations

import math

import numpy as np

DISTURBANCE_BOUND = 3.0  # m/s^2: the estimate is clipped to this per axis


class DisturbanceObserver:
    """Low-pass estimate of the CoM acceleration the LIP does not explain (heading frame, m/s^2).

    Args:
        time_constant: the low-pass time constant (s); 0 switches the observer off.
        impulse: a one-tick residual above this (m/s^2) is an impulse, not learnt.
    """

    def __init__(self, time_constant: float, impulse: float):
        self.time_constant, self.impulse = time_constant, impulse
        self.value = np.zeros(2)
        self._previous: tuple | None = None  # (t, CoM velocity, model acceleration) of the last tick

    def reset(self) -> None:
        """Forget the estimate and the last tick (after a flight, say)."""
        self._previous = None
        self.value[:] = 0.0

    def update(self, t: float, velocity: np.ndarray, model: np.ndarray | None) -> bool:
        """Learn from the velocity change since the last tick against the model's acceleration then (None: no model
        this tick, e.g. the fans carry the weight). Returns True when the residual was an impulse."""
        previous = self._previous
        self._previous = None if model is None else (t, velocity, model)
        if previous is None or self.time_constant <= 0:
            return False
        dt = t - previous[0]
        if dt <= 0:
            return False
        residual = (velocity - previous[1]) / dt - previous[2]
        if math.hypot(*residual.tolist()) > self.impulse:  # a velocity step: the plan starts from it, no force to learn
            return True
        self.value += min(dt / self.time_constant, 1.0) * (residual - self.value)
        self.value[:] = [min(max(x, -DISTURBANCE_BOUND), DISTURBANCE_BOUND) for x in self.value.tolist()]
        return False


class SpeedIntegral:
    """The speed bias (m/s) that integrates out the walk's own speed offset, with anti-windup.

    Args:
        gain: the integral gain (1/s); 0 switches it off.
        max_bias: its bound (m/s) ...
        fraction: ... and it grows no further than this share of the command ...
        floor: ... plus this (m/s).
    """

    def __init__(self, gain: float, max_bias: float, fraction: float, floor: float):
        self.gain, self.max_bias, self.fraction, self.floor = gain, max_bias, fraction, floor
        self.bias = 0.0

    def update(self, error: float, command: float, dt: float) -> float:
        """Integrate the speed ``error`` (m/s) over ``dt`` (s) at ``command`` (m/s); returns the bias."""
        bound = min(self.max_bias, self.floor + self.fraction * abs(command))
        bias = self.bias + self.gain * error * dt
        if abs(bias) > bound and abs(bias) > abs(self.bias):  # may not grow past the bound
            bias = math.copysign(max(bound, abs(self.bias)), bias)
        self.bias = bias
        return bias

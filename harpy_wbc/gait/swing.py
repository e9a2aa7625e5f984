"""A swing foot trajectory that can be retargeted mid-swing (capture point steps move the foothold).

At a retarget at time ``t`` with ``T_r`` seconds of swing left, a new curve starts at the current foot
position ``p`` with a start control point that keeps the velocity ``v`` continuous (``p + v T_r / n`` for
a curve of degree ``n``), its middle point the midpoint plus the swing height scaled by the fraction of
swing left, and it ends at the new target with zero velocity:

* ``approach = 0``: the 4th-order ``[p, p + v T_r / 4, mid, end, end]``. Near the end it leans like
  ``mid - end``, about half a step forward per swing height: the foot touches down still moving along the
  ground;
* ``approach = a > 0``: the 5th-order ``[p, p + v T_r / 5, mid, end + (0, 0, a), end, end]``, which near
  the end is ``end + 10 (1 - s)^2 (0, 0, a) + O((1 - s)^3)``: the foot comes down vertically, its
  horizontal motion finished.

The acceleration may jump at a retarget.
"""

from __future__ import annotations

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.gait.bezier import BezierCurve, swing_curve


class SwingTrajectory:
    """Foot position, velocity and acceleration (world frame, m, m/s, m/s^2) over one swing."""

    def __init__(self, start, end, height: float, t_start: float, duration: float, approach: float = 0.0):
        if not duration > 0:
            raise ParameterError(f"swing duration must be > 0 s, got {duration!r}")
        if not approach >= 0:
            raise ParameterError(f"swing approach height must be >= 0 m, got {approach!r}")
        self.approach = float(approach)
        self.height = float(height)
        self.t_start = float(t_start)
        self.t_end = float(t_start + duration)
        self.duration = float(duration)
        self._segment_start = self.t_start
        self._curve = swing_curve(start, end, height, duration)
        self._velocity = self._curve.derivative()
        self._acceleration = self._velocity.derivative()

    @property
    def target(self) -> np.ndarray:
        """Where the foot lands (m)."""
        return self._curve.points[-1].copy()

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time ``t`` (clamped to the swing)."""
        tau = min(max(t, self._segment_start), self.t_end) - self._segment_start
        return self._curve.at_time(tau), self._velocity.at_time(tau), self._acceleration.at_time(tau)

    def retarget(self, t: float, end) -> None:
        """Move the landing point to ``end`` (m) from time ``t`` on, keeping position and velocity continuous."""
        end = np.asarray(end, dtype=float).reshape(3)
        if not np.all(np.isfinite(end)):
            raise ParameterError(f"swing target must be finite, got {end.tolist()}")
        remaining = self.t_end - t
        if remaining <= 1e-6:
            raise ParameterError(f"cannot retarget at t = {t} s: the swing ends at {self.t_end} s")
        p, v, _ = self.sample(t)
        fraction = remaining / self.duration
        mid = 0.5 * (p + end) + np.array([0.0, 0.0, self.height * fraction])
        if self.approach > 0.0:
            above = end + np.array([0.0, 0.0, min(self.approach, self.height * fraction)])
            self._curve = BezierCurve(np.vstack([p, p + v * remaining / 5.0, mid, above, end, end]), remaining)
        else:
            self._curve = BezierCurve(np.vstack([p, p + v * remaining / 4.0, mid, end, end]), remaining)
        self._velocity = self._curve.derivative()
        self._acceleration = self._velocity.derivative()
        self._segment_start = t

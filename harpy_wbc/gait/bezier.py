r"""Bezier curves of any order in Bernstein form, with derivatives (thesis ch. 5).

.. math:: B(s) = \sum_{i=0}^{n} \binom{n}{i} s^i (1-s)^{n-i} P_i, \qquad s \in [0, 1]

The derivative is again a Bezier curve, of order ``n - 1``, with control points
:math:`n (P_{i+1} - P_i)`. A curve spread over ``duration`` seconds is evaluated at time
``t = s * duration``; its time derivatives divide by ``duration`` per order.
"""

from __future__ import annotations

from math import comb

import numpy as np
from numpy.typing import ArrayLike

from harpy_wbc.errors import ParameterError


class BezierCurve:
    """A Bezier curve of order ``len(control_points) - 1`` over ``duration`` seconds.

    Args:
        control_points: array ``(n + 1, dim)`` (or ``(n + 1,)`` for a scalar curve).
        duration: time the curve spans (s); ``s = t / duration``.
    """

    def __init__(self, control_points: ArrayLike, duration: float = 1.0):
        points = np.asarray(control_points, dtype=float)
        if points.ndim == 1:
            points = points[:, None]
        if points.ndim != 2 or points.shape[0] < 1:
            raise ParameterError(f"control points must be an array (n + 1, dim), got shape {np.shape(control_points)}")
        if not np.all(np.isfinite(points)):
            raise ParameterError("control points must be finite")
        if not duration > 0:
            raise ParameterError(f"duration must be > 0 s, got {duration!r}")
        self._set(points, float(duration))

    def _set(self, points: np.ndarray, duration: float) -> None:
        self.points = points
        self.duration = duration
        n = points.shape[0] - 1
        self._binomials = np.array([comb(n, i) for i in range(n + 1)], dtype=float)
        self._powers = np.arange(n + 1)[None, :]
        self._co_powers = n - self._powers

    @classmethod
    def _trusted(cls, points: np.ndarray, duration: float) -> "BezierCurve":
        """A curve from points already checked (a derivative's)."""
        curve = cls.__new__(cls)
        curve._set(points, duration)
        return curve

    @property
    def order(self) -> int:
        return self.points.shape[0] - 1

    def basis(self, s) -> np.ndarray:
        """Bernstein basis :math:`B_i^n(s)`, shape ``(len(s), n + 1)``."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)[:, None]
        return self._binomials * s ** self._powers * (1.0 - s) ** self._co_powers

    def evaluate(self, s) -> np.ndarray:
        """Curve at normalised parameter ``s`` in [0, 1] (clamped); shape ``(dim,)`` or ``(len(s), dim)``."""
        if isinstance(s, float):  # one point (the controller's, every tick): the basis's arithmetic, fewer array calls
            sv = np.array([[0.0 if s < 0.0 else (1.0 if s > 1.0 else s)]])
            return (self._binomials * sv ** self._powers * (1.0 - sv) ** self._co_powers @ self.points)[0]
        out = self.basis(s) @ self.points
        return out[0] if np.ndim(s) == 0 else out

    def derivative(self) -> "BezierCurve":
        """The time derivative, a curve of order ``n - 1`` over the same duration (units per second)."""
        n = self.order
        if n == 0:
            return BezierCurve._trusted(np.zeros_like(self.points), self.duration)
        return BezierCurve._trusted(n * np.diff(self.points, axis=0) / self.duration, self.duration)

    def at_time(self, t) -> np.ndarray:
        """Curve at time ``t`` (s), clamped to ``[0, duration]``."""
        if isinstance(t, (float, int)):
            return self.evaluate(float(t) / self.duration)
        return self.evaluate(np.asarray(t, dtype=float) / self.duration)


def swing_curve(start: ArrayLike, end: ArrayLike, height: float, duration: float = 1.0, apex: bool = False) -> BezierCurve:
    """The thesis's 4th-order swing curve from 5 control points.

    Points 1-2 are the start, 4-5 the end (so the foot leaves and lands with zero velocity), and point 3
    is the midpoint of start and end plus ``height`` along world z. The curve's apex then sits at
    ``6/16 height`` above the midpoint; with ``apex=True`` ``height`` is the apex and the control point is
    raised by ``16/6 height``.

    Args:
        start: foot position where the swing begins (m), 3D.
        end: foot position where it lands (m), 3D.
        height: control-point offset (or apex with ``apex=True``) above the midpoint (m), >= 0.
        duration: swing time (s).
    """
    p0 = np.asarray(start, dtype=float).reshape(3)
    p4 = np.asarray(end, dtype=float).reshape(3)
    if not height >= 0:
        raise ParameterError(f"swing height must be >= 0 m, got {height!r}")
    lift = height * 16.0 / 6.0 if apex else height
    mid = 0.5 * (p0 + p4) + np.array([0.0, 0.0, lift])
    return BezierCurve(np.vstack([p0, p0, mid, p4, p4]), duration)

"""Gait schedules: which foot is in stance or swing at each time, and how far through its swing.

Each leg's phase is ``((t - t_start) / period + offset) mod 1``; a leg is in stance while its phase is
below ``duty_factor`` and swings for the rest. With offsets 0 and 0.5 the legs alternate; the double
support fraction of the cycle is ``2 duty_factor - 1`` (none for a trot at 0.5, flight phases below).
Before ``t_start`` both feet stand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from harpy_wbc.errors import ParameterError
from harpy_wbc.world.constants import SIDES


@dataclass(frozen=True)
class GaitSchedule:
    """A periodic biped gait.

    Attributes:
        period: time of one full cycle, both legs stepping once (s), > 0.
        duty_factor: fraction of the cycle each foot is in stance, in (0, 1).
        step_length: forward foot travel per step relative to the body (m); 0 steps in place.
        step_height: the swing curve's middle control point above the step's midpoint (m), >= 0.
        t_start: time the gait starts (s); both feet stand before it.
        offsets: phase offset of each leg in [0, 1).
        name: a label for logs and plots.
    """

    period: float
    duty_factor: float
    step_length: float = 0.0
    step_height: float = 0.05
    t_start: float = 0.0
    offsets: dict = field(default_factory=lambda: {"left": 0.0, "right": 0.5})
    name: str = "gait"

    def __post_init__(self):
        if not (isinstance(self.period, (int, float)) and math.isfinite(self.period) and self.period > 0):
            raise ParameterError(f"gait period must be > 0 s, got {self.period!r}")
        if not 0.0 < self.duty_factor < 1.0:
            raise ParameterError(f"duty_factor must be in (0, 1), got {self.duty_factor!r}")
        if not self.step_height >= 0:
            raise ParameterError(f"step_height must be >= 0 m, got {self.step_height!r}")
        if not math.isfinite(self.step_length):
            raise ParameterError(f"step_length must be finite, got {self.step_length!r}")
        if set(self.offsets) != set(SIDES) or not all(0.0 <= o < 1.0 for o in self.offsets.values()):
            raise ParameterError(f"offsets need 'left' and 'right' in [0, 1), got {self.offsets!r}")

    @property
    def stance_time(self) -> float:
        """Time each foot spends in stance per cycle (s)."""
        return self.duty_factor * self.period

    @property
    def swing_time(self) -> float:
        """Time each foot spends in swing per cycle (s)."""
        return (1.0 - self.duty_factor) * self.period

    def phase(self, side: str, t: float) -> float:
        """The leg's phase in [0, 1) at time ``t`` (0 = touchdown); 0 before ``t_start``."""
        if t < self.t_start:
            return 0.0
        return ((t - self.t_start) / self.period + self.offsets[side]) % 1.0

    def in_stance(self, side: str, t: float) -> bool:
        """True while the foot is on the ground by plan."""
        return t < self.t_start or self.phase(side, t) < self.duty_factor

    def swing_progress(self, side: str, t: float) -> float | None:
        """How far through its swing the foot is, in [0, 1), or None in stance."""
        if self.in_stance(side, t):
            return None
        return (self.phase(side, t) - self.duty_factor) / (1.0 - self.duty_factor)

    def swing_start(self, side: str, t: float) -> float:
        """Start time (s) of the swing the foot is in at ``t`` (or of its next swing when in stance)."""
        if t < self.t_start:
            t = self.t_start
        phase = self.phase(side, t)
        if phase >= self.duty_factor:
            return t - (phase - self.duty_factor) * self.period
        return t + (self.duty_factor - phase) * self.period

    def next_touchdown(self, side: str, t: float) -> float:
        """Time (s) the foot next touches down after ``t`` (end of its current or next swing)."""
        return self.swing_start(side, t) + self.swing_time

    def contacts(self, t: float) -> dict[str, bool]:
        """Planned contact of each foot at ``t``."""
        return {side: self.in_stance(side, t) for side in SIDES}


def trot_in_place(period: float = 0.5, duty_factor: float = 0.5, step_height: float = 0.04,
                  t_start: float = 0.0) -> GaitSchedule:
    """The thesis's rig experiment: legs alternate, no forward step."""
    return GaitSchedule(period, duty_factor, 0.0, step_height, t_start, name="trot-in-place")


def walk(step_length: float = 0.08, period: float = 0.6, duty_factor: float = 0.6, step_height: float = 0.04,
         t_start: float = 0.0) -> GaitSchedule:
    """A walk: legs alternate with double support (``2 duty_factor - 1`` of the cycle)."""
    if duty_factor <= 0.5:
        raise ParameterError(f"a walk needs duty_factor > 0.5 (double support), got {duty_factor!r}")
    return GaitSchedule(period, duty_factor, step_length, step_height, t_start, name="walk")

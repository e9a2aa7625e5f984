"""The walk's step sequence: double support, lift-off, swing, touchdown, as events of the measured state.

A step is a single-support swing of ``swing_time`` and then a double support of ``double_support_time``. In double
support the foot just landed ramps its contact weight from 0 to 1 over ``ramp_time`` and the other foot from 1 to
0 over the double support, so neither the ground force nor the torques jump; then that foot lifts off. A swing
foot is down when its sphere is within ``touch_tolerance`` of the ground after half its swing; one that has not
touched down when its curve ends keeps descending at ``descent_speed``. Times in s, positions in m (world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.gait.swing import SwingTrajectory

OTHER = {"left": "right", "right": "left"}
LATE_S = 0.02  # a touchdown this long after the swing curve's end counts as late


@dataclass
class StepTiming:
    """The step's times and the swing curve's shape (s, m, m/s); the walker hands its config's values over."""

    swing_time: float
    double_support_time: float
    ramp_time: float
    freeze_time: float
    descent_speed: float
    touch_tolerance: float
    step_height: float
    approach_height: float


class StepSequencer:
    """The phase of the walk (``"stand"``, ``"double"``, ``"swing"``), the stance foot, the swing curve, and the record
    of lift-offs and touchdowns.

    Args:
        timing: the step's times (read at each event, so a change of gait takes effect at the next one).
        first_stance: the foot that stands first (the walk begins as if it had just landed).
    """

    def __init__(self, timing: StepTiming, first_stance: str):
        self.timing = timing
        self.phase = "stand"
        self.stance = OTHER[first_stance]
        self.swing: SwingTrajectory | None = None
        self.touchdown_time = -math.inf
        self.steps = 0
        self.late_touchdowns = 0
        self.touchdowns: list[dict] = []  # per touchdown: time, side, planned and actual foot position, CoM (m, m/s)
        self.liftoffs: list[tuple[float, str]] = []  # per lift-off: time (s), side

    @property
    def swing_side(self) -> str:
        return OTHER[self.stance]

    def begin(self, t: float, first_stance: str) -> None:
        """Start walking at ``t``: ``first_stance`` counts as just landed."""
        self.phase, self.stance, self.touchdown_time = "double", first_stance, t

    def double_support(self, t: float, contact: dict) -> bool:
        """Write both feet's contact weights into ``contact``; True when the double support is over (lift off)."""
        since, k = t - self.touchdown_time, self.timing
        contact[self.stance] = min(1.0, since / k.ramp_time)
        contact[self.swing_side] = max(0.0, 1.0 - since / k.double_support_time)
        return since >= k.double_support_time

    def lift_off(self, t: float, start: np.ndarray, landing: np.ndarray) -> None:
        """The swing foot leaves ``start`` at ``t`` on a curve to ``landing`` (foot frame, world)."""
        k = self.timing
        self.liftoffs.append((t, self.swing_side))
        self.swing = SwingTrajectory(start, landing, k.step_height, t, k.swing_time, approach=k.approach_height)
        self.phase = "swing"

    def retargetable(self, t: float) -> bool:
        """The swing's landing point may still move (until ``freeze_time`` before its curve ends)."""
        return t < self.swing.t_end - self.timing.freeze_time

    def swing_reference(self, t: float) -> tuple:
        """The swing foot's (position, velocity, acceleration) at ``t``; past the curve's end, reaching down."""
        sw = self.swing
        p, v, a = sw.sample(t)
        if t > sw.t_end:  # late: keep reaching down
            p = p.copy()
            p[2] -= self.timing.descent_speed * (t - sw.t_end)
            v = np.array([0.0, 0.0, -self.timing.descent_speed])
            a = np.zeros(3)
        return p, v, a

    def landed(self, t: float, clearance: float) -> bool:
        """The swing foot, ``clearance`` (m) above the ground, has touched down."""
        return (t - self.swing.t_start) / self.swing.duration > 0.5 and clearance < self.timing.touch_tolerance

    def touch_down(self, t: float, foot: np.ndarray, com: np.ndarray, com_velocity: np.ndarray) -> None:
        """Record the touchdown at ``t`` (the foot's and CoM's horizontal position, the CoM's velocity); the foot
        that landed becomes the stance foot."""
        side, sw = self.swing_side, self.swing
        if t > sw.t_end + LATE_S:
            self.late_touchdowns += 1
        self.steps += 1
        self.touchdowns.append({"t": t, "side": side, "planned": sw.target[:2].copy(), "actual": foot[:2].copy(),
                                "com": com[:2].copy(), "com_velocity": com_velocity[:2].copy()})
        self.stance, self.touchdown_time, self.phase = side, t, "double"

    def time_to_touchdown(self, t: float) -> float:
        """Until the next touchdown (s, at least 20 ms): the swing's end, or a double support and a swing ahead."""
        if self.phase == "swing":
            return max(self.swing.t_end - t, 0.02)
        k = self.timing
        return max(self.touchdown_time + k.double_support_time + k.swing_time - t, 0.02)

    def expected_touchdown(self, t: float, touchdown_depth: float) -> float:
        """When the swing curve brings the foot within ``touch_tolerance`` of the ground (s): before its end, which
        is ``touchdown_depth`` (m) below the ground (measured: 25 ms before it on the fan gait)."""
        sw = self.swing
        touch = sw.target[2] + touchdown_depth + self.timing.touch_tolerance
        for tau in np.linspace(max(t, sw.t_start + 0.5 * sw.duration), sw.t_end, 16):
            if sw.sample(float(tau))[0][2] < touch:
                return float(tau)
        return sw.t_end

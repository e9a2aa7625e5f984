"""A thruster as the whole-body QP plans it: a ducted fan on a pitch gimbal.

As in crocoddyl's thruster model, a thruster is data: where it acts (its URDF frame: the force is along the frame's
z axis, the gimbal turns it about the frame's y axis, so the QP's thrust lives in the frame's x-z plane), its thrust
range, and what the QP assumes of it: a first-order spin-up lag and the gimbal's range and rate. The QP reads them each
tick; a thruster switched off (a fan found failed) is held at zero thrust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harpy_wbc.errors import ParameterError


@dataclass
class Thruster:
    """One fan (SI units).

    Attributes:
        side: ``"left"`` or ``"right"``.
        frame: its URDF frame (thrust along z, gimbal about y).
        max_thrust: N; the thrust is within ``[0, max_thrust]``.
        time_constant: s, the spin-up lag the QP plans with (``T_next = beta T + (1 - beta) T_cmd``).
        gimbal_range: rad, the gimbal's stops either side of the frame's z axis.
        gimbal_rate: rad/s, how fast the gimbal's servo turns.
        enabled: off, the QP allocates it nothing (a failed fan).
    """

    side: str
    frame: str
    max_thrust: float
    time_constant: float
    gimbal_range: float
    gimbal_rate: float
    enabled: bool = True
    revision: int = 0  # counts the changes of what the compiled rows hold (max_thrust, time_constant)

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        if name in ("max_thrust", "time_constant"):
            object.__setattr__(self, "revision", getattr(self, "revision", 0) + 1)

    def __post_init__(self):
        for name in ("max_thrust", "time_constant", "gimbal_range", "gimbal_rate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"thruster {self.side}: {name} must be a number >= 0, got {value!r}")

    def lag_factor(self, dt: float) -> float:
        """``beta = exp(-dt / time_constant)``: the share of its thrust a fan keeps over one tick of ``dt`` s."""
        return math.exp(-dt / self.time_constant) if self.time_constant > 0 else 0.0

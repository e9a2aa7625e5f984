"""A foot's point contact with the ground as the whole-body QP plans it: its friction, its active flag, its ramp.

Contacts are data the QP reads each tick (TSID and placo do the same): a contact is switched off and on, or given a
new friction coefficient, between builds, not rebuilt. The planner's per-tick weight (``References.contact``) still
shapes the ramps of a gait; a contact's own weight multiplies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harpy_wbc.errors import ParameterError


@dataclass
class Contact:
    """One foot's contact (SI units).

    Attributes:
        side: ``"left"`` or ``"right"``.
        friction: the ground's friction coefficient the QP plans with (its pyramid is inscribed in this cone with
            ``WbcConfig.friction_margin``).
        active: off, the foot carries no force whatever the planner's weight.
        ramp_time: switched on, the contact's weight rises from 0 to 1 over this (s of builds; 0: at once).
    """

    side: str
    friction: float
    active: bool = True
    ramp_time: float = 0.0
    _progress: float = 1.0  # s of builds since it was switched on, over ramp_time (1 once ramped in)
    revision: int = 0  # counts the changes of what the compiled rows hold (the friction)

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        if name == "friction":
            object.__setattr__(self, "revision", getattr(self, "revision", 0) + 1)

    @property
    def settled(self) -> bool:
        """Active and ramped in: its weight is 1."""
        return self.active and self._progress >= 1.0

    def __post_init__(self):
        if self.side not in ("left", "right"):
            raise ParameterError(f"a contact's side is 'left' or 'right', got {self.side!r}")
        self.set_friction(self.friction)
        if not (isinstance(self.ramp_time, (int, float)) and math.isfinite(self.ramp_time) and self.ramp_time >= 0):
            raise ParameterError(f"contact {self.side}: ramp_time must be >= 0 s, got {self.ramp_time!r}")

    def set_friction(self, friction: float) -> None:
        if not (isinstance(friction, (int, float)) and not isinstance(friction, bool) and 0.0 < friction <= 3.0):
            raise ParameterError(f"contact {self.side}: friction must be a coefficient in (0, 3], got {friction!r}")
        self.friction = float(friction)

    def activate(self) -> None:
        """Switch the contact on; its weight ramps in over ``ramp_time``."""
        if not self.active:
            self.active, self._progress = True, 0.0 if self.ramp_time > 0 else 1.0

    def deactivate(self) -> None:
        self.active = False

    def weight(self, dt: float) -> float:
        """This build's weight, 0 .. 1, and one build of ``dt`` s further along its ramp."""
        if not self.active:
            return 0.0
        if self._progress >= 1.0:
            return 1.0
        weight = self._progress
        self._progress = min(1.0, self._progress + dt / self.ramp_time) if self.ramp_time > 0 else 1.0
        return weight

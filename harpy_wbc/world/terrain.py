"""Terrain for the plant: flat ground, a slope of any angle, boxes.

A slope rises along world +x from ``slope_start_x`` at ``slope_deg`` (flat before it); boxes are
axis-aligned obstacles given by centre and full size (m). All terrain shares the floor's friction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from harpy_wbc.errors import ParameterError


@dataclass
class Box:
    center: tuple  # (x, y, z) m
    size: tuple  # full extents (x, y, z) m
    name: str = "box"


@dataclass
class Terrain:
    slope_deg: float = 0.0
    slope_start_x: float = 0.3
    boxes: list = field(default_factory=list)

    def __post_init__(self):
        if not -80.0 < self.slope_deg < 80.0:
            raise ParameterError(f"slope_deg must be in (-80, 80) deg, got {self.slope_deg!r}")

    def normal_rotation(self, x: float, y: float = 0.0):
        """Rotation whose z axis is the ground normal at (x, y) and whose x axis points up the slope."""
        import numpy as np

        if self.slope_deg == 0.0 or x <= self.slope_start_x:
            return np.eye(3)
        a = math.radians(self.slope_deg)
        return np.array([[math.cos(a), 0.0, -math.sin(a)], [0.0, 1.0, 0.0], [math.sin(a), 0.0, math.cos(a)]])

    def height(self, x: float, y: float = 0.0) -> float:
        """Ground height at (x, y), ignoring boxes (m)."""
        if self.slope_deg == 0.0 or x <= self.slope_start_x:
            return 0.0
        return (x - self.slope_start_x) * math.tan(math.radians(self.slope_deg))

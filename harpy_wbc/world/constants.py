"""The constants every layer shares: gravity and the names of the robot's two sides."""

from __future__ import annotations

from harpy_wbc.errors import ParameterError

GRAVITY = 9.81  # m/s^2, along world -z
SIDES = ("left", "right")  # the legs and fans, in this order wherever a pair is stored


def side_sign(side: str) -> float:
    """+1 for the left leg, -1 for the right leg (base y axis points left)."""
    if side == "left":
        return 1.0
    if side == "right":
        return -1.0
    raise ParameterError(f"side must be 'left' or 'right', got {side!r}")

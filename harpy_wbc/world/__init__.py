"""What the robot lives in: gravity, the two sides' names, the terrain."""

from harpy_wbc.world.constants import GRAVITY, SIDES, side_sign
from harpy_wbc.world.terrain import Box, Terrain

__all__ = ["GRAVITY", "SIDES", "Box", "Terrain", "side_sign"]

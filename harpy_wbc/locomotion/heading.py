"""The walk's heading: the frame the planner works in (x along the heading, y to its left) and the torso's yaw.

The heading frame is the world's turned by the heading's yaw about the world's z axis. The MPC, the capture point
and the two-foot stand work in it; the whole-body QP's references are in the world.
"""

from __future__ import annotations

import math

import numpy as np


def level_rotation(yaw: float) -> np.ndarray:
    """The level orientation with this yaw (rad) about the world's z axis (3 x 3)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Heading:
    """A heading (rad, world yaw): its frame and the torso's level reference.

    Attributes:
        yaw: the heading (rad).
        R: heading frame -> world, horizontal (2 x 2).
        base_rotation: the torso's level reference facing the heading (3 x 3, world).
    """

    def __init__(self, yaw: float = 0.0):
        self.set(yaw)

    def set(self, yaw: float) -> None:
        self.yaw = float(yaw)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self.R = np.array([[c, -s], [s, c]])
        self.base_rotation = level_rotation(self.yaw)

    @property
    def forward(self) -> np.ndarray:
        """The heading's unit vector in the world (x, y)."""
        return self.R[:, 0]

    def to_frame(self, xy) -> np.ndarray:
        """World (x, y) -> heading frame."""
        return self.R.T @ np.asarray(xy, float)

    def to_world(self, xy) -> np.ndarray:
        """Heading frame (x, y) -> world."""
        return self.R @ np.asarray(xy, float)

    def yaw_error(self, base_rotation: np.ndarray) -> tuple[float, float]:
        """The torso's yaw (rad, from its rotation in the world) and its error from the heading, wrapped to
        [-pi, pi)."""
        yaw = math.atan2(base_rotation[1, 0], base_rotation[0, 0])
        return yaw, (yaw - self.yaw + math.pi) % (2.0 * math.pi) - math.pi

"""Frames of a configuration in Pinocchio's layout (the free flyer's position, then its quaternion x, y, z, w)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def base_rotation(q: np.ndarray) -> np.ndarray:
    """The base's rotation matrix (world from base) of a configuration ``q`` (its quaternion normalised)."""
    return pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()

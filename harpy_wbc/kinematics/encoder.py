"""Joint angles to encoder counts and back (thesis's Simulink chain, last block before the drives).

The RMB20 encoder sits on the motor: 8192 counts per motor revolution, the CSF-11-30 gear divides by
30, so one joint radian is ``8192 * 30 / (2 pi)`` = 39,114.9 counts and one count is 25.6 microrad
at the joint. Counts are measured from the URDF joint zero (plus an optional offset, counts).
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.model.parameters import HarpyParameters, load_parameters


class EncoderConversion:
    """Converts joint angles (rad) to integer motor encoder counts and back."""

    def __init__(self, counts_per_rev: float, gear_ratio: float, offset_counts=0):
        if counts_per_rev <= 0 or gear_ratio <= 0:
            raise ParameterError(f"counts_per_rev and gear_ratio must be > 0, got {counts_per_rev}, {gear_ratio}")
        self.counts_per_rad = counts_per_rev * gear_ratio / (2.0 * math.pi)
        self.offset_counts = np.asarray(offset_counts, dtype=np.int64)

    @classmethod
    def from_parameters(cls, params: HarpyParameters | None = None, offset_counts=0) -> "EncoderConversion":
        p = params if params is not None else load_parameters()
        return cls(p.drive.encoder_counts_per_rev, p.drive.gear_ratio, offset_counts)

    @property
    def resolution(self) -> float:
        """One count at the joint (rad)."""
        return 1.0 / self.counts_per_rad

    def to_counts(self, angles) -> np.ndarray:
        """Joint angles (rad) to the nearest encoder counts (int64)."""
        a = np.asarray(angles, dtype=float)
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"cannot convert non-finite joint angles to counts: {a.tolist()}")
        return np.rint(a * self.counts_per_rad).astype(np.int64) + self.offset_counts

    def to_angles(self, counts) -> np.ndarray:
        """Encoder counts to joint angles (rad)."""
        return (np.asarray(counts, dtype=np.int64) - self.offset_counts) / self.counts_per_rad

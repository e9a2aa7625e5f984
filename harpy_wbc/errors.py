"""Typed exceptions of harpy_wbc.

Every error the package raises on bad input is a :class:`HarpyError`, with a message that names
the bad value and, where there is one, the allowed range.
"""

from __future__ import annotations

import math


def is_nonnegative_number(x) -> bool:
    """A finite number >= 0 (a load in N, a weight, a gain), not a string, NaN or None: the check behind many
    :class:`ParameterError` messages."""
    return isinstance(x, (int, float)) and math.isfinite(x) and x >= 0


class HarpyError(Exception):
    """Base class of every error harpy_wbc raises on purpose."""


class ModelError(HarpyError):
    """The robot description (URDF or parameter file) is missing, malformed or inconsistent."""


class ParameterError(HarpyError, ValueError):
    """A parameter is missing, of the wrong type, or out of its allowed range."""


class UnreachableError(HarpyError, ValueError):
    """A foot target lies outside the leg's workspace.

    Attributes:
        distance: how far outside the workspace the target is, in metres (> 0).
    """

    def __init__(self, message: str, distance: float):
        super().__init__(message)
        self.distance = float(distance)


class UnknownNameError(ParameterError, KeyError):
    """A task, weight or constraint name the whole-body QP does not have (the message lists the ones it has)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class DriveModeError(ParameterError):
    """A controller's commands are for the other drive mode than the plant's (torque on position drives, say)."""

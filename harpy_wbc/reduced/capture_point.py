r"""The classic capture point of the 3D linear inverted pendulum (thesis ch. 5) and the thesis's hardware law.

LIP over the stance foot at height :math:`z_c`: :math:`\ddot x = (g/z_c) x` (x measured from the foot).
Its orbital energy :math:`E = \tfrac12 \dot x^2 - \tfrac12 (g/z_c) x^2` is conserved; stepping so that
``E = 0`` brings the CoM to rest over the new foot, which gives the thesis's

.. math:: x_{cap} = \dot x \sqrt{z_c / g}, \qquad y_{cap} = \dot y \sqrt{z_c / g}

measured from the CoM's ground projection, i.e. the instantaneous capture point
:math:`\xi = x + \dot x / \omega`, :math:`\omega = \sqrt{g / z_c}`, in the foot's frame.

The hardware law (thesis ch. 6) acts only when the filtered pitch or roll leaves a +/-3 deg band and maps
pitch to x and roll to y independently. Here the torso's tilt is read as the pendulum's: a pitch
:math:`\theta` (about +y, positive nose down) puts the CoM at :math:`x = z_c \sin\theta` from the foot with
:math:`\dot x = z_c \cos\theta\,\dot\theta`; a roll :math:`\phi` (about +x) at :math:`y = -z_c \sin\phi`,
:math:`\dot y = -z_c\cos\phi\,\dot\phi`. The step offset is the capture point :math:`x + \dot x \sqrt{z_c/g}`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.world.constants import GRAVITY



def lip_omega(z_c: float, g: float = GRAVITY) -> float:
    """Natural frequency ``sqrt(g / z_c)`` of the LIP (1/s)."""
    if not z_c > 0:
        raise ParameterError(f"CoM height z_c must be > 0 m, got {z_c!r}")
    if not g > 0:
        raise ParameterError(f"gravity g must be > 0 m/s^2, got {g!r}")
    return math.sqrt(g / z_c)


def capture_point_offset(velocity, z_c: float, g: float = GRAVITY) -> np.ndarray:
    """The thesis's ``x_cap = xdot sqrt(z_c / g)`` (m), from the CoM's ground projection; works per axis."""
    return np.asarray(velocity, dtype=float) / lip_omega(z_c, g)


def instantaneous_capture_point(position, velocity, z_c: float, g: float = GRAVITY) -> np.ndarray:
    """``xi = c + cdot / omega`` (m): where to put the foot so the LIP comes to rest over it."""
    return np.asarray(position, dtype=float) + capture_point_offset(velocity, z_c, g)


def orbital_energy(x: float, xdot: float, z_c: float, g: float = GRAVITY) -> float:
    """LIP orbital energy per unit mass ``xdot^2/2 - g x^2/(2 z_c)`` (m^2/s^2), x from the foot."""
    return 0.5 * xdot**2 - 0.5 * lip_omega(z_c, g) ** 2 * x**2


@dataclass
class ThesisCapturePointLaw:
    """The thesis's hardware capture point law: foot offsets from filtered pitch and roll, outside a deadband.

    Attributes:
        z_c: CoM height above the feet (m).
        deadband: half-width of the band (rad) inside which an axis gives no offset (thesis: 3 deg).
        g: gravity (m/s^2).
    """

    z_c: float
    deadband: float = math.radians(3.0)
    g: float = GRAVITY

    def __post_init__(self):
        lip_omega(self.z_c, self.g)
        if not self.deadband >= 0:
            raise ParameterError(f"deadband must be >= 0 rad, got {self.deadband!r}")

    def __call__(self, pitch: float, roll: float, pitch_rate: float = 0.0, roll_rate: float = 0.0) -> np.ndarray:
        """Foot offset ``[x, y]`` in the base frame's ground plane (m) for torso pitch and roll (rad, rad/s)."""
        values = (pitch, roll, pitch_rate, roll_rate)
        if not all(math.isfinite(v) for v in values):
            raise ParameterError(f"pitch, roll and rates must be finite, got {values}")
        out = np.zeros(2)
        if abs(pitch) > self.deadband:
            x = self.z_c * math.sin(pitch)
            xdot = self.z_c * math.cos(pitch) * pitch_rate
            out[0] = instantaneous_capture_point(x, xdot, self.z_c, self.g)
        if abs(roll) > self.deadband:
            y = -self.z_c * math.sin(roll)
            ydot = -self.z_c * math.cos(roll) * roll_rate
            out[1] = instantaneous_capture_point(y, ydot, self.z_c, self.g)
        return out

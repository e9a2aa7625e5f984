r"""The fans pushing forward on a steep slope: the angle the feet's force must lean back, and what it costs.

On ground rising at :math:`\theta` the fans add a force :math:`F_x = m g_{eff} \tan\phi` along the heading, so the feet
push back by as much and their force leans :math:`\phi` back from the vertical, into the slope's friction cone. Its
moment about the CoM (the fans are :math:`h` above it) moves the pendulum's pivot back by
:math:`\delta = (z_c + h)\tan\phi`. The gimbals can tilt the thrust by :math:`\gamma` at most, so the fans must lift
at least :math:`T / m g \ge \tan\phi / (\tan\gamma + \tan\phi)` of the weight (with a margin).
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.reduced.lip import ThrusterLip

PUSH_COLLECTIVE_MARGIN = 1.3  # the gimbal cone is met by chords, and the fans lag: keep this much more lift


def push_angle(rise: float, friction: float, margin: float) -> float:
    """How far (rad) the fans must lean the feet's force back from the vertical on ground rising at ``rise`` (rad):
    a vertical force leans ``rise`` from the ground's normal, the friction ``friction`` allows ``atan(friction)``, and
    the force is kept ``margin`` (rad) inside it; 0 where friction suffices."""
    return max(0.0, rise - math.atan(friction) + margin)


def push_collective_fraction(push_angle: float, gimbal_range: float) -> float:
    """The share of the weight the fans must lift for their gimbals to push forward by ``tan(push_angle)`` of the
    feet's load: ``F_x = tan(phi) (m g - T) <= tan(gamma) T`` gives ``T / m g >= tan(phi) / (tan(gamma) + tan(phi))``,
    times :data:`PUSH_COLLECTIVE_MARGIN`."""
    t = math.tan(push_angle)
    return PUSH_COLLECTIVE_MARGIN * t / (math.tan(gimbal_range) + t)


class SlopePush:
    """The push angle (rad), approached at a bounded rate, and the pivot lag and fan force it makes.

    Args:
        lip: the walker's :class:`~harpy_wbc.reduced.lip.ThrusterLip` (mass, CoM height, fans' height, gravity).
        gimbal_range: the gimbals' range (rad).
        max_collective_fraction: the MPC's cap on the fans' share of the weight.
    """

    def __init__(self, lip: ThrusterLip, gimbal_range: float, max_collective_fraction: float):
        self.lip, self.gimbal_range = lip, gimbal_range
        self.angle = self.peak_angle = 0.0  # rad, the fans' forward push now and its largest
        self.tan = 0.0
        self.pivot_lag = np.zeros(2)  # m, heading frame
        # the steepest push the collective cap leaves the gimbals: PUSH_COLLECTIVE_MARGIN t / (tan gamma + t) <= cap
        tan_gimbal, cap = math.tan(gimbal_range), max_collective_fraction
        self.max_angle = math.atan(cap * tan_gimbal / (PUSH_COLLECTIVE_MARGIN - cap)) if cap < PUSH_COLLECTIVE_MARGIN else 0.5 * math.pi

    def update(self, wanted: float, step: float) -> float:
        """Move the angle toward ``wanted`` (rad) by at most ``step`` (rad); returns the share of the weight the fans
        must then lift (0 without a push)."""
        self.angle += min(max(wanted - self.angle, -step), step)
        self.peak_angle = max(self.peak_angle, self.angle)
        self.tan = math.tan(self.angle)
        self.pivot_lag[0] = (self.lip.z_c + self.lip.fan_height) * self.tan
        return push_collective_fraction(self.angle, self.gimbal_range) if self.angle > 0 else 0.0

    def force(self, f_left: float, f_right: float) -> float:
        """The fans' forward force (N, heading frame) with these vertical thrusts (N): ``m g_eff tan(phi)``."""
        if self.tan == 0.0:
            return 0.0
        m = self.lip.mass  # the robot's (HarpyModel.mass sums the URDF's inertias at every call)
        return m * max(self.lip.g - (f_left + f_right) / m, 0.0) * self.tan

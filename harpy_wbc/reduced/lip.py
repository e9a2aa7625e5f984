r"""The thruster-augmented 3D linear inverted pendulum (thesis ch. 5, with its "future work" terms).

CoM ``c = (x, y)`` at constant height ``z_c`` above the stance foot ``p``; fans ``f_L, f_R`` push along the
body's vertical (small tilts), at lateral arm ``d`` from the CoM; a pitch gimbal adds a horizontal force
``F_x`` at the fans' height ``h`` above the CoM:

.. math::
    g_{eff} = g - (f_L + f_R)/m, \qquad \omega^2 = g_{eff} / z_c,

    \ddot x = \omega^2 (x - p_x) + F_x / m + \tau_p / (m z_c), \quad \tau_p = -(f_L + f_R)\, e + F_x h, \qquad
    \ddot y = \omega^2 (y - p_y) - \tau_r / (m z_c), \quad \tau_r = (f_L - f_R)\, d.

With zero thrust this is exactly the thesis's LIP, :math:`\ddot x = (g/z_c) x`. Thrust acts like a
buoyancy (lower :math:`g_{eff}`, slower pendulum) and like a shift of the pivot: the lateral equation is
:math:`\ddot y = \omega^2 (y - p'_y)` with :math:`p'_y = p_y + \tau_r / (m g_{eff})`, and
:math:`p'_x = p_x - F_x (z_c + h) / (m g_{eff}) + (f_L + f_R)\, e / (m g_{eff})`, where :math:`e` is the fans'
longitudinal offset from the CoM (Harpy's fans sit 2.5 cm behind it: their lift pitches the body nose
down, which a point foot turns into a forward push unless the planner knows it). The pitch moments
:math:`\tau_p` come from the point foot's force not passing through the CoM (the torso held level, no
ankle torque): a forward push ``F_x`` of the fans 19 cm above the CoM asks the foot to push back by the
same moment, so the pivot moves back by the fans' whole height above the foot, :math:`z_c + h`.

**Extended capture point.** :math:`\xi = c + \dot c / \omega` (with :math:`g_{eff}`); the pendulum comes to
rest over the effective pivot when :math:`p' = \xi`, so with constant thrust the foot goes to
:math:`p = \xi - (p' - p)`, or, with the foot fixed, the differential thrust
:math:`f_L - f_R = m g_{eff} (\xi_y - p_y) / d` stops it laterally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.world.constants import GRAVITY



@dataclass(frozen=True)
class ThrusterLip:
    """Parameters of the thruster-augmented LIP (SI units)."""

    mass: float
    z_c: float
    arm: float  # lateral arm d of each fan from the CoM (m)
    fan_x: float = 0.0  # longitudinal offset e of the fans from the CoM (m, + forward)
    fan_height: float = 0.0  # height h of the fans above the CoM (m): the moment arm of their horizontal force
    g: float = GRAVITY
    max_thrust: float = 53.0
    roll_term: float = 1.0  # the fans' roll torque in the pivot shift: 1 the model, 0 left out, -1 flipped (ablations)

    def __post_init__(self):
        for name in ("mass", "z_c", "arm", "g"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"LIP {name} must be > 0, got {getattr(self, name)!r}")
        if self.roll_term not in (-1.0, 0.0, 1.0):
            raise ParameterError(f"LIP roll_term must be 1 (the model), 0 (left out) or -1 (flipped), got {self.roll_term!r}")

    @classmethod
    def for_robot(cls, robot, z_c: float | None = None) -> "ThrusterLip":
        from harpy_wbc.model.robot import THRUSTER_FRAMES

        import pinocchio as pin

        q = robot.q_neutral
        com = pin.centerOfMass(robot.model, robot.model.createData(), q)
        arm = float(np.mean([abs(robot.frame_position(q, f)[1]) for f in THRUSTER_FRAMES]))
        fan_x = float(np.mean([robot.frame_position(q, f)[0] for f in THRUSTER_FRAMES]) - com[0])
        fan_height = float(np.mean([robot.frame_position(q, f)[2] for f in THRUSTER_FRAMES]) - com[2])
        if z_c is None:
            z_c = float(com[2])
        return cls(mass=robot.mass, z_c=z_c, arm=arm, fan_x=fan_x, fan_height=fan_height,
                   max_thrust=robot.params.thruster.max_thrust)

    def g_eff(self, f_left: float = 0.0, f_right: float = 0.0) -> float:
        """Effective gravity ``g - (f_L + f_R) / m`` (m/s^2); must stay positive (the feet keep pushing)."""
        g_eff = self.g - (f_left + f_right) / self.mass
        if not g_eff > 0:
            raise ParameterError(f"thrust {f_left + f_right:.1f} N lifts the robot (g_eff = {g_eff:.2f} m/s^2 <= 0)")
        return g_eff

    def omega(self, f_left: float = 0.0, f_right: float = 0.0) -> float:
        return math.sqrt(self.g_eff(f_left, f_right) / self.z_c)

    def pivot_shift(self, f_left: float = 0.0, f_right: float = 0.0, f_x: float = 0.0) -> np.ndarray:
        """``p' - p`` (m): how far thrust moves the pendulum's effective pivot."""
        g_eff = self.g_eff(f_left, f_right)
        tau_r = self.roll_term * (f_left - f_right) * self.arm
        shift_x = (f_left + f_right) * self.fan_x / (self.mass * g_eff)
        return np.array([shift_x - f_x * (self.z_c + self.fan_height) / (self.mass * g_eff), tau_r / (self.mass * g_eff)])

    def acceleration(self, c, foot, f_left: float = 0.0, f_right: float = 0.0, f_x: float = 0.0) -> np.ndarray:
        """CoM acceleration (m/s^2) for CoM ``c`` and foot ``foot`` (x, y in m)."""
        c, foot = np.asarray(c, float), np.asarray(foot, float)
        w2 = self.omega(f_left, f_right) ** 2
        return w2 * (c - (foot + self.pivot_shift(f_left, f_right, f_x)))

    def step(self, state, foot, dt: float, f_left: float = 0.0, f_right: float = 0.0, f_x: float = 0.0) -> np.ndarray:
        """Exact propagation of ``state = [x, y, xdot, ydot]`` over ``dt`` with constant inputs."""
        s = np.asarray(state, float)
        w = self.omega(f_left, f_right)
        pivot = np.asarray(foot, float) + self.pivot_shift(f_left, f_right, f_x)
        ch, sh = math.cosh(w * dt), math.sinh(w * dt)
        e = s[:2] - pivot
        return np.concatenate([pivot + ch * e + sh / w * s[2:], w * sh * e + ch * s[2:]])

    def capture_point(self, c, cdot, f_left: float = 0.0, f_right: float = 0.0) -> np.ndarray:
        """The extended capture point ``xi = c + cdot / omega`` (m), omega from the effective gravity."""
        return np.asarray(c, float) + np.asarray(cdot, float) / self.omega(f_left, f_right)

    def capture_foothold(self, c, cdot, f_left: float = 0.0, f_right: float = 0.0, f_x: float = 0.0) -> np.ndarray:
        """Where to step (m) so that, with this thrust held, the CoM comes to rest: ``xi - (p' - p)``."""
        return self.capture_point(c, cdot, f_left, f_right) - self.pivot_shift(f_left, f_right, f_x)

    def capture_thrust(self, c, cdot, foot, collective: float) -> tuple[float, float]:
        """Fan forces (N) with sum ``collective`` that stop the lateral motion over a fixed foot.

        Differential ``f_L - f_R = m g_eff (xi_y - p_y) / d``; each fan clipped to ``[0, max_thrust]``.
        """
        g_eff = self.g_eff(collective / 2, collective / 2)
        xi = self.capture_point(c, cdot, collective / 2, collective / 2)
        diff = self.mass * g_eff * (xi[1] - float(np.asarray(foot, float)[1])) / self.arm
        f_l = min(max(0.5 * (collective + diff), 0.0), self.max_thrust)
        f_r = min(max(0.5 * (collective - diff), 0.0), self.max_thrust)
        return f_l, f_r

r"""Explicit Reference Governor (Garone, Nicotra) for the CoM reference of the whole-body QP.

The applied reference :math:`v` moves toward the desired :math:`r` only as fast as a dynamic safety margin
allows:

.. math:: v_{k+1} = v_k + \Delta t\, \max(\Delta(x, v), 0)\, \rho(r, v), \qquad
          \rho = \frac{r - v}{\max(\|r - v\|, \eta)}

**Prediction model.** The QP tracks the CoM with a PD, :math:`\ddot c = k_p (v - c) - k_d \dot c`, so per axis
the error :math:`\tilde x = (c - v, \dot c)` obeys :math:`\dot{\tilde x} = A \tilde x`,
:math:`A = [[0, 1], [-k_p, -k_d]]`, with the Lyapunov function :math:`\tilde x^T P \tilde x`,
:math:`A^T P + P A = -I`.

**Constraints** (linear in :math:`\tilde x`, :math:`a_i^T \tilde x + b_i \ge 0`): the horizontal acceleration
the feet can produce within the friction pyramid, :math:`|k_p e + k_d \dot e| \le \mu_{eff} g (1 - m)`, per
horizontal axis; vertically, the feet must keep pushing, :math:`\ddot c_z \ge -(1 - m) g`, and the legs
cannot lift faster than :math:`a_{z,max}`.

**Dynamic safety margin.** :math:`\Delta = \kappa \min_i (\Gamma_i - \tilde x^T P \tilde x)` with
:math:`\Gamma_i = b_i^2 / (a_i^T P^{-1} a_i)`, the largest Lyapunov level set inside constraint :math:`i`
(the equilibrium of the error dynamics is the origin for any constant :math:`v`). :math:`\kappa` is set so
the reference moves at most ``max_speed`` when the robot is at rest.

**Static admissibility.** :math:`r` is first clipped to the box over the support: laterally between the
feet with a margin, longitudinally within ``x_margin`` of the feet's line, vertically within the legs'
height range. :math:`v` starts inside it and moves along a straight line toward a point inside it, so it
stays inside (the box is convex); no repulsion term is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from harpy_wbc.errors import ParameterError
from harpy_wbc.model.robot import FOOT_FRAMES, HarpyModel
from harpy_wbc.wbc.problem import References, WbcConfig
from harpy_wbc.wbc.state import RobotState
from harpy_wbc.world.constants import GRAVITY



@dataclass
class ComGovernor:
    """ERG on the CoM reference (SI units).

    Attributes:
        kp, kd: the QP's CoM gains (1/s^2, 1/s).
        a_horizontal: largest horizontal CoM acceleration the feet may be asked for (m/s^2).
        a_down, a_up: largest downward / upward CoM acceleration (m/s^2).
        dt: control period (s); max_speed: largest reference speed at rest (m/s); eta: smoothing radius (m).
        lateral_margin, x_margin: static admissibility margins (m); z_range: CoM heights allowed (m).
    """

    kp: float
    kd: float
    a_horizontal: float
    a_down: float
    a_up: float
    dt: float
    max_speed: float = 0.3
    eta: float = 0.005
    lateral_margin: float = 0.04
    x_margin: float = 0.02
    z_range: tuple = (0.40, 0.56)

    def __post_init__(self):
        for name in ("kp", "kd", "a_horizontal", "a_down", "a_up", "dt", "max_speed", "eta"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"governor {name} must be > 0, got {getattr(self, name)!r}")
        A = np.array([[0.0, 1.0], [-self.kp, -self.kd]])
        self.P = solve_continuous_lyapunov(A.T, -np.eye(2))
        P_inv = np.linalg.inv(self.P)
        a = np.array([self.kp, self.kd])  # the acceleration is -(a . x~)
        level = 1.0 / float(a @ P_inv @ a)
        self.gamma_horizontal = self.a_horizontal**2 * level
        self.gamma_down = self.a_down**2 * level
        self.gamma_up = self.a_up**2 * level
        self.kappa = self.max_speed / min(self.gamma_horizontal, self.gamma_down, self.gamma_up)
        self._p = (float(self.P[0, 0]), float(self.P[0, 1]), float(self.P[1, 1]))
        self.v: np.ndarray | None = None
        self.margin = 0.0

    @classmethod
    def for_robot(cls, robot: HarpyModel, config: WbcConfig, margin: float = 0.2, **kwargs) -> "ComGovernor":
        """A governor matched to the QP's CoM gains and friction pyramid, keeping ``margin`` in reserve."""
        mu_eff = robot.params.contact.friction * (1.0 - config.friction_margin) / math.sqrt(2.0)
        return cls(kp=config.com_kp, kd=config.com_kd, a_horizontal=(1.0 - margin) * mu_eff * GRAVITY,
                   a_down=(1.0 - margin) * GRAVITY, a_up=0.5 * GRAVITY, dt=config.dt, **kwargs)

    def admissible(self, r: np.ndarray, state: RobotState, refs: References) -> np.ndarray:
        """``r`` clipped to the static admissible box over the feet in contact."""
        return np.array(self._admissible(np.asarray(r, dtype=float).tolist(), state, refs))

    def _admissible(self, r: list, state: RobotState, refs: References) -> list:
        feet = refs.feet_in_contact()
        if not feet:
            return list(r)
        x_mid, lo_y, _ = state.foot[FOOT_FRAMES[feet[0]]]["position"].tolist()
        hi_y = lo_y
        if len(feet) == 2:
            x1, y1, _ = state.foot[FOOT_FRAMES[feet[1]]]["position"].tolist()
            x_mid = 0.5 * (x_mid + x1)
            lo_y, hi_y = min(lo_y, y1) + self.lateral_margin, max(hi_y, y1) - self.lateral_margin
            if lo_y > hi_y:
                lo_y = hi_y = 0.5 * (lo_y + hi_y)
        x, y, z = r
        return [min(max(x, x_mid - self.x_margin), x_mid + self.x_margin), min(max(y, lo_y), hi_y),
                min(max(z, self.z_range[0]), self.z_range[1])]

    def safety_margin(self, state: RobotState) -> float:
        """The dynamic safety margin Delta for the present state and applied reference."""
        p00, p01, p11 = self._p
        (cx, cy, cz), (vx, vy, vz), (dx, dy, dz) = state.com.tolist(), self.v.tolist(), state.com_velocity.tolist()
        ex, ey, ez = cx - vx, cy - vy, cz - vz  # per axis x~' P x~, x~ = (c - v, c')
        energy_x = p00 * ex * ex + 2.0 * p01 * ex * dx + p11 * dx * dx
        energy_y = p00 * ey * ey + 2.0 * p01 * ey * dy + p11 * dy * dy
        energy_z = p00 * ez * ez + 2.0 * p01 * ez * dz + p11 * dz * dz
        return self.kappa * min(self.gamma_horizontal - max(energy_x, energy_y), min(self.gamma_down, self.gamma_up) - energy_z)

    def __call__(self, t: float, state: RobotState, refs: References) -> References:
        if self.v is None:
            self.v = state.com.copy()
        # (on floats, without comprehensions: it runs every tick)
        rx, ry, rz = self._admissible(np.asarray(refs.com, dtype=float).tolist(), state, refs)
        delta = self.safety_margin(state)
        self.margin = delta
        vx, vy, vz = self.v.tolist()
        if not (math.isfinite(delta) and math.isfinite(rx + ry + rz)):
            delta, rx, ry, rz = 0.0, vx, vy, vz  # a non-finite margin or target: the reference holds (no NaN in its state)
        dx, dy, dz = rx - vx, ry - vy, rz - vz
        step = self.dt * max(delta, 0.0) / max(math.sqrt(dx * dx + dy * dy + dz * dz), self.eta)
        self.v = np.array((vx + step * dx, vy + step * dy, vz + step * dz))
        refs.com = self.v.copy()
        refs.com_velocity = np.zeros(3)
        refs.com_acceleration = np.zeros(3)
        return refs

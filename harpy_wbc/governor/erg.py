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
from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.wbc.problem import References, WbcConfig
from harpy_wbc.wbc.state import RobotState
from harpy_wbc.world.constants import GRAVITY, SIDES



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
        points = [state.foot[f"{SIDES[i]}_foot"]["position"] for i in refs.feet_in_contact()]
        if not points:
            return r.copy()
        ys = [float(p[1]) for p in points]
        x_mid = sum(float(p[0]) for p in points) / len(points)
        if len(points) == 2:
            lo_y, hi_y = min(ys) + self.lateral_margin, max(ys) - self.lateral_margin
            if lo_y > hi_y:
                lo_y = hi_y = 0.5 * (lo_y + hi_y)
        else:
            lo_y = hi_y = ys[0]
        x, y, z = (float(c) for c in r)
        return np.array([min(max(x, x_mid - self.x_margin), x_mid + self.x_margin), min(max(y, lo_y), hi_y),
                         min(max(z, self.z_range[0]), self.z_range[1])])

    def safety_margin(self, state: RobotState) -> float:
        """The dynamic safety margin Delta for the present state and applied reference."""
        P = self.P
        p00, p01, p11 = float(P[0, 0]), float(P[0, 1]), float(P[1, 1])
        energy = []
        for c, v, de in zip(state.com.tolist(), self.v.tolist(), state.com_velocity.tolist()):
            e = c - v
            energy.append(p00 * e * e + 2.0 * p01 * e * de + p11 * de * de)  # per axis x~' P x~
        return self.kappa * min(self.gamma_horizontal - max(energy[0], energy[1]),
                                min(self.gamma_down, self.gamma_up) - energy[2])

    def __call__(self, t: float, state: RobotState, refs: References) -> References:
        if self.v is None:
            self.v = state.com.copy()
        r = self.admissible(np.asarray(refs.com, dtype=float), state, refs).tolist()
        delta = self.safety_margin(state)
        self.margin = delta
        if not (math.isfinite(delta) and all(math.isfinite(x) for x in r)):
            delta, r = 0.0, self.v.tolist()  # a non-finite margin or target: the reference holds (no NaN in its state)
        v = self.v.tolist()
        diff = [a - b for a, b in zip(r, v)]
        step = self.dt * max(delta, 0.0) / max(math.sqrt(sum(d * d for d in diff)), self.eta)
        self.v = np.array([b + step * d for b, d in zip(v, diff)])
        refs.com = self.v.copy()
        refs.com_velocity = np.zeros(3)
        refs.com_acceleration = np.zeros(3)
        return refs

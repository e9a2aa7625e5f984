r"""A thruster-assisted jump over an obstacle, inside the walk: spin-up and crouch, push, flight, landing, walk on.

:class:`JumpWalker` walks like :class:`~harpy_wbc.locomotion.walker.Walker` until its CoM, in double
support with both feet down, passes ``takeoff_x``; then:

* **Spin-up** (at most ``spinup_time``): both feet stay down while the fans' thrust reference ramps up and the
  CoM is lowered by ``crouch_depth``. The fans' 0.1 s lag is why this is a phase of its own: asking the legs and
  the lagging fans for a fast rise at once gives one tick of push and no rise.
* **Push** (``push_time``, with a crouch): the fans at ``push_thrust_ratio`` of the weight, the legs carry the
  rest and extend, the CoM rising on a quintic from the crouch to ``push_height`` above where it started, at rest
  at the start and at full speed at the end; the flight begins when it ends or when both feet are off. Without a
  crouch the feet are released once the fans make ``lift_off_ratio`` times the weight (the fans lift off alone).
* **Flight** (``flight_time``): the feet's contacts are released and the CoM follows Bezier curves, height
  :math:`[z_0, z_0 + v_{z0} T / 7, z_0 + H \times 4, z_s, z_s]` (7th order, a flat top at about :math:`\tfrac{7}{8} H`
  above the take-off, leaving at the push's vertical speed :math:`v_{z0}` and landing at the starting height
  :math:`z_s` at rest)
  and, quintic, forward :math:`[x_0, x_0 + v_0 T/5, x_0 + 2 v_0 T/5, x_1 - 2 v_0 T/5, x_1 - v_0 T/5, x_1]` (the walking
  speed :math:`v_0` at both ends, ``flight_distance`` in all). The body is pitched so that its thrust
  points along the wanted acceleration, :math:`\theta = \operatorname{atan}(\ddot x / (g + \ddot z))`
  (how a multirotor flies), and the fans' feed-forward is :math:`m \sqrt{\ddot x^2 + (g + \ddot z)^2} / 2`
  each. The feet follow the body, tucked ``tuck_depth`` below the CoM at mid-flight and swung
  ``tuck_back`` behind it.
* **Landing**: each foot is switched to contact when its sphere touches the ground; when both are
  down the walk resumes in double support (the MPC starts afresh).

The apex is chosen so that the tucked feet clear the obstacle's top by ``clearance``.

**Why the feet swing back in flight.** The fans sit 2.5 cm behind and 19 cm above the CoM: their lift
pitches the body nose down, and a gimbal force that cancels that moment points backward. The legs
(about 1.4 kg together) move the CoM back under the fans when the feet swing ``tuck_back`` behind it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.gait.bezier import BezierCurve
from harpy_wbc.locomotion.walker import Walker, WalkerConfig
from harpy_wbc.wbc.problem import References
from harpy_wbc.wbc.state import RobotState
from harpy_wbc.world.constants import GRAVITY, SIDES

DESCENT_SPEED = 0.25  # m/s
FLIGHT_KP, FLIGHT_KD = 2.0, 3.5  # 1/s^2, 1/s: the flight's horizontal CoM correction, through the body's pitch
MAX_PITCH = math.radians(25.0)


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass
class JumpConfig:
    """Where and how to jump (SI units, world frame, along +x)."""

    takeoff_x: float  # m: the CoM passes it in double support -> spin-up
    flight_distance: float  # m: CoM travel from lift-off to landing
    obstacle_top: float  # m: height the feet must clear
    clearance: float = 0.15  # m above the obstacle's top (the height lags the curve by about 0.1 m)
    tuck_depth: float = 0.25  # m: the feet below the CoM at mid-flight
    tuck_back: float = 0.2  # m: the feet behind the CoM at mid-flight (see the module doc)
    spinup_time: float = 0.6  # s, at most
    lift_off_ratio: float = 1.05  # the fans' thrust / weight at which the feet are released (or the push begins)
    flight_time: float = 2.4  # s
    crouch_depth: float = 0.0  # m: the CoM lowered during the spin-up, then pushed up by the legs (0: no push)
    push_height: float = 0.0  # m: ... up to this above where it started, over push_time
    push_time: float = 0.15  # s
    push_thrust_ratio: float = 0.6  # the fans' thrust / weight during the push (the legs carry the rest)


class JumpWalker(Walker):
    """A walker that jumps once (see the module doc)."""

    def __init__(self, robot, config: WalkerConfig, jump: JumpConfig, terrain=None, posture=None):
        super().__init__(robot, config, terrain=terrain, posture=posture)
        self.jump = jump
        self.jumped = False
        self.takeoff_time: float | None = None  # start of the spin-up
        self.liftoff_time: float | None = None  # feet released
        self.landing_time: float | None = None  # first foot down again
        self._curves: tuple | None = None
        self._landed: set = set()

    # ---------------------------------------------------------------------------------------------
    def _start_spinup(self, t: float, state: RobotState) -> None:
        self.takeoff_time = t
        self._hold = state.com.copy()
        self._thrust0 = np.asarray(getattr(state, "thrust", np.zeros(2)), float).copy()
        # in flight the feet come together under the body (side by side, at their lateral offsets)
        self._feet_offset = {s: np.array([0.0, state.foot[f"{s}_foot"]["position"][1] - state.com[1]]) for s in SIDES}
        self._stand_depth = float(state.com[2] - np.mean([state.foot[f"{s}_foot"]["position"][2] for s in SIDES]))
        self.phase = "spinup"
        self.jumped = True

    def _start_push(self, t: float, state: RobotState) -> None:
        """The legs extend from the crouch: a quintic CoM rise (zero velocity and acceleration at its start) to
        ``push_height`` above the stand, over ``push_time``, ending at its peak speed."""
        j = self.jump
        self._push_start, self._push_from = t, float(state.com[2])
        top = float(self._hold[2]) + j.push_height
        # a quintic [z0, z0, z0, top - 2d, top - d, top]: at rest at its start (no velocity, no acceleration), no
        # acceleration at its end, where it leaves at 5 d / T (d = 0.4 of the rise keeps it monotone)
        d = 0.4 * max(top - self._push_from, 0.0)
        z = BezierCurve(np.array([[self._push_from]] * 3 + [[top - 2 * d], [top - d], [top]]), j.push_time)
        self._push_curves = (z, z.derivative(), z.derivative().derivative())
        self.phase = "push"

    def _push_refs(self, t: float, state: RobotState) -> References:
        j = self.jump
        tau = t - self._push_start
        if tau >= j.push_time or (self.foot_clearance(state, "left") > 0.01 and self.foot_clearance(state, "right") > 0.01):
            self._start_flight(t, state)
            return self._flight_refs(t, state)
        z, vz, az = (float(curve.at_time(tau)[0]) for curve in self._push_curves)
        weight = self.robot.mass * GRAVITY
        fans = 0.5 * j.push_thrust_ratio * weight
        refs = References(com=np.array([self._hold[0], self._hold[1], z]), com_velocity=np.array([0.0, 0.0, vz]),
                          com_acceleration=np.array([0.0, 0.0, az]), base_rotation=self.base_rotation,
                          posture=self.posture, contact={s: 1.0 for s in SIDES}, max_thrust_fraction=3.0,
                          thrust_effort=0.01, thrust_ref=np.array([[0.0, fans], [0.0, fans]]))
        self.log = {"phase": 3.5}
        return refs

    def _start_flight(self, t: float, state: RobotState) -> None:
        j = self.jump
        c0 = state.com.copy()
        v0 = max(float(state.com_velocity[0]), 0.0)
        T = j.flight_time
        apex = j.obstacle_top + j.clearance + j.tuck_depth + self.foot_radius  # CoM height that clears
        z_land = float(self._hold[2])  # the height the jump started at
        vz0 = max(float(state.com_velocity[2]), 0.0) if j.crouch_depth > 0 else 0.0  # the legs' push carried on
        H = max(apex - c0[2], 0.05) / 0.875
        x1 = c0[0] + j.flight_distance
        # a flat-topped 7th-order height curve: the descent waits for the forward motion, which lags; it leaves with the
        # take-off's vertical speed (``7 (P1 - P0) / T``) and lands at the height the jump started at
        z = BezierCurve(np.array([[c0[2]], [c0[2] + vz0 * T / 7]] + [[c0[2] + H]] * 4 + [[z_land], [z_land]]), T)
        x = BezierCurve(np.array([[c0[0]], [c0[0] + v0 * T / 5], [c0[0] + 2 * v0 * T / 5], [x1 - 2 * v0 * T / 5],
                                  [x1 - v0 * T / 5], [x1]]), T)
        self._curves = (x, x.derivative(), x.derivative().derivative(), z, z.derivative(), z.derivative().derivative())
        self._y = float(c0[1])
        self.liftoff_time = t
        self.phase = "flight"

    # ---------------------------------------------------------------------------------------------
    def _spinup_refs(self, t: float, state: RobotState) -> References:
        j = self.jump
        weight = self.robot.mass * GRAVITY
        u = min((t - self.takeoff_time) / (0.7 * j.spinup_time), 1.0)
        thrust = float(np.sum(getattr(state, "thrust", np.zeros(2))))
        pushing = j.crouch_depth > 0
        if (not pushing and thrust >= 0.95 * j.lift_off_ratio * weight) or t - self.takeoff_time >= j.spinup_time \
                or (pushing and thrust >= 0.95 * j.push_thrust_ratio * weight and t - self.takeoff_time >= 0.7 * j.spinup_time):
            if pushing:
                self._start_push(t, state)
                return self._push_refs(t, state)
            self._start_flight(t, state)
            return self._flight_refs(t, state)
        # the fans spin up toward their share of the weight: the push's (crouching meanwhile), or the lift-off's
        target = 0.5 * (j.push_thrust_ratio if pushing else j.lift_off_ratio) * weight
        ramp = (1.0 - u) * self._thrust0 + u * target
        hold = self._hold.copy()
        hold[2] -= j.crouch_depth * _smoothstep(u)
        refs = References(com=hold, base_rotation=self.base_rotation, posture=self.posture,
                          contact={s: 1.0 for s in SIDES}, max_thrust_fraction=3.0, thrust_effort=0.01,
                          thrust_ref=np.array([[0.0, ramp[0]], [0.0, ramp[1]]]))
        self.log = {"phase": 3.0}
        return refs

    def _flight_refs(self, t: float, state: RobotState) -> References:
        j = self.jump
        tau = min(max(t - self.liftoff_time, 0.0), j.flight_time)
        xc, xv, xa, zc, zv, za = self._curves
        late = max(t - self.liftoff_time - j.flight_time, 0.0)  # not down yet: keep descending, as a late swing
        com = np.array([float(xc.at_time(tau)[0]), self._y, float(zc.at_time(tau)[0]) - DESCENT_SPEED * late])
        vel = np.array([float(xv.at_time(tau)[0]), 0.0, float(zv.at_time(tau)[0]) - (DESCENT_SPEED if late > 0 else 0.0)])
        acc = np.array([float(xa.at_time(tau)[0]), 0.0, float(za.at_time(tau)[0])])
        # thrust along the wanted acceleration (the curve's, plus a PD on the CoM's error: the cascade of a
        # multirotor): pitch the body toward it, feed the fans the force
        a_x = acc[0] + FLIGHT_KP * (com[0] - state.com[0]) + FLIGHT_KD * (vel[0] - state.com_velocity[0])
        up = GRAVITY + acc[2]
        pitch = min(max(math.atan2(a_x, max(up, 1.0)), -MAX_PITCH), MAX_PITCH)
        cp, sp = math.cos(pitch), math.sin(pitch)
        rotation = self.base_rotation @ np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])  # heading, then pitch
        lift = 0.5 * self.robot.mass * up / math.cos(pitch)
        contact = {s: 0.0 for s in SIDES}
        swing = {}
        u = tau / j.flight_time
        # the legs: tucked over the first quarter, held, extended for the landing from 70 % of the flight
        bump = _smoothstep(u / 0.25) * (1.0 - _smoothstep((u - 0.7) / 0.2))
        depth = self._stand_depth - (self._stand_depth - j.tuck_depth) * bump
        back = j.tuck_back * bump
        for s in SIDES:
            if s in self._landed:
                contact[s] = 1.0
                continue
            # under the measured body, not the plan: chasing a plan that runs ahead throws the legs forward
            off = self._feet_offset[s]
            c_now, v_now = state.com, state.com_velocity
            p = np.array([c_now[0] + off[0] - back, c_now[1] + off[1], c_now[2] - depth - (0.01 if u > 0.85 else 0.0)])
            swing[s] = (p, np.array([v_now[0], v_now[1], v_now[2]]), np.zeros(3))
            if u > 0.5 and self.foot_clearance(state, s) < self.cfg.touch_tolerance:
                self._landed.add(s)
                if self.landing_time is None:
                    self.landing_time = t
        if len(self._landed) == 2 or t - self.liftoff_time >= j.flight_time + 1.5:
            self.phase, self.touchdown_time = "double", t
            self.stance = "left" if self.stance == "right" else "right"
            self.mpc.reset()
            self._next_mpc = -math.inf
            self.observer.reset()
        refs = References(com=com, com_velocity=vel, com_acceleration=acc, base_rotation=rotation, posture=self.posture,
                          contact=contact, swing=swing, max_thrust_fraction=3.0, thrust_effort=0.01,
                          thrust_ref=np.array([[0.0, lift], [0.0, lift]]))
        self.log = {"phase": 4.0}
        return refs

    def __call__(self, t: float, state: RobotState) -> References:
        if self.phase == "spinup":
            return self._spinup_refs(t, state)
        if self.phase == "push":
            return self._push_refs(t, state)
        if self.phase == "flight":
            return self._flight_refs(t, state)
        if (not self.jumped and self.phase == "double" and self.mpc is not None
                and float(state.com[0]) >= self.jump.takeoff_x
                and all(self.foot_clearance(state, s) < self.cfg.touch_tolerance for s in SIDES)):
            self._start_spinup(t, state)
            return self._spinup_refs(t, state)
        return super().__call__(t, state)

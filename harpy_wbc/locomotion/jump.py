r"""A thruster-assisted jump over an obstacle, inside the walk: launch, flight, landing, walk on.

:class:`JumpWalker` walks like :class:`~harpy_wbc.locomotion.walker.Walker` until its CoM, in double
support, passes ``takeoff_x``; then:

* **Launch** (``launch_time``): both feet still down, the CoM starts along the flight curve while the
  fans spin up (their 0.1 s lag is why the launch is not instant); the feet's contact weights ramp to 0.
* **Flight**: the CoM height follows a quintic Bezier curve over launch and flight with control heights
  :math:`[0, 0, H, H, 0, 0]` (apex :math:`\tfrac{5}{8} H` above the start, zero vertical velocity and
  acceleration at both ends); along x the legs bring the body to the flight speed during the launch
  and the flight coasts at it, ``flight_distance`` in all. With no foot down the fans carry
  everything: the QP has no thrust-share cap. The feet follow the CoM, tucked ``tuck_depth`` below it at mid-flight and
  extended back to their standing depth for the landing.
* **Landing**: each foot is switched to contact when its sphere touches the ground; when both are
  down the walk resumes in double support (the MPC starts afresh).

The apex is chosen so that the tucked feet clear the obstacle's top by ``clearance``.

**Why the feet swing back in flight.** The fans sit 2.5 cm behind and 19 cm above the CoM: their lift
pitches the body nose down, and a gimbal force that cancels that moment points backward. Any thrust
through the CoM from there points back and up, so a forward flight needs the CoM behind the fans:
the legs (about 1.4 kg together) move it back when the feet swing ``tuck_back`` behind the CoM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.gait.bezier import BezierCurve
from harpy_wbc.kinematics.leg import SIDES
from harpy_wbc.locomotion.walker import Walker, WalkerConfig
from harpy_wbc.wbc.problem import References
from harpy_wbc.wbc.state import RobotState


@dataclass
class JumpConfig:
    """Where and how to jump (SI units, world frame, along +x)."""

    takeoff_x: float  # m: the CoM passes it in double support -> launch
    flight_distance: float  # m: CoM travel from take-off to landing
    obstacle_top: float  # m: height the feet must clear
    clearance: float = 0.06  # m above the obstacle's top
    tuck_depth: float = 0.30  # m: the feet below the CoM at mid-flight
    tuck_back: float = 0.15  # m: the feet behind the CoM at mid-flight (see the module doc)
    launch_time: float = 0.35  # s
    flight_time: float = 1.2  # s


class JumpWalker(Walker):
    """A walker that jumps once (see the module doc)."""

    def __init__(self, robot, config: WalkerConfig, jump: JumpConfig, terrain=None, posture=None):
        super().__init__(robot, config, terrain=terrain, posture=posture)
        self.jump = jump
        self.jumped = False
        self.takeoff_time: float | None = None
        self.landing_time: float | None = None
        self._z_curve: BezierCurve | None = None
        self._feet_offset: dict = {}
        self._landed: set = set()

    def _start_launch(self, t: float, state: RobotState) -> None:
        j, c = self.jump, self.cfg
        c0 = state.com.copy()
        T = j.launch_time + j.flight_time
        stand_depth = float(c0[2] - np.mean([state.foot[f"{s}_foot"]["position"][2] for s in SIDES]))
        apex = j.obstacle_top + j.clearance + j.tuck_depth + self.foot_radius  # CoM height that clears
        H = max(apex - c0[2], 0.05) / 0.625
        # height: a quintic over launch and flight; along x: the legs accelerate the body to the flight speed
        # during the launch, and the flight coasts at it (no horizontal thrust needed, see the module doc)
        self._z_curve = BezierCurve(np.array([[c0[2]], [c0[2]], [c0[2] + H], [c0[2] + H], [c0[2]], [c0[2]]]), T)
        self._z_velocity = self._z_curve.derivative()
        self._z_acceleration = self._z_velocity.derivative()
        v0 = float(state.com_velocity[0])
        self._flight_speed = j.flight_distance / (0.5 * j.launch_time + j.flight_time)
        self._x0, self._v0, self._c0 = float(c0[0]), v0, c0.copy()
        self._ax = (self._flight_speed - v0) / j.launch_time
        self._duration = T
        self._stand_depth = stand_depth
        self._feet_offset = {s: state.foot[f"{s}_foot"]["position"][:2] - c0[:2] for s in SIDES}
        self.takeoff_time = t
        self.phase = "launch"
        self.jumped = True

    def _flight_refs(self, t: float, state: RobotState) -> References:
        j = self.jump
        tau = min(max(t - self.takeoff_time, 0.0), self._duration)
        tl = min(tau, j.launch_time)
        x = self._x0 + self._v0 * tl + 0.5 * self._ax * tl * tl + self._flight_speed * max(tau - j.launch_time, 0.0)
        vx = self._v0 + self._ax * tl if tau < j.launch_time else self._flight_speed
        ax = self._ax if tau < j.launch_time else 0.0
        com = np.array([x, self._c0[1], float(self._z_curve.at_time(tau)[0])])
        vel = np.array([vx, 0.0, float(self._z_velocity.at_time(tau)[0])])
        acc = np.array([ax, 0.0, float(self._z_acceleration.at_time(tau)[0])])
        contact = {s: 0.0 for s in SIDES}
        swing = {}
        if tau < j.launch_time:  # launch: feet down, unloading over its last 0.1 s
            for s in SIDES:
                contact[s] = min(1.0, max(0.0, (j.launch_time - tau) / 0.1))
        else:
            self.phase = "flight"
            # the feet: tucked at mid-flight, back to the standing depth for the landing (a smooth bump)
            u = (tau - j.launch_time) / j.flight_time
            bump = math.sin(math.pi * min(u / 0.85, 1.0)) ** 2
            depth = self._stand_depth - (self._stand_depth - j.tuck_depth) * bump
            d_depth = 0.0
            back = j.tuck_back * bump
            for s in SIDES:
                if s in self._landed:
                    contact[s] = 1.0
                    continue
                off = self._feet_offset[s]
                # under the measured body, not the plan: chasing a plan that runs ahead would throw the legs
                # forward and the body back
                c_now, v_now = state.com, state.com_velocity
                p = np.array([c_now[0] + off[0] - back, c_now[1] + off[1], c_now[2] - depth - (0.01 if u > 0.85 else 0.0)])
                swing[s] = (p, np.array([v_now[0], v_now[1], v_now[2] - d_depth]), np.zeros(3))
                if u > 0.6 and self.foot_clearance(state, s) < self.cfg.touch_tolerance:
                    self._landed.add(s)
                    if self.landing_time is None:
                        self.landing_time = t
            if len(self._landed) == 2 or t - self.takeoff_time >= self._duration + 0.3:
                self.phase, self.touchdown_time = "double", t
                self.stance = "left" if self.stance == "right" else "right"
                self.mpc.reset()
                self._next_mpc = -math.inf
                self._previous = None
                self.disturbance[:] = 0.0
        # the fans carry the flight: their feed-forward is the curve's vertical force, and the QP's thrust
        # effort is lowered (their 0.1 s lag is why the launch spins them up while the feet are still down)
        lift = 0.5 * self.robot.mass * (9.81 + acc[2])
        refs = References(com=com, com_velocity=vel, com_acceleration=acc, base_rotation=self.base_rotation,
                          posture=self.posture, contact=contact, swing=swing, max_thrust_fraction=3.0,
                          thrust_ref=np.array([[0.0, lift], [0.0, lift]]), thrust_effort=0.01)
        self.log = {"phase": 3.0}
        return refs

    def __call__(self, t: float, state: RobotState) -> References:
        if self.phase in ("launch", "flight"):
            return self._flight_refs(t, state)
        both_down = all(self.foot_clearance(state, s) < self.cfg.touch_tolerance for s in SIDES)
        if (not self.jumped and self.phase == "double" and self.mpc is not None and both_down
                and float(state.com[0]) >= self.jump.takeoff_x):
            self._start_launch(t, state)
            return self._flight_refs(t, state)
        return super().__call__(t, state)

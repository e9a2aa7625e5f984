r"""The walking reference: MPC footholds and thrust -> swing curves, contact ramps -> whole-body QP references.

Each tick :class:`Walker` turns the measured state into :class:`~harpy_wbc.wbc.problem.References`:

* **Steps are events, not a clock** (:class:`~harpy_wbc.locomotion.step_sequencer.StepSequencer`): a swing
  of ``swing_time`` ends when the foot touches the ground, then a double support of ``double_support_time``
  ramps the landed foot in and the other out before it lifts.
* **The MPC** (:class:`~harpy_wbc.mpc.lip_mpc.LipMpc`, re-solved every ``mpc_period``) plans in the
  heading frame from the measured CoM: the next footholds and the fans' vertical forces. The swing
  curve is retargeted to the planned foothold until ``freeze_time`` before its end.
* **CoM.** Horizontally the CoM of a point-footed pendulum is not servoed within a step (its
  acceleration is what gravity, the stance foot and the thrust give): the QP gets the LIP's
  acceleration :math:`\omega^2 (c - p')` as a feed-forward (with :math:`\omega` and the pivot
  :math:`p'` from the planned thrust) and the present position and velocity as the reference; the
  MPC's footholds close the loop. Vertically the CoM is held ``com_height`` above the ground under
  it. Before ``start_time`` the robot stands (PD on the initial CoM).
* **Disturbance observer** (:class:`~harpy_wbc.locomotion.observer.DisturbanceObserver`). What the LIP does not explain (a double support, the CoM's bobbing, the
  legs' swing, a slope's pull) shows as :math:`d = \ddot c_{measured} - \omega^2 (c - p')`; its low-pass
  estimate (``observer_time``) goes to the MPC as a constant acceleration over the horizon, which makes
  the plan offset-free (without it the robot drifts about 0.1 m/s from the commanded speed). A one-tick
  residual above ``observer_impulse`` (30 m/s^2, a 6 cm/s velocity step in 2 ms) is an impulse, a push or an
  impact: the plan starts from the velocity it left, and it is not learnt as a lasting force (a 1 N s push
  reads as 125 m/s^2 for one tick; learnt, it made the MPC step for a force that was gone).
* **Speed integral** (:class:`~harpy_wbc.locomotion.observer.SpeedIntegral`). The speed handed to the MPC is the command plus
  :math:`k_i \int (v_{cmd} - v)\, dt` (bounded by ``max_speed_bias``, and below): the loop's own offset (about 30 %
  short at 0.5 m/s without it, from the landing impacts the LIP does not model) is integrated out, as a
  cruise control would. The offset is a share of the command (the bias settles at 0.2-0.25 of it), so the
  integral may not grow past ``speed_bias_fraction`` of the command plus :data:`SPEED_BIAS_FLOOR` (anti-windup):
  without that, a 4 N s push while stepping in place wound it to -0.39 m/s in the second the robot ran on, and the
  robot then walked backward at 0.15-0.2 m/s for 3 s after it had stopped.
* **Torso** level with yaw ``heading``; thrust tracked from the MPC's plan.
* **A heading that gives way** (``heading_follow``, the legs-first reaction to a fan failure): with no fan to turn
  the body, its yaw is held only through the short double supports (below), and it swings 20-60 deg off in the
  falls measured. At each touchdown the heading then moves ``heading_follow`` of the way to the torso's yaw, so the
  footholds are planned where the hips can reach them: when it was chosen (with the controller of then) 0.5
  survived 188 of 210 failure cases on the legs, against 176 holding the heading and 179 following the yaw all the way
  (the reaction as a whole now survives 293 of 294: ``docs/scenarios/thruster-failure.md``).
* **Yaw without fans** (``yaw_rate_gain``). The centroidal yaw momentum changes by
  :math:`\tau_z = (p - c)_x f_y - (p - c)_y f_x`; on one point foot the pendulum's force :math:`f = m\omega^2 (c - p)`
  is parallel to :math:`c - p`, so :math:`\tau_z = 0`: without fans only a double support (the feet's forces across
  their 0.2 m) turns the body, and the legs-only gait's lasts 30 ms (50 ms after a fan failure). There the QP's orientation PD (150 1/s^2 on
  the yaw error) asks for the whole correction at once. With ``yaw_rate_gain`` :math:`K` the QP is asked for a yaw
  rate instead, :math:`\omega_{z,ref} = -K\,(\psi - \psi_{heading})`, with no yaw stiffness (the reference's yaw
  is the measured one), approached at the QP's damping (25 1/s). Measured stepping in place on the legs
  (``benchmarks/legs_only_yaw.py``, 20 s): the double supports reverse the yaw momentum either way (the sway's
  lateral forces act on staggered feet too), but into a larger one in 6 of 21 with the PD and 1 of 21 with
  :math:`K = 3` 1/s; the yaw rate is 0.47 rad/s rms instead of 0.61 and the momentum 0.038 N m s instead of
  0.047, while the yaw's range grows from 20 to 26 deg (no stiffness holds it).
* **Lateral thrust from the torso's roll** (``roll_gain``, ``max_roll``). The gimbals tilt the thrust only about the
  pitch axis, so sideways the fans give no force and a push is caught by the feet alone, at their friction limit.
  With the fans lifting, the torso's reference rolls against the lateral velocity,
  :math:`\rho = \mathrm{clip}(K v_y, \pm\rho_{max})`, which tilts the collective :math:`T` by as much:
  :math:`F_y = -T \sin\rho` at the fans' height :math:`h` above the CoM, whose effect on the pendulum,
  :math:`F_y (1 + h/z_c)/m`, goes to the QP's CoM feed-forward (the MPC does not plan it; the disturbance observer
  learns what lasts). Measured (``benchmarks/push_ratio.py``): the fans recover 3 N s in 7 of 8 directions and
  phases and 4 N s in 6 of 8, against 4 and 4; walking, the torso rolls at most 2.3-2.8 deg. At a fan failure the
  roll found then eases back to level over ``roll_release_time`` (0.3 s) instead of at once: a failure at 0 or 0.5 m/s
  stands in 167 of 168 cases, against 166 (``benchmarks/thruster_failure_sweep.py``; 168 with
  :data:`~harpy_wbc.locomotion.two_foot_stand.HALT_MAX_LIFT_FRACTION` at 0.25).
* **Fans on demand** (``fans_on_demand``). The fans idle, nothing planned and the QP's collective capped at 0, until
  the disturbance observer sees an impulse (a one-tick residual above ``observer_impulse``: a push); from then on they
  act as usual. On the legs-only gait in place (``push --set fans_on_demand=on``) the fans recover as many pushes as
  when they lift all along on their own gait (``benchmarks/push_ratio.py --fans-on-demand``: 3 N s in 7 of 8
  directions and phases, 4 N s in 6, 6 N s in 2; which case fails moves with details as small as 0.04 N of idle
  thrust), and spend nothing before the push (a 3 N s push over 7 s: 2.2 kJ against 3.8 kJ). Walking
  (``walk --set fans_on_demand=on``, ``push --set speed=0.5``) the legs' walking gait carries the robot up to 0.75 m/s
  with the fans asleep, and a push wakes them the same way (docs/scenarios/push.md). With ``fans_sleep_after`` the
  woken fans sleep again (:mod:`harpy_wbc.locomotion.fan_policy`): once the heading-frame velocity error, low-passed
  over ``FANS_CALM_TIME``, has stayed under ``FANS_CALM_SPEED`` that long, their collective winds down linearly over ``fans_sleep_ramp`` (another
  impulse wakes them again at once). A fan failure's handler, once it has found one, owns the fans instead.
* **A gentle start** (``speed_rate``). The speed command can follow ``speed`` at a bounded rate, from 0 at
  ``start_time`` and after any change of ``speed``; the legs alone need it to start walking
  (``harpy_wbc.locomotion.presets.LEGS_SPEED_RATE``).
* **Friction in the plan** (``plan_friction`` :math:`\mu`): the pendulum's foot force leans
  :math:`F_x / F_z = (c - p')/z_c - \tan\phi` from the vertical (heading frame, :math:`p'` the effective pivot). On
  ground rising at :math:`\theta` along the heading, the friction cone about its normal allows
  :math:`\tan(\theta - \mathrm{atan}\,\mu) \le -F_x/F_z \le \tan(\theta + \mathrm{atan}\,\mu)`, so the MPC keeps the
  CoM's lead over every planned pivot within
  :math:`z_c [\tan\phi - \tan(\theta + \mathrm{atan}\,\mu),\ \tan\phi - \tan(\theta - \mathrm{atan}\,\mu)]`.
  Without it, a friction-limited stance reads as a backward pull in the disturbance observer, the MPC puts the
  feet further back, and the next stance is more friction-limited still (measured on 30 deg).
* **Fans pushing forward** (``push_margin``, with ``plan_friction``; for steep slopes): the fans add a force
  :math:`F_x = m g_{eff} \tan\phi` along the heading, so in steady walking the feet push back by as much and
  their force leans :math:`\phi` back from the vertical, into a slope's friction cone. Its moment about the
  CoM (the fans are :math:`h` above it) moves the pendulum's pivot back by :math:`\delta = (z_c + h)\tan\phi`
  (:class:`~harpy_wbc.reduced.lip.ThrusterLip`), independent of the lift; the MPC plans the effective
  pivots :math:`p - \delta` and the feet land :math:`\delta` ahead of them, the CoM trailing its stance foot.
  The MPC then keeps the collective above what the gimbals need to tilt that far
  (:math:`T \ge m g \tan\phi / (\tan\gamma + \tan\phi)`, with a margin). The angle follows the ground
  (``friction_lookahead`` ahead of the CoM): :math:`\phi = \max(0, \theta - \mathrm{atan}\,\mu + \text{margin})`,
  approached at ``push_rate``; on flat ground a push would itself slide the feet (the cone's backward side).

Frames: world (z up); the heading frame is the world rotated by ``heading`` about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from harpy_wbc.errors import ParameterError, is_nonnegative_number
from harpy_wbc.locomotion.fan_policy import FansOnDemand
from harpy_wbc.locomotion.heading import Heading, level_rotation
from harpy_wbc.locomotion.observer import DisturbanceObserver, SpeedIntegral
from harpy_wbc.locomotion.slope_push import SlopePush, push_angle
from harpy_wbc.locomotion.step_sequencer import OTHER as _OTHER
from harpy_wbc.locomotion.step_sequencer import StepSequencer, StepTiming
from harpy_wbc.locomotion.two_foot_stand import TwoFootStand, hip_reach
from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.mpc.beside import MpcBeside
from harpy_wbc.mpc.lip_mpc import LipMpc, MpcConfig, MpcPlan
from harpy_wbc.reduced.lip import ThrusterLip
from harpy_wbc.wbc.problem import References
from harpy_wbc.wbc.state import RobotState
from harpy_wbc.world.constants import GRAVITY, SIDES

if TYPE_CHECKING:
    from harpy_wbc.world.terrain import Terrain

MPC_BESIDE_DELAY_TICKS = 2  # with the MPC beside the tick, its plan is taken this many ticks after it was sent
SPEED_BIAS_FLOOR = 0.05  # m/s: the speed integral's bound at a zero command (WalkerConfig.speed_bias_fraction)


@dataclass
class WalkerConfig:
    """Timing and geometry of the walk (SI units)."""

    speed: float = 0.0  # m/s along the heading
    heading: float = 0.0  # rad, world yaw of the walk and of the torso
    start_time: float = 0.5  # s, stand before
    speed_rate: float | None = None  # m/s^2: the speed command follows ``speed`` at most this fast, from 0 (None: at once)
    swing_time: float = 0.25  # s
    double_support_time: float = 0.05  # s
    ramp_time: float = 0.04  # s, contact weight 0 -> 1 after touchdown
    step_height: float = 0.06  # m, the swing curve's middle control point above the step
    approach_height: float = 0.015  # m: the retargeted swing comes down through this point above its target (0: no)
    touchdown_depth: float = 0.005  # m, the swing curve ends this far below the ground (a firm touchdown)
    touch_tolerance: float = 0.004  # m, sphere bottom within this of the ground: touched down
    descent_speed: float = 0.3  # m/s, a late swing keeps descending
    freeze_time: float = 0.12  # s, the foothold is fixed this long before touchdown
    mpc_period: float = 0.01  # s
    com_height: float | None = None  # m above the ground; None: the initial one, less com_lowering
    com_lowering: float = 0.0  # m: with com_height None, walk this much lower than the initial height
    max_collective_fraction: float = 0.4  # the MPC's fans carry at most this share of the weight
    w_thrust: float = 0.005  # the MPC's thrust effort weight
    w_lane: float = 10.0  # the MPC's pull of the CoM back to its lane (the initial lateral position)
    weight_shift: float = 0.06  # m, the CoM moves this far toward the first stance foot before the walk
    shift_time: float = 0.4  # s, over the last shift_time of the stand
    gravity: float = GRAVITY  # m/s^2, what the planner assumes (the lunar scenario lowers it)
    relief_thrust: float = 0.0  # N, a collective the fans carry on top of the plan (the lunar scenario's)
    first_stance: str = "left"
    on_fan_failure: dict | None = None  # WalkerConfig fields to switch to when a fan fails (a legs-first gait)
    halt: bool = False  # stand at the first touchdown whose feet can hold the robot (see TwoFootStand.can_stand)
    fan_ramp_down: float = 0.0  # s: after a fan fails, the other one's thrust is ramped to 0 over this (0: kept)
    hold_gimbals_on_failure: bool = True  # after a fan fails, stepping: the QP may not tilt the gimbals further
    yaw_rate_gain: float | None = None  # 1/s: stepping, ask the QP for the yaw rate -gain x yaw error (module doc); None: PD
    heading_follow: float = 0.0  # at each touchdown the heading moves this share of the way to the torso's yaw (module doc)
    roll_term: float = 1.0  # the fans' roll torque in the LIP's capture point: 1 on, 0 off, -1 flipped (ablations)
    roll_gain: float = 0.3  # rad per m/s: with the fans lifting, the torso rolls against the lateral velocity (module doc)
    max_roll: float = 0.3  # rad, ... at most this far
    roll_release_time: float = 0.3  # s: after a fan failure the roll eases back to level over this (0: at once)
    mpc_beside: bool = False  # the MPC in its own process beside the tick: its plan reaches the QP 2 ticks later
    fans_on_demand: bool = False  # the fans idle (no thrust planned or allowed) until the walker sees an impulse (module doc)
    fans_sleep_after: float | None = None  # s: with fans_on_demand, woken fans sleep again once calm this long (None: never)
    fans_sleep_ramp: float = 1.0  # s: ... winding their collective down to 0 over this
    step_width: float | None = 0.1  # m, the feet's nominal lateral offset from the CoM; None: the stance's half-width
    double_support_gain: float = 15.0  # 1/s: in double support the CoM accelerates toward the commanded speed
    speed_integral_gain: float = 0.5  # 1/s: the speed handed to the MPC integrates the speed error
    max_speed_bias: float = 0.4  # m/s, the integral's bound ...
    speed_bias_fraction: float = 0.5  # ... and it grows no further than this share of the command, plus 0.05 m/s
    observer_time: float = 0.3  # s, time constant of the disturbance observer (0: off)
    observer_impulse: float = 30.0  # m/s^2: a one-tick residual above this is an impulse (a push, an impact), not a force
    plan_friction: float | None = None  # the feet's friction coefficient the MPC bounds the pendulum with (None: not)
    push_margin: float | None = None  # rad: with plan_friction, the fans push forward on steep ground (module doc)
    push_rate: float = 0.6  # rad/s: how fast the push angle follows the ground (0.2: 30 deg climbs 3.3 m in 14 s, 0.6: 3.9 m)
    friction_lookahead: float = 0.3  # m: the MPC's friction bound takes the ground's slope this far ahead of the CoM
    mpc: dict | None = None  # other MpcConfig fields of the walker's MPC, e.g. {"dt": 0.05, "horizon": 30} (None: defaults)

    def __post_init__(self):
        for name in ("swing_time", "double_support_time", "ramp_time", "mpc_period"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"walker {name} must be > 0 s, got {getattr(self, name)!r}")
        if not is_nonnegative_number(self.speed_bias_fraction):
            raise ParameterError(f"speed_bias_fraction must be a number >= 0, got {self.speed_bias_fraction!r}")
        if not (isinstance(self.heading_follow, (int, float)) and 0 <= self.heading_follow <= 1):
            raise ParameterError(f"heading_follow must be a share in [0, 1], got {self.heading_follow!r}")
        if self.roll_term not in (-1.0, 0.0, 1.0) or isinstance(self.roll_term, bool):
            raise ParameterError(f"roll_term must be 1 (on), 0 (off) or -1 (flipped), got {self.roll_term!r}")
        if not is_nonnegative_number(self.roll_gain):
            raise ParameterError(f"roll_gain must be a number >= 0 rad per m/s, got {self.roll_gain!r}")
        if not (isinstance(self.max_roll, (int, float)) and 0 <= self.max_roll <= 0.5):
            raise ParameterError(f"max_roll must be in [0, 0.5] rad, got {self.max_roll!r}")
        if self.speed_rate is not None and not (is_nonnegative_number(self.speed_rate) and self.speed_rate > 0):
            raise ParameterError(f"speed_rate must be None or > 0 m/s^2, got {self.speed_rate!r}")
        if self.fans_sleep_after is not None and not (self.fans_on_demand and is_nonnegative_number(self.fans_sleep_after)):
            raise ParameterError(f"fans_sleep_after needs fans_on_demand and must be >= 0 s, got {self.fans_sleep_after!r}")
        if not (is_nonnegative_number(self.fans_sleep_ramp) and self.fans_sleep_ramp > 0):
            raise ParameterError(f"fans_sleep_ramp must be > 0 s, got {self.fans_sleep_ramp!r}")
        if not is_nonnegative_number(self.roll_release_time):
            raise ParameterError(f"roll_release_time must be a number >= 0 s, got {self.roll_release_time!r}")
        if not (math.isfinite(self.speed) and abs(self.speed) <= 2.0):
            raise ParameterError(f"walking speed must be within +/-2 m/s, got {self.speed!r}")
        if self.first_stance not in SIDES:
            raise ParameterError(f"first_stance must be left or right, got {self.first_stance!r}")
        if self.yaw_rate_gain is not None and not (math.isfinite(self.yaw_rate_gain) and self.yaw_rate_gain > 0):
            raise ParameterError(f"yaw_rate_gain must be > 0 1/s (or None), got {self.yaw_rate_gain!r}")
        if self.mpc is not None:
            fixed = {"form", "step_time", "control_dt", "w_thrust", "max_collective_fraction", "w_lane"}  # set from above
            unknown = set(self.mpc) - (set(MpcConfig.__dataclass_fields__) - fixed)
            if unknown:
                raise ParameterError(f"walker mpc takes MpcConfig fields other than {sorted(fixed)}, got {sorted(unknown)}")
        if self.plan_friction is not None and not self.plan_friction > 0:
            raise ParameterError(f"plan_friction must be > 0, got {self.plan_friction!r}")
        if self.push_margin is not None and not (self.plan_friction is not None and 0.0 <= self.push_margin < 0.5):
            raise ParameterError("push_margin needs plan_friction and must be in [0, 0.5) rad")


def _on_steps(name: str) -> property:
    return property(lambda self: getattr(self.sequencer, name), lambda self, value: setattr(self.sequencer, name, value))


class Walker:
    """Reference source for :class:`~harpy_wbc.stack.WbcController` (``(t, state) -> References``).

    Args:
        robot: the model.
        config: the walk.
        terrain: the ground the controller knows (:class:`~harpy_wbc.world.terrain.Terrain`; flat when None).
        posture: the posture task's configuration (the standing one by default).
    """

    def __init__(self, robot: HarpyModel, config: WalkerConfig | None = None, terrain: "Terrain | None" = None,
                 posture: np.ndarray | None = None):
        from harpy_wbc.world.terrain import Terrain

        self.robot = robot
        self.cfg = c = config or WalkerConfig()
        self.terrain = terrain or Terrain()
        self.ground = self.terrain.height
        self.posture = robot.q_neutral.copy() if posture is None else posture
        self.foot_radius = robot.params.geometry.foot_radius
        self.heading = Heading(c.heading)
        self.mpc_config = MpcConfig(form="nonlinear", step_time=c.swing_time + c.double_support_time, control_dt=c.mpc_period,
                                    w_thrust=c.w_thrust, max_collective_fraction=c.max_collective_fraction,
                                    w_lane=c.w_lane, **(c.mpc or {}))
        self.lip: ThrusterLip | None = None
        self.mpc: LipMpc | None = None
        self.sequencer = StepSequencer(self._step_timing(), c.first_stance)
        self._step_target: np.ndarray | None = None  # heading frame, m: the next foothold when not the MPC's
        self.plan: MpcPlan | None = None
        self._next_mpc = -math.inf
        self._plan_wait = 0  # ticks until the plan sent to the MPC beside the tick is taken (mpc_beside)
        self._pending_lag = np.zeros(2)  # the pivot lag of the plan sent (m, heading frame)
        self.observer = DisturbanceObserver(c.observer_time, c.observer_impulse)
        self.speed_integral = SpeedIntegral(c.speed_integral_gain, c.max_speed_bias, c.speed_bias_fraction,
                                            SPEED_BIAS_FLOOR)
        self.fan_policy = FansOnDemand(c.fans_on_demand, c.fans_sleep_after, c.fans_sleep_ramp, robot.mass)
        self._last_t: float | None = None
        self._stand_com: np.ndarray | None = None
        self._halted = False
        self.halt_time: float | None = None  # s, when the robot stood (``halt``: the first touchdown that can stand)
        self._failure_time: float | None = None  # when a fan failure was found (s)
        self._failure_thrust: float | None = None  # the fans' thrust then (N), where the other fan's ramp starts
        self.speed_command = 0.0  # m/s along the heading: ``speed``, followed at ``speed_rate`` (from 0 at the start)
        self.roll = 0.0  # rad, the torso's roll reference of the last tick (``roll_gain``; heading frame)
        self._failure_roll = 0.0  # rad, ... when the fan failure was found (eased back to level from there)
        self.log: dict = {}

    def _step_timing(self) -> StepTiming:
        c = self.cfg
        return StepTiming(c.swing_time, c.double_support_time, c.ramp_time, c.freeze_time, c.descent_speed,
                          c.touch_tolerance, c.step_height, c.approach_height)

    def _configure_components(self) -> None:
        """Hand the config's fields to the components, keeping their state (a fan failure's gait may change them)."""
        c = self.cfg
        self.sequencer.timing = self._step_timing()
        self.observer.time_constant, self.observer.impulse = c.observer_time, c.observer_impulse
        integral = self.speed_integral
        integral.gain, integral.max_bias, integral.fraction = c.speed_integral_gain, c.max_speed_bias, c.speed_bias_fraction
        fans = self.fan_policy
        fans.enabled, fans.sleep_after, fans.sleep_ramp = c.fans_on_demand, c.fans_sleep_after, c.fans_sleep_ramp

    @property
    def disturbance(self) -> np.ndarray:
        """The disturbance observer's estimate (heading frame, m/s^2)."""
        return self.observer.value

    @disturbance.setter
    def disturbance(self, value) -> None:
        self.observer.value = np.asarray(value, dtype=float)

    @property
    def speed_bias(self) -> float:
        """The speed integral (m/s) added to the command the MPC is given."""
        return self.speed_integral.bias

    # ---------------------------------------------------------------------------------------------
    def _setup(self, state: RobotState) -> None:
        c = self.cfg
        feet = [state.foot[f"{s}_foot"]["position"] for s in SIDES]
        ground = self.ground(float(state.com[0]), float(state.com[1]))
        self.com_height = (float(state.com[2]) - ground - c.com_lowering) if c.com_height is None else c.com_height
        fans = [state.thruster[n]["position"] - state.com for n in state.thruster]
        self.lip = ThrusterLip(mass=self.robot.mass, z_c=self.com_height, arm=float(np.mean([abs(f[1]) for f in fans])),
                               fan_x=float(np.mean([f[0] for f in fans])), fan_height=float(np.mean([f[2] for f in fans])),
                               g=c.gravity, max_thrust=self.robot.params.thruster.max_thrust - 0.5 * c.relief_thrust,
                               roll_term=float(c.roll_term))
        self.slope_push = SlopePush(self.lip, self.robot.params.thruster.gimbal_range, c.max_collective_fraction)
        self._set_step_width(0.5 * abs(float(feet[0][1] - feet[1][1])) if c.step_width is None else c.step_width)
        self.hip_reach = hip_reach(self.robot)
        self.stand = TwoFootStand(self.lip, self.hip_reach, self.robot.params.thruster.gimbal_range, self.heading)
        self.mpc = self._make_mpc()
        if c.fans_on_demand:  # asleep: the MPC plans no thrust until an impulse wakes the fans (_observe)
            self.mpc.fan_max[:] = 0.0
        self._stand_com = state.com.copy()
        self.lane = float(self.heading.to_frame(state.com[:2])[1])
        toward = state.foot[f"{c.first_stance}_foot"]["position"][:2] - state.com[:2]
        self._shift = c.weight_shift * toward / max(float(np.linalg.norm(toward)), 1e-9)

    def _set_step_width(self, half_width: float) -> None:
        """The MPC's lateral foothold offsets from the CoM: ``half_width`` (m), within -0.05 / +0.1 m of it."""
        self.mpc_config.nominal_width = half_width
        self.mpc_config.max_width = half_width + 0.1
        self.mpc_config.min_width = max(half_width - 0.05, 0.04)

    def foot_clearance(self, state: RobotState, side: str) -> float:
        """Height of the foot sphere's bottom above the ground under it (m)."""
        p = state.foot[f"{side}_foot"]["position"]
        return float(p[2]) - self.foot_radius - self.ground(float(p[0]), float(p[1]))

    # ---------------------------------------------------------------------------------------------
    def _make_mpc(self):
        """The walker's MPC: in this process, or beside it (``mpc_beside``)."""
        return MpcBeside(self.lip, self.mpc_config) if self.cfg.mpc_beside else LipMpc(self.lip, self.mpc_config)

    def _mpc_problem(self, t: float, state: RobotState, thrust_now) -> tuple[tuple, dict]:
        """The MPC's problem of this tick: :meth:`LipMpc.solve`'s arguments."""
        c = self.cfg
        stance_foot = state.foot[f"{self.stance}_foot"]["position"][:2]
        t_remaining = self.sequencer.time_to_touchdown(t)
        s = np.concatenate([self.heading.to_frame(state.com[:2]), self.heading.to_frame(state.com_velocity[:2])])
        return (s, self.heading.to_frame(stance_foot) - self.pivot_lag, self.stance, t_remaining), dict(
            velocity_ref=(self.speed_command + self.speed_bias, 0.0), thrust_now=thrust_now, lane=self.lane,
            disturbance=self.disturbance, reach_shift=float(self.pivot_lag[0]), lean_window=self.lean_window(state))

    def _replan(self, t: float, state: RobotState, thrust_now) -> None:
        """Re-plan from this tick's state: at once, or (``mpc_beside``) sent now and taken
        :data:`MPC_BESIDE_DELAY_TICKS` ticks later, while the plant steps (a fixed delay keeps a run deterministic)."""
        args, kwargs = self._mpc_problem(t, state, thrust_now)
        if self.cfg.mpc_beside:
            if self.mpc.pending:  # (a re-plan before the last plan was taken: take it first)
                self._collect_plan()
            self.mpc.submit(*args, **kwargs)
            self._pending_lag = self.pivot_lag.copy()
            self._plan_wait = MPC_BESIDE_DELAY_TICKS
            return
        plan = self.mpc.solve(*args, **kwargs)
        plan.footholds = plan.footholds + self.pivot_lag  # the feet land ahead of the pivots planned
        self.plan = plan

    def _collect_plan(self) -> None:
        """The plan sent at the last tick (``mpc_beside``), once it is in."""
        plan = self.mpc.result()
        plan.footholds = plan.footholds + self._pending_lag
        self.plan = plan

    def close(self) -> None:
        """Stop what the walker started (the MPC's process)."""
        if isinstance(self.mpc, MpcBeside):
            self.mpc.close()

    def ground_rise(self, state: RobotState) -> float:
        """The ground's slope along the heading ``friction_lookahead`` ahead of the CoM (rad, + uphill)."""
        ahead = state.com[:2] + self.cfg.friction_lookahead * self.heading.forward
        normal = self.terrain.normal_rotation(float(ahead[0]), float(ahead[1]))[:, 2]
        return math.atan2(-float(normal[:2] @ self.heading.forward), float(normal[2]))

    def lean_window(self, state: RobotState) -> tuple[float, float] | None:
        """Bounds (m) of the CoM's lead over its pivot that keep the foot's force in the friction cone (module doc);
        None without ``plan_friction``."""
        c = self.cfg
        if c.plan_friction is None:
            return None
        rise, cone, z_c = self.ground_rise(state), math.atan(c.plan_friction), self.lip.z_c
        return z_c * (self.push_tan - math.tan(rise + cone)), z_c * (self.push_tan - math.tan(rise - cone))

    def _update_push(self, t: float, state: RobotState) -> None:
        """Move the push angle toward what the ground ahead needs (:class:`~harpy_wbc.locomotion.slope_push.SlopePush`)
        and keep the MPC's collective above what it costs."""
        c = self.cfg
        wanted = min(push_angle(self.ground_rise(state), c.plan_friction, c.push_margin), self.slope_push.max_angle)
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self.mpc_config.min_collective_fraction = self.slope_push.update(wanted, c.push_rate * dt)

    def push_force(self, f_left: float, f_right: float) -> float:
        """The fans' forward force (N, heading frame) with these vertical thrusts: ``m g_eff tan(phi)``."""
        return self.slope_push.force(f_left, f_right)

    # the slope push's figures, by their names on the walker
    push_angle = property(lambda self: self.slope_push.angle)  # rad, the fans' forward push now
    peak_push_angle = property(lambda self: self.slope_push.peak_angle)  # rad, its largest
    push_tan = property(lambda self: self.slope_push.tan)
    pivot_lag = property(lambda self: self.slope_push.pivot_lag)  # m, heading frame: the effective pivot behind the foot

    def _on_fan_failure(self, failed) -> None:
        """Replan without the failed fan; switch to the ``on_fan_failure`` gait (the MPC is rebuilt for its
        step time, once)."""
        c = self.cfg
        if c.on_fan_failure:
            for name, value in c.on_fan_failure.items():
                setattr(c, name, value)
            self._configure_components()
            self.mpc_config.step_time = c.swing_time + c.double_support_time
            self._set_step_width(c.step_width if c.step_width is not None else self.mpc_config.nominal_width)
            fan_max = self.mpc.fan_max.copy()
            self.close()
            self.mpc = self._make_mpc()
            self.mpc.fan_max[:] = fan_max
        for j in range(2):
            if failed[j]:
                self.mpc.fan_max[j] = 0.0
        self.mpc.reset()
        self._next_mpc = -math.inf
        self._failure_time = self._last_t
        self._failure_roll = self.roll

    def _fan_ramp(self, t: float) -> float | None:
        """After a fan failure with ``fan_ramp_down``: the fraction (1 -> 0) of thrust the other fan keeps."""
        c = self.cfg
        start = self._failure_time
        if start is None or c.fan_ramp_down <= 0:
            return None
        return max(0.0, 1.0 - (t - start) / c.fan_ramp_down)

    def _observe(self, t: float, state: RobotState, thrust) -> None:
        """Update the disturbance estimate from the CoM's measured velocity change over the last tick."""
        c = self.cfg
        velocity = self.heading.to_frame(state.com_velocity[:2])
        try:
            stance = self.heading.to_frame(state.foot[f"{self.stance}_foot"]["position"][:2])
            model = self.lip.acceleration(self.heading.to_frame(state.com[:2]), stance, thrust[0], thrust[1],
                                          self.push_force(thrust[0], thrust[1]))
        except ParameterError:  # the fans carry the weight: no pendulum to compare with
            model = None
        if self.observer.update(t, velocity, model) and c.fans_on_demand:  # an impulse: a push wakes the fans
            self._wake_fans(t)

    def _liftoff(self, t: float, state: RobotState, side: str) -> None:
        start = state.foot[f"{side}_foot"]["position"].copy()
        self._update_step_target(t, state, t + self.cfg.swing_time)  # (self.swing is still the last swing's)
        self.sequencer.lift_off(t, start, self._landing_point(start[:2] if self.plan is None else None))

    def _lateral_capture_at(self, t: float, state: RobotState, t_end: float) -> float:
        """Where the lateral capture point (heading frame, m) will be at ``t_end`` (s), carried on from now over the
        stance foot: ``xi' = omega (xi - p - d(t)) + a / omega``, ``d`` the roll torque's pivot shift of the fans'
        thrust as it winds down, ``a`` the disturbance observer's lateral acceleration."""
        lip, ramp_now = self.lip, self._fan_ramp(t)
        made = np.asarray(getattr(state, "thrust", np.zeros(2)), float)
        stance = self.heading.to_frame(state.foot[f"{self.stance}_foot"]["position"][:2])[1]
        com, velocity = self.heading.to_frame(state.com[:2]), self.heading.to_frame(state.com_velocity[:2])
        xi = com[1] + velocity[1] / lip.omega(*made)
        n = 10
        dt = max(t_end - t, 0.0) / n
        for k in range(n):
            ramp = self._fan_ramp(t + (k + 0.5) * dt)
            f = made * (1.0 if ramp is None or not ramp_now else ramp / ramp_now)
            w = lip.omega(*f)
            xi += dt * (w * (xi - stance - lip.pivot_shift(*f)[1]) + self.disturbance[1] / w)
        return xi

    def _stand_step(self, t: float, state: RobotState, foothold: np.ndarray, t_end: float) -> np.ndarray:
        """Stepping toward a stand: the MPC's next foothold (heading frame, m) moved out sideways, if need be, past the
        lateral capture point at touchdown (``t_end``, s; :meth:`_lateral_capture_at`), so the stand can begin there
        (:meth:`TwoFootStand.step_out`; the prediction's error measured 0-4 cm). The MPC plans a walk in place, whose
        feet land inside the capture point so that the sway swings back."""
        xi = self._lateral_capture_at(t, state, t_end)
        stance = self.heading.to_frame(state.foot[f"{self.stance}_foot"]["position"][:2])[1]
        sign = 1.0 if _OTHER[self.stance] == "left" else -1.0
        return self.stand.step_out(xi, stance, sign, foothold)

    def _halt_refs(self, t: float, state: RobotState, z_ref: float, failed=(False, False)) -> References:
        """Stand on both feet (:meth:`TwoFootStand.refs`), the foot just landed ramping in."""
        contact = {self.stance: min(1.0, (t - self.touchdown_time) / self.cfg.ramp_time), _OTHER[self.stance]: 1.0}
        self.log = {"phase": 5.0}
        return self.stand.refs(state, z_ref, contact, self.base_rotation, self.posture, failed)

    def _update_step_target(self, t: float, state: RobotState, touchdown: float | None = None) -> None:
        """The next foothold: the MPC's, or toward a stand :meth:`_stand_step`'s (after a failure, ``halt``), for a
        touchdown at ``touchdown`` (s; None: :meth:`StepSequencer.expected_touchdown`, which samples the swing curve, 0.4 ms,
        and so is worked out only toward a stand)."""
        toward_stand = self.cfg.halt and self._failure_time is not None and not self._halted and self.plan is not None
        if not toward_stand:
            self._step_target = None
            return
        t_end = self.sequencer.expected_touchdown(t, self.cfg.touchdown_depth) if touchdown is None else touchdown
        self._step_target = self._stand_step(t, state, self.plan.footholds[0], t_end)

    def _landing_point(self, xy=None) -> np.ndarray:
        """The swing curve's end (foot frame, world) over the planned foothold (or ``xy``)."""
        if xy is None:
            xy = self.heading.to_world(self.plan.footholds[0] if self._step_target is None else self._step_target)
        z = self.ground(float(xy[0]), float(xy[1])) + self.foot_radius - self.cfg.touchdown_depth
        return np.array([xy[0], xy[1], z])

    def __call__(self, t: float, state: RobotState) -> References:
        c = self.cfg
        if self.mpc is None:
            self._setup(state)
        thrust_now = getattr(state, "thrust", np.zeros(2))
        contact = {"left": 1.0, "right": 1.0}
        swing_refs = {}
        ground = self.ground(float(state.com[0]), float(state.com[1]))
        z_ref = ground + self.com_height
        if t < c.start_time:
            x = min(max((t - (c.start_time - c.shift_time)) / c.shift_time, 0.0), 1.0)
            com_xy = self._stand_com[:2] + self._shift * 0.5 * (1.0 - math.cos(math.pi * x))
            refs = References(com=np.array([com_xy[0], com_xy[1], z_ref]),
                              base_rotation=self.base_rotation, posture=self.posture, contact=contact)
            if self._fans_asleep:  # ... and the QP lifts nothing
                refs.max_thrust_fraction = 0.0
            self.log = {"phase": 0.0}
            return refs
        steps = self.sequencer
        if steps.phase == "stand":  # the walk begins as if the first stance foot had just landed
            steps.begin(t, c.first_stance)
        failed = getattr(state, "fan_failed", (False, False))
        if any(failed[j] and self.mpc.fan_max[j] > 0 for j in range(2)):  # a fan died: plan without it, now
            self._on_fan_failure(failed)
        thrust_now = np.maximum(thrust_now - 0.5 * c.relief_thrust, 0.0)  # the plan's share of what the fans make
        if c.speed_rate is None:
            self.speed_command = c.speed
        else:
            step = c.speed_rate * (0.0 if self._last_t is None else max(t - self._last_t, 0.0))
            self.speed_command += min(max(c.speed - self.speed_command, -step), step)
        if c.push_margin is not None:
            self._update_push(t, state)
        self._observe(t, state, thrust_now)
        if self._last_t is not None and c.speed_integral_gain > 0:
            error = self.speed_command - float(self.heading.to_frame(state.com_velocity[:2])[0])
            self.speed_integral.update(error, self.speed_command, t - self._last_t)
        self._last_t = t
        if self.phase == "double" and c.halt and self._halted:  # standing: the MPC's steps are not needed
            return self._halt_refs(t, state, z_ref, failed)
        if c.mpc_beside and self.mpc.pending:
            self._plan_wait -= 1
            if self._plan_wait <= 0:
                self._collect_plan()
        if t >= self._next_mpc:
            self._replan(t, state, thrust_now)
            self._next_mpc = t + c.mpc_period
        swing_side = steps.swing_side
        if steps.phase == "double" and steps.double_support(t, contact):
            self._liftoff(t, state, swing_side)
        if steps.phase == "swing":
            contact[swing_side] = 0.0
            if steps.retargetable(t) and self.plan is not None:
                self._update_step_target(t, state)
                steps.swing.retarget(t, self._landing_point())
            swing_refs[swing_side] = steps.swing_reference(t)
            if steps.landed(t, self.foot_clearance(state, swing_side)):
                steps.touch_down(t, state.foot[f"{swing_side}_foot"]["position"], state.com, state.com_velocity)
                if c.heading_follow > 0:
                    self._follow_yaw(state)
                self._halted = c.halt and self.stand.can_stand(state, failed)
                if self._halted and self.halt_time is None:
                    self.halt_time = t
                swing_refs.pop(swing_side)
                self._next_mpc = -math.inf  # replan with the new stance foot next tick
        # CoM: LIP feed-forward horizontally (see module doc), height held
        plan = self.plan
        f = plan.thrust[0] if plan is not None else np.zeros(2)
        stance_xy = state.foot[f"{self.stance}_foot"]["position"][:2]
        try:
            accel_h = self.lip.acceleration(self.heading.to_frame(state.com[:2]), self.heading.to_frame(stance_xy), f[0], f[1],
                                            self.push_force(f[0], f[1]))
        except ParameterError:
            accel_h = np.zeros(2)
        if self.phase == "double":  # two feet: the centre of pressure can move between them, so the speed is servoed
            accel_h = accel_h + np.array([c.double_support_gain * (self.speed_command - self.heading.to_frame(state.com_velocity[:2])[0]), 0.0])
        accel = self.heading.to_world(accel_h)
        com = np.array([state.com[0], state.com[1], z_ref])
        com_velocity = np.array([state.com_velocity[0], state.com_velocity[1], 0.0])
        refs = References(com=com, com_velocity=com_velocity, com_acceleration=np.array([accel[0], accel[1], 0.0]),
                          base_rotation=self.base_rotation, posture=self.posture, contact=contact, swing=swing_refs)
        ramp = self._fan_ramp(t)
        if ramp is not None:  # the surviving fan winds down: cap the collective, and plan with what is left
            max_thrust = self.robot.params.thruster.max_thrust
            self.mpc.fan_max[:] = [0.0 if failed[j] else ramp * max_thrust for j in range(2)]
            if self._failure_thrust is None:
                self._failure_thrust = float(np.sum(state.thrust))
            refs.max_thrust_fraction = ramp * self._failure_thrust / (self.robot.mass * GRAVITY) + 1e-3
        # one fan left, stepping: its gimbal's tilt (the QP's yaw and pitch lever) would push the body along, lunges of
        # 0.7-1.2 m/s measured; its horizontal thrust may only decay (the stand, which needs the gimbal, gets it back)
        refs.hold_gimbals = self._failure_time is not None and c.hold_gimbals_on_failure
        if c.fans_on_demand:
            self._fans_on_demand_refs(t, state, refs)
        push = 0.5 * self.push_force(f[0], f[1])  # N per fan, along the torso's x (level, heading yaw)
        refs.thrust_ref = np.array([[push, f[0]], [push, f[1]]]) + 0.5 * c.relief_thrust * np.array([[0.0, 1.0], [0.0, 1.0]])
        if self.terrain.slope_deg != 0.0:
            refs.contact_rotation = {side: self.terrain.normal_rotation(*state.foot[f"{side}_foot"]["position"][:2])
                                     for side in SIDES}
        if c.yaw_rate_gain is not None:
            self._yaw_rate_refs(refs, state)
        if c.roll_gain > 0:
            self._roll_thrust_refs(refs, state, t)
        self.log = {"phase": 1.0 if self.phase == "swing" else 2.0}
        return refs

    def _roll_thrust_refs(self, refs: References, state: RobotState, t: float) -> None:
        """Tilt the fans' thrust against the lateral velocity by rolling the torso (the gimbals only pitch): the
        torso's reference rolls by ``rho = clip(roll_gain v_y, +/-max_roll)`` (heading frame; a positive roll about
        the heading's x axis tilts the thrust toward -y), and the CoM's feed-forward gets the lateral force's effect,
        ``-T sin(rho) (1 + h / z_c) / m`` (the force at the fans' height ``h`` above the CoM moves the pendulum's
        pivot too, as the forward push does). No roll without lift (``T`` the plan's collective, N). After a fan
        failure the roll found then eases linearly back to level over ``roll_release_time`` (s); once the robot
        stands (:meth:`_halt_refs`) its reference is level."""
        c, lip = self.cfg, self.lip
        lift = 0.0 if refs.thrust_ref is None else float(np.sum(np.asarray(refs.thrust_ref, dtype=float)[:, 1]))
        if self._failure_time is not None:
            left = 1.0 - (t - self._failure_time) / c.roll_release_time if c.roll_release_time > 0 else 0.0
            rho = self._failure_roll * min(max(left, 0.0), 1.0)
        elif lift >= 1.0:
            lateral = float(self.heading.to_frame(state.com_velocity[:2])[1])
            rho = min(max(c.roll_gain * lateral, -c.max_roll), c.max_roll)
        else:
            rho = 0.0
        self.roll = rho
        if rho == 0.0:
            return
        cos, sin = math.cos(rho), math.sin(rho)
        refs.base_rotation = refs.base_rotation @ np.array([[1.0, 0.0, 0.0], [0.0, cos, -sin], [0.0, sin, cos]])
        accel = -lift * sin * (1.0 + lip.fan_height / lip.z_c) / lip.mass
        refs.com_acceleration = refs.com_acceleration + np.append(self.heading.to_world([0.0, accel]), 0.0)

    @property
    def _fans_asleep(self) -> bool:
        """With ``fans_on_demand``, before an impulse has woken the fans (or after they slept again)."""
        return self.fan_policy.asleep

    @property
    def fan_wakes(self) -> list:
        """With ``fans_on_demand``: (woken, asleep again or None) per wake, s."""
        return self.fan_policy.wakes

    def fans_awake_time(self) -> float:
        """With ``fans_on_demand``: how long (s) the fans have been awake, up to the last tick."""
        return self.fan_policy.awake_time(self._last_t)

    def _wake_fans(self, t: float) -> None:
        self.fan_policy.wake(t, self.mpc.fan_max, self.lip.max_thrust)

    def _fans_on_demand_refs(self, t: float, state: RobotState, refs: References) -> None:
        """Fans on demand, each walking tick (:class:`~harpy_wbc.locomotion.fan_policy.FansOnDemand`)."""
        error, thrust = None, 0.0
        if self.fan_policy.sleep_after is not None:  # what only the sleep reads
            error = self.heading.to_frame(state.com_velocity[:2]) - np.array([self.speed_command, 0.0])
            thrust = float(np.sum(state.thrust))
        self.fan_policy.update(t, error, thrust, self._failure_time is not None, refs, self.mpc.fan_max,
                               self.lip.max_thrust)

    def _set_heading(self, heading: float) -> None:
        """The walk's heading (rad, world yaw); ``cfg.heading`` follows it."""
        self.cfg.heading = heading
        self.heading.set(heading)

    base_rotation = property(lambda self: self.heading.base_rotation)  # the torso's level reference (world)

    # the step sequencer's state and record, by their names on the walker (the jump sets its own phases)
    phase = _on_steps("phase")
    stance = _on_steps("stance")
    swing = _on_steps("swing")
    touchdown_time = _on_steps("touchdown_time")
    steps = _on_steps("steps")
    late_touchdowns = _on_steps("late_touchdowns")
    touchdowns = _on_steps("touchdowns")
    liftoffs = _on_steps("liftoffs")

    def _follow_yaw(self, state: RobotState) -> None:
        """Move the heading ``heading_follow`` of the way to the torso's measured yaw (at a touchdown): the heading
        frame, the torso's reference, the disturbance estimate (kept in the world) and the lane turn with it."""
        c = self.cfg
        disturbance = self.heading.to_world(self.disturbance)
        self._set_heading(c.heading + c.heading_follow * self.heading.yaw_error(state.base_rotation)[1])
        self.disturbance = self.heading.to_frame(disturbance)
        self.lane = float(self.heading.to_frame(state.com[:2])[1])

    def _yaw_rate_refs(self, refs: References, state: RobotState) -> None:
        """Ask for the yaw rate ``-yaw_rate_gain * (yaw - heading)`` (rad/s) with no yaw stiffness: the reference
        rotation is level at the measured yaw (see the module doc). The rate is about the base's z axis, which is
        the world's to within the torso's roll and pitch (a few degrees)."""
        yaw, error = self.heading.yaw_error(state.base_rotation)
        refs.base_rotation = level_rotation(yaw)
        refs.base_angular_velocity = np.array([0.0, 0.0, -self.cfg.yaw_rate_gain * error])

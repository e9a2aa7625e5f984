"""Scenarios of thruster-assisted locomotion: the full stack in MuJoCo, pitch and yaw free.

Each tick: the :class:`~harpy_wbc.locomotion.walker.Walker` re-solves the CasADi MPC on the
thruster-augmented LIP (footholds, fan forces), turns it into swing curves, contact ramps, a CoM and a
thrust reference; before the walk the ERG (:class:`~harpy_wbc.governor.erg.ComGovernor`) governs the
CoM's weight shift onto the first stance foot; the whole-body QP allocates joint torques and thrust
under friction, torque, thrust, lag and joint limits. A :class:`~harpy_wbc.wbc.controller.FanMonitor`
finds a failed fan from the measured thrust. Every criterion is judged from MuJoCo's state and contact
forces (:mod:`harpy_wbc.metrics`).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.estimation.base_state import BaseStateEstimator
from harpy_wbc.metrics.estimate import estimation_errors
from harpy_wbc.metrics.jump import landed_beyond, takeoff_impulses
from harpy_wbc.governor.erg import ComGovernor
from harpy_wbc.locomotion import presets
from harpy_wbc.locomotion.slope_push import push_angle, push_collective_fraction
from harpy_wbc.locomotion.walker import Walker, WalkerConfig
from harpy_wbc.locomotion.walking_controller import StandPhaseGovernor, WalkingController
from harpy_wbc.model.robot import load_harpy
from harpy_wbc.scenarios.base import FRICTION_COMP_KEY, NAN_KEY, PLANT_KEYS, Key, Scenario, ScenarioSetup, nan_time, plant_settings
from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig
from harpy_wbc.world.terrain import Terrain
from harpy_wbc.wbc.problem import WbcConfig, inscribed_friction
from harpy_wbc.world.constants import GRAVITY

# the controller's view of the base: the simulator's state, or estimated from what the robot senses
ESTIMATOR_KEY = Key("estimator", False, "on: the controller reads the base's pose and twist from a Kalman filter on the "
                    "IMU (the thesis's noise and 15 deg spikes, an accelerometer), the encoders and the planned "
                    "contacts, not from the simulator (docs/estimator.md)")
GOVERNOR_KEY = Key("governor", True, "on: the ERG governs the CoM reference the QP gets before the walk; off: the "
                   "reference goes to the QP as planned (an ablation)")
ROLL_TERM_KEY = Key("roll_term", True, "on: the walker's LIP, its MPC and capture point carry the fans' roll torque; "
                    "off: the pendulum's pivot ignores it (an ablation)")
PLAN_MU_KEY = Key("plan_mu", 0.0, "the ground's friction coefficient the QP's contacts plan with (0: the parameter "
                  "file's 0.7; the plant's is mu)", 0.0, 3.0)
NORMAL_MARGIN_KEY = Key("friction_normal_margin_n", 0.0, "the QP's friction pyramid keeps its tangential force "
                        "inside mu (f_n - this) (N; 0: mu f_n): MuJoCo's normal force falls short of the plan", 0.0, 20.0)
MPC_BESIDE_KEY = Key("mpc_beside", False, "on: the MPC runs in its own process beside the whole-body tick, its plan "
                     "reaching the QP one control period later (off: solved within the tick)")
FRICTION_OBSERVER_KEY = Key("friction_observer", True, "with friction_comp_nm: on, each drive's friction is learnt "
                            "from the swing legs' dynamics, starting from friction_comp_nm; off: friction_comp_nm throughout")
# every full-stack scenario's keys beside its own: the controller's view, the robot as it is, the ablations
STACK_KEYS = (ESTIMATOR_KEY, NAN_KEY, *PLANT_KEYS, FRICTION_COMP_KEY, FRICTION_OBSERVER_KEY, PLAN_MU_KEY, NORMAL_MARGIN_KEY, MPC_BESIDE_KEY,
              GOVERNOR_KEY, ROLL_TERM_KEY)


def walking_setup(params: dict, seed: int, *, terrain: Terrain | None = None, walker: dict | None = None,
                  thrusters: bool = True, relief_thrust: float = 0.0, planner_gravity: float = GRAVITY,
                  thrust_share: float = 0.4, success: Callable | None = None, extra: Callable | None = None,
                  travel: tuple = (1.0, 0.0), fail: tuple | None = None, make_walker: Callable = Walker,
                  monitor: Callable | None = None, net_horizontal_weight: float = 10.0,
                  start_yaw: float = 0.0) -> ScenarioSetup:
    """Plant, walker, governor and whole-body QP for a walking scenario.

    Args:
        terrain: the world (flat by default), known to the walker.
        walker: :class:`WalkerConfig` fields.
        thrusters: off: the QP and the MPC get no thrust at all (the legs and the capture point alone).
        relief_thrust: N the fans carry on top of the plan, as a lower bound of the QP's collective.
        planner_gravity: the gravity the MPC and the walker assume (m/s^2).
        thrust_share: the MPC's fans may carry at most this fraction of the (planner's) weight.
        fail: (side, time) of a fan failure in the plant.
        make_walker: ``(robot, config, terrain=...) -> Walker`` (a :class:`~harpy_wbc.locomotion.jump.JumpWalker`, say).
        net_horizontal_weight: the QP's penalty on the fans' net horizontal force with a foot down.
        monitor: called with the plant after every tick.
        start_yaw: the torso's yaw at the start (rad, world): a walk along a heading starts facing it.
    """
    robot = load_harpy()
    estimate = bool(params.get("estimator", False))
    # the simulator's state needs no sensor; the estimator reads a noisy IMU (its noise is then what the seed sets)
    plant = HarpyPlant(PlantConfig(drive_mode="torque", terrain=terrain or Terrain(),
                                   imu_noise=ImuNoise() if estimate else ImuNoise.perfect(), seed=seed,
                                   nan_at_s=nan_time(params), **plant_settings(params)), robot)
    q0 = robot.q_neutral.copy()
    q0[3:7] = [0.0, 0.0, math.sin(0.5 * start_yaw), math.cos(0.5 * start_yaw)]  # (x, y, z, w), about the world's z
    plant.reset(q0)
    if fail is not None:
        plant.thrusters.fail(*fail)
    weight = robot.mass * GRAVITY
    gait = {} if thrusters else presets.LEGS_ONLY_GAIT
    ablation = {"roll_term": 1.0 if params.get("roll_term", True) else 0.0,
                "mpc_beside": bool(params.get("mpc_beside", False))}
    walker_config = WalkerConfig(start_time=presets.START_TIME, gravity=planner_gravity, relief_thrust=relief_thrust,
                                 max_collective_fraction=thrust_share if thrusters else 0.0,
                                 **{**ablation, **gait, **(walker or {})})
    walk = make_walker(robot, walker_config, terrain=plant.config.terrain)
    cap = min(1.0, (relief_thrust + thrust_share * robot.mass * planner_gravity) / weight + 0.1)
    config = WbcConfig(dt=plant.config.control_dt, max_thrust_fraction=cap if thrusters else 0.0, use_thrusters=thrusters,
                       drive_friction_comp_nm=float(params.get("friction_comp_nm", 0.0)),
                       friction_observer=bool(params.get("friction_observer", True)),
                       friction_normal_margin=float(params.get("friction_normal_margin_n", 0.0)),
                       min_collective_thrust=relief_thrust)
    config.weights["thrust_net_horizontal"] = net_horizontal_weight
    config.weights["thrust_effort"] = 1.0  # the fans cost about 0.5 kW at 10 N: ask the legs first
    governor = StandPhaseGovernor(ComGovernor.for_robot(robot, config), walk) if params.get("governor", True) else None
    estimator = None
    if estimate:
        t = plant.config.terrain
        estimator = BaseStateEstimator(robot, plant.config.control_dt, ground=t.height, normal=t.normal_rotation)
        estimator.reset(q0)  # the world frame is where the robot starts, at rest
    controller = WalkingController(robot, walk, config, governor=governor, estimator=estimator)
    if params.get("plan_mu", 0.0) > 0.0:
        for contact in controller.qp.builder.contacts.values():
            contact.set_friction(float(params["plan_mu"]))
    nominal = float(robot.q_neutral[2])

    def extra_metrics(log) -> dict:
        out = {"steps": walk.steps, "late_touchdowns": walk.late_touchdowns,
               "mean_thrust_n": round(float(np.mean(log.thrust.sum(axis=1))), 2)}
        if estimator is not None:
            out["estimator"] = estimation_errors(log, estimator)
        if extra is not None:
            out.update(extra(log, walk, controller))
        return out

    return ScenarioSetup(plant, controller, success or (lambda log, m: not m["fell"]), nominal,
                         travel_direction=travel, walk_start=presets.START_TIME, extra_metrics=extra_metrics, monitor=monitor)


def _speed_ok(measured: float, commanded: float) -> bool:
    if commanded < 0.05:
        return abs(measured) <= 0.05
    return abs(measured - commanded) <= 0.2 * commanded


def _late(log, seconds: float):
    return log.t >= log.t[-1] - seconds


# ------------------------------------------------------------------------------------------------- walk
WALK_LOWERING_PER_SPEED = 0.08  # m of CoM height per m/s above 0.5 m/s
# the fans' share of the weight the walk may plan (measured on 20 s walks): 0.3 walks 0-1.0 m/s with 14-26 % less thrust
# energy than 0.4; 0.2 walks 0-0.8 m/s but the base bobs 8 cm; 0.1 fell at 0.6 m/s after 15.7 s. At speed the feet need
# more: at 1.0 m/s, 0.2 slid them 29 mm and 0.3 19 mm. So the share is at least 0.2 + (v - 0.7 m/s) / 3 (0.3 at 1.0 m/s)
WALK_SHARE_BASE, WALK_SHARE_PER_SPEED, WALK_SHARE_FROM_SPEED, WALK_SHARE_MAX = 0.2, 1.0 / 3.0, 0.7, 0.4


def walk_thrust_share(share: float, speed: float) -> float:
    """The share the walk plans with at ``speed`` (m/s): ``share``, but at least ``0.2 + (|v| - 0.7) / 3`` (0.4 at most)."""
    floor = WALK_SHARE_BASE + WALK_SHARE_PER_SPEED * max(abs(speed) - WALK_SHARE_FROM_SPEED, 0.0)
    return max(share, min(floor, WALK_SHARE_MAX))


def build_walk(params: dict, seed: int) -> ScenarioSetup:
    heading = math.radians(params["heading_deg"])

    def success(log, m) -> bool:
        return (not m["fell"]) and _speed_ok(m["mean_speed_mps"], params["speed"])

    # above 0.5 m/s the stance leg sweeps a longer arc: at 1.0 m/s from the standing height its knee reached
    # 10 deg against its 8.6 deg straight-leg stop and the walk fell at 3.7 s (measured). Walking lower keeps
    # the knee bent: 8 cm lower per m/s above 0.5 m/s (1.0 m/s: 4 cm lower, which walks 20 s; 0.46-0.50 m
    # of CoM height all did)
    lowering = WALK_LOWERING_PER_SPEED * max(abs(params["speed"]) - 0.5, 0.0)
    share = walk_thrust_share(params["thrust_share"], params["speed"])
    walker = {"speed": params["speed"], "heading": heading, "com_lowering": lowering, **_legs_first("walk", params)}
    # 0: the gait's own swing (the legs alone need their quicker one: with the fans' 0.25 s they fell within 5 s)
    if params["swing_time"] > 0:
        if params["swing_time"] < 0.2:
            raise ParameterError(f"walk swing_time must be 0 (the gait's own) or within 0.2 .. 0.6 s, got {params['swing_time']!r}")
        walker["swing_time"] = params["swing_time"]
    return walking_setup(params, seed, walker=walker,
                         thrusters=params["thrusters"], thrust_share=share, success=success,
                         travel=(math.cos(heading), math.sin(heading)), start_yaw=heading,
                         extra=lambda log, walk, controller: {"thrust_share_used": round(share, 3), **_woken(params, walk)})


WALK = Scenario(
    name="walk",
    summary="walk at a commanded speed on flat ground: MPC -> ERG -> whole-body QP, pitch and yaw free",
    keys=(
        Key("speed", 0.5, "commanded walking speed along the heading (m/s)", 0.0, 1.5),
        Key("heading_deg", 0.0, "direction of the walk and of the torso (deg, 0 = +x); the robot starts facing it",
            -180.0, 180.0),
        Key("swing_time", 0.0, "duration of a swing (s), 0.2 .. 0.6; 0: the gait's own, 0.25 s and a 0.05 s double "
            "support with the fans walking, 0.22 s and 0.05 s on the legs alone; in place 0.21 s and 0.03 s, fans or not", 0.0, 0.6),
        Key("thrust_share", 0.3, "the MPC's fans may carry at most this fraction of the weight (at least "
            "0.2 + (speed - 0.7 m/s) / 3, at most 0.4 so: see thrust_share_used in the metrics)", 0.0, 0.9),
        Key("thrusters", True, "off: legs and capture point alone (measured to walk 0.1-0.75 m/s; 0.8 m/s falls)"),
        Key("fans_on_demand", False, "on (with thrusters, up to 0.75 m/s): the legs' gait with the fans idle until the "
            "walker sees an impulse, then the fans too (metric fans_woken_s)"),
        Key("fans_sleep_after_s", 0.0, "with fans_on_demand: once woken, the fans wind down and sleep again after this "
            "long calm (s; 0: they stay awake; metrics fans_awake_s, fan_wakes)", 0.0, 10.0),
        *STACK_KEYS,
    ),
    build=build_walk,
    duration=20.0,
    success_doc="no fall, and the mean speed since the first step within 20 % of the command (within 0.05 m/s of "
                "zero when stepping in place)",
    script="scenarios/walk.py",
)


# ------------------------------------------------------------------------------------------------- push
def legs_gait(speed: float, fans_on_demand: bool, sleep_after: float = 0.0) -> dict:
    """The walker fields of the legs-first gait at ``speed`` (m/s): the legs-only gait (fans asleep until an impulse
    with ``fans_on_demand``, asleep again after ``sleep_after`` s of calm when > 0), and when walking its longer swings
    and double supports and gentle start."""
    gait = {**presets.LEGS_ONLY_GAIT, "fans_on_demand": fans_on_demand, "fans_sleep_after": sleep_after if sleep_after > 0 else None}
    if speed != 0.0:  # see presets.LEGS_WALKING_DOUBLE_SUPPORT, presets.LEGS_WALKING_SWING and presets.LEGS_SPEED_RATE
        gait.update(_legs_walking(), speed_rate=presets.LEGS_SPEED_RATE)
    return gait


def _legs_walking() -> dict:
    """The legs alone's walking timing, which replaces the in-place gait's (walking, and on the legs after a fan
    failure): ``presets.LEGS_WALKING_SWING`` and ``presets.LEGS_WALKING_DOUBLE_SUPPORT``."""
    return {"swing_time": presets.LEGS_WALKING_SWING, "double_support_time": presets.LEGS_WALKING_DOUBLE_SUPPORT}


def _legs_first(name: str, params: dict) -> dict:
    """The walker fields of scenario ``name`` (walk, push) from its keys ``thrusters``, ``fans_on_demand``,
    ``fans_sleep_after_s`` and ``speed``: :func:`legs_gait` for the legs alone, the fans on demand, and any gait stepping
    in place; none with the fans lifting while walking; a combination that cannot run is refused by name.

    Stepping in place the fans lift on the legs' gait as well: over 32 pushes spread over 3.0-4.65 s they
    recover 3 and 4 N s in 30 and 27 cases, against 25 and 14 on the fans' walking gait (0.25 s swings, 0.05 s
    double supports), and the push ratio then compares runs that differ only by the fans. The price: in the recovered
    3-4 N s pushes the feet slide more (median 18-20 mm against 9-12; docs/scenarios/push.md)."""
    if params["fans_sleep_after_s"] > 0 and not params["fans_on_demand"]:
        raise ParameterError(f"{name} fans_sleep_after_s needs fans_on_demand=on (the fans it puts back to sleep)")
    if params["fans_on_demand"] and not params["thrusters"]:
        raise ParameterError(f"{name} fans_on_demand needs thrusters=on (the fans it wakes)")
    if params["fans_on_demand"] and abs(params["speed"]) > presets.LEGS_MAX_SPEED:
        raise ParameterError(f"{name} fans_on_demand walks on the legs, measured to {presets.LEGS_MAX_SPEED} m/s; speed "
                             f"{params['speed']!r} m/s needs the fans lifting (fans_on_demand=off)")
    # the legs first (Walker's module doc); stepping in place the fans lift on the legs' quick gait too (docstring)
    if params["fans_on_demand"] or not params["thrusters"] or params["speed"] == 0.0:
        return legs_gait(params["speed"], params["fans_on_demand"], params["fans_sleep_after_s"])
    return {}


def _woken(params: dict, walk: Walker) -> dict:
    """With ``fans_on_demand``, the metrics ``fans_woken_s`` (the first wake, s; None: never), ``fans_awake_s`` and
    ``fan_wakes``."""
    if not params["fans_on_demand"]:
        return {}
    return {"fans_woken_s": round(walk.fan_wakes[0][0], 4) if walk.fan_wakes else None,
            "fans_awake_s": round(walk.fans_awake_time(), 4), "fan_wakes": len(walk.fan_wakes)}


def build_push(params: dict, seed: int) -> ScenarioSetup:
    command = np.array([params["speed"], 0.0])  # m/s, world: the walk's velocity the push is judged against

    def extra(log, walk, controller) -> dict:
        late = _late(log, 1.0)
        end_speed = float(np.linalg.norm(log.v[late, :2], axis=1).mean())
        end_error = float(np.linalg.norm(log.v[late, :2] - command, axis=1).mean())
        out = {"impulse_ns": params["impulse_ns"], "end_speed_mps": round(end_speed, 4),
               "end_speed_error_mps": round(end_error, 4)}
        return {**out, **_woken(params, walk)}

    def success(log, m) -> bool:
        m["recovered"] = (not m["fell"]) and m["end_speed_error_mps"] < 0.3
        return m["recovered"]

    walker = {"speed": params["speed"], **_legs_first("push", params)}
    if params["swing_time"] > 0:  # a gait of a campaign's (0: the gait's own)
        walker["swing_time"] = params["swing_time"]
    if params["yaw_rate_gain"] > 0:
        walker["yaw_rate_gain"] = params["yaw_rate_gain"]

    setup = walking_setup(params, seed, walker=walker, thrusters=params["thrusters"], success=success, extra=extra)
    if params["impulse_ns"] > 0:
        angle = math.radians(params["direction_deg"])
        setup.plant.add_impulse(params["push_time"], params["impulse_ns"] * np.array([math.cos(angle), math.sin(angle), 0.0]))
    return setup


PUSH = Scenario(
    name="push",
    summary="walking in place (or at speed), an impulse on the base; thrusters on (with the legs) or off (legs and capture point)",
    keys=(
        Key("impulse_ns", 2.0, "impulse on the base (N s)", 0.0, 20.0),
        Key("direction_deg", 0.0, "direction of the push in the ground plane (deg, 0 forward, 90 left)", -180.0, 180.0),
        Key("push_time", 3.0, "time of the push (s)", 1.0, 30.0, event=True),
        Key("speed", 0.0, "walking speed forward (m/s; 0: in place), the velocity the recovery is judged against",
            0.0, 1.0),
        Key("thrusters", True, "off: the legs and the capture point alone"),
        Key("fans_on_demand", False, "on (with thrusters): the legs-only gait with the fans idle until the walker sees "
            "the push, then the fans too (metric fans_woken_s)"),
        Key("fans_sleep_after_s", 0.0, "with fans_on_demand: once woken, the fans wind down and sleep again after this "
            "long calm (s; 0: they stay awake; metrics fans_awake_s, fan_wakes)", 0.0, 10.0),
        Key("swing_time", 0.0, "duration of a swing (s; 0: the gait's own, 0.21 s in place)", 0.0, 0.6),
        Key("yaw_rate_gain", 0.0, "stepping, steer the yaw by this rate gain (1/s; 0: the orientation PD)", 0.0, 20.0),
        *STACK_KEYS,
    ),
    build=build_push,
    duration=7.0,
    success_doc="recovered: no fall, and over the last second the base's horizontal velocity within 0.3 m/s of the "
                "walk's (speed forward; at rest when stepping in place)",
    script="scenarios/push.py",
)


# ------------------------------------------------------------------------------------------------- lunar
def build_lunar(params: dict, seed: int) -> ScenarioSetup:
    fraction = params["gravity_fraction"]
    robot_mass = load_harpy().mass
    relief = (1.0 - fraction) * robot_mass * GRAVITY
    target = fraction * GRAVITY
    swing = 0.3 / fraction**0.25  # a slower pendulum takes slower steps

    def extra(log, walk, controller) -> dict:
        walking = log.t >= presets.START_TIME + 1.0
        support = log.foot_force[walking, :, 2].sum(axis=1)  # what the ground carries, from MuJoCo's contacts
        g_eff = float(support.mean()) / robot_mass
        return {"target_gravity_mps2": round(target, 4), "effective_gravity_mps2": round(g_eff, 4),
                "gravity_error_fraction": round(abs(g_eff - target) / target, 4),
                "relief_thrust_n": round(relief, 2)}

    def success(log, m) -> bool:
        return (not m["fell"]) and m["gravity_error_fraction"] <= 0.05

    return walking_setup(params, seed, walker={"speed": params["speed"], "swing_time": swing, "double_support_time": 0.15,
                                               "step_height": 0.05},
                         relief_thrust=relief, planner_gravity=target, thrust_share=0.4, success=success, extra=extra)


LUNAR = Scenario(
    name="lunar",
    summary="the fans cancel 1 - gravity_fraction of the weight while walking; the planner uses the effective gravity",
    keys=(
        Key("gravity_fraction", 0.17, "gravity left for the legs to carry (0.17: the LLRV cancelled 83 %)", 0.1, 1.0),
        Key("speed", 0.2, "commanded walking speed (m/s)", 0.0, 1.0),
        *STACK_KEYS,
    ),
    build=build_lunar,
    duration=10.0,
    success_doc="no fall, and the effective gravity (mean ground support / mass, from MuJoCo's contact forces) "
                "within 5 % of gravity_fraction x 9.81",
    script="scenarios/lunar.py",
)


# ------------------------------------------------------------------------------------------------- thruster failure
def build_failure(params: dict, seed: int) -> ScenarioSetup:
    side = params["fail"]

    def extra(log, walk, controller) -> dict:
        j = 0 if side == "left" else 1
        found = controller.fans.failure_time[j]
        after = log.t >= params["fail_time"] + 1.0
        distance_after = float(log.q[-1, 0] - log.q[after, 0][0]) if after.any() else 0.0
        return {"failed_fan": side, "detected_after_s": None if found is None else round(found - params["fail_time"], 4),
                "distance_after_failure_m": round(distance_after, 4),
                "stood_after_s": None if walk.halt_time is None else round(walk.halt_time - params["fail_time"], 4)}

    # one fan alone makes a roll torque a single point foot cannot hold (measured: with the other fan left on and
    # the same gait, the body drifts sideways at 0.7 m/s and falls 1.2 s after the failure; winding it down and
    # switching to the legs-only gait falls 1.6 s after). In double support the two feet take a roll torque,
    # so ``reaction=stand`` stops at the next double support and stands, the other fan's gimbal holding the
    # sagittal plane; ``reaction=legs`` winds the other fan down and walks on the legs alone, at half speed
    if params["reaction"] == "stand":
        walker = {"speed": params["speed"], "on_fan_failure": {**presets.AFTER_FAN_FAILURE, "halt": True, "speed": 0.0},
                  "fan_ramp_down": params["other_fan_ramp_s"]}
    else:
        # ... and lets its heading follow half of the torso's yaw at each touchdown (Walker._follow_yaw)
        after = {**presets.LEGS_ONLY_GAIT, **_legs_walking(), **presets.AFTER_FAN_FAILURE, "speed": 0.5 * params["speed"],
                 "heading_follow": 0.5}
        walker = {"speed": params["speed"], "on_fan_failure": after, "fan_ramp_down": params["other_fan_ramp_s"]}
    return walking_setup(params, seed, walker=walker, fail=(side, params["fail_time"]), extra=extra)


THRUSTER_FAILURE = Scenario(
    name="thruster-failure",
    summary="one fan stops while walking; the controller notices from the measured thrust and walks on",
    keys=(
        Key("fail", "left", "which fan fails", choices=("left", "right")),
        Key("fail_time", 3.0, "when it fails (s)", 0.5, 30.0, event=True),
        Key("speed", 0.3, "commanded walking speed (m/s)", 0.0, 1.0),
        Key("reaction", "stand", "after the failure: stand at the next double support, or walk on the legs alone",
            choices=("stand", "legs")),
        Key("other_fan_ramp_s", 0.3, "the other fan winds down over this (s) while walking on (0 keeps it); standing, "
            "its gimbal is used again", 0.0, 10.0),
        *STACK_KEYS,
    ),
    build=build_failure,
    duration=10.0,
    success_doc="no fall",
    script="scenarios/thruster_failure.py",
)


# ------------------------------------------------------------------------------------------------- slope
SLOPE_START_X = 0.6


def build_slope(params: dict, seed: int) -> ScenarioSetup:
    angle = math.radians(params["slope_deg"])
    robot = load_harpy()
    pyramid = inscribed_friction(robot.params.contact.friction, WbcConfig().friction_margin)  # the QP's
    push = push_angle(angle, pyramid, math.radians(params["push_margin_deg"]))  # on the slope itself (the walker's)
    # the fans lift at least what their gimbals need to push that far (and a little more room to plan in)
    share = params["thrust_share"]
    if push > 0:
        share = max(share, push_collective_fraction(push, robot.params.thruster.gimbal_range) + 0.05)

    def extra(log, walk, controller) -> dict:
        x = log.q[:, 0]
        along = max(float(x.max()) - SLOPE_START_X, 0.0) / math.cos(angle)
        return {"slope_deg": params["slope_deg"], "distance_along_slope_m": round(along, 4),
                "fan_push_deg": round(math.degrees(walk.peak_push_angle), 2), "thrust_share_used": round(share, 3)}

    def success(log, m) -> bool:
        return (not m["fell"]) and m["distance_along_slope_m"] >= 2.0

    return walking_setup(params, seed, terrain=Terrain(slope_deg=params["slope_deg"], slope_start_x=SLOPE_START_X),
                         walker={"speed": params["speed"], "plan_friction": pyramid, "push_margin": math.radians(params["push_margin_deg"])},
                         thrust_share=share,
                         success=success, extra=extra, net_horizontal_weight=params["net_horizontal_weight"])


SLOPE = Scenario(
    name="slope",
    summary="walk up a slope; the friction cones turn with the ground, thrust helps where friction alone cannot",
    keys=(
        Key("slope_deg", 15.0, "the slope's angle (deg, uphill along +x from x = 0.6 m)", 0.0, 50.0),
        Key("speed", 0.3, "commanded walking speed (m/s)", 0.0, 1.0),
        Key("thrust_share", 0.3, "the MPC's fans may carry at most this fraction of the weight (raised where the uphill "
            "push needs more lift: see thrust_share_used in the metrics)", 0.0, 0.9),
        Key("net_horizontal_weight", 10.0, "the QP's penalty on the fans' net horizontal force away from the plan's "
            "(0: the gimbals free)", 0.0, 1000.0),
        Key("push_margin_deg", 8.0, "the feet's force is kept this far inside the friction pyramid's angle; the fans "
            "push uphill for the rest (see fan_push_deg in the metrics)", 0.0, 20.0),
        *STACK_KEYS,
    ),
    build=build_slope,
    duration=14.0,
    success_doc="at least 2 m travelled along the slope without falling",
    script="scenarios/slope.py",
)


# ------------------------------------------------------------------------------------------------- jump
BOX_FRONT_X = 1.2  # m


def build_jump(params: dict, seed: int) -> ScenarioSetup:
    from harpy_wbc.locomotion.jump import JumpConfig, JumpWalker
    from harpy_wbc.world.terrain import Box

    h, d = params["obstacle_height_m"], params["obstacle_depth_m"]
    box = Box(center=(BOX_FRONT_X + d / 2, 0.0, h / 2), size=(d, 1.0, h), name="obstacle")
    jump = JumpConfig(takeoff_x=BOX_FRONT_X - 0.32, flight_distance=0.32 + d + 0.7, obstacle_top=h,
                      flight_time=params["flight_time"], crouch_depth=params["crouch_m"], push_height=params["push_height_m"],
                      push_thrust_ratio=params["push_thrust_ratio"])
    touched = {"box": False}

    def monitor(plant) -> None:
        if not touched["box"] and plant.robot_touches("obstacle"):
            touched["box"] = True

    def extra(log, walk, controller) -> dict:
        landed = walk.landing_time
        out = {"obstacle_height_m": h, "cleared": walk.jumped and not touched["box"],
               "takeoff_time_s": None if walk.takeoff_time is None else round(walk.takeoff_time, 3),
               "liftoff_time_s": None if walk.liftoff_time is None else round(walk.liftoff_time, 3),
               "landing_time_s": None if landed is None else round(landed, 3), "landing_peak_grf_n": None,
               "walking_after_landing": False, "steps_after_landing": 0, "landed_beyond_box": False,
               **takeoff_impulses(log, walk.takeoff_time, controller.robot.mass)}
        if landed is not None:
            window = (log.t >= landed) & (log.t <= landed + 0.3)
            out["landing_peak_grf_n"] = round(float(log.foot_force[window, :, 2].sum(axis=1).max()), 2)
            steps = sum(1 for touchdown in walk.touchdowns if touchdown["t"] > landed)
            later = log.t >= landed + 1.0
            out["walking_after_landing"] = bool(later.any()) and steps >= 2
            out["steps_after_landing"] = steps
            out["landed_beyond_box"] = landed_beyond(log, landed, BOX_FRONT_X + d)
        return out

    def success(log, m) -> bool:
        return (m["cleared"] and m["landed_beyond_box"] and m["steps_after_landing"] >= 2 and not m["fell"])

    # the approach to the jump was tuned with the foothold frozen 80 ms before touchdown (the walks use 120 ms);
    # the jump is that sensitive (see docs/scenarios/jump.md)
    return walking_setup(params, seed, terrain=Terrain(boxes=[box]), walker={"speed": params["speed"], "freeze_time": 0.08},
                         success=success,
                         extra=extra, monitor=monitor,
                         make_walker=lambda robot, config, terrain: JumpWalker(robot, config, jump, terrain=terrain))


JUMP = Scenario(
    name="jump",
    summary="walk up to a box, crouch and push off with the legs, the fans lifting, land, walk on",
    keys=(
        Key("obstacle_height_m", 0.5, "the box's height (m)", 0.05, 1.5),
        Key("obstacle_depth_m", 0.2, "the box's depth along the walk (m)", 0.05, 1.0),
        Key("flight_time", 2.4, "time from lift-off to landing (s)", 0.6, 4.0),
        Key("crouch_m", 0.06, "the legs crouch this far during the spin-up and push off (m; 0: the fans lift off alone)",
            0.0, 0.12),
        Key("push_height_m", 0.04, "with a crouch: the legs push the CoM this far above where it started (m)", 0.0, 0.08),
        Key("push_thrust_ratio", 0.6, "with a crouch: the fans' share of the weight during the push", 0.0, 1.5),
        Key("speed", 0.3, "walking speed before and after (m/s)", 0.1, 1.0),
        *STACK_KEYS,
    ),
    build=build_jump,
    duration=10.0,
    success_doc="cleared (no contact with the box), both feet landed past the box's far face, at least two steps "
                "after the landing, and no fall",
    script="scenarios/jump.py",
)

"""The thesis's two experiments, in MuJoCo under the thesis's baseline controller.

* ``drop-walk`` (thesis ch. 5, the Simscape result): the body is released with its base 0.5 m above
  the ground, walking starts at 0.1 s, pitch and yaw are held by a gantry (``gantry=off`` frees
  them), thrust comes from the roll PID.
* ``trot-capture`` (thesis ch. 6, the rig experiment): trotting in place, a push, the capture point
  moving the footholds. The rig's tethers held the robot; the gantry stands in for them by default.
"""

from __future__ import annotations


import numpy as np

from harpy_wbc.control.baseline import BaselineConfig, ThesisBaselineController
from harpy_wbc.gait.schedule import GaitSchedule
from harpy_wbc.kinematics.leg import leg_ik
from harpy_wbc.world.constants import SIDES
from harpy_wbc.model.robot import load_harpy
from harpy_wbc.scenarios.base import NAN_KEY, Key, Scenario, ScenarioSetup, apply_push, nan_time, push_keys
from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig

THESIS_THRUST_N = 11.5  # thesis ch. 5: "about 11 N" per thruster (11-12 N) for stable walking

_COMMON = (
    Key("gantry", True, "hold pitch and yaw (the thesis's Simscape set-up); off frees them"),
    Key("leg_length", 0.46, "stance foot depth below the hip sagittal joint (m)", 0.35, 0.55),
    Key("step_height", 0.04, "swing curve's middle control point above the step (m)", 0.0, 0.12),
    Key("collective_n", 0.0, "thrust both fans give before the roll PID's differential (N)", 0.0, 26.5),
    Key("roll_kp", 150.0, "roll PID proportional gain on the differential thrust (N/rad)", 0.0, 2000.0),
    Key("roll_kd", 30.0, "roll PID derivative gain (N s/rad)", 0.0, 500.0),
    Key("imu_noise", True, "IMU noise and spikes as the thesis saw them"),
    Key("capture_gain", 1.0, "scale of the capture offset (1 = the LIP's capture point)", 0.0, 3.0),
    NAN_KEY,
)


def _capture_key(default: str) -> Key:
    return Key("capture_source", default, "imu: the thesis's law (x from pitch, y from roll, +/-3 deg band); "
               "velocity: x_cap = xdot sqrt(z_c/g) on the base velocity", choices=("imu", "velocity"))


def _setup(params: dict, seed: int, gait: GaitSchedule, base_height: float,
           robot) -> tuple[HarpyPlant, ThesisBaselineController]:
    noise = ImuNoise() if params["imu_noise"] else ImuNoise.perfect()
    plant = HarpyPlant(PlantConfig(gantry=params["gantry"], imu_noise=noise, seed=seed, nan_at_s=nan_time(params)), robot)
    config = BaselineConfig(gait=gait, leg_length=params["leg_length"], collective_n=params["collective_n"],
                            roll_kp=params["roll_kp"], roll_kd=params["roll_kd"],
                            thrust_cap_n=params.get("thrust_cap_n"),
                            capture_source=params["capture_source"], capture_gain=params["capture_gain"])
    controller = ThesisBaselineController(robot, config, plant.config.control_dt)
    q0 = robot.q_neutral.copy()
    q0[2] = base_height
    for side in SIDES:
        robot.set_leg_angles(q0, side, leg_ik(side, controller.nominal_foot(side), robot.geometry))
    plant.reset(q0)
    return plant, controller


def _standing_height(params: dict, robot) -> float:
    return params["leg_length"] + robot.params.geometry.foot_radius


def _mean_after(log, column: str, t0: float) -> list[float]:
    rows = getattr(log, column)[log.t >= t0]
    return [round(float(x), 3) for x in rows.mean(axis=0)] if len(rows) else [None, None]


def build_drop_walk(params: dict, seed: int) -> ScenarioSetup:
    gait = GaitSchedule(period=params["period"], duty_factor=params["duty_factor"], step_length=params["step_length"],
                        step_height=params["step_height"], t_start=params["walk_start"], name="walk")
    robot = load_harpy()
    plant, controller = _setup(params, seed, gait, params["drop_height"], robot)
    planned_speed = gait.step_length / gait.stance_time
    steady_from = params["walk_start"] + 1.0

    def extra(log) -> dict:
        return {"planned_speed_mps": round(planned_speed, 4),
                "steady_thrust_mean_n": _mean_after(log, "thrust", steady_from),
                "thesis_thrust_n": THESIS_THRUST_N,
                "ik_failures": controller.ik_failures}

    def success(log, metrics) -> bool:
        return (not metrics["fell"]) and metrics["mean_speed_mps"] >= 0.5 * planned_speed

    return ScenarioSetup(plant, controller, success, _standing_height(params, robot), walk_start=params["walk_start"],
                         extra_metrics=extra)


def build_trot_capture(params: dict, seed: int) -> ScenarioSetup:
    gait = GaitSchedule(period=params["period"], duty_factor=params["duty_factor"], step_length=0.0,
                        step_height=params["step_height"], t_start=0.1, name="trot-in-place")
    robot = load_harpy()
    plant, controller = _setup(params, seed, gait, _standing_height(params, robot) + 0.005, robot)
    apply_push(plant, params)

    def extra(log) -> dict:
        after = log.t >= params["push_time"]
        last = log.t >= log.t[-1] - 1.0
        capture = np.nan_to_num(log.capture[after]) if after.any() else np.zeros((1, 2))
        speed_end = float(np.linalg.norm(log.v[last, :2], axis=1).mean()) if last.any() else None
        roll_end = float(np.degrees(np.abs(log.imu_true_rpy[last, 0]).max())) if last.any() else None
        return {"impulse_ns": params["push_ns"],
                "max_capture_offset_m": [round(float(x), 4) for x in np.abs(capture).max(axis=0)],
                "end_speed_mps": round(speed_end, 4) if speed_end is not None else None,
                "end_max_roll_deg": round(roll_end, 3) if roll_end is not None else None,
                "ik_failures": controller.ik_failures}

    def success(log, metrics) -> bool:
        ran_past_push = log.t[-1] >= params["push_time"] + 1.0
        recovered = (not metrics["fell"]) and ran_past_push and metrics["end_max_roll_deg"] < 10.0 \
            and metrics["end_speed_mps"] < 0.3
        metrics["recovered"] = bool(recovered)
        return recovered

    return ScenarioSetup(plant, controller, success, _standing_height(params, robot), walk_start=0.1, extra_metrics=extra)


DROP_WALK = Scenario(
    name="drop-walk",
    summary="thesis Simscape result: dropped from 0.5 m, walks from 0.1 s, roll PID on the thrusters",
    keys=_COMMON + (
        _capture_key("imu"),
        Key("drop_height", 0.5, "initial base height above the ground (m)", 0.45, 1.0),
        Key("thrust_cap_n", 53.0, "the most either fan is commanded (N): the least that walks answers the thesis's "
            "question (docs/thesis.md)", 0.0, 53.0),
        Key("walk_start", 0.1, "time walking starts (s)", 0.0, 5.0),
        Key("step_length", 0.08, "forward foot travel per step (m)", 0.0, 0.16),
        Key("period", 0.6, "gait cycle, both legs stepping once (s)", 0.3, 2.0),
        Key("duty_factor", 0.6, "fraction of the cycle each foot stands", 0.51, 0.9),
    ),
    build=build_drop_walk,
    duration=5.0,
    success_doc="no fall (see metrics) for the whole run, and a mean speed of at least half the planned one",
    script="scenarios/drop_walk.py",
)

TROT_CAPTURE = Scenario(
    name="trot-capture",
    summary="thesis rig experiment: trot in place, a push, the capture point moving the footholds",
    keys=_COMMON + (
        _capture_key("velocity"),
        *push_keys(0.5, 2.0, 90.0),
        Key("period", 0.5, "gait cycle (s)", 0.3, 2.0),
        Key("duty_factor", 0.5, "fraction of the cycle each foot stands", 0.3, 0.9),
        Key("thrust_cap_n", 0.0, "the most either fan is commanded (N; 0: none, as on the thesis's rig, which had no "
            "fans on board; 53: the roll PID's fans)", 0.0, 53.0),
    ),
    build=build_trot_capture,
    duration=5.0,
    success_doc="no fall, ran at least 1 s past the push, and over the last second |roll| < 10 deg and the base's "
                "mean horizontal speed < 0.3 m/s (recovered)",
    script="scenarios/trot_capture.py",
)

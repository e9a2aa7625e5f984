"""Scenario ``stand``: torque-controlled standing under the whole-body QP, with a push.

Harpy stands on flat ground in torque control; the whole-body QP holds the CoM over the feet and the
torso level, allocating ground forces and thrust (with the gimbal) under friction, torque and thrust
limits. A push of ``push_ns`` hits the base at ``push_time`` in ``push_direction_deg``. With point
feet the sagittal support is a line: ground forces alone can hold the CoM only through the angular
momentum they leave behind, so the fans' gimballed thrust carries the rest.
"""

from __future__ import annotations

import numpy as np

from harpy_wbc.model.robot import load_harpy
from harpy_wbc.scenarios.base import NAN_KEY, Key, Scenario, ScenarioSetup, apply_push, nan_time, push_keys
from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc.controller import StandingReference
from harpy_wbc.wbc.problem import WbcConfig
from harpy_wbc.wbc.solve import SOLVERS
from harpy_wbc.wbc.state import RobotState


def build_stand(params: dict, seed: int) -> ScenarioSetup:
    robot = load_harpy()
    plant = HarpyPlant(PlantConfig(drive_mode="torque", imu_noise=ImuNoise.perfect(), seed=seed,
                                   nan_at_s=nan_time(params)), robot)
    m = plant.reset()
    state = RobotState(robot).update(m.q, m.v)
    config = WbcConfig(dt=plant.config.control_dt, friction_margin=params["friction_margin"],
                       use_gimbal=params["gimbal"])
    reference = StandingReference(com=state.com.copy(), posture=robot.q_neutral.copy())
    governor = None
    if params["governor"]:
        from harpy_wbc.governor.erg import ComGovernor

        governor = ComGovernor.for_robot(robot, config)
    controller = WbcController(robot, reference, config, solver=params["solver"], governor=governor)
    apply_push(plant, params)
    nominal = float(robot.q_neutral[2])

    def extra(log) -> dict:
        last = log.t >= log.t[-1] - 0.5
        return {"impulse_ns": params["push_ns"],
                "end_height_m": round(float(log.q[-1, 2]), 4),
                "end_speed_mps": round(float(np.linalg.norm(log.v[last, :2], axis=1).mean()), 4),
                "end_max_tilt_deg": round(float(np.degrees(np.abs(log.imu_true_rpy[last, :2]).max())), 3),
                "qp_failure_diagnosis": controller.last_diagnosis}

    def success(log, metrics) -> bool:
        standing = (not metrics["fell"]) and abs(metrics["end_height_m"] - nominal) < 0.1 * nominal \
            and metrics["end_max_tilt_deg"] < 10.0 and metrics["end_speed_mps"] < 0.1
        return standing and metrics["max_foot_slip_m"] < 0.02

    return ScenarioSetup(plant, controller, success, nominal, extra_metrics=extra)


STAND = Scenario(
    name="stand",
    summary="torque-controlled standing under the whole-body QP, a push, thrust helping where feet cannot",
    keys=(
        *push_keys(1.0, 1.0, 0.0),
        NAN_KEY,
        Key("gimbal", True, "let the QP tilt the fans (pitch gimbal, +/-0.5 rad)"),
        Key("governor", True, "the ERG governor filters the CoM reference"),
        Key("friction_margin", 0.1, "fraction of the friction cone kept in reserve", 0.0, 0.9),
        Key("solver", "daqp", "QP backend", choices=SOLVERS),
    ),
    build=build_stand,
    duration=4.0,
    success_doc="no fall; at the end the base within 10 % of its standing height, tilt < 10 deg, speed < 0.1 m/s; "
                "no foot slid more than 2 cm within a contact",
    script="scenarios/stand.py",
)

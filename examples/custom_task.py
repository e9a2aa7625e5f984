"""A task written in Python, added to the whole-body QP through the public API: the left foot's orientation.

    .venv/bin/python examples/custom_task.py

Harpy stands; the task asks the left foot's frame to turn 0.1 rad (pitch, about world y) from where it starts,
through the legs and the base. It prints the orientation error at the start and at the end (rad) as one JSON line.
"""

import json

import numpy as np
import pinocchio as pin

from harpy_wbc import load_harpy
from harpy_wbc.scenarios.base import ScenarioSetup
from harpy_wbc.scenarios.runner import run_setup
from harpy_wbc.sim import HarpyPlant, ImuNoise, PlantConfig
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc import RobotState, StandingReference, WbcConfig


class FootOrientationTask:
    """Drive a foot frame's rotation to ``target`` (world frame): ``J_w dv = -kp e - kd w - Jdot_w v``, with ``e``
    the rotation vector from the target to the frame (world) and ``w`` its angular velocity (LOCAL_WORLD_ALIGNED)."""

    def __init__(self, robot, frame: str, target: np.ndarray, weight: float = 100.0, kp: float = 100.0, kd: float = 20.0):
        self.name, self.weight, self.target, self.kp, self.kd = f"orientation_{frame}", weight, target, kp, kd
        self.model, self.data = robot.model, robot.model.createData()
        self.frame = robot.model.getFrameId(frame)
        self.error = None  # rad, the last tick's

    def rows(self, state, refs, layout):
        model, data, f, lwa = self.model, self.data, self.frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        pin.forwardKinematics(model, data, state.q, state.v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        R = data.oMf[f].rotation
        e = pin.log3(R @ self.target.T)
        self.error = float(np.linalg.norm(e))
        J = pin.computeFrameJacobian(model, data, state.q, f, lwa)[3:]
        drift = pin.getFrameClassicalAcceleration(model, data, f, lwa).angular
        return J, -self.kp * e - self.kd * (J @ state.v) - drift


robot = load_harpy()
plant = HarpyPlant(PlantConfig(drive_mode="torque", imu_noise=ImuNoise.perfect()), robot)
start = plant.reset()
state = RobotState(robot).update(start.q, start.v)
reference = StandingReference(com=state.com.copy(), posture=robot.q_neutral.copy())
controller = WbcController(robot, reference, WbcConfig(dt=plant.config.control_dt))

data = robot.model.createData()
pin.framesForwardKinematics(robot.model, data, start.q)
target = pin.rpy.rpyToMatrix(0.0, 0.1, 0.0) @ data.oMf[robot.model.getFrameId("left_foot")].rotation
task = FootOrientationTask(robot, "left_foot", target)
controller.builder.add_task(task)

errors = []
setup = ScenarioSetup(plant, controller, lambda log, metrics: not metrics["fell"], float(robot.q_neutral[2]),
                      monitor=lambda plant: errors.append(task.error))
result = run_setup(setup, "custom-task", {}, duration=2.0, seed=0)
print(json.dumps({"error_start": round(errors[0], 4), "error_end": round(errors[-1], 4),
                  "fell": result.metrics["fell"], "qp_failures": result.metrics["qp_failures"]}))

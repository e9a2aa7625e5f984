"""Compose a standing controller from the package's public pieces, stand 2 s in MuJoCo, print the metrics.

    .venv/bin/python examples/stand_from_parts.py
"""

import json

from harpy_wbc import load_harpy
from harpy_wbc.scenarios.base import ScenarioSetup
from harpy_wbc.scenarios.runner import run_setup
from harpy_wbc.sim import HarpyPlant, ImuNoise, PlantConfig
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc import RobotState, StandingReference, WbcConfig

robot = load_harpy()
plant = HarpyPlant(PlantConfig(drive_mode="torque", imu_noise=ImuNoise.perfect()), robot)
start = plant.reset()

# stand where the robot starts: its CoM held over the feet, the base level, the standing posture
com = RobotState(robot).update(start.q, start.v).com.copy()
reference = StandingReference(com=com, posture=robot.q_neutral.copy())
controller = WbcController(robot, reference, WbcConfig(dt=plant.config.control_dt))


def success(log, metrics) -> bool:
    return not metrics["fell"] and metrics["limit_violations"] == 0


setup = ScenarioSetup(plant, controller, success, nominal_height=float(robot.q_neutral[2]))
result = run_setup(setup, "stand-from-parts", {}, duration=2.0, seed=0)
keys = ("success", "fell", "max_foot_slip_m", "qp_failures", "limit_violations", "realtime_factor")
print(json.dumps({k: result.metrics[k] for k in keys}))

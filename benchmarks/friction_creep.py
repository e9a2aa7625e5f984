#!/usr/bin/env python3
"""How far MuJoCo's soft contacts let a foot creep below its friction limit, per ``PlantConfig.impratio``.

    .venv/bin/python benchmarks/friction_creep.py          # 6 runs of 3 s on the gantry, about 2 s

On the gantry (pitch and yaw held) the robot stands in its neutral posture while both fans, 10 N each, tilt their
gimbals so that the feet's tangential force is a given share of their normal force:
``2 T sin(g) / (m g - 2 T cos(g))``. Printed: the ratio the feet carry (MuJoCo's contact forces) and how far the feet
moved over the last 2 s. A foot inside its friction cone (mu = 0.7) should not move; at MuJoCo's default impratio of 1
it creeps like a viscous contact (docs/plant.md).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from harpy_wbc.model.robot import ACTUATED_JOINTS, load_harpy
from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig
from harpy_wbc.types import Command

THRUST = 10.0  # N per fan


def drift(robot, impratio: float, ratio: float) -> tuple[float, float]:
    """(the feet's tangential / normal force, their mean drift over the last 2 s in mm) at this impratio and ratio."""
    weight = robot.mass * 9.81
    tilts = np.linspace(0.0, 0.5, 501)
    share = 2 * THRUST * np.sin(tilts) / (weight - 2 * THRUST * np.cos(tilts))
    tilt = float(tilts[np.argmin(abs(share - ratio))])
    plant = HarpyPlant(PlantConfig(gantry=True, imu_noise=ImuNoise.perfect(), impratio=impratio), robot)
    plant.reset()
    hold = robot.q_neutral[[robot.q_index[name] for name in ACTUATED_JOINTS]]
    command = Command(joint_position=hold, thrust=np.array([THRUST, THRUST]), gimbal=np.array([tilt, tilt]))
    feet = []
    for _ in range(1500):  # 3 s at the 2 ms control period
        m = plant.step(command)
        feet.append(plant.foot_positions()[:, :2].copy())
    total = m.foot_forces["left"] + m.foot_forces["right"]
    moved = np.linalg.norm(feet[-1] - feet[499], axis=1).mean()
    return math.hypot(total[0], total[1]) / total[2], 1e3 * float(moved)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--impratio", default="1,10,100", help="comma-separated values of PlantConfig.impratio")
    parser.add_argument("--ratios", default="0.2,0.4", help="comma-separated tangential / normal force shares")
    args = parser.parse_args()
    robot = load_harpy()
    values = [float(v) for v in args.impratio.split(",")]
    print("| tangential / normal | " + " | ".join(f"impratio {v:g}" for v in values) + " |")
    print("|---" * (len(values) + 1) + "|")
    for ratio in (float(r) for r in args.ratios.split(",")):
        cells = [drift(robot, v, ratio) for v in values]
        print(f"| {cells[0][0]:.2f} ({cells[0][0] / robot.params.contact.friction:.2f} of mu) | "
              + " | ".join(f"{mm:.2f} mm in 2 s" for _, mm in cells) + " |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The legs alone, stepping in place: the torso's yaw with the orientation PD against the yaw-rate law.

    .venv/bin/python benchmarks/legs_only_yaw.py            # 2 runs of 20 s, about 30 s on 2 cores

For each (``yaw_rate_gain`` None = the QP's PD on the yaw, or the legs-only gait's rate law) it prints: the fall
time if any; the torso's yaw range and yaw-rate rms; the centroidal yaw momentum's rms; and, over the double
supports of the first 6 s, the median ratio of the momentum after one (10 ms after the lift-off) to before it, and
how many turned it into a larger one of the other sign (ratio below -1). See the walker's module doc.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from harpy_wbc.model.robot import load_harpy
from harpy_wbc.scenarios.locomotion import YAW_RATE_GAIN, walking_setup
from harpy_wbc.scenarios.runner import run_setup


def _run(job):
    gain, speed, duration = job
    setup = walking_setup({}, 0, walker={"speed": speed, "yaw_rate_gain": gain}, thrusters=False)
    result = run_setup(setup, "legs-only-yaw", {}, duration, 0)
    log, robot = result.log, load_harpy()
    k_z = np.empty(len(log.t))
    for i in range(len(log.t)):
        pin.computeCentroidalMomentum(robot.model, robot.data, log.q[i], log.v[i])
        k_z[i] = robot.data.hg.angular[2]
    end = result.metrics["fall_time_s"] or log.t[-1]
    walking = (log.t > 1.0) & (log.t < end - 0.3)
    yaw = Rotation.from_quat(log.q[walking, 3:7]).as_euler("xyz")[:, 2]
    both = (log.foot_force[:, 0, 2] > 1.0) & (log.foot_force[:, 1, 2] > 1.0)
    change = np.diff(both.astype(int))
    rises, falls = np.flatnonzero(change == 1) + 1, np.flatnonzero(change == -1) + 1
    ratios = []
    for a in rises:
        later = falls[falls > a]
        if log.t[a] < 1.0 or log.t[a] > 6.0 or not len(later) or abs(k_z[a - 1]) < 1e-3:
            continue
        ratios.append(k_z[min(later[0] + 5, len(k_z) - 1)] / k_z[a - 1])
    ratios = np.array(ratios)
    return (gain, result.metrics["fall_time_s"], np.degrees(np.ptp(yaw)), float(np.sqrt(np.mean(log.v[walking, 5] ** 2))),
            float(np.sqrt(np.mean(k_z[walking] ** 2))), float(np.median(ratios)), int(np.sum(ratios < -1.0)), len(ratios))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.0, help="walking speed (m/s)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time per run (s)")
    args = parser.parse_args()
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_run, [(None, args.speed, args.duration), (YAW_RATE_GAIN, args.speed, args.duration)]))
    print("| yaw | fall (s) | yaw range (deg) | yaw rate rms (rad/s) | yaw momentum rms (N m s) | after / before a double support | reversed into a larger one |")
    print("|---|---|---|---|---|---|---|")
    for gain, fall, yaw_range, rate, k_rms, ratio, larger, count in rows:
        label = "orientation PD" if gain is None else f"rate law, {gain:g} 1/s"
        print(f"| {label} | {fall if fall is not None else 'none'} | {yaw_range:.1f} | {rate:.2f} | {k_rms:.4f} | {ratio:.2f} | {larger} of {count} |")


if __name__ == "__main__":
    main()

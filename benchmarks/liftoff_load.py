#!/usr/bin/env python3
"""The load a foot still carries when the walker lifts it (its QP contact weight reaches 0), measured in MuJoCo.

    .venv/bin/python benchmarks/liftoff_load.py          # 6 runs of 6-8 s, about 30 s on 2 cores

A point foot's load moves only as fast as the legs compress one ankle spring and relax the other (15 N preload,
3000 N/m). A double support too short for that lifts a loaded foot: the swing then drags it along the ground at the
friction limit until it comes free. For each run it prints, over the liftoffs after ``from`` (s), MuJoCo's normal
force on the lifting foot at the liftoff tick (median, largest, how many above 10 N) and the largest tangential force
on it in the 50 ms after (while still loaded).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harpy_wbc import scenarios

# (label, scenario, params, duration s, count liftoffs from this time on s, the failure reaction's double support s)
RUNS = (
    ("walk 0.5 m/s (fan gait)", "walk", {"speed": 0.5}, 6.0, 1.5, None),
    ("walk in place (fan gait)", "walk", {"speed": 0.0}, 6.0, 1.5, None),
    ("legs alone in place (push, thrusters off, no push)", "push", {"impulse_ns": 0.0, "thrusters": False}, 8.0, 1.5, None),
    ("legs after a fan failure, 0.03 s double supports", "thruster-failure",
     {"reaction": "legs", "fail": "left", "fail_time": 3.5}, 8.0, 3.85, 0.03),
    ("legs after a fan failure, 0.05 s (the reaction's)", "thruster-failure",
     {"reaction": "legs", "fail": "left", "fail_time": 3.5}, 8.0, 3.85, 0.05),
)
LOADED_N = 10.0


def _run(job):
    label, name, params, duration, start, double_support = job
    from harpy_wbc.locomotion import presets

    if double_support is not None:
        presets.LEGS_WALKING_DOUBLE_SUPPORT = double_support
    result = scenarios.run(name, params, duration=duration)
    log = result.log
    loads, dragged = [], []
    for t, side in result.setup.controller.walker.liftoffs:
        i = 0 if side == "left" else 1
        k = int(np.searchsorted(log.t, t))
        if t < start or k >= len(log.t):
            continue
        after = log.foot_force[k:k + 25, i]  # 50 ms at the 2 ms control period
        loaded = after[:, 2] > 2.0
        loads.append(float(log.foot_force[k, i, 2]))
        dragged.append(float(np.max(np.linalg.norm(after[loaded, :2], axis=1))) if loaded.any() else 0.0)
    return label, np.array(loads), np.array(dragged), result.metrics["fell"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with ProcessPoolExecutor(args.workers, max_tasks_per_child=1) as pool:  # each run sets the reaction's double support in its own process
        results = list(pool.map(_run, RUNS))
    print("| run | liftoffs | load at liftoff: median, largest (N) | above 10 N | largest drag after it (N) | fell |")
    print("|---|---|---|---|---|---|")
    for label, loads, dragged, fell in results:
        if loads.size == 0:
            print(f"| {label} | 0 | - | - | - | {fell} |")
            continue
        print(f"| {label} | {loads.size} | {np.median(loads):.1f}, {loads.max():.1f} | {int(np.sum(loads > LOADED_N))} "
              f"| {dragged.max():.1f} | {fell} |")


if __name__ == "__main__":
    main()

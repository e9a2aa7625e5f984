#!/usr/bin/env python3
"""The legs alone stepping in place unpushed: how the body rides its ankle springs, per swing time.

    .venv/bin/python benchmarks/in_place_height.py [--swings 0.18,0.2,0.21,0.22] [--duration 8]

For each swing time (the legs-only gait's ``swing_time``, the rest unchanged), one run of ``push`` with no impulse and
``thrusters=off`` on the simulator's state (no MPC solve cut short): the CoM height's mean over each 0.25 s window
from 3 s on (lowest and highest: a settled gait repeats, a beating one wanders), its reference, the CoM's vertical
velocity (largest up and down, from MuJoCo's state), and whether it fell.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

os.environ.setdefault("HARPY_WBC_MPC_BUDGET_S", "10")  # read by the workers' MpcConfig (no solve cut short)


def _run(job):
    swing, duration = job
    from harpy_wbc import scenarios
    from harpy_wbc.locomotion import presets

    presets.LEGS_ONLY_GAIT["swing_time"] = swing
    result = scenarios.run("push", {"impulse_ns": 0.0, "thrusters": False}, duration=duration)
    log, walker = result.log, result.setup.controller.reference
    late = log.t >= 3.0
    t, z = log.t[late], log.com[late, 2]
    windows = [z[(t >= a) & (t < a + 0.25)].mean() for a in np.arange(3.0, duration - 0.2, 0.25)]
    vz = np.gradient(log.com[:, 2], log.t)[late]
    return swing, min(windows), max(windows), walker.com_height, float(vz.max()), float(vz.min()), result.metrics["fell"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--swings", default="0.18,0.2,0.21,0.22", help="comma-separated swing times (s)")
    parser.add_argument("--duration", type=float, default=8.0, help="each run's length (s, > 3.5)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if not args.duration > 3.5:
        parser.error("--duration must be > 3.5 s (the windows start at 3 s)")
    jobs = [(float(s), args.duration) for s in args.swings.split(",")]
    with ProcessPoolExecutor(args.workers) as pool:
        for swing, low, high, height, up, down, fell in pool.map(_run, jobs):
            print(f"swing {swing:.3f} s: CoM height 0.25 s means {low:.4f}-{high:.4f} m (reference {height:.4f} above "
                  f"the floor), vertical velocity {down:+.2f} .. {up:+.2f} m/s" + ("  FELL" if fell else ""))


if __name__ == "__main__":
    main()

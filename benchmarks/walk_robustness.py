#!/usr/bin/env python3
"""How robust the walk is to random pushes, for a few fan shares (prefer the legs, but not at any price).

    .venv/bin/python benchmarks/walk_robustness.py                 # 2 shares x 8 trials of 20 s, about 1.5 min

Each trial walks 20 s at ``--speed`` and takes ``--pushes`` impulses of ``--impulse`` N s on the base, at random
times (3-18 s) and directions in the ground plane (seeded per trial, the same for every share). Prints, per share,
the trials that did not fall, the mean fan energy and the largest foot slip, all from MuJoCo's state.
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harpy_wbc import scenarios
from harpy_wbc.scenarios.runner import run_setup


def _trial(job):
    share, trial, args = job
    scenario = scenarios.get_scenario("walk")
    params = scenario.resolve({"speed": args.speed, "thrust_share": share})
    setup = scenario.build(params, trial)
    rng = np.random.default_rng(1000 + trial)
    for _ in range(args.pushes):
        t, angle = rng.uniform(3.0, 18.0), rng.uniform(-math.pi, math.pi)
        setup.plant.add_impulse(t, args.impulse * np.array([math.cos(angle), math.sin(angle), 0.0]))
    m = run_setup(setup, "walk", params, 20.0, trial).metrics
    return share, not m["fell"], m["thrust_energy_j"], m["max_foot_slip_m"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shares", default="0.3,0.4")
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--speed", type=float, default=0.5)
    parser.add_argument("--pushes", type=int, default=3)
    parser.add_argument("--impulse", type=float, default=1.0, help="N s per push")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    shares = [float(s) for s in args.shares.split(",")]
    jobs = [(s, k, args) for s in shares for k in range(args.trials)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_trial, jobs))
    print(f"| share | survived {args.pushes} pushes of {args.impulse} N s | mean fan energy | largest slip |")
    print("|---|---|---|---|")
    for s in shares:
        rows = [r for r in results if r[0] == s]
        print(f"| {s} | {sum(r[1] for r in rows)} of {len(rows)} | {np.mean([r[2] for r in rows]) / 1000:.1f} kJ | "
              f"{1000 * max(r[3] for r in rows):.0f} mm |")


if __name__ == "__main__":
    main()

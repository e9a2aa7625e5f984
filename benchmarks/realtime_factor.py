#!/usr/bin/env python3
"""Closed-loop realtime factor of each locomotion scenario, one run at a time (goal: at least 1, aim 3).

    .venv/bin/python benchmarks/realtime_factor.py          # 6 scenarios x 3 runs of 6 s, about 1 min
    .venv/bin/python benchmarks/realtime_factor.py --set estimator=on   # the controller on the estimated state

``realtime_factor`` is simulated time over the wall time of the loop (controller, MuJoCo, logging; the metrics
after it are not counted). Runs share the machine with nothing else here; the best of ``--repeat`` runs is
printed, with the median, since other load only ever slows a run down.
"""

from __future__ import annotations

import argparse
import statistics

from harpy_wbc import scenarios
from harpy_wbc.cli import parse_sets

CASES = (("walk", {}), ("slope", {"slope_deg": 30}), ("jump", {}), ("push", {}), ("lunar", {}), ("thruster-failure", {}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a key every run takes")
    args = parser.parse_args()
    common = parse_sets(args.set)
    print("| scenario | best | median |")
    print("|---|---|---|")
    for name, params in CASES:
        factors = [scenarios.run(name, {**params, **common}, duration=args.duration).metrics["realtime_factor"] for _ in range(args.repeat)]
        print(f"| {name} {params or ''} | {max(factors):.2f} | {statistics.median(factors):.2f} |")


if __name__ == "__main__":
    main()

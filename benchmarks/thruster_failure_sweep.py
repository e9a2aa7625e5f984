#!/usr/bin/env python3
"""Thruster failure at many gait phases: which failure times, sides and reactions the robot survives.

    .venv/bin/python benchmarks/thruster_failure_sweep.py            # 28 runs of 10 s, about 1 min on 2 cores

Prints one row per (reaction, fan): for each failure time "ok" or how long after the failure it fell (``--detail``:
and, standing, whether and when it stood first); then, per reaction, how many runs that did not fall had a foot slide
2 cm or more within one contact (``max_foot_slip_m``), and the largest.

The docs' figures (docs/scenarios/thruster-failure.md) come from four sets of times, each both fans and both
reactions: ``--times`` the grid plus 2.125-5.375 s every 0.25 s (A), 2.0625-5.3125 s and 2.1875-5.4375 s
(B and C), 2.03125-5.28125 s (D, a held-out set), 2.09375-5.34375 s (E), e.g. ``--times $(python3 -c "print(','.join(str(2.0625 + 0.25 * k) for k in range(14)))")``.
Two runs at a time on 2 cores: an MPC solve over its budget can change a case at the edge, so a re-run may differ
by a cell or two.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

from harpy_wbc import scenarios
from harpy_wbc.cli import parse_sets

TIMES = (2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)


def _run(job):
    reaction, fan, t, extra = job
    m = scenarios.run("thruster-failure", {**extra, "fail": fan, "fail_time": t, "reaction": reaction}, duration=10.0).metrics
    return reaction, fan, t, m["fall_time_s"], m.get("stood_after_s"), m["max_foot_slip_m"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--reactions", default="stand,legs", help="comma-separated reactions to sweep")
    parser.add_argument("--times", default=",".join(str(t) for t in TIMES), help="comma-separated failure times (s)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="another scenario key")
    parser.add_argument("--detail", action="store_true",
                        help="a fall's cell also says whether it stood first: 'stood 1.9 s, fell 3.3 s' or 'never stood'")
    parser.add_argument("--deterministic", action="store_true", help="no MPC solve cut short by its wall-clock budget "
                        "(HARPY_WBC_MPC_BUDGET_S=10): the counts do not move with the machine's load")
    args = parser.parse_args()
    if args.deterministic:  # read by the workers' MpcConfig (harpy_wbc.mpc.lip_mpc.default_budget)
        os.environ["HARPY_WBC_MPC_BUDGET_S"] = "10"
    extra = parse_sets(args.set)
    reactions = tuple(args.reactions.split(","))
    times = tuple(float(t) for t in args.times.split(","))
    jobs = [(r, f, t, extra) for r in reactions for f in ("left", "right") for t in times]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_run, jobs))
    print("| reaction, fan | " + " | ".join(f"{t} s" for t in times) + " |")
    print("|---" * (len(times) + 1) + "|")
    survived = 0
    for reaction in reactions:
        for fan in ("left", "right"):
            cells = []
            for r, f, t, fall, stood, _ in results:
                if (r, f) == (reaction, fan):
                    survived += fall is None
                    cell = "ok" if fall is None else f"{fall - t:.1f} s"
                    if args.detail and fall is not None and r == "stand":
                        cell = "never stood, fell " + cell if stood is None else f"stood {stood:.1f} s, fell {cell}"
                    cells.append(cell)
            print(f"| {reaction}, {fan} | " + " | ".join(cells) + " |")
    print(f"survived: {survived} of {len(jobs)}")
    for reaction in reactions:
        up = [(slip, f, t) for r, f, t, fall, _, slip in results if r == reaction and fall is None]
        sliding = [u for u in up if u[0] >= 0.02]
        worst = max(up, default=None)
        print(f"{reaction}: {len(sliding)} of {len(up)} that stood up slid 2 cm or more"
              + ("" if worst is None else f"; the most {worst[0] * 1000:.0f} mm ({worst[1]} fan at {worst[2]} s)"))


if __name__ == "__main__":
    main()

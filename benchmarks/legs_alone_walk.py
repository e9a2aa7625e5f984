#!/usr/bin/env python3
"""Walking on the legs alone (``walk --set thrusters=off``) against walking with the fans, speed by speed.

    .venv/bin/python benchmarks/legs_alone_walk.py            # 14 runs of 20 s, about 1 min on 2 cores

Prints one row per speed: for the legs alone and for the fans (the walk's defaults), success, mean speed since the
first step, the largest foot slip, the lateral drift, the fans' and the joints' energy and the cost of transport,
all metrics of ``harpy-wbc run walk`` judged from MuJoCo's state. ``--speeds`` narrows or widens the set.
``--fans-on-demand`` runs the legs' column with the fans idle until an impulse (``walk --set fans_on_demand=on``, at most
0.75 m/s) and says when, if ever, one woke them.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

from harpy_wbc import scenarios

SPEEDS = (0.0, 0.3, 0.5, 0.6, 0.7, 0.8, 1.0)


def _run(job):
    speed, thrusters, on_demand = job
    params = {"speed": speed, "fans_on_demand": True} if on_demand and not thrusters else {"speed": speed, "thrusters": thrusters}
    m = scenarios.run("walk", params, duration=20.0).metrics
    return speed, thrusters, m


def _cell(m) -> str:
    if m["fell"]:
        return f"falls at {m['fall_time_s']:.1f} s"
    cot = "-" if m["cost_of_transport"] is None or m["mean_speed_mps"] < 0.05 else f"{m['cost_of_transport']:.2f}"
    return (f"{m['mean_speed_mps']:.2f} m/s, slip {m['max_foot_slip_m'] * 1000:.0f} mm, drift {m['max_lateral_drift_m']:.2f} m, "
            f"fans {m['thrust_energy_j'] / 1000:.1f} kJ, joints {m['joint_energy_j']:.0f} J, CoT {cot}"
            + (f", fans woken at {m['fans_woken_s']} s" if m.get("fans_woken_s") is not None else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--speeds", default=",".join(f"{s:g}" for s in SPEEDS), help="comma-separated (m/s)")
    parser.add_argument("--fans-on-demand", action="store_true", help="the legs' column with the fans asleep until an impulse")
    args = parser.parse_args()
    speeds = [float(s) for s in args.speeds.split(",")]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_run, [(s, t, args.fans_on_demand) for s in speeds for t in (False, True)]))
    print(f"| command | {'fans on demand' if args.fans_on_demand else 'legs alone'} | fans and legs |")
    print("|---|---|---|")
    for speed in speeds:
        legs, fans = (m for s, t, m in sorted(results, key=lambda r: r[1]) if s == speed)
        print(f"| {speed:g} m/s | {_cell(legs)} | {_cell(fans)} |")


if __name__ == "__main__":
    main()

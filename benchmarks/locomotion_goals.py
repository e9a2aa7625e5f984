#!/usr/bin/env python3
"""The locomotion scenarios' goal figures, measured in MuJoCo: prints a table, writes JSON.

    .venv/bin/python benchmarks/locomotion_goals.py [--quick] [--json out/locomotion_goals.json]
        [--set estimator=on] [--seed N]

Runs: walk at several speeds (20 s), slope at several angles, push impulses with the fans on and off
(the largest recovered of each), lunar, thruster failure, jump over boxes. Every figure is a metric
of ``harpy-wbc run`` (``harpy_wbc.metrics``), judged from the simulator's state and contact forces.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.cli import parse_sets

KEEP = ("success", "fell", "fall_time_s", "mean_speed_mps", "distance_m", "max_foot_slip_m", "max_lateral_drift_m",
        "thrust_energy_j", "joint_energy_j", "cost_of_transport", "realtime_factor", "limit_violations", "qp_failures", "recovered",
        "distance_along_slope_m", "effective_gravity_mps2", "gravity_error_fraction", "detected_after_s",
        "distance_after_failure_m", "cleared", "landing_peak_grf_n", "walking_after_landing", "max_friction_ratio",
        "fan_push_deg", "estimator", "landed_beyond_box", "steps_after_landing", "takeoff_leg_share", "constraint_violations")


def _run(job):
    name, params, duration, seed = job
    try:
        m = scenarios.run(name, params, duration=duration, seed=seed).metrics
    except Exception as exc:  # noqa: BLE001 - a broken run is reported, the others still count
        return name, params, {"success": False, "error": f"{type(exc).__name__}: {exc}"}
    return name, params, {k: m[k] for k in KEEP if k in m}


def jobs(quick: bool):
    out = []
    for speed in ((0.5,) if quick else (0.0, 0.3, 0.5, 0.7, 1.0)):
        out.append(("walk", {"speed": speed}, 20.0))
    for angle in ((30.0,) if quick else (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0)):
        out.append(("slope", {"slope_deg": angle}, None))
    for fans in (True, False):
        for impulse in ((2.0,) if quick else (1.0, 2.0, 3.0, 4.0, 6.0, 8.0)):
            out.append(("push", {"impulse_ns": impulse, "thrusters": fans}, None))
    out.append(("lunar", {"gravity_fraction": 0.17}, None))
    out.append(("thruster-failure", {"fail": "left"}, None))
    for height in ((0.5,) if quick else (0.2, 0.5, 1.0)):
        out.append(("jump", {"obstacle_height_m": height}, None))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one case per scenario")
    parser.add_argument("--json", type=Path, default=Path("out/locomotion_goals.json"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a key every run takes (estimator=on, say)")
    parser.add_argument("--seed", type=int, default=0, help="the runs' seed (the sensor noise's, with estimator=on)")
    args = parser.parse_args()
    common = parse_sets(args.set)
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_run, [(n, {**p, **common}, d, args.seed) for n, p, d in jobs(args.quick)]))
    for name, params, m in results:
        figures = ", ".join(f"{k}={v}" for k, v in m.items() if v is not None and k not in ("limit_violations",))
        print(f"{name:17s} {json.dumps(params):45s} {figures}")
    pushes = {fans: max([p["impulse_ns"] for n, p, m in results if n == "push" and p["thrusters"] == fans and m["success"]],
                        default=0.0) for fans in (True, False)}
    print(f"largest push recovered: with fans {pushes[True]} N s, legs alone {pushes[False]} N s")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"runs": [{"scenario": n, "params": p, "metrics": m} for n, p, m in results],
                                     "largest_push_ns": {"thrusters_on": pushes[True], "thrusters_off": pushes[False]}},
                                    indent=2))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Push recovery, fans and legs against legs alone, over directions and gait phases (the push ratio).

    .venv/bin/python benchmarks/push_ratio.py --deterministic   # 288 runs of 7-9 s, about 6 min on 2 cores

For each impulse, the share of (direction, push time) cases recovered, with the fans and with the legs
alone; then the largest impulse recovered in every case and in most cases (at least 3 of 4), and their ratio.
The cases are 8 directions (every 45 deg) x 4 push times spread over 1.65 s (3.0, 3.55, 4.1, 4.65 s): pushes
within one step of each other share the gait's state at the push, and a gait change then moves them all together
(0, 17, 31 of 32 for swings of 0.16, 0.18, 0.2 s at 3.0-3.225 s). The older, smaller set is
``--directions 0,90,180,-90 --times 3.0,3.15`` (8 cases).

``--fans-on-demand`` runs the fans' side on the legs' gait with the fans idle until the push (the push's
``fans_on_demand`` key). ``--speed 0.5`` pushes a walk at 0.5 m/s instead of stepping in place (recovered: back within
0.3 m/s of the walk's velocity); ``--fans-sleep-after 1`` lets the woken fans sleep again; ``--deterministic`` keeps
the machine's load out of the counts (without it an MPC solve past its 10 ms budget falls back, and 32-case counts
moved by 2-4 with two runs sharing the cores). ``--legs-yaw-rate-gain 3`` runs the legs alone with the yaw-rate law of the fan-failure reactions,
``--legs-gait swing_time=0.2`` (repeatable; ``mpc.dt=0.05``: a field of the walker's MPC) changes their gait (in
place also the fans' gait: both sides step on ``LEGS_ONLY_GAIT``; walking, only the fields the
walking timing does not set), and
``--directions``, ``--times``, ``--legs-only``, ``--fans-only`` widen or narrow the set: the docs' 64-case comparison is the 1 and 2 N s rows
of ``--legs-only --directions -135,-90,-45,0,45,90,135,180 --times 3.0,3.075,3.15,3.225``, each gain.
``--estimator`` runs the controller on the estimated base state (the push's ``estimator`` key: a noisy IMU, so
``--seeds 0,1,2`` repeats each case over sensor noises and counts every run).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from concurrent.futures import ProcessPoolExecutor

from harpy_wbc import scenarios
from harpy_wbc.cli import parse_sets
from harpy_wbc.locomotion.walker import WalkerConfig

DIRECTIONS = (-135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0)
PUSH_TIMES = (3.0, 3.55, 4.1, 4.65)  # s: spread over several steps of 0.24-0.3 s (the module doc)
IMPULSES = {True: (1.0, 2.0, 3.0, 4.0, 6.0), False: (0.5, 1.0, 2.0, 3.0)}


def _use_legs_gait(changes):
    """Worker set-up: the legs-only gait (``LEGS_ONLY_GAIT``: the legs alone's, the fans on demand's, and stepping in
    place the fans' too) with these WalkerConfig fields changed (``yaw_rate_gain`` None: the orientation PD, the
    baseline)."""
    from harpy_wbc.locomotion import presets

    presets.LEGS_ONLY_GAIT.update(changes)


def _run(job):
    fans, impulse, direction, push_time, on_demand, speed, after, sleep, estimator, seed = job
    m = scenarios.run("push", {"impulse_ns": impulse, "thrusters": fans, "direction_deg": direction,
                               "push_time": push_time, "fans_on_demand": fans and on_demand, "speed": speed,
                               "fans_sleep_after_s": sleep if fans and on_demand else 0.0, "estimator": estimator},
                      duration=push_time + after, seed=seed).metrics
    return fans, impulse, direction, push_time, bool(m["recovered"]), m["thrust_energy_j"], m.get("fans_awake_s"), seed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--legs-yaw-rate-gain", type=float, default=None, help="the legs alone steer the yaw by this rate gain (1/s)")
    parser.add_argument("--legs-gait", action="append", default=[], metavar="FIELD=VALUE",
                        help="change a field of the legs-only gait, which both sides step on in place (a WalkerConfig "
                        "field, e.g. swing_time=0.2, or mpc.FIELD of its MPC), repeatable")
    parser.add_argument("--directions", default=",".join(f"{d:g}" for d in DIRECTIONS), help="comma-separated (deg)")
    parser.add_argument("--times", default=",".join(f"{t:g}" for t in PUSH_TIMES), help="comma-separated push times (s)")
    parser.add_argument("--legs-only", action="store_true", help="only the legs-alone runs")
    parser.add_argument("--fans-only", action="store_true", help="only the fans' runs")
    parser.add_argument("--fans-on-demand", action="store_true",
                        help="the fans' runs step on the legs' gait with the fans idle until the push (fans_on_demand)")
    parser.add_argument("--impulses", default=None, help="comma-separated impulses (N s) for both sides")
    parser.add_argument("--fans-sleep-after", type=float, default=0.0, help="with --fans-on-demand: the fans sleep again after this calm (s)")
    parser.add_argument("--deterministic", action="store_true", help="no MPC solve is cut short by its wall-clock budget "
                        "(HARPY_WBC_MPC_BUDGET_S=10): the counts do not move with the machine's load")
    parser.add_argument("--after", type=float, default=4.0, help="each run lasts this long after its push (s)")
    parser.add_argument("--speed", type=float, default=0.0, help="walking speed forward (m/s; 0: in place)")
    parser.add_argument("--estimator", action="store_true", help="the controller reads the estimated base state")
    parser.add_argument("--seeds", default="0", help="comma-separated seeds (the sensor noise's, with --estimator)")
    parser.add_argument("--json", type=Path, default=None, help="also write the counts as JSON (for make results)")
    args = parser.parse_args()
    if args.deterministic:  # read by the workers' MpcConfig (harpy_wbc.mpc.lip_mpc.default_budget)
        os.environ["HARPY_WBC_MPC_BUDGET_S"] = "10"
    directions = [float(d) for d in args.directions.split(",")]
    times = [float(t) for t in args.times.split(",")]
    sides = (False,) if args.legs_only else (True,) if args.fans_only else (True, False)
    impulses = IMPULSES if args.impulses is None else {f: [float(i) for i in args.impulses.split(",")] for f in (True, False)}
    seeds = [int(x) for x in args.seeds.split(",")]
    jobs = [(f, i, d, t, args.fans_on_demand, args.speed, args.after, args.fans_sleep_after, args.estimator, seed)
            for f in sides for i in impulses[f] for d in directions for t in times for seed in seeds]
    gait = {"yaw_rate_gain": args.legs_yaw_rate_gain}
    for key, value in parse_sets(args.legs_gait).items():  # mpc.FIELD: a field of the walker's MpcConfig
        if key.startswith("mpc."):
            gait.setdefault("mpc", {})[key[4:]] = int(value) if value.isdigit() else float(value)
        else:
            gait[key] = float(value)
    unknown = set(gait) - set(WalkerConfig.__dataclass_fields__)
    if unknown:
        parser.error(f"--legs-gait: not a WalkerConfig field: {', '.join(sorted(unknown))}")
    with ProcessPoolExecutor(args.workers, initializer=_use_legs_gait, initargs=(gait,)) as pool:
        results = list(pool.map(_run, jobs))
    cases = len(directions) * len(times) * len(seeds)
    every, most = {}, {}
    report = {"cases": cases, "rows": [], "every": {}, "most": {}}
    for fans in sides:
        label = ("fans on demand" if args.fans_on_demand else "fans and legs") if fans else "legs alone"
        every[fans] = most[fans] = 0.0
        all_so_far = most_so_far = True  # every smaller impulse met the bar too
        for impulse in impulses[fans]:
            rows = [r for r in results if r[0] == fans and r[1] == impulse]
            ok = sum(r[4] for r in rows)
            report["rows"].append({"side": label, "impulse_ns": impulse, "recovered": int(ok)})
            failed = [f"{d:+.0f} deg at {t} s" + (f" seed {seed}" if len(seeds) > 1 else "")
                      for _, _, d, t, recovered, _, _, seed in rows if not recovered]
            energy = sum(r[5] for r in rows) / len(rows) / 1000.0
            awake = [r[6] for r in rows if r[6] is not None]
            figures = f"fans {energy:.1f} kJ" + (f", awake {sum(awake) / len(awake):.1f} s" if awake else "") if fans else ""
            print(f"{label:14s} {impulse:4.1f} N s: {ok}/{cases} recovered" + (f" ({figures}, mean)" if figures else "")
                  + (f"  (not: {', '.join(failed)})" if failed else ""))
            all_so_far = all_so_far and ok == cases
            most_so_far = most_so_far and ok >= 0.75 * cases
            if all_so_far:
                every[fans] = impulse
            if most_so_far:
                most[fans] = impulse
    report["every"] = {("fans" if f else "legs"): v for f, v in every.items()}
    report["most"] = {("fans" if f else "legs"): v for f, v in most.items()}
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    if len(sides) < 2:
        return
    for name, table in (("in every case", every), ("in at least 3 of 4 cases", most)):
        if table[False] > 0:
            legs, ratio = f"{table[False]} N s", f"{table[True] / table[False]:.1f}"
        else:  # not even the smallest impulse: the ratio is a lower bound
            smallest = min(impulses[False])
            legs, ratio = f"under {smallest} N s", f"over {table[True] / smallest:.1f}"
        print(f"largest impulse recovered {name}: fans {table[True]} N s, legs alone {legs}, ratio {ratio}")


if __name__ == "__main__":
    main()

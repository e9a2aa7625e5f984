#!/usr/bin/env python3
"""How fast the gimbals turn, and how fast a servo the controller needs.

    .venv/bin/python benchmarks/gimbal_rate.py                    # slew of the commands, 4 scenarios: about 30 s
    .venv/bin/python benchmarks/gimbal_rate.py --rates 10,15,20,30 # the edge set at each servo rate: about 40 s each
    .venv/bin/python benchmarks/gimbal_rate.py --rates 10,15 --yaw-share 0.1  # ... with the QP's yaw row softened

The gimbals are servos that turn at most ``thruster.gimbal_rate`` (rad/s, ``robots/harpy_urdf/harpy_params.toml``);
the plant slews them at that rate and the QP keeps each tick's thrust direction within ``gimbal_rate dt`` of the
angle now. The first table prints, per scenario, the commanded gimbal slew ``|g_k - g_(k-1)| / dt`` (median, 90th
and 99th percentile, largest; rad/s) and the share of ticks at the servo's rate. With ``--rates``, the edge set
(slopes 20-35 deg, jumps over 0.2-1.0 m boxes, pushes of 4 and 6 N s in four directions: the runs that moved with
the servo's rate; the walking scenarios read the true state, so a run repeats to the digit and there is no seed to vary) runs with the plant's and the QP's servo rate set to each value, and prints the
successes per group (success as each scenario defines it, from MuJoCo's state).

Measured with the servo at 30 rad/s: the commands move at the servo's rate in 10-19 % of the ticks (walking
at 0.5 m/s the most; the differential tilt, which turns the body in yaw, does most of it), median 2-8 rad/s. Before
the servo was modelled the same commands slewed at a median of 3-6 rad/s and a 99th percentile of 130-150 rad/s (up to
390 rad/s): the QP swung the gimbals across their range from tick to tick. The edge set's successes by rate are in
docs/plant.md; with ``--yaw-share 0.1`` (``WbcConfig.torso_yaw_share``) the set holds 12/15 at 15 rad/s and 10/15 at
10 rad/s, against 8 and 6.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harpy_wbc import scenarios
from harpy_wbc.scenarios.runner import run_setup

SLEW_CASES = (("walk", {"speed": 0.5}, 6.0), ("push", {"impulse_ns": 3.0}, 6.0), ("slope", {"slope_deg": 30.0}, 8.0),
              ("jump", {"obstacle_height_m": 1.0}, 6.0))


def edge_set():
    """The runs whose outcome moved with the servo's rate: (scenario, params, seed)."""
    out = [("slope", {"slope_deg": deg}, 0) for deg in (20.0, 25.0, 30.0, 35.0)]
    out += [("jump", {"obstacle_height_m": h}, 0) for h in (0.2, 0.5, 1.0)]
    out += [("push", {"impulse_ns": j, "direction_deg": d}, 0) for j in (4.0, 6.0) for d in (0.0, 90.0, 180.0, -90.0)]
    return out


def run_at_rate(name: str, params: dict, seed: int, rate: float | None, duration: float | None = None,
                yaw_share: float | None = None):
    """One run with the servo at ``rate`` rad/s in the plant and the QP (None: the parameter file's), and the QP's
    ``torso_yaw_share`` (None: the default)."""
    sc = scenarios.get_scenario(name)
    resolved = sc.resolve(params)
    setup = sc.build(resolved, seed)
    builder = setup.controller.builder
    if rate is not None:
        setup.plant.thrusters.gimbal_rate = rate
        builder.gimbal_step = rate * builder.config.dt
    if yaw_share is not None:  # (before the first tick: the C++ builder takes its copy then)
        builder.config.torso_yaw_share = yaw_share
    return run_setup(setup, name, resolved, sc.duration if duration is None else duration, seed)


def _slew(case):
    name, params, duration = case
    r = run_at_rate(name, params, 0, None, duration)
    g, t = np.asarray(r.log.gimbal_cmd, float), np.asarray(r.log.t, float)
    rate = (np.abs(np.diff(g, axis=0)) / np.diff(t)[:, None]).ravel()
    servo = r.setup.plant.robot.params.thruster.gimbal_rate
    return name, params, np.percentile(rate, [50, 90, 99]), rate.max(), float(np.mean(rate >= 0.999 * servo)), r.metrics["fell"]


def _edge(job):
    name, params, seed, rate, yaw_share = job
    return name, params, seed, bool(run_at_rate(name, params, seed, rate, yaw_share=yaw_share).metrics["success"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", default="", help="comma-separated servo rates (rad/s) for the edge set")
    parser.add_argument("--yaw-share", type=float, default=None, help="the QP's torso_yaw_share for the edge set")
    args = parser.parse_args()
    with ProcessPoolExecutor(2) as pool:
        if not args.rates:
            print("commanded gimbal slew (rad/s): median, p90, p99, max; share of ticks at the servo's rate (short runs)")
            for name, params, (p50, p90, p99), top, at_rate, fell in pool.map(_slew, SLEW_CASES):
                print(f"  {name:6s} {params!s:28s} {p50:6.1f} {p90:6.1f} {p99:6.1f} {top:6.1f}  {at_rate:.2f}  fell={fell}")
        for rate in [float(x) for x in args.rates.split(",") if x]:
            results = list(pool.map(_edge, [(n, p, s, rate, args.yaw_share) for n, p, s in edge_set()]))
            groups: dict[str, list[bool]] = {}
            for name, params, _, ok in results:
                groups.setdefault(f"{name} {next(iter(params.values()))}", []).append(ok)
            total = sum(ok for *_, ok in results)
            print(f"servo {rate:5.1f} rad/s: {total}/{len(results)} |", " ".join(f"{k}: {sum(v)}/{len(v)}" for k, v in groups.items()))


if __name__ == "__main__":
    main()

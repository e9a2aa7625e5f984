#!/usr/bin/env python3
"""Render docs/results.md from the benchmarks' JSON (``make results`` runs them first).

    .venv/bin/python scripts/make_results.py [--goals out/locomotion_goals.json] [--push out/push_ratio.json]

Every figure in the page is read from those files: nothing is typed by hand.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join("-" if v is None else str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _verdict(m: dict) -> str:
    if m.get("error"):
        return f"error: {m['error']}"
    if m["success"]:
        return "yes"
    return f"no (fell at {m['fall_time_s']} s)" if m.get("fell") else "no"


def _mm(x) -> str | None:
    return None if x is None else f"{1000 * x:.0f}"


CAMPAIGN = ("harpy-wbc sweep push --grid impulse_ns=2,4,6 --grid direction_deg=-90,0,90,180 --duration 7 "
            "--out out/campaign_pushes")


def campaign_section(directory: Path) -> list[str]:
    """The example campaign's report (its table and success map; the map copied into docs/figures/campaigns)."""
    import shutil

    from harpy_wbc.campaigns.report import report, success_table
    from harpy_wbc.campaigns.table import read_table

    _, pngs = report(directory)
    figures = ROOT / "docs" / "figures" / "campaigns"
    figures.mkdir(parents=True, exist_ok=True)
    for png in pngs:
        shutil.copy(png, figures / png.name)
    rows = read_table(directory).to_pylist()
    return ["## A campaign", "", f"`{CAMPAIGN}`, then `harpy-wbc report out/campaign_pushes`: pushes at 3 s while"
            " stepping in place with the fans, recovered of 1 run each.", "",
            success_table(rows, ["impulse_ns", "direction_deg"]), ""]




def faults_section(directory: Path) -> list[str]:
    """Each imperfection alone (campaigns/single_faults.toml), with and without the controller's answer."""
    from harpy_wbc.campaigns.table import read_table
    from harpy_wbc.scenarios import get_scenario
    from harpy_wbc.scenarios.base import FRICTION_COMP_KEY, NAN_KEY, PLANT_KEYS
    from harpy_wbc.scenarios.locomotion import ESTIMATOR_KEY

    fault_keys = [k.name for k in (ESTIMATOR_KEY, *PLANT_KEYS, FRICTION_COMP_KEY, NAN_KEY)]
    defaults = get_scenario("walk").resolve({})
    rows = []
    for r in sorted(read_table(directory).to_pylist(), key=lambda r: r["run_key"]):
        changed = [f"{k}={r['param_' + k]:g}" if not isinstance(r["param_" + k], bool) else f"{k}=on"
                   for k in fault_keys if r.get("param_" + k) != defaults[k]]
        verdict = _verdict({"success": r["success"], "fell": r["fell"], "fall_time_s": r["fall_time_s"],
                            "error": r["error"]})
        rows.append([", ".join(changed) or "the ideal plant", verdict, r.get("mean_speed_mps"),
                     _mm(r.get("max_foot_slip_m")), r.get("rejected_samples")])
    rows.sort(key=lambda row: row[0])
    return ["## The robot as it is", "", "`harpy-wbc sweep --spec campaigns/single_faults.toml`: walking at 0.5 m/s for"
            " 20 s with each imperfection alone ([the plant](plant.md#the-robot-as-it-is)).", "",
            _table(["plant and controller", "success", "mean speed (m/s)", "max slip (mm)", "samples rejected"], rows), ""]


def robustness_section(directory: Path) -> list[str]:
    """The randomized campaign (campaigns/robustness.toml): success rate and its map."""
    import shutil

    from harpy_wbc.campaigns.report import report, success_table, swept
    from harpy_wbc.campaigns.table import read_table

    rows = read_table(directory).to_pylist()
    _, pngs = report(directory)
    figures = ROOT / "docs" / "figures" / "campaigns"
    figures.mkdir(parents=True, exist_ok=True)
    for png in pngs:
        shutil.copy(png, figures / f"robustness_{png.name}")
    ok = sum(bool(r["success"]) and r["error"] is None for r in rows)
    keys = swept(rows)
    out = ["## Randomized robustness", "", f"`harpy-wbc sweep --spec campaigns/robustness.toml`: {len(rows)} walks at"
           f" 0.5 m/s (10 s) on the estimate, the plant drawn at random; {ok} succeeded ({ok / len(rows):.0%}).", ""]
    for key in keys:
        out += [success_table(rows, [key]), ""]
    if len(keys) >= 2:
        out += [f"![each run over {keys[0]} and {keys[1]}](figures/campaigns/robustness_success_{keys[0]}_{keys[1]}.png)", ""]
    return out


def _rows(name: str) -> list[dict] | None:
    from harpy_wbc.campaigns.table import read_table

    directory = ROOT / "out" / name
    return read_table(directory).to_pylist() if (directory / "runs").is_dir() else None


def ablations_section() -> list[str]:
    """The governor's and the roll term's ablations (campaigns/governor_*.toml, roll_term.toml), with a figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = ["## Ablations", ""]
    governed = []
    for name, key, label in (("governor_walk", "speed", "walk at {} m/s"), ("governor_slope", "slope_deg", "slope {} deg"),
                             ("governor_jump", "obstacle_height_m", "jump over {} m")):
        rows = _rows(name)
        for value in sorted({r[f"param_{key}"] for r in rows or []}):
            pair = {r["param_governor"]: r for r in rows if r[f"param_{key}"] == value and r["seed"] == 0}
            if True in pair and False in pair:
                governed.append([label.format(value), *[pair[g]["constraint_violations"] for g in (True, False)],
                                 *[_verdict(pair[g]) for g in (True, False)]])
    if governed:
        out += ["`governor=on|off` (`campaigns/governor_walk.toml`, `governor_slope.toml`, `governor_jump.toml`):"
                " `constraint_violations`, control ticks with a foot at its friction cone's edge, pulling, or a fan out"
                " of range (walk 8 s, slope 14 s, jump 10 s).", "",
                _table(["run", "violations, governor on", "off", "success on", "off"], governed), ""]
    rows = _rows("roll_term")
    roll = []
    if rows:
        impulses = sorted({r["param_impulse_ns"] for r in rows})
        for i in impulses:
            roll.append([i, *[sum(r["success"] for r in rows if r["param_impulse_ns"] == i and r["param_roll_term"] is on)
                              for on in (True, False)], sum(1 for r in rows if r["param_impulse_ns"] == i) // 2])
        out += ["`roll_term=on|off` (`campaigns/roll_term.toml`): sideways pushes walking at 0.3 m/s, left and right,"
                " 8 push times over 1.4 s; recovered of each set.", "",
                _table(["impulse (N s)", "roll term on", "off", "of"], roll), ""]
    rows = _rows("thesis_thrust")
    if rows:
        table = []
        for kp in sorted({r["param_roll_kp"] for r in rows}):
            mine = [r for r in rows if r["param_roll_kp"] == kp]
            walking = sorted({r["param_thrust_cap_n"] for r in mine
                              if all(x["success"] for x in mine if x["param_thrust_cap_n"] == r["param_thrust_cap_n"])})
            free = [r for r in mine if r["param_thrust_cap_n"] == max(x["param_thrust_cap_n"] for x in mine)]
            table.append([kp, walking[0] if walking else None, round(max(max(r["thrust_max_n_left"], r["thrust_max_n_right"])
                                                                       for r in free), 1),
                          round(max(r["max_roll_deg"] for r in free), 2),
                          round(max(r["max_roll_deg"] for r in mine if r["param_thrust_cap_n"] == 0.0), 2)])
        out += ["`campaigns/thesis_thrust.toml`: drop-walk (5 s, the gantry holding pitch and yaw), each fan's command"
                " capped, three IMU noise seeds; the least cap at which every run walks, and what the uncapped PID asks.",
                "", _table(["roll kp (N/rad)", "least thrust that walks (N)", "uncapped peak (N)", "uncapped max roll (deg)",
                            "no-thrust max roll (deg)"], table), ""]
    if governed or roll:
        figures = ROOT / "docs" / "figures" / "ablations"
        figures.mkdir(parents=True, exist_ok=True)
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        if governed:
            x = range(len(governed))
            axes[0].bar([i - 0.2 for i in x], [g[1] for g in governed], 0.4, label="governor on")
            axes[0].bar([i + 0.2 for i in x], [g[2] for g in governed], 0.4, label="governor off")
            axes[0].set_xticks(list(x), [g[0] for g in governed], rotation=30, ha="right", fontsize=8)
            axes[0].set_ylabel("constraint_violations (ticks)")
            axes[0].legend(fontsize=8)
        if roll:
            x = range(len(roll))
            axes[1].bar([i - 0.2 for i in x], [r[1] for r in roll], 0.4, label="roll term on")
            axes[1].bar([i + 0.2 for i in x], [r[2] for r in roll], 0.4, label="roll term off")
            axes[1].set_xticks(list(x), [f"{r[0]:g} N s" for r in roll])
            axes[1].set_ylabel(f"sideways pushes recovered (of {roll[0][3]})")
            axes[1].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(figures / "ablations.png", dpi=110)
        plt.close(fig)
        out += ["![the governor's and the roll term's ablations](figures/ablations/ablations.png)", ""]
    return out


def render(goals: dict, push: dict | None) -> str:
    runs = goals["runs"]

    def of(name):
        return [r for r in runs if r["scenario"] == name]

    out = ["# Results", "",
           "Generated by `make results` from `benchmarks/locomotion_goals.py` and `benchmarks/push_ratio.py`"
           " (no MPC solve cut short by its wall-clock budget). Every figure is a metric of `harpy-wbc run`, judged"
           " from MuJoCo's state and contact forces ([the metrics](cli.md#metrics)).", ""]
    out += ["## Walk (20 s)", "", _table(
        ["command (m/s)", "success", "mean speed (m/s)", "max slip (mm)", "lateral drift (m)", "fans (kJ)", "CoT"],
        [[r["params"]["speed"], _verdict(r["metrics"]), r["metrics"]["mean_speed_mps"], _mm(r["metrics"]["max_foot_slip_m"]),
          r["metrics"]["max_lateral_drift_m"], round(r["metrics"]["thrust_energy_j"] / 1000, 1),
          r["metrics"]["cost_of_transport"]] for r in of("walk")]), ""]
    out += ["## Slope (14 s at 0.3 m/s)", "", _table(
        ["slope (deg)", "success", "along the slope (m)", "fan push (deg)", "max slip (mm)", "CoT"],
        [[r["params"]["slope_deg"], _verdict(r["metrics"]), r["metrics"].get("distance_along_slope_m"),
          r["metrics"].get("fan_push_deg"), _mm(r["metrics"]["max_foot_slip_m"]), r["metrics"]["cost_of_transport"]]
         for r in of("slope")]), ""]
    out += ["## Push while stepping in place (forward, at 3 s)", "", _table(
        ["impulse (N s)", "fans and legs", "legs alone"],
        [[i, *[_verdict(next(r["metrics"] for r in of("push") if r["params"] == {"impulse_ns": i, "thrusters": f}))
               for f in (True, False)]]
         for i in sorted({r["params"]["impulse_ns"] for r in of("push")})]), "",
        f"Largest recovered: with the fans {goals['largest_push_ns']['thrusters_on']} N s, the legs alone "
        f"{goals['largest_push_ns']['thrusters_off']} N s.", ""]
    if push is not None:
        sides = sorted({row["side"] for row in push["rows"]})
        impulses = sorted({row["impulse_ns"] for row in push["rows"]})
        counts = {(row["side"], row["impulse_ns"]): row["recovered"] for row in push["rows"]}
        out += ["## The push ratio", "",
                f"Recovered of {push['cases']} cases (8 directions x 4 push times over 1.65 s, stepping in place;"
                " `benchmarks/push_ratio.py --deterministic`):", "", _table(
                    ["impulse (N s)", *sides], [[i, *[counts.get((s, i)) for s in sides]] for i in impulses]), ""]
        every, most = push["every"], push["most"]
        if every.get("legs") and most.get("legs"):
            out += [f"Largest impulse recovered in every case: fans {every['fans']} N s, legs alone {every['legs']} N s "
                    f"(ratio {every['fans'] / every['legs']:.1f}); in at least 3 of 4 cases: fans {most['fans']} N s, "
                    f"legs alone {most['legs']} N s (ratio {most['fans'] / most['legs']:.1f}).", ""]
    rows = []
    for r in of("lunar"):
        m = r["metrics"]
        rows.append(["lunar, gravity fraction 0.17", _verdict(m), f"effective gravity {m['effective_gravity_mps2']} m/s^2"])
    for r in of("thruster-failure"):
        m = r["metrics"]
        rows.append([f"thruster failure, {r['params']['fail']} fan", _verdict(m),
                     f"found after {m['detected_after_s']} s, {m['distance_after_failure_m']} m after it"])
    for r in of("jump"):
        m = r["metrics"]
        rows.append([f"jump over {r['params']['obstacle_height_m']} m", _verdict(m),
                     f"cleared {m['cleared']}, landed past it {m.get('landed_beyond_box')}, landing peak "
                     f"{m['landing_peak_grf_n']} N, {m.get('steps_after_landing')} steps after, the legs' share of the "
                     f"take-off {m.get('takeoff_leg_share')}"])
    out += ["## Lunar, fan failure, jump", "", _table(["run", "success", "figures"], rows), ""]
    campaign = ROOT / "out" / "campaign_pushes"
    if (campaign / "runs").is_dir():
        out += campaign_section(campaign)
    if (ROOT / "out" / "single_faults" / "runs").is_dir():
        out += faults_section(ROOT / "out" / "single_faults")
    if (ROOT / "out" / "robustness" / "runs").is_dir():
        out += robustness_section(ROOT / "out" / "robustness")
    out += ablations_section()
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=Path, default=ROOT / "out" / "locomotion_goals.json")
    parser.add_argument("--push", type=Path, default=ROOT / "out" / "push_ratio.json")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md")
    args = parser.parse_args(argv)
    if not args.goals.is_file():
        print(f"make_results: {args.goals} is missing: run benchmarks/locomotion_goals.py first", file=sys.stderr)
        return 2
    push = json.loads(args.push.read_text()) if args.push.is_file() else None
    args.out.write_text(render(json.loads(args.goals.read_text()), push) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

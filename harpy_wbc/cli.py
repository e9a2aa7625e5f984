"""The ``harpy-wbc`` command line (``../shared/DESIGN.md`` section 3).

* ``harpy-wbc info [--json FILE|-]``: the robot's figures.
* ``harpy-wbc list [-v]``: the scenarios, one a line; ``-v`` adds each one's keys with defaults and ranges.
* ``harpy-wbc run NAME [--set KEY=VALUE ...] [--duration S] [--seed N] [--json FILE|-] [--html FILE]
  [--plots DIR] [--log FILE.npz|.parquet|.rrd] [--check] [--quiet]``: run a scenario in closed loop;
  ``--json -`` prints the metrics JSON as the last line of stdout.

* ``harpy-wbc sweep SCENARIO --grid KEY=START:STOP:N ... --out DIR`` (or ``--spec FILE.toml``): a campaign on Dask
  into a Parquet table, resumed where it stopped; ``harpy-wbc report DIR``: its summary and success maps;
  ``harpy-wbc check``: the reliability campaign (exit 1 when a bar is missed).

Exit codes: 0 done; 1 a scenario failed under ``--check``, or ``check`` missed a bar; 2 bad input (unknown scenario or key, a value out
of range, an event after the run's end, an output path that cannot be written, a malformed URDF), with one
line naming it; 130 interrupted (Ctrl-C). Output paths are checked before the run; each output is written
under a temporary name and renamed once all are written, so a failure leaves none half-written.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

from harpy_wbc import __version__
from harpy_wbc.errors import HarpyError, ParameterError


def _write_json(obj: dict, target: str) -> None:
    if target == "-":
        print(json.dumps(obj))
    else:
        with open(target, "w") as fh:
            fh.write(json.dumps(obj, indent=2) + "\n")


class Outputs:
    """A run's output files: checked before the run, written under temporary names, renamed together at the end.

    ``add(option, path, is_dir)`` checks a target (a name given, its directory writable) and returns the temporary
    path to write; :meth:`commit` renames every one into place, :meth:`discard` removes what was written.
    """

    def __init__(self):
        self.pending: list[tuple[Path, Path, bool]] = []  # (temporary, final, is a directory)

    def add(self, option: str, target: str, is_dir: bool = False) -> Path:
        if not target.strip():
            raise ParameterError(f"{option} needs a {'directory' if is_dir else 'file'} name, got an empty one")
        final = Path(target)
        if final.exists() and final.is_dir() != is_dir:
            raise ParameterError(f"{option} {target}: exists and is {'not ' if is_dir else ''}a directory")
        parent = final.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"{option} {target}: cannot make its directory ({exc.strerror})") from None
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ParameterError(f"{option} {target}: its directory {parent} is not writable")
        temporary = parent / f".{final.stem}.partial-{os.getpid()}{final.suffix}"
        if is_dir:
            temporary.mkdir(exist_ok=True)
        self.pending.append((temporary, final, is_dir))
        return temporary

    def commit(self) -> list[Path]:
        """Rename every output into place (a directory's files into the directory); returns the final paths."""
        done = []
        for temporary, final, is_dir in self.pending:
            if is_dir:
                final.mkdir(parents=True, exist_ok=True)
                for item in sorted(temporary.iterdir()):
                    os.replace(item, final / item.name)
                    done.append(final / item.name)
                temporary.rmdir()
            else:
                os.replace(temporary, final)
                done.append(final)
        self.pending = []
        return done

    def discard(self) -> None:
        for temporary, _, is_dir in self.pending:
            if is_dir:
                shutil.rmtree(temporary, ignore_errors=True)
            else:
                temporary.unlink(missing_ok=True)
        self.pending = []


def _cmd_info(args) -> int:
    from harpy_wbc.model.figures import robot_figures
    from harpy_wbc.model.robot import load_harpy

    from harpy_wbc import native

    figures = robot_figures(load_harpy(args.urdf))
    figures["wbc_tick_backend"] = ("compiled (harpy_wbc.native)" if native.available()
                                   else "not installed: reinstall with `pip install -e .` (needs a C++17 compiler)")
    if args.json:
        _write_json(figures, args.json)
        if args.json == "-":
            return 0
    print(f"Harpy ({figures['urdf']})")
    print(f"  mass                {figures['mass_kg']:.3f} kg")
    print(f"  standing height     {figures['standing_height_m']:.3f} m   (hip {figures['hip_height_m']:.3f} m)")
    print(f"  width               {figures['width_m']:.3f} m")
    print(f"  leg reach           {figures['leg_reach_m'][0]:.3f} .. {figures['leg_reach_m'][1]:.3f} m")
    print(f"  thrust              2 x {figures['thrust_max_n']:.1f} N, thrust-to-weight {figures['thrust_to_weight']:.2f}, "
          f"lateral arm {figures['thruster_lateral_arm_m']:.3f} m")
    print(f"  joints              {figures['joint_peak_torque_nm']} N m peak, {figures['joint_max_velocity_radps']} rad/s")
    spring = figures["ankle_spring"]
    print(f"  ankle springs       {spring['stiffness_npm']:.0f} N/m, preload {spring['preload_n']:.1f} N, "
          f"stroke {spring['stroke_m'] * 1000:.0f} mm")
    print(f"  friction            {figures['friction']}")
    print("  joint limits")
    for name, lim in figures["joint_limits"].items():
        print(f"    {name:<22} {lim['lower']:>8.2f} .. {lim['upper']:>7.2f} {lim['unit']:<3}  "
              f"effort {lim['effort']:.1f}, velocity {lim['velocity']:.1f}")
    print(f"  whole-body tick     {figures['wbc_tick_backend']}")
    return 0


def _cmd_list(args) -> int:
    from harpy_wbc.scenarios import SCENARIOS

    width = max(len(name) for name in SCENARIOS)
    for name, scenario in SCENARIOS.items():
        print(f"{name:<{width}}  {scenario.summary}")
        if args.verbose:
            print(f"{'':<{width}}  duration {scenario.duration} s; success: {scenario.success_doc}")
            for key in scenario.keys:
                print(f"{'':<{width}}    --set {key.describe()}")
    return 0


def parse_sets(items: list[str]) -> dict[str, str]:
    """``--set KEY=VALUE`` items as a dict of strings (the scenario parses each value); a malformed item is refused."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set takes KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


class _LiveView:
    """Streams the run's poses to a meshcat server on 127.0.0.1 at about 30 frames per simulated second."""

    def __init__(self):
        from harpy_wbc.model.robot import load_harpy
        from harpy_wbc.viz.replay import ReplayScene
        from harpy_wbc.viz.server import LocalMeshcat

        self.server = LocalMeshcat()
        self.scene = ReplayScene(load_harpy(), visualizer=self.server.vis)
        print(f"meshcat live view: {self.server.url}", flush=True)
        self.next_t = 0.0

    def __call__(self, measurement, plant) -> None:
        if measurement.t >= self.next_t:
            self.next_t = measurement.t + 1.0 / 30.0
            self.scene.show(measurement.q, measurement.thrust,
                            [measurement.foot_forces["left"], measurement.foot_forces["right"]])

    def finish(self, result) -> None:
        log = result.log
        self.scene.animate(log.t, log.q, log.thrust, forces=log.foot_force)
        print(f"the run is loaded as an animation at {self.server.url}", flush=True)
        if sys.stdin.isatty():
            input("press Enter to close the viewer ")

    def close(self) -> None:
        self.server.close()


def _cmd_run(args) -> int:
    from harpy_wbc import scenarios

    scenario = scenarios.get_scenario(args.name)
    overrides = parse_sets(args.set or [])
    params = scenario.resolve(overrides)  # fail fast on bad keys, before any set-up
    duration = scenario.duration if args.duration is None else args.duration
    if not 0.0 < duration <= 600.0:
        raise ParameterError(f"--duration must be in (0, 600] s, got {duration}")
    scenario.check_run(params, duration, args.seed, overrides)
    if args.realtime and args.view:
        raise ParameterError("--realtime and --view together: the live view would take the controller's time")
    outputs = Outputs()
    try:
        targets = {}
        if args.json is not None and args.json != "-":
            targets["json"] = outputs.add("--json", args.json)
        if args.html is not None:
            targets["html"] = outputs.add("--html", args.html)
        if args.plots is not None:
            targets["plots"] = outputs.add("--plots", args.plots, is_dir=True)
        if args.log is not None:
            from harpy_wbc.logfiles import check_log_path

            check_log_path(args.log)
            targets["log"] = outputs.add("--log", args.log)
        result = _simulate(args, scenarios, overrides)
        m = result.metrics
        if "plots" in targets:
            from harpy_wbc.viz.plots import write_plots

            write_plots(result, targets["plots"])
        if "html" in targets:
            from harpy_wbc.viz.replay import write_replay

            write_replay(result, targets["html"])
        if "log" in targets:
            from harpy_wbc.logfiles import write_log

            write_log(result, targets["log"])
        if "json" in targets:
            _write_json(m, str(targets["json"]))
        written = outputs.commit()
    finally:
        outputs.discard()
    if not args.quiet and args.json != "-":
        verdict = "SUCCESS" if m["success"] else f"FAILURE: {m['failure_reason']}"
        print(f"{m['scenario']}: {verdict}")
        print(f"  simulated {m['sim_time_s']} s in {m['wall_time_s']} s, realtime factor {m['realtime_factor']}"
              + (f", deadline misses {m['deadline_misses']}" if m.get("realtime") else ""))
        print(f"  distance {m['distance_m']} m, mean speed {m['mean_speed_mps']} m/s, "
              f"max roll {m['max_roll_deg']} deg, max pitch {m['max_pitch_deg']} deg")
        print(f"  thrust mean {m['thrust_mean_n']} N, max {m['thrust_max_n']} N, energy {m['thrust_energy_j']} J")
        print(f"  max friction ratio {m['max_friction_ratio']}, max foot slip {m['max_foot_slip_m']} m, "
              f"limit violations {m['limit_violations']}")
        if m["events_not_reached"]:
            print(f"  not reached (the run ends first): {', '.join(m['events_not_reached'])}")
        for path in written:
            print(f"  wrote {path}")
    if args.json == "-":
        _write_json(m, "-")
    return 1 if args.check and not m["success"] else 0


def _simulate(args, scenarios, overrides):
    """The run itself, with its progress bar and live view (both closed however it ends)."""
    show_bar = not args.quiet and sys.stderr.isatty()
    bar = progress = view = None
    if show_bar:
        from tqdm import tqdm

        bar = tqdm(total=100, desc=args.name, unit="%", leave=False, file=sys.stderr)

        def progress(fraction):
            bar.n = int(round(100 * fraction))
            bar.refresh()

    try:
        if args.realtime:  # (wall-clock time: no progress bar, no live view)
            return scenarios.run(args.name, overrides, args.duration, args.seed, realtime=True)
        if args.view:
            view = _LiveView()
        result = scenarios.run(args.name, overrides, args.duration, args.seed, progress, view)
        if view is not None:
            view.finish(result)
        return result
    finally:
        if bar is not None:
            bar.close()
        if view is not None:
            view.close()


def _cmd_sweep(args) -> int:
    from harpy_wbc.campaigns.execute import execute
    from harpy_wbc.campaigns.spec import Campaign, parse_axis, parse_range

    if args.spec:
        if args.scenario or args.grid or args.random or args.set:
            raise ParameterError("--spec FILE holds the whole campaign: give no scenario, --grid, --random or --set with it")
        campaign = Campaign.from_file(args.spec)
        if args.seeds is not None:
            campaign.seeds = args.seeds
    else:
        if not args.scenario:
            raise ParameterError("sweep needs a scenario (or --spec FILE.toml)")
        campaign = Campaign(scenario=args.scenario, fixed=parse_sets(args.set or []),
                            grid=dict(parse_axis(g) for g in args.grid or []),
                            random={k: (lo, hi) for k, lo, hi in (parse_range(r) for r in args.random or [])},
                            samples=args.samples, seeds=args.seeds or 1, duration=args.duration,
                            sample_seed=args.sample_seed)
        campaign.check()
    if not args.out.strip():
        raise ParameterError("--out needs a directory name, got an empty one")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers must be at least 1, got {args.workers}")
    counts = execute(campaign, args.out, scheduler=args.scheduler, workers=args.workers,
                     deterministic=not args.wall_clock_budget, progress=not args.quiet)
    if not args.quiet:
        print(f"{counts['ran']} ran ({counts['failed']} failed or missed their criterion), "
              f"{counts['total']} in the table: {args.out}")
    return 0


def _cmd_report(args) -> int:
    from harpy_wbc.campaigns.report import report

    text, pngs = report(args.directory, by=[k.strip() for k in args.by.split(",")] if args.by else None)
    print(text)
    for path in pngs:
        print(f"wrote {path}")
    return 0


def _cmd_check(args) -> int:
    from harpy_wbc.campaigns.check import check

    if args.states < 1:
        raise ParameterError(f"--states must be at least 1, got {args.states}")
    if args.json and args.json != "-":
        target = Outputs()
        temporary = target.add("--json", args.json)
    report = check(args.states, with_faults=not args.no_faults, scheduler=args.scheduler, workers=args.workers,
                   cli_main=main)
    if args.json == "-":
        _write_json(report, "-")
    else:
        print(f"states tried {report['states_tried']}: {report['nan_outputs']} NaN outputs, "
              f"{report['limit_violations']} limit violations, {report['exceptions']} exceptions")
        print(f"bad inputs tried {report['inputs_tried']}: {report['inputs_refused']} refused by name")
        print(f"faults injected {report['faults_injected']}: {report['faults_survived']} survived")
        for line in report["failures"][:10]:
            print(f"  {line}")
        print("PASSED" if report["passed"] else "FAILED", f"in {report['wall_time_s']} s")
        if args.json:
            _write_json(report, str(temporary))
            target.commit()
    return 0 if report["passed"] else 1


def _cmd_bench(args) -> int:
    from harpy_wbc.bench import run_bench

    if args.ticks < 100:
        raise ParameterError(f"--ticks must be >= 100, got {args.ticks}")
    report = run_bench(args.ticks, progress=args.json != "-", with_tsid=args.with_tsid)
    if args.json:
        _write_json(report, args.json)
        if args.json == "-":
            return 0
    w, p = report["wbc_tick_us"], report["peer_task_us"]
    print(f"full Harpy QP tick: median {w['median']} us, p99 {w['p99']} us over {report['ticks']} ticks")
    print("  breakdown (median us): " + ", ".join(f"{k} {v}" for k, v in report["wbc_breakdown_us"].items()))
    print(f"peer task set, ours: median {p['median']} us, p99 {p['p99']} us")
    for name, peer in report["peers"].items():
        t = peer["tick_us"]
        print(f"peer task set, {name}: " + (f"median {t['median']} us, p99 {t['p99']} us" if t else peer.get("note", "not run")))
    inter = report["interleaved_us"]
    print(f"interleaved tick by tick (median us): full {inter['full']['median']}, peer set {inter['peer']['median']}, "
          f"placo {inter['placo']['median']}")
    print("ratio ours / peer (median, interleaved; TSID's against the separate run): "
          + ", ".join(f"{k} {v}" for k, v in report["peer_ratios"].items()))
    mpc = report["mpc"]
    for form in ("qp", "nonlinear"):
        print(f"LIP MPC, {form} form: median {mpc[form]['median']} us, p99 {mpc[form]['p99']} us "
              f"({mpc[form]['failures']} fallbacks; horizon {mpc['horizon']}, {mpc['plugin']})")
    print("speed goals (figure, aim, must -> met):")
    for g in report["goals"]:
        must = "-" if g["must"] is None else g["must"]
        print(f"  {g['goal']}: {g['figure']} (aim {g['aim']}, must {must}) -> {g['met']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="harpy-wbc", description="Whole-body control for Harpy, a thruster-assisted biped.")
    parser.add_argument("--version", action="version", version=f"harpy-wbc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print the robot's figures (mass, heights, joint limits, thrust-to-weight)")
    info.add_argument("--json", metavar="FILE", help="also write the figures as JSON ('-' prints only JSON)")
    info.add_argument("--urdf", metavar="FILE", help="a URDF other than robots/harpy_urdf/harpy.urdf")
    info.set_defaults(func=_cmd_info)
    lst = sub.add_parser("list", help="list the scenarios")
    lst.add_argument("-v", "--verbose", action="store_true", help="also each scenario's keys, defaults and ranges")
    lst.set_defaults(func=_cmd_list)
    run = sub.add_parser("run", help="run a scenario in closed loop in MuJoCo")
    run.add_argument("name", help="scenario name (see 'harpy-wbc list')")
    run.add_argument("--set", action="append", metavar="KEY=VALUE", help="set a scenario key (repeatable)")
    run.add_argument("--duration", type=float, metavar="S", help="simulated time (s); default: the scenario's")
    run.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    run.add_argument("--json", metavar="FILE", help="write the metrics JSON ('-': print it as the last line)")
    run.add_argument("--html", metavar="FILE", help="write a self-contained meshcat replay")
    run.add_argument("--plots", metavar="DIR", help="write the run's figures as PNG into DIR")
    run.add_argument("--log", metavar="FILE", help="write the log, a row per control tick: .npz, .parquet or .rrd (rerun)")
    run.add_argument("--check", action="store_true", help="exit 1 when the scenario fails its success criteria")
    run.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    run.add_argument("--view", action="store_true", help="open a meshcat server, print its URL, show the run live")
    run.add_argument("--realtime", action="store_true",
                     help="wall-clock time: the plant in its own process at the control rate (deadline_misses)")
    run.set_defaults(func=_cmd_run)
    sweep = sub.add_parser("sweep", help="run a campaign (grids, random draws, seeds) on Dask into a Parquet table")
    sweep.add_argument("scenario", nargs="?", help="scenario name (or --spec FILE)")
    sweep.add_argument("--spec", metavar="FILE.toml", help="a campaign written as a file (campaigns/*.toml)")
    sweep.add_argument("--grid", action="append", metavar="KEY=START:STOP:N|V1,V2", help="a swept key (repeatable: a product)")
    sweep.add_argument("--random", action="append", metavar="KEY=LO:HI", help="a key drawn uniformly, --samples times")
    sweep.add_argument("--samples", type=int, default=1, help="random draws (default 1)")
    sweep.add_argument("--sample-seed", type=int, default=0, help="seed of the random draws")
    sweep.add_argument("--seeds", type=int, default=None, help="seeds 0..K-1 of each run (the sensor noise's)")
    sweep.add_argument("--set", action="append", metavar="KEY=VALUE", help="a fixed key (repeatable)")
    sweep.add_argument("--duration", type=float, metavar="S", help="simulated time of each run (s)")
    sweep.add_argument("--out", required=True, metavar="DIR", help="the results table's directory (resumed if it exists)")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://host:port); default: a local cluster")
    sweep.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sweep.add_argument("--wall-clock-budget", action="store_true", help="the MPC's 10 ms wall-clock budget (default: none cut short)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    sweep.set_defaults(func=_cmd_sweep)
    rep = sub.add_parser("report", help="summarize a campaign's table: success by key, medians, success maps (PNG)")
    rep.add_argument("directory", help="the sweep's --out directory")
    rep.add_argument("--by", metavar="KEY[,KEY]", help="also a table over these keys together")
    rep.set_defaults(func=_cmd_report)
    chk = sub.add_parser("check", help="the reliability campaign: fuzzed states, bad inputs, faults in closed loop")
    chk.add_argument("--json", metavar="FILE", help="write the counts as JSON ('-': print only JSON)")
    chk.add_argument("--states", type=int, default=400, help="fuzzed states per controller (3 controllers; default 400)")
    chk.add_argument("--no-faults", action="store_true", help="skip the closed-loop faults (minutes)")
    chk.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler for the faults' runs")
    chk.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    chk.set_defaults(func=_cmd_check)
    bench = sub.add_parser("bench", help="time the controllers (whole-body QP tick, peers)")
    bench.add_argument("--json", metavar="FILE", help="write the figures as JSON ('-': print only JSON)")
    bench.add_argument("--ticks", type=int, default=3000, help="ticks to time (default 3000)")
    bench.add_argument("--with-tsid", action="store_true",
                       help="also time TSID, building its own environment in .venv-tsid when missing (minutes)")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (HarpyError, OSError) as exc:
        if isinstance(exc, BrokenPipeError):
            return _quiet_broken_pipe()
        print(f"harpy-wbc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("harpy-wbc: interrupted", file=sys.stderr)
        return 130


def _quiet_broken_pipe() -> int:
    """The reader of stdout went away (``harpy-wbc list | head -1``): say nothing more, exit as SIGPIPE would."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 141


if __name__ == "__main__":
    sys.exit(main())

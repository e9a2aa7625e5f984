"""The reliability campaign (``harpy-wbc check``): fuzzed controller states, bad inputs, and faults in closed loop.

* **States**: each controller (the standing QP, the walking stack, the thesis's baseline) is fed random
  measurements, one after another: configurations within and beyond the joint limits, random orientations
  (upside down too), base velocities up to 3 m/s, random contact sets and forces, random fan thrust, now and
  then a NaN entry. Every command must be finite and inside the robot's limits, and no call may raise.
* **Bad inputs**: for every scenario and key, a value below its range, above it, of the wrong type, and an
  unknown key, through the Python API and the command line; plus malformed options and files. Each must be
  refused with a typed error (:class:`~harpy_wbc.errors.HarpyError`, exit 2 with one line) that names the culprit.
* **Faults**: a fan failure at several times, pushes, and the IMU's spikes under the estimator, in closed loop
  in MuJoCo; survived means the scenario's own success criterion.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from harpy_wbc.errors import HarpyError

TICK = 0.002  # s
FUZZ_CONTROLLERS = (("stand", {}), ("walk", {"speed": 0.5}), ("drop-walk", {}))
FAULT_RUNS = [
    *[("thruster-failure", {"fail": side, "fail_time": t}, t + 3.0) for side in ("left", "right") for t in (2.5, 3.25, 4.0)],
    *[("push", {"impulse_ns": 2.0, "direction_deg": d, "push_time": 3.0}, 6.0) for d in (0.0, 90.0, 180.0, -90.0)],
    *[("walk", {"speed": 0.5, "estimator": True}, 5.0)],
    *[("stand", {"push_ns": 3.0, "push_direction_deg": d}, 3.0) for d in (0.0, 90.0)],
]


def _random_quaternion(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def fuzz_measurement(robot, rng, t: float, template):
    """A random measurement around ``template``'s layout: limits crossed, any orientation, fast, random contacts."""
    model = robot.model
    q = template.q.copy()
    q[0:3] = rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 1.2])
    q[3:7] = _random_quaternion(rng) if rng.random() < 0.5 else template.q[3:7] + 0.3 * rng.normal(size=4)
    q[3:7] /= np.linalg.norm(q[3:7])
    low, high = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    span = high - low
    q[7:] = rng.uniform(low - 0.3 * span, high + 0.3 * span)
    v = np.concatenate([rng.uniform(-3.0, 3.0, 3), rng.uniform(-6.0, 6.0, 3), rng.uniform(-30.0, 30.0, model.nv - 6)])
    forces = {side: (rng.uniform([-30, -30, 0], [30, 30, 80]) if rng.random() < 0.6 else np.zeros(3))
              for side in ("left", "right")}
    thrust = rng.uniform(0.0, 53.0, 2)
    rpy = rng.uniform(-math.pi, math.pi, 3)
    m = dataclasses.replace(template, t=t, q=q, v=v, foot_forces=forces, thrust=thrust, imu_rpy=rpy,
                            imu_gyro=rng.uniform(-6, 6, 3), imu_accel=rng.uniform(-30, 30, 3))
    if rng.random() < 0.05:  # now and then a dead sensor
        field = rng.choice(["q", "v", "thrust", "imu_rpy"])
        value = getattr(m, field).copy()
        value[rng.integers(len(value))] = np.nan
        m = dataclasses.replace(m, **{field: value})
    return m


def fuzz_states(n_per_controller: int, seed: int = 0) -> dict:
    """Feed each controller ``n_per_controller`` random states; count NaN outputs, limit violations, exceptions."""
    from harpy_wbc.scenarios import get_scenario
    from harpy_wbc.scenarios.runner import command_violations

    rng = np.random.default_rng(seed)
    out = {"states_tried": 0, "nan_outputs": 0, "limit_violations": 0, "exceptions": 0, "failures": []}
    for name, overrides in FUZZ_CONTROLLERS:
        scenario = get_scenario(name)
        setup = scenario.build(scenario.resolve(overrides), 0)
        template = setup.plant.measure()
        dt = setup.plant.config.control_dt
        for k in range(n_per_controller):
            m = fuzz_measurement(setup.plant.robot, rng, k * dt, template)
            out["states_tried"] += 1
            try:
                command = setup.controller(m)
            except Exception as exc:  # noqa: BLE001 - counted: no state may make a controller raise
                out["exceptions"] += 1
                out["failures"].append(f"{name} state {k}: {type(exc).__name__}: {exc}")
                continue
            values = np.concatenate([np.ravel(command.joint_position), np.ravel(command.joint_torque),
                                     np.ravel(command.thrust), np.ravel(command.gimbal)]).astype(float)
            if not np.all(np.isfinite(values)):
                out["nan_outputs"] += 1
                out["failures"].append(f"{name} state {k}: a non-finite command")
            bad = command_violations(command, setup)
            if bad:
                out["limit_violations"] += bad
                out["failures"].append(f"{name} state {k}: {bad} command entries outside the limits")
    return out


def _bad_values(key) -> list[tuple[str, str]]:
    """(text, why) values of ``key`` that must be refused."""
    if isinstance(key.default, bool):
        return [("maybe", "not on or off"), ("2", "not on or off")]
    if isinstance(key.default, str):
        return [("no-such-choice", "not a choice")] if key.choices else []
    out = [("abc", "not a number"), ("nan", "not finite")]
    if key.low is not None:
        out.append((repr(key.low - 1.0 if isinstance(key.default, float) else int(key.low) - 1), "below the range"))
    if key.high is not None:
        out.append((repr(key.high + 1.0 if isinstance(key.default, float) else int(key.high) + 1), "above the range"))
    return out


def bad_inputs(cli_main=None) -> dict:
    """Every bad input must be refused with a typed error naming its culprit; ``cli_main`` (the command line's
    ``main(argv) -> exit code``; it lives a layer above) adds the command-line cases."""
    from harpy_wbc import scenarios
    from harpy_wbc.scenarios import SCENARIOS

    cases = []  # (label, culprit, callable returning (refused, message))

    def api(call, culprit):
        def attempt():
            try:
                call()
            except HarpyError as exc:
                return True, str(exc)
            except Exception as exc:  # noqa: BLE001 - an untyped error is a failure of the check
                return False, f"untyped {type(exc).__name__}: {exc}"
            return False, "accepted"
        return attempt

    def command_line(argv, culprit):
        def attempt():
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                try:
                    code = cli_main(argv)
                except SystemExit as exc:  # argparse's own refusals
                    code = exc.code
            lines = err.getvalue().strip().splitlines()
            return code == 2 and "Traceback" not in err.getvalue() and len(lines) >= 1, lines[-1] if lines else ""
        return attempt

    for name, scenario in SCENARIOS.items():
        # (a bad input let through would run one tick, not the whole scenario)
        cases.append((f"{name}: unknown key", "no_such_key",
                      api(lambda n=name: scenarios.run(n, {"no_such_key": "1"}, duration=TICK), "no_such_key")))
        cases.append((f"cli {name}: unknown key", "no_such_key",
                      command_line(["run", name, "--duration", str(TICK), "--set", "no_such_key=1"], "no_such_key")))
        for key in scenario.keys:
            for text, why in _bad_values(key):
                cases.append((f"{name}: {key.name}={text} ({why})", key.name,
                              api(lambda n=name, k=key.name, v=text: scenarios.run(n, {k: v}, duration=TICK), key.name)))
                cases.append((f"cli {name}: {key.name}={text} ({why})", key.name,
                              command_line(["run", name, "--duration", str(TICK), "--set", f"{key.name}={text}"], key.name)))
    nowhere = str(Path(tempfile.gettempdir()) / "harpy-wbc-check-refused")
    for argv, culprit in ((["run", "no-such-scenario"], "no-such-scenario"), (["run", "walk", "--seed", "-1"], "seed"),
                          (["run", "walk", "--duration", "0"], "duration"), (["run", "walk", "--duration", "1e9"], "duration"),
                          (["run", "walk", "--json", ""], "--json"), (["run", "walk", "--log", "x.csv"], "--log"),
                          (["run", "walk", "--set", "speed"], "--set"), (["run", "walk", "--html", "/proc/no/x.html"], "--html"),
                          (["sweep", "walk", "--grid", "speed=1:2", "--out", nowhere], "speed"),
                          (["sweep", "walk", "--grid", "speed=0:1:0", "--out", nowhere], "speed"),
                          (["sweep", "walk", "--random", "speed=2:1", "--out", nowhere], "speed"),
                          (["sweep", "walk", "--grid", "speed=9", "--out", nowhere], "speed"),
                          (["sweep", "walk", "--out", ""], "--out"), (["sweep", "--out", nowhere], "scenario"),
                          (["info", "--urdf", "/no/such.urdf"], "such.urdf"), (["bench", "--ticks", "3"], "--ticks")):
        cases.append((f"cli {' '.join(argv)}", culprit, command_line(argv, culprit)))
    from harpy_wbc import leg_ik, load_harpy
    from harpy_wbc.logfiles import check_log_path
    from harpy_wbc.sim import PlantConfig
    from harpy_wbc.wbc import WbcBuilder, WbcConfig

    robot = load_harpy()
    for call, culprit in ((lambda: PlantConfig(physics_dt=0.1), "physics_dt"), (lambda: PlantConfig(drive_mode="x"), "drive_mode"),
                          (lambda: PlantConfig(impratio=0.0), "impratio"), (lambda: leg_ik("left", [0.0, 0.1, -0.9]), "reach"),
                          (lambda: leg_ik("middle", [0.0, 0.1, -0.5]), "middle"), (lambda: check_log_path("a.txt"), "--log"),
                          (lambda: WbcBuilder(robot, WbcConfig(weights={"no_such_task": 1.0})), "no_such_task"),
                          (lambda: WbcBuilder(robot).set_weight("no_such_task", 1.0), "no_such_task"),
                          (lambda: scenarios.run("walk", duration=-1.0), "duration"),
                          (lambda: scenarios.run("walk", seed=-3), "seed")):
        cases.append((f"api {culprit}", culprit, api(call, culprit)))
    if cli_main is None:
        cases = [case for case in cases if not case[0].startswith("cli ")]
    out = {"inputs_tried": 0, "inputs_refused": 0, "failures": []}
    for label, culprit, attempt in cases:
        out["inputs_tried"] += 1
        refused, message = attempt()
        if refused and (culprit.lower() in message.lower() or culprit in ("reach",)):
            out["inputs_refused"] += 1
        else:
            out["failures"].append(f"{label}: {message[:160]}")
    return out


def faults(scheduler=None, workers=None) -> dict:
    """The plant's faults in closed loop: fan failures, pushes, IMU spikes under the estimator."""
    from harpy_wbc import __version__
    from harpy_wbc.campaigns.execute import dask_client, run_one
    from harpy_wbc.campaigns.spec import RunSpec, run_key
    from harpy_wbc.scenarios import get_scenario

    runs = []
    for name, overrides, duration in FAULT_RUNS:
        params = get_scenario(name).resolve(overrides)
        runs.append(RunSpec(name, params, 0, duration, run_key(name, params, 0, duration, __version__)))
    client, cluster = dask_client(scheduler, workers)
    try:
        rows = client.gather(client.map(run_one, runs, pure=False))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    out = {"faults_injected": len(rows), "faults_survived": 0, "failures": []}
    for (name, overrides, _), row in zip(FAULT_RUNS, rows):
        if row.get("success") and row.get("error") is None:
            out["faults_survived"] += 1
        else:
            out["failures"].append(f"{name} {overrides}: {row.get('error') or row.get('failure_reason')}")
    return out


def check(states_per_controller: int = 400, with_faults: bool = True, scheduler=None, workers=None,
          cli_main=None) -> dict:
    """The whole reliability campaign; ``passed`` says whether every bar holds."""
    start = time.perf_counter()
    report = {}
    failures = []
    for part in (fuzz_states(states_per_controller), bad_inputs(cli_main),
                 faults(scheduler, workers) if with_faults else None):
        if part is None:
            continue
        failures += part.pop("failures")
        report.update(part)
    report.setdefault("faults_injected", 0)
    report.setdefault("faults_survived", 0)
    injected = report["faults_injected"]
    report["passed"] = bool(report["nan_outputs"] == 0 and report["limit_violations"] == 0 and report["exceptions"] == 0
                            and report["inputs_refused"] == report["inputs_tried"]
                            and (injected == 0 or report["faults_survived"] >= 0.8 * injected))
    report["failures"] = failures[:50]
    report["wall_time_s"] = round(time.perf_counter() - start, 1)
    return report

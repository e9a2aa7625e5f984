"""Scenarios: named closed-loop experiments (plant + controller + disturbances + success criterion).

``SCENARIOS`` maps each name to its :class:`~harpy_wbc.scenarios.base.Scenario`; :func:`run` runs one.
"""

from __future__ import annotations

from harpy_wbc.errors import ParameterError
from harpy_wbc.scenarios.base import Key, Scenario, ScenarioSetup
from harpy_wbc.scenarios.runner import RunResult, run_setup
from harpy_wbc.scenarios.locomotion import JUMP, LUNAR, PUSH, SLOPE, THRUSTER_FAILURE, WALK
from harpy_wbc.scenarios.stand import STAND
from harpy_wbc.scenarios.thesis import DROP_WALK, TROT_CAPTURE

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (DROP_WALK, TROT_CAPTURE, STAND, WALK, SLOPE, JUMP, PUSH,
                                                       LUNAR, THRUSTER_FAILURE)}


def get_scenario(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ParameterError(f"unknown scenario {name!r} (known: {', '.join(SCENARIOS)})") from None


def run(name: str, overrides: dict | None = None, duration: float | None = None, seed: int = 0,
        progress=None, observer=None, realtime: bool = False) -> RunResult:
    """Run scenario ``name`` with ``overrides`` (key -> value or string) for ``duration`` s (default: its own);
    ``realtime``: the plant in its own process in wall-clock time (:mod:`harpy_wbc.scenarios.realtime`; no
    ``progress`` or ``observer``)."""
    scenario = get_scenario(name)
    params = scenario.resolve(overrides)
    duration = scenario.duration if duration is None else float(duration)
    if not 0.0 < duration <= 600.0:
        raise ParameterError(f"duration must be in (0, 600] s, got {duration!r}")
    missed = scenario.check_run(params, duration, seed, overrides)
    setup = scenario.build(params, seed)
    if realtime:
        from harpy_wbc.scenarios.realtime import run_realtime

        result = run_realtime(setup, name, params, duration, seed)
    else:
        result = run_setup(setup, name, params, duration, seed, progress, observer)
    m = result.metrics
    m["events_not_reached"] = missed  # events at their default times after the run's end: they did not happen
    gate = getattr(setup.controller, "gate", None)
    m["rejected_samples"] = gate.rejected if gate is not None else None  # measurements the gate replaced
    m["failure_reason"] = failure_reason(m, scenario)
    m["provenance"] = provenance(setup)
    return result


def failure_reason(metrics: dict, scenario: Scenario) -> str | None:
    """Why a run failed, in one line (None when it succeeded)."""
    if metrics["success"]:
        return None
    if metrics["fell"]:
        return f"fell at {metrics['fall_time_s']} s"
    if metrics["limit_violations"]:
        return f"{metrics['limit_violations']} commands outside the robot's limits"
    return f"criteria not met after {metrics['sim_time_s']} s: {scenario.success_doc}"


def provenance(setup: ScenarioSetup) -> dict:
    """What made the run: the package's version, its git commit where known, the QP tick's backend, the plant."""
    import dataclasses
    import subprocess
    from pathlib import Path

    from harpy_wbc import __version__, native

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                                text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    controller = setup.controller
    qp = getattr(controller, "qp", None)
    if qp is None:
        backend = "none (no whole-body QP)"
    else:
        backend = "compiled"
    plant = dataclasses.asdict(setup.plant.config)
    return {"version": __version__, "commit": commit, "wbc_tick_backend": backend,
            "native_available": native.available(), "plant": plant}


__all__ = ["Key", "Scenario", "ScenarioSetup", "RunResult", "SCENARIOS", "get_scenario", "run"]

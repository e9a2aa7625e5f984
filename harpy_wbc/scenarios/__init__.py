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
        progress=None, observer=None) -> RunResult:
    """Run scenario ``name`` with ``overrides`` (key -> value or string) for ``duration`` s (default: its own)."""
    scenario = get_scenario(name)
    params = scenario.resolve(overrides)
    duration = scenario.duration if duration is None else float(duration)
    if not 0.0 < duration <= 600.0:
        raise ParameterError(f"duration must be in (0, 600] s, got {duration!r}")
    setup = scenario.build(params, seed)
    return run_setup(setup, name, params, duration, seed, progress, observer)


__all__ = ["Key", "Scenario", "ScenarioSetup", "RunResult", "SCENARIOS", "get_scenario", "run"]

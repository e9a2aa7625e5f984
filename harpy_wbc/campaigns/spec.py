"""What a campaign runs: a scenario, grids and random draws over its keys, seeds, a duration.

A campaign expands into runs (:class:`RunSpec`), each keyed by a hash of its scenario, its effective keys, its seed,
its duration and the package's version (:func:`run_key`), so a table of results knows what it holds already.

From the command line (``harpy-wbc sweep``): ``--grid KEY=START:STOP:N`` (N values, ends included) or
``--grid KEY=V1,V2,...``, ``--random KEY=LO:HI`` with ``--samples N``, ``--seeds K``, ``--set KEY=VALUE``. As a file
(``harpy-wbc sweep --spec FILE.toml``)::

    scenario = "push"
    seeds = 1
    duration_after = { key = "push_time", seconds = 4.0 }   # or: duration = 7.0
    [set]
    speed = 0.0
    [grid]
    direction_deg = [-135, -90, -45, 0, 45, 90, 135, 180]
    push_time = [3.0, 3.55, 4.1, 4.65]
    [[arms]]                                               # optional: the union of several grids
    set = { thrusters = true }
    grid = { impulse_ns = [1, 2, 3, 4, 6] }
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.scenarios import get_scenario


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: the scenario, every effective key, the seed, the duration (s; None: the scenario's)."""

    scenario: str
    params: dict
    seed: int
    duration: float | None
    key: str


def run_key(scenario: str, params: dict, seed: int, duration: float | None, version: str) -> str:
    """The run's identity in a results table: a hash of what decides its outcome."""
    text = json.dumps({"scenario": scenario, "params": params, "seed": seed, "duration": duration, "version": version},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def parse_axis(text: str, option: str = "--grid") -> tuple[str, list[str]]:
    """``KEY=START:STOP:N`` or ``KEY=V1,V2,...`` as (key, values as strings)."""
    if "=" not in text:
        raise ParameterError(f"{option} takes KEY=START:STOP:N or KEY=V1,V2,..., got {text!r}")
    key, values = (part.strip() for part in text.split("=", 1))
    parts = values.split(":")
    if len(parts) == 3:
        try:
            start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ParameterError(f"{option} {key}: START:STOP:N needs two numbers and a count, got {values!r}") from None
        if n < 1:
            raise ParameterError(f"{option} {key}: N must be at least 1, got {n}")
        return key, [repr(float(v)) for v in np.linspace(start, stop, n)]
    items = [v.strip() for v in values.split(",") if v.strip()]
    if not items:
        raise ParameterError(f"{option} {key}: no values in {values!r}")
    return key, items


def parse_range(text: str) -> tuple[str, float, float]:
    """``KEY=LO:HI`` as (key, lo, hi)."""
    if "=" not in text or text.count(":") != 1:
        raise ParameterError(f"--random takes KEY=LO:HI, got {text!r}")
    key, values = (part.strip() for part in text.split("=", 1))
    try:
        lo, hi = (float(v) for v in values.split(":"))
    except ValueError:
        raise ParameterError(f"--random {key}: LO:HI needs two numbers, got {values!r}") from None
    if not lo <= hi:
        raise ParameterError(f"--random {key}: LO must not exceed HI, got {lo} > {hi}")
    return key, lo, hi


def _strings(values) -> list[str]:
    out = []
    for v in values if isinstance(values, list) else [values]:
        out.append(("on" if v else "off") if isinstance(v, bool) else str(v))
    return out


@dataclass
class Campaign:
    """A campaign: the union over its arms of the product of each arm's grid, random draws and seeds."""

    scenario: str
    fixed: dict = field(default_factory=dict)  # key -> value string
    grid: dict = field(default_factory=dict)  # key -> list of value strings
    random: dict = field(default_factory=dict)  # key -> (lo, hi)
    samples: int = 1
    seeds: int = 1
    duration: float | None = None
    duration_after: tuple[str, float] | None = None  # (event key, s): the run lasts this long after the event
    arms: list[dict] = field(default_factory=list)  # each {"set": {...}, "grid": {...}}
    sample_seed: int = 0
    name: str = ""

    @classmethod
    def from_file(cls, path: str | Path) -> "Campaign":
        """Read a campaign written as TOML (the module doc shows one)."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ParameterError(f"--spec {path}: {exc}") from None
        known = {"scenario", "set", "grid", "random", "samples", "seeds", "duration", "duration_after", "arms",
                 "sample_seed", "name", "description"}
        unknown = set(data) - known
        if unknown:
            raise ParameterError(f"--spec {path}: unknown entries {', '.join(sorted(unknown))} (known: {', '.join(sorted(known))})")
        if "scenario" not in data:
            raise ParameterError(f"--spec {path}: no scenario")
        after = data.get("duration_after")
        campaign = cls(
            scenario=data["scenario"], fixed={k: _strings(v)[0] for k, v in data.get("set", {}).items()},
            grid={k: _strings(v) for k, v in data.get("grid", {}).items()},
            random={k: (float(v[0]), float(v[1])) for k, v in data.get("random", {}).items()},
            samples=int(data.get("samples", 1)), seeds=int(data.get("seeds", 1)), duration=data.get("duration"),
            duration_after=(after["key"], float(after["seconds"])) if after else None,
            arms=[{"set": {k: _strings(v)[0] for k, v in arm.get("set", {}).items()},
                   "grid": {k: _strings(v) for k, v in arm.get("grid", {}).items()}} for arm in data.get("arms", [])],
            sample_seed=int(data.get("sample_seed", 0)), name=data.get("name", path.stem))
        campaign.check()
        return campaign

    def check(self) -> None:
        """Refuse what cannot run, naming it, before any run: unknown keys, bad values, counts."""
        scenario = get_scenario(self.scenario)
        if self.samples < 1 or self.seeds < 1:
            raise ParameterError(f"samples and seeds must be at least 1, got {self.samples} and {self.seeds}")
        if self.duration is not None and not 0.0 < float(self.duration) <= 600.0:
            raise ParameterError(f"duration must be in (0, 600] s, got {self.duration}")
        for arm in self.arms or [{}]:
            keys = {**self.fixed, **arm.get("set", {})}
            for name, value in keys.items():
                scenario.key(name).parse(value)
            for name, values in {**self.grid, **arm.get("grid", {})}.items():
                for value in values:
                    scenario.key(name).parse(value)
        for name, (lo, hi) in self.random.items():
            key = scenario.key(name)
            if isinstance(key.default, (bool, str)):
                raise ParameterError(f"--random {name}: only a number key can be drawn at random")
            key.check(lo if isinstance(key.default, float) else int(lo))
            key.check(hi if isinstance(key.default, float) else int(hi))
        if self.duration_after is not None:
            scenario.key(self.duration_after[0])

    def runs(self, version: str) -> list[RunSpec]:
        """Every run, in a fixed order (the random draws are seeded by ``sample_seed``)."""
        self.check()
        scenario = get_scenario(self.scenario)
        rng = np.random.default_rng(self.sample_seed)
        draws = [{name: float(rng.uniform(lo, hi)) for name, (lo, hi) in self.random.items()} for _ in range(self.samples)]
        out, seen = [], set()
        for arm in self.arms or [{}]:
            grid = {**self.grid, **arm.get("grid", {})}
            names = list(grid)
            for combo in itertools.product(*(grid[n] for n in names)):
                for draw in draws:
                    overrides: dict[str, Any] = {**self.fixed, **arm.get("set", {}), **dict(zip(names, combo))}
                    params = scenario.resolve(overrides)
                    for name, value in draw.items():
                        default = scenario.key(name).default
                        params[name] = scenario.key(name).check(int(round(value)) if isinstance(default, int) else value)
                    duration = self.duration
                    if self.duration_after is not None:
                        duration = float(params[self.duration_after[0]]) + self.duration_after[1]
                    for seed in range(self.seeds):
                        key = run_key(self.scenario, params, seed, duration, version)
                        if key not in seen:
                            seen.add(key)
                            out.append(RunSpec(self.scenario, params, seed, duration, key))
        return out

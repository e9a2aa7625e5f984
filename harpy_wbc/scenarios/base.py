"""What a scenario is: its documented keys, and the set-up it builds (plant, controller, criteria).

A scenario's keys are typed, with a default and an allowed range or set of choices; ``--set KEY=VALUE``
on the command line is parsed by :meth:`Key.parse`, and an unknown key, an unparsable value or a value
out of range raises :class:`~harpy_wbc.errors.ParameterError` naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.sim.plant import HarpyPlant
from harpy_wbc.types import Command, Measurement

_TRUE = {"1", "true", "on", "yes"}
_FALSE = {"0", "false", "off", "no"}


@dataclass(frozen=True)
class Key:
    """One ``--set`` key of a scenario.

    Attributes:
        name: the key.
        default: its value when not set (its type sets the key's type: float, int, bool or str).
        help: one line, with the unit.
        low, high: inclusive range of a number.
        choices: allowed values of a string.
        event: the key is the time of an event in the run (s): a run that ends before it is refused.
    """

    name: str
    default: Any
    help: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    event: bool = False

    def describe(self) -> str:
        if self.choices:
            allowed = "|".join(self.choices)
        elif isinstance(self.default, bool):
            allowed = "on|off"
        else:
            allowed = f"{self.low} .. {self.high}"
        default = ("on" if self.default else "off") if isinstance(self.default, bool) else self.default
        return f"{self.name}={default}  ({allowed})  {self.help}"

    def check(self, value: Any) -> Any:
        """Check a value of the key's type against its range or choices."""
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(f"{self.name} must be on or off, got {value!r}")
            return value
        if isinstance(self.default, str):
            if self.choices and value not in self.choices:
                raise ParameterError(f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"{self.name} must be a finite number, got {value!r}")
        if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
            raise ParameterError(f"{self.name}={value} is out of range [{self.low}, {self.high}]")
        return int(value) if isinstance(self.default, int) else float(value)

    def parse(self, text: str) -> Any:
        """Parse a command-line string into the key's type and check it."""
        if isinstance(self.default, bool):
            low = text.strip().lower()
            if low in _TRUE:
                return True
            if low in _FALSE:
                return False
            raise ParameterError(f"{self.name} must be on or off, got {text!r}")
        if isinstance(self.default, str):
            return self.check(text)
        try:
            value = int(text) if isinstance(self.default, int) else float(text)
        except ValueError:
            kind = "an integer" if isinstance(self.default, int) else "a number"
            raise ParameterError(f"{self.name} must be {kind}, got {text!r}") from None
        return self.check(value)


@dataclass
class ScenarioSetup:
    """Everything a run needs, built by a scenario from its parameters.

    Attributes:
        plant: the simulated robot and world, reset to its initial state.
        controller: maps a Measurement to a Command (with ``.log`` dict of its internals, optional).
        success: judges the run from its log and metrics (the simulator's own state).
        nominal_height: standing base height above the ground (m), for the fall test.
        travel_direction: unit vector (x, y) of the intended travel, for distance and speed.
        walk_start: time (s) the robot is meant to start moving.
        extra_metrics: scenario-specific metrics from the log.
        monitor: called with the plant after every tick (to record what the log does not, a box contact say).
    """

    plant: HarpyPlant
    controller: Callable[[Measurement], Command]
    success: Callable[[Any, dict], bool]
    nominal_height: float
    travel_direction: tuple[float, float] = (1.0, 0.0)
    walk_start: float = 0.0
    extra_metrics: Callable[[Any], dict] | None = None
    monitor: Callable[[HarpyPlant], None] | None = None


@dataclass
class Scenario:
    """A named closed-loop experiment: documented keys and a builder of its set-up."""

    name: str
    summary: str
    keys: tuple[Key, ...]
    build: Callable[[dict, int], ScenarioSetup]
    duration: float
    success_doc: str
    script: str = ""
    notes: list[str] = field(default_factory=list)

    def key(self, name: str) -> Key:
        for key in self.keys:
            if key.name == name:
                return key
        known = ", ".join(k.name for k in self.keys)
        raise ParameterError(f"scenario {self.name!r} has no key {name!r} (its keys: {known})")

    def resolve(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        """Every effective parameter: the defaults with ``overrides`` (strings are parsed) applied."""
        params = {k.name: k.default for k in self.keys}
        for name, value in (overrides or {}).items():
            key = self.key(name)
            params[name] = key.parse(value) if isinstance(value, str) else key.check(value)
        return params

    def check_run(self, params: dict[str, Any], duration: float, seed: int, overrides: dict | None = None) -> list[str]:
        """Refuse a run that cannot show what it is set to: a negative seed, or an event set (in ``overrides``) at or
        after its end. Returns the events left at their defaults that the run ends before (they do not happen)."""
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
        missed = []
        for key in self.keys:
            if key.event and params[key.name] >= duration:
                if key.name in (overrides or {}):
                    raise ParameterError(f"{key.name}={params[key.name]} s is at or after the run's end ({duration} s): "
                                         "the event would never happen; lengthen --duration or move it")
                missed.append(key.name)
        return missed


NAN_KEY = Key("nan_at_s", 0.0, "one measurement at this time is all NaN, a sensor glitch (s; 0: none)", 0.0, 60.0,
              event=True)


# the robot as it is: each a plant setting unknown to the controller (harpy_wbc.sim.plant.PlantConfig); 0 is ideal
PLANT_KEYS = (
    Key("drive_friction_nm", 0.0, "Coulomb friction in each leg drive (N m; the thesis's drive back-drives at 1.3)", 0.0, 8.5),
    Key("fan_lag_s", 0.0, "the fans' spin-up time constant in the plant (s; 0: the parameter file's 0.1 s, which the "
        "controller assumes)", 0.0, 1.0),
    Key("latency_ms", 0.0, "sensing to actuation (ms, whole control periods)", 0.0, 100.0),
    Key("imu_tilt_bias_deg", 0.0, "a constant bias on the IMU's roll and pitch (deg)", -20.0, 20.0),
    Key("gyro_bias_rad_s", 0.0, "a constant bias on each gyro axis (rad/s)", -1.0, 1.0),
    Key("accel_bias_mps2", 0.0, "a constant bias on each accelerometer axis (m/s^2)", -5.0, 5.0),
    Key("imu_stale_ms", 0.0, "from 1 s on, every 2 s the IMU holds its last value this long (ms)", 0.0, 1000.0),
    Key("payload_kg", 0.0, "a mass on the base, unknown to the controller (kg)", 0.0, 4.0),
    Key("mu", 0.0, "the ground's friction coefficient (0: the parameter file's 0.7, which the controller assumes)", 0.0, 3.0),
)
# the keys whose 0 means the parameter file's value (PlantConfig's None), with their PlantConfig field
_FILE_VALUE_AT_ZERO = {"fan_lag_s": "thruster_time_constant", "mu": "mu"}
FRICTION_COMP_KEY = Key("friction_comp_nm", 0.0, "the controller's belief of the drives' Coulomb friction, fed forward "
                        "(N m; 0: none)", 0.0, 4.0)


def plant_settings(params: dict) -> dict:
    """The :class:`~harpy_wbc.sim.plant.PlantConfig` settings of the :data:`PLANT_KEYS` in ``params``."""
    out = {}
    for key in PLANT_KEYS:
        if key.name not in params:
            continue
        value = float(params[key.name])
        if key.name not in _FILE_VALUE_AT_ZERO:
            out[key.name] = value
        elif value > 0:
            out[_FILE_VALUE_AT_ZERO[key.name]] = value
    return out


def nan_time(params: dict) -> float | None:
    """The plant's ``nan_at_s`` from the scenario key (0: none)."""
    value = params.get("nan_at_s", 0.0)
    return float(value) if value and value > 0 else None


def push_keys(push_ns: float, push_time: float, direction_deg: float) -> tuple[Key, ...]:
    """The keys of a push on the base, with the scenario's defaults."""
    return (
        Key("push_ns", push_ns, "impulse on the base (N s)", 0.0, 10.0),
        Key("push_time", push_time, "time of the push (s)", 0.0, 60.0, event=True),
        Key("push_direction_deg", direction_deg, "direction of the push in the ground plane (deg, 0 forward, 90 left)",
            -180.0, 180.0),
    )


def apply_push(plant: HarpyPlant, params: dict) -> None:
    """Schedule the push the ``push_*`` keys describe (nothing for a zero impulse)."""
    if params["push_ns"] > 0:
        angle = math.radians(params["push_direction_deg"])
        plant.add_impulse(params["push_time"], params["push_ns"] * np.array([math.cos(angle), math.sin(angle), 0.0]))

"""The robot's parameter file (``robots/harpy_urdf/harpy_params.toml``), loaded and checked.

Every entry of the file is ``{value, unit, source}``. :func:`load_parameters` returns a
:class:`HarpyParameters` whose sections are read as attributes (``params.mass.torso`` in kg,
``params.geometry.femur_length`` in m) and whose :meth:`HarpyParameters.source` tells where a number
comes from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from harpy_wbc.errors import ParameterError

import tomllib

ROBOT_DIR = Path(__file__).resolve().parents[2] / "robots" / "harpy_urdf"
DEFAULT_PARAMETER_FILE = ROBOT_DIR / "harpy_params.toml"
DEFAULT_URDF = ROBOT_DIR / "harpy.urdf"

# (section, key) -> (length of the value or 0 for a scalar, must be positive)
_REQUIRED: dict[tuple[str, str], tuple[int, bool]] = {
    **{("mass", k): (0, True) for k in ("torso", "hip", "femur", "tibia", "tarsus", "foot", "thruster")},
    **{
        ("geometry", k): (0, True)
        for k in (
            "hip_frontal_offset_y", "hip_lateral_offset", "femur_length", "tibia_length",
            "tarsus_length", "link_radius", "foot_radius", "duct_diameter", "duct_length",
            "mount_thickness",
        )
    },
    ("geometry", "torso_size"): (3, True),
    ("geometry", "torso_center"): (3, False),
    ("geometry", "thruster_position"): (3, False),
    **{
        ("drive", k): (0, True)
        for k in (
            "gear_ratio", "peak_torque", "max_velocity", "backdrive_torque",
            "encoder_counts_per_rev", "rotor_inertia", "joint_damping",
        )
    },
    ("joint_limits", "hip_frontal_left"): (2, False),
    ("joint_limits", "hip_sagittal"): (2, False),
    ("joint_limits", "knee"): (2, False),
    **{("ankle_spring", k): (0, True) for k in ("stiffness", "damping", "preload", "stroke")},
    **{
        ("thruster", k): (0, True)
        for k in ("max_thrust", "time_constant", "gimbal_range", "gimbal_rate", "exhaust_velocity",
                  "esc_current_limit", "esc_voltage", "figure_of_merit", "air_density")
    },
    ("thruster", "min_thrust"): (0, False),
    ("contact", "friction"): (0, True),
    ("stance", "leg_length"): (0, True),
    ("saturation", "midplane_clearance"): (0, True),
    ("control", "rate"): (0, True),
    ("control", "capture_deadband"): (0, True),
}


class Section:
    """One section of the parameter file; entries read as attributes (SI units)."""

    def __init__(self, name: str, values: Mapping[str, Any]):
        self._name = name
        self._values = MappingProxyType(dict(values))

    def __getattr__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            raise AttributeError(f"parameter section [{self._name}] has no entry {key!r}") from None

    def keys(self):
        return self._values.keys()

    def __repr__(self) -> str:
        return f"Section({self._name!r}, {dict(self._values)!r})"


@dataclass(frozen=True)
class HarpyParameters:
    """All physical numbers of Harpy, in SI units, with their sources."""

    path: Path
    sections: Mapping[str, Section]
    sources: Mapping[str, str]
    units: Mapping[str, str]

    def __getattr__(self, name: str) -> Section:
        sections = object.__getattribute__(self, "sections")
        try:
            return sections[name]
        except KeyError:
            raise AttributeError(f"the parameter file has no section [{name}]") from None

    def source(self, dotted: str) -> str:
        """Where the number ``section.key`` comes from (for example ``"mass.torso"``)."""
        try:
            return self.sources[dotted]
        except KeyError:
            raise ParameterError(f"no parameter named {dotted!r} in {self.path}") from None

    @property
    def leg_mass(self) -> float:
        """Mass of one leg, hip link to foot, in kg."""
        m = self.mass
        return m.hip + m.femur + m.tibia + m.tarsus + m.foot

    @property
    def total_mass(self) -> float:
        """Total mass of the robot, in kg."""
        return self.mass.torso + 2.0 * self.leg_mass + 2.0 * self.mass.thruster


def _check_value(where: str, value: Any, length: int, positive: bool) -> Any:
    items = value if length else [value]
    if length and (not isinstance(value, list) or len(value) != length):
        raise ParameterError(f"{where}: expected a list of {length} numbers, got {value!r}")
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise ParameterError(f"{where}: expected a finite number, got {item!r}")
        if positive and item <= 0:
            raise ParameterError(f"{where}: must be > 0, got {item!r}")
    if length == 2 and not value[0] < value[1]:
        raise ParameterError(f"{where}: a range [lower, upper] needs lower < upper, got {value!r}")
    return tuple(float(v) for v in value) if length else float(value)


def load_parameters(path: str | Path | None = None) -> HarpyParameters:
    """Read and check the parameter file.

    Args:
        path: the TOML file; defaults to ``robots/harpy_urdf/harpy_params.toml``.

    Raises:
        ParameterError: the file is missing or unreadable, an entry is missing, has no source,
            is not a number, or is out of range.
    """
    path = Path(path) if path is not None else DEFAULT_PARAMETER_FILE
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"parameter file not found: {path}") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"parameter file {path} could not be read: {exc}") from None

    sections: dict[str, dict[str, Any]] = {}
    sources: dict[str, str] = {}
    units: dict[str, str] = {}
    for section_name, entries in raw.items():
        if not isinstance(entries, dict):
            raise ParameterError(f"{path}: [{section_name}] must be a table of entries")
        for key, entry in entries.items():
            where = f"{path.name}: {section_name}.{key}"
            if not isinstance(entry, dict) or set(entry) != {"value", "unit", "source"}:
                raise ParameterError(f"{where}: each entry must be {{value, unit, source}}, got {entry!r}")
            if not str(entry["source"]).strip():
                raise ParameterError(f"{where}: the source is empty (write 'assumed' if none)")
            length, positive = _REQUIRED.get((section_name, key), (len(entry["value"]) if isinstance(entry["value"], list) else 0, False))
            sections.setdefault(section_name, {})[key] = _check_value(where, entry["value"], length, positive)
            sources[f"{section_name}.{key}"] = str(entry["source"])
            units[f"{section_name}.{key}"] = str(entry["unit"])
    for section_name, key in _REQUIRED:
        if key not in sections.get(section_name, {}):
            raise ParameterError(f"{path}: missing parameter {section_name}.{key}")
    params = HarpyParameters(
        path=path,
        sections=MappingProxyType({k: Section(k, v) for k, v in sections.items()}),
        sources=MappingProxyType(sources),
        units=MappingProxyType(units),
    )
    t = params.thruster
    if not t.min_thrust < t.max_thrust:
        raise ParameterError(f"{path.name}: thruster.min_thrust {t.min_thrust} must be below max_thrust {t.max_thrust}")
    return params

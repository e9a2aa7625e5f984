"""The record of a run, one row per control tick, from the simulator (and the controller's internals)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SimLog:
    """Arrays over control ticks (SI units; world frame unless said).

    Fields: ``t`` (s); ``q``, ``v`` (Pinocchio layout); ``com`` (m); ``foot_pos`` (n x 2 x 3, m);
    ``foot_force`` (n x 2 x 3, N, on each foot); ``other_contact`` (a non-foot body on the ground);
    ``thrust`` and ``thrust_cmd`` (n x 2, N); ``joint_cmd`` and ``joint_q`` (n x 6, rad);
    ``joint_torque`` (n x 6, N m, what the drives applied); ``joint_vel`` (n x 6, rad/s);
    ``imu_rpy`` (n x 3, rad, raw); ``pitch_f``, ``roll_f`` (rad, filtered); ``capture`` (n x 2, m);
    ``tick_us`` (controller time per tick, microseconds); with a base-state estimator, ``estimate_t``, ``estimate_q``,
    ``estimate_v``: the base the controller used, estimated at the time of the row before (its measurement's).
    """

    rows: dict = field(default_factory=dict)

    def append(self, **values) -> None:
        for key, value in values.items():
            self.rows.setdefault(key, []).append(np.array(value, dtype=float, copy=True))

    def __getattr__(self, key: str) -> np.ndarray:
        rows = object.__getattribute__(self, "rows")
        if key not in rows:
            raise AttributeError(f"the log has no column {key!r}")
        value = rows[key]
        if isinstance(value, list):
            value = np.array(value)
            rows[key] = value
        return value

    def has(self, key: str) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows.get("t", []))

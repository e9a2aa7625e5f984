"""The record of a run, one row per control tick, from the simulator (and the controller's internals)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# What a controller reports each tick (its ``log`` dict), by name and shape; the run logs every one of them,
# NaN where a controller has no such thing (the thesis baseline plans no ground forces, say).
CONTROLLER_COLUMNS: dict[str, tuple[int, ...]] = {
    "com_ref": (3,),          # the CoM reference the QP tracks, after the governor (m, world)
    "com_plan": (3,),         # the planner's CoM reference before the governor (m, world)
    "planned_force": (2, 3),  # the QP's ground reaction force at each foot (N, world; left, right)
    "thrust_qp": (2,),        # the QP's thrust allocation per fan (N; left, right)
    "thrust_plan": (2,),      # the MPC's planned thrust for now (N)
    "foothold": (2,),         # where the swing foot lands next (m, world x, y)
    "capture_point": (2,),    # the MPC's extended capture point (m, world x, y)
    "qp_ok": (),              # 1 when the QP solved, 0 when the tick fell back
    "mpc_solve_us": (),       # the MPC solve's time on the ticks that solved it (microseconds)
}


_MISSING = {key: np.full(shape, np.nan) for key, shape in CONTROLLER_COLUMNS.items()}  # (read only: append copies)


def controller_row(internals: dict) -> dict[str, np.ndarray]:
    """The :data:`CONTROLLER_COLUMNS` of one tick from a controller's ``log`` dict, NaN where it has none."""
    row = {}
    for key, shape in CONTROLLER_COLUMNS.items():
        value = internals.get(key)
        row[key] = _MISSING[key] if value is None else np.asarray(value, dtype=float).reshape(shape)
    return row


@dataclass
class SimLog:
    """Arrays over control ticks (SI units; world frame unless said).

    Fields: ``t`` (s); ``q``, ``v`` (Pinocchio layout); ``com`` (m); ``foot_pos`` (n x 2 x 3, m);
    ``foot_force`` (n x 2 x 3, N, on each foot); ``other_contact`` (a non-foot body on the ground);
    ``thrust`` and ``thrust_cmd`` (n x 2, N); ``joint_cmd`` and ``joint_q`` (n x 6, rad);
    ``joint_torque`` (n x 6, N m, what the drives applied); ``joint_vel`` (n x 6, rad/s);
    ``imu_rpy`` (n x 3, rad, raw); ``pitch_f``, ``roll_f`` (rad, filtered); ``capture`` (n x 2, m);
    ``tick_us`` (controller time per tick, microseconds); with a base-state estimator, ``estimate_t``, ``estimate_q``,
    ``estimate_v``: the base the controller used, estimated at the time of the row before (its measurement's);
    and the controller's references and plan, :data:`CONTROLLER_COLUMNS`.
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

    def columns(self) -> dict[str, np.ndarray]:
        """Every column as an array (one row per control tick)."""
        return {key: getattr(self, key) for key in self.rows}

    def __len__(self) -> int:
        return len(self.rows.get("t", []))

"""A run's log on disk, by extension: ``.npz`` (numpy), ``.parquet`` (a row per control tick, flat named
columns) and ``.rrd`` (a rerun recording: the robot, force and thrust arrows, the main signals on one timeline).

Column names are flat and say what they hold: ``com_ref_x`` (m), ``thrust_left`` (N),
``foot_force_right_z`` (N), ``joint_q_left_knee`` (rad), ``q_base_qw``. Every file carries the run's
metrics (version, commit, backend, plant settings included): in the npz as the JSON string ``metrics``,
in the Parquet file's schema metadata under ``harpy_wbc.metrics``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.model.robot import ACTUATED_JOINTS, HarpyModel
from harpy_wbc.world import SIDES

FORMATS = (".npz", ".parquet", ".rrd")
_XYZ = ("x", "y", "z")
_RPY = ("roll", "pitch", "yaw")
_COMPONENTS = {
    "com": _XYZ, "com_ref": _XYZ, "com_plan": _XYZ, "foothold": _XYZ[:2], "capture_point": _XYZ[:2],
    "capture": _XYZ[:2], "imu_rpy": _RPY, "imu_true_rpy": _RPY,
    "thrust": SIDES, "thrust_cmd": SIDES, "thrust_qp": SIDES, "thrust_plan": SIDES, "gimbal_cmd": SIDES,
    "joint_cmd": ACTUATED_JOINTS, "joint_q": ACTUATED_JOINTS, "joint_torque": ACTUATED_JOINTS,
    "joint_vel": ACTUATED_JOINTS,
}
_SIDE_XYZ = ("foot_pos", "foot_force", "planned_force")


def check_log_path(path: str | Path) -> Path:
    """The log's path, refused (:class:`ParameterError`) unless its extension is one of :data:`FORMATS`."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ParameterError(f"--log takes a file ending in {', '.join(FORMATS)}, got {str(path)!r}")
    return path


def _configuration_names(robot: HarpyModel, tangent: bool) -> list[str]:
    model = robot.model
    names = [""] * (model.nv if tangent else model.nq)
    for j in range(1, model.njoints):
        start, size = (model.idx_vs[j], model.nvs[j]) if tangent else (model.idx_qs[j], model.nqs[j])
        if model.names[j] == "root_joint":
            parts = ("vx", "vy", "vz", "wx", "wy", "wz") if tangent else ("x", "y", "z", "qx", "qy", "qz", "qw")
            names[start:start + size] = [f"base_{p}" for p in parts]
        elif size == 1:
            names[start] = model.names[j]
    return names


def flat_columns(log, robot: HarpyModel) -> dict[str, np.ndarray]:
    """Every log column as 1-D arrays (one entry per control tick), under flat names."""
    q_names, v_names = _configuration_names(robot, False), _configuration_names(robot, True)
    out = {}
    for key, value in log.columns().items():
        value = np.asarray(value, dtype=float)
        if value.ndim == 1:
            out[key] = value
            continue
        if key in _SIDE_XYZ:
            parts = [f"{side}_{axis}" for side in SIDES for axis in _XYZ]
        elif key in ("q", "estimate_q"):
            parts = q_names
        elif key in ("v", "estimate_v"):
            parts = v_names
        else:
            parts = _COMPONENTS.get(key, [str(i) for i in range(int(np.prod(value.shape[1:])))])
        flat = value.reshape(len(value), -1)
        for i, part in enumerate(parts):
            out[f"{key}_{part}"] = flat[:, i]
    return out


def write_log(result, path: str | Path) -> Path:
    """Write ``result``'s log (a :class:`~harpy_wbc.scenarios.runner.RunResult`) to ``path`` by its extension."""
    path = check_log_path(path)
    robot = result.setup.plant.robot
    if path.suffix == ".npz":
        with open(path, "wb") as fh:
            np.savez_compressed(fh, metrics=json.dumps(result.metrics), **result.log.columns())
    elif path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table(flat_columns(result.log, robot))
        table = table.replace_schema_metadata({"harpy_wbc.metrics": json.dumps(result.metrics)})
        pq.write_table(table, path)
    else:
        _write_rerun(result, path)
    return path


def _leg_chains(robot: HarpyModel) -> dict[str, list[int]]:
    model = robot.model
    return {side: [j for j in range(1, model.njoints) if model.names[j].startswith(side)] for side in SIDES}


def _write_rerun(result, path: Path, fps: float = 50.0) -> None:
    """A rerun recording: the robot's legs as lines, the CoM, foot forces (5 mm/N) and thrust (10 mm/N) as arrows at
    ``fps`` frames per simulated second, and the main signals at every tick."""
    import pinocchio as pin
    import rerun as rr

    log, robot = result.log, result.setup.plant.robot
    rec = rr.RecordingStream("harpy_wbc", recording_id=f"{result.metrics['scenario']}-{result.metrics['seed']}")
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    chains = _leg_chains(robot)
    radius = robot.params.geometry.foot_radius
    next_t = -math.inf
    for i, t in enumerate(log.t):
        if t < next_t:
            continue
        next_t = t + 1.0 / fps
        rec.set_time("sim_time", duration=float(t))
        q = log.q[i]
        pin.forwardKinematics(robot.model, robot.data, q)
        pin.updateFramePlacements(robot.model, robot.data)
        base = robot.data.oMi[1].translation
        legs = [[base] + [robot.data.oMi[j].translation for j in chains[side]]
                + [robot.data.oMf[robot.frame_ids[f"{side}_foot"]].translation] for side in SIDES]
        rec.log("world/robot/legs", rr.LineStrips3D(legs, colors=[(50, 115, 215), (215, 75, 50)], radii=0.006))
        rec.log("world/robot/com", rr.Points3D([log.com[i]], radii=0.02, colors=[(20, 20, 20)]))
        feet = [robot.data.oMf[robot.frame_ids[f"{side}_foot"]].translation - [0.0, 0.0, radius] for side in SIDES]
        rec.log("world/forces/ground", rr.Arrows3D(origins=feet, vectors=0.005 * log.foot_force[i],
                                                   colors=[(25, 190, 50)]))
        fans = [robot.data.oMf[robot.frame_ids[f"{side}_thruster"]] for side in SIDES]
        rec.log("world/forces/thrust", rr.Arrows3D(origins=[f.translation for f in fans],
                                                   vectors=[0.01 * log.thrust[i, k] * f.rotation[:, 2]
                                                            for k, f in enumerate(fans)], colors=[(255, 140, 0)]))
        if log.has("foothold") and np.all(np.isfinite(log.foothold[i])):
            rec.log("world/plan/foothold", rr.Points3D([[*log.foothold[i], 0.0]], radii=0.015, colors=[(240, 215, 25)]))
        if log.has("capture_point") and np.all(np.isfinite(log.capture_point[i])):
            rec.log("world/plan/capture_point", rr.Points3D([[*log.capture_point[i], 0.0]], radii=0.015,
                                                            colors=[(140, 50, 190)]))
    times = rr.TimeColumn("sim_time", duration=np.asarray(log.t, dtype=float))
    flat = flat_columns(log, robot)
    signals = {"com/x": "com_x", "com/ref_x": "com_ref_x", "com/z": "com_z", "com/ref_z": "com_ref_z",
               "thrust/left": "thrust_left", "thrust/right": "thrust_right", "thrust/cmd_left": "thrust_cmd_left",
               "thrust/cmd_right": "thrust_cmd_right", "attitude/roll": "imu_true_rpy_roll",
               "attitude/pitch": "imu_true_rpy_pitch", "solver/qp_ok": "qp_ok", "solver/tick_us": "tick_us",
               "solver/mpc_solve_us": "mpc_solve_us"}
    for entity, column in signals.items():
        if column in flat:
            rec.send_columns(f"signals/{entity}", indexes=[times], columns=rr.Scalars.columns(scalars=flat[column]))
    rec.flush()
    rec.disconnect()

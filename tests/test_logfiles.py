"""A run's log on disk: one row per control tick, the controller's references beside the plant's state."""

import json

import numpy as np
import pytest

from harpy_wbc import scenarios
from harpy_wbc.errors import ParameterError
from harpy_wbc.logfiles import check_log_path, write_log


@pytest.fixture(scope="module")
def walk():
    return scenarios.run("walk", duration=1.0)


def test_the_log_carries_the_controllers_references_and_plan(walk):
    log = walk.log
    n = len(log)
    assert n == 500  # 1 s at the 2 ms control period
    for key in ("com_ref", "com_plan", "planned_force", "thrust_qp", "thrust_plan", "foothold", "capture_point",
                "qp_ok", "mpc_solve_us"):
        assert len(getattr(log, key)) == n, key
    assert np.all(log.qp_ok == 1.0)
    # the QP's planned ground forces hold the robot up: their vertical sum is about the weight less the thrust
    weight = walk.setup.plant.robot.mass * 9.81
    support = log.planned_force[:, :, 2].sum(axis=1) + log.thrust_qp.sum(axis=1)
    assert abs(np.median(support) - weight) < 0.15 * weight
    # the CoM reference is tracked: within 3 cm of the CoM throughout
    assert np.max(np.linalg.norm(log.com_ref[:, :2] - log.com[:, :2], axis=1)) < 0.03
    solves = log.mpc_solve_us[np.isfinite(log.mpc_solve_us)]
    assert 10 < len(solves) < n and walk.metrics["mpc_solve_us"]["median"] > 0


def test_parquet_has_a_row_per_tick_and_named_columns(walk, tmp_path):
    import pyarrow.parquet as pq

    table = pq.read_table(write_log(walk, tmp_path / "walk.parquet"))
    assert table.num_rows == len(walk.log)
    for column in ("t", "com_ref_x", "com_ref_z", "thrust_left", "thrust_right", "foot_force_right_z",
                   "joint_q_left_knee", "q_base_qw", "qp_ok"):
        assert column in table.column_names, column
    np.testing.assert_array_equal(table["thrust_right"].to_numpy(), walk.log.thrust[:, 1])
    metrics = json.loads(table.schema.metadata[b"harpy_wbc.metrics"])
    assert metrics["scenario"] == "walk" and metrics["provenance"]["version"]


def test_npz_round_trips(walk, tmp_path):
    data = np.load(write_log(walk, tmp_path / "walk.npz"))
    np.testing.assert_array_equal(data["com_ref"], walk.log.com_ref)
    assert json.loads(str(data["metrics"]))["seed"] == 0


def test_rerun_recording_holds_the_robot_and_the_signals(walk, tmp_path):
    from rerun.chunk import RrdReader

    summary = str(RrdReader(write_log(walk, tmp_path / "walk.rrd")).store().summary())
    assert f"/signals/thrust/left rows={len(walk.log)}" in summary
    assert f"/signals/com/ref_x rows={len(walk.log)}" in summary
    for entity in ("/world/robot/legs", "/world/forces/ground", "/world/forces/thrust", "/world/plan/foothold"):
        assert entity in summary, entity


def test_an_unknown_extension_is_refused():
    with pytest.raises(ParameterError, match="parquet"):
        check_log_path("run.csv")

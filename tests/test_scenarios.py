"""Scenarios in closed loop, shortened, judged from the simulator's own state and contact forces."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from harpy_wbc import ParameterError, scenarios
from harpy_wbc.scenarios.runner import command_violations, run_setup
from harpy_wbc.types import Command

COMMON_KEYS = {
    "scenario", "params", "seed", "sim_time_s", "wall_time_s", "realtime_factor", "fell", "success", "distance_m",
    "mean_speed_mps", "max_roll_deg", "max_pitch_deg", "thrust_mean_n", "thrust_max_n", "thrust_energy_j",
    "cost_of_transport", "max_friction_ratio", "max_foot_slip_m", "max_lateral_drift_m", "limit_violations", "qp_failures",
    "mpc_failures", "controller_tick_us", "mpc_solve_us",
}


@pytest.fixture(scope="module")
def drop_walk():
    return scenarios.run("drop-walk", duration=2.5)


def test_drop_walk_walks_without_falling(drop_walk):
    m, log = drop_walk.metrics, drop_walk.log
    assert COMMON_KEYS <= set(m)
    assert m["success"] and not m["fell"]
    assert m["limit_violations"] == 0
    assert m["distance_m"] > 0.15  # walked forward, measured from the simulated base
    base_height = log.q[:, 2]
    assert base_height[-1] > 0.4  # still standing
    assert np.all(log.thrust >= 0) and np.all(log.thrust <= 53.0)
    # both feet took turns carrying the robot, by MuJoCo's contact forces
    normal = log.foot_force[log.t > 1.0, :, 2]
    assert (normal[:, 0] > 5).any() and (normal[:, 1] > 5).any()
    assert ((normal[:, 0] < 1) & (normal[:, 1] > 5)).any()  # single support on the right


def test_trot_capture_is_the_thesis_rig_without_fans_by_default():
    result = scenarios.run("trot-capture", {"push_ns": 1.5, "push_time": 1.5}, duration=3.5)
    assert result.metrics["recovered"] and np.all(result.log.thrust_cmd == 0.0) and np.all(result.log.thrust == 0.0)


def test_trot_capture_moves_the_footholds_after_a_push():
    result = scenarios.run("trot-capture", {"push_ns": 1.5, "push_time": 1.5, "thrust_cap_n": 53.0}, duration=3.5)
    m, log = result.metrics, result.log
    assert m["recovered"] and m["success"] and m["limit_violations"] == 0
    after = log.t > 1.5
    assert np.abs(log.capture[after, 1]).max() > 0.03  # the capture point asked for a lateral step
    # and the feet did land further to the left after the push (world frame, from the simulator)
    left_y = log.foot_pos[:, 0, 1] - log.q[:, 1]
    before = (log.t > 0.5) & (log.t < 1.5)
    assert left_y[after].max() > left_y[before].max() + 0.02


def test_success_is_judged_from_the_simulator():
    """The thesis's IMU law does not recover a 3 N s push: the run says so, from the simulated state."""
    result = scenarios.run("trot-capture", {"capture_source": "imu", "push_ns": 3.0, "push_time": 1.0,
                                            "push_direction_deg": -90.0}, duration=3.0)
    m = result.metrics
    assert not m["success"] and not m["recovered"]
    assert m["end_speed_mps"] >= 0.3 or m["fell"] or m["end_max_roll_deg"] >= 10.0


def test_gantry_off_falls_and_the_fall_is_detected():
    result = scenarios.run("drop-walk", {"gantry": False}, duration=3.0)
    m = result.metrics
    assert m["fell"] and not m["success"]
    assert m["fall_time_s"] is not None and m["sim_time_s"] < 3.0 + 1e-9


class _BadController:
    """Asks for a joint beyond its range, negative thrust and NaN."""

    def __init__(self, q):
        self.q = q

    def __call__(self, m):
        q = self.q.copy()
        q[2] = 10.0
        q[4] = np.nan
        return Command(joint_position=q, thrust=np.array([-5.0, np.nan]))


def test_out_of_limit_and_nan_commands_are_counted_and_never_sent():
    scenario = scenarios.get_scenario("drop-walk")
    params = scenario.resolve({})
    setup = scenario.build(params, 0)
    q0 = setup.plant.actuated_positions()
    setup.controller = _BadController(q0)
    assert command_violations(setup.controller(None), setup) == 4
    result = run_setup(setup, "drop-walk", params, 0.1, 0)
    assert result.metrics["limit_violations"] == 4 * 50
    assert np.all(np.isfinite(result.log.joint_cmd)) and np.all(np.isfinite(result.log.thrust))


def test_torque_commands_out_of_limit_or_nan_are_counted():
    scenario = scenarios.get_scenario("walk")
    setup = scenario.build(scenario.resolve({}), 0)
    command = Command(joint_position=np.zeros(6), joint_torque=np.array([0.0, 9.0, -9.0, np.nan, 1.0, 8.5]),
                      thrust=np.array([53.0, 60.0]), gimbal=np.array([np.inf, -0.5]))
    assert command_violations(command, setup) == 3 + 1 + 1  # 9, -9 and NaN N m; 60 N; an infinite gimbal


def test_a_gimbal_turned_faster_than_its_servo_is_counted():
    """A gimbal asked to move more than ``gimbal_rate`` x the control period from the previous command is a limit
    violation (the plant's servo would not follow it); within it, none."""
    scenario = scenarios.get_scenario("walk")
    setup = scenario.build(scenario.resolve({}), 0)
    step = setup.plant.robot.params.thruster.gimbal_rate * setup.plant.config.control_dt
    previous = Command(joint_position=np.zeros(6), gimbal=np.array([0.1, -0.2]))
    for change, count in ((0.99, 0), (1.01, 1), (-1.5, 1)):
        command = Command(joint_position=np.zeros(6), gimbal=previous.gimbal + np.array([change * step, 0.0]))
        assert command_violations(command, setup, previous) == count
    both = Command(joint_position=np.zeros(6), gimbal=np.array([0.1 + 2 * step, -0.2 - 2 * step]))
    assert command_violations(both, setup, previous) == 2 and command_violations(both, setup) == 0


def test_bad_scenario_inputs_are_named():
    with pytest.raises(ParameterError, match="unknown scenario 'fly'"):
        scenarios.run("fly")
    with pytest.raises(ParameterError, match="has no key 'speed'"):
        scenarios.run("drop-walk", {"speed": "1"})
    with pytest.raises(ParameterError, match=r"push_ns=-1.0 is out of range"):
        scenarios.run("trot-capture", {"push_ns": "-1"})
    with pytest.raises(ParameterError, match="duration"):
        scenarios.run("drop-walk", duration=0.0)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "harpy_wbc.cli", *args], capture_output=True, text=True, timeout=300)


def test_cli_run_prints_metrics_json_last(tmp_path):
    out = _cli("run", "trot-capture", "--duration", "0.6", "--set", "push_ns=0", "--json", "-",
               "--plots", str(tmp_path / "plots"), "--html", str(tmp_path / "replay.html"))
    assert out.returncode == 0, out.stderr
    metrics = json.loads(out.stdout.strip().splitlines()[-1])
    assert COMMON_KEYS <= set(metrics) and metrics["scenario"] == "trot-capture"
    assert metrics["params"]["push_ns"] == 0.0
    assert {p.name for p in (tmp_path / "plots").glob("*.png")} == {
        "joint_angles_left.png", "joint_angles_right.png", "joint_torques.png", "body_height_thrust.png",
        "ground_reaction_forces.png", "pitch_roll.png", "top_view.png", "solve_times.png", "capture_offsets.png"}
    html = (tmp_path / "replay.html").read_text()
    assert "<html" in html.lower() and len(html) > 100_000  # meshcat's viewer and the animation, offline


@pytest.mark.parametrize("args, message", [
    (("run", "fly"), "unknown scenario"),
    (("run", "drop-walk", "--set", "speed=1"), "has no key 'speed'"),
    (("run", "drop-walk", "--set", "step_length=long"), "must be a number"),
    (("run", "drop-walk", "--set", "step_length=1"), "out of range"),
    (("run", "drop-walk", "--set", "gantry"), "KEY=VALUE"),
])
def test_cli_run_errors_exit_2_without_traceback(args, message):
    out = _cli(*args)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr


def test_cli_list():
    out = _cli("list", "-v")
    assert out.returncode == 0
    assert "drop-walk" in out.stdout and "trot-capture" in out.stdout and "push_ns=0.5" in out.stdout


def test_every_scenario_names_a_script_that_exists():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    for name, scenario in scenarios.SCENARIOS.items():
        assert scenario.script, name
        assert (root / scenario.script).is_file(), f"{name}: {scenario.script} is missing"


def _foot_log(robot, poses, foot_force_left=20.0):
    """A log of the robot moved rigidly through base placements ``poses``, the left foot loaded."""
    from types import SimpleNamespace

    import pinocchio as pin

    data = robot.model.createData()
    qs, feet = [], []
    for pose in poses:
        q = robot.q_neutral.copy()
        q[:7] = pin.SE3ToXYZQUAT(pose)
        pin.framesForwardKinematics(robot.model, data, q)
        qs.append(q)
        feet.append([data.oMf[robot.frame_ids[f"{s}_foot"]].translation.copy() for s in ("left", "right")])
    force = np.zeros((len(poses), 2, 3))
    force[:, 0, 2] = foot_force_left
    return SimpleNamespace(q=np.array(qs), foot_pos=np.array(feet), foot_force=force)


def test_a_rolling_foot_is_not_sliding_but_a_dragged_one_is():
    """Closed forms: the whole robot turned about the left sphere's bottom point rolls it (its centre moves
    r phi, its contact point stays); the whole robot translated drags it (both move the same)."""
    import pinocchio as pin

    from harpy_wbc.metrics import foot_sliding, foot_slip
    from harpy_wbc.model.robot import load_harpy

    robot = load_harpy()
    r = robot.params.geometry.foot_radius
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_neutral)
    bottom = data.oMf[robot.frame_ids["left_foot"]].translation - np.array([0.0, 0.0, r])
    base = pin.XYZQUATToSE3(robot.q_neutral[:7])
    about = pin.SE3(np.eye(3), bottom)
    phis = np.linspace(0.0, 0.2, 41)
    rolled = [about * pin.SE3(pin.exp3(np.array([0.0, phi, 0.0])), np.zeros(3)) * about.inverse() * base for phi in phis]
    log = _foot_log(robot, rolled)
    assert foot_slip(log) == pytest.approx(r * 0.2, rel=0.02)  # the centre rolls r phi
    assert foot_sliding(log, robot) < 1e-4
    dragged = [pin.SE3(np.eye(3), np.array([0.01 * k / 40, 0.0, 0.0])) * base for k in range(41)]
    log = _foot_log(robot, dragged)
    assert foot_sliding(log, robot) == pytest.approx(0.01, abs=1e-9)
    assert foot_slip(log) == pytest.approx(0.01, abs=1e-9)


def test_lateral_drift_is_the_bases_largest_offset_across_the_travel_from_the_walks_start():
    """Closed form: a base that goes 1 m along the heading while swaying sin(2 pi x) * 0.1 m to its left and right
    (and whose position before the walk starts is ignored) drifts 0.1 m, whichever way the heading points."""
    from types import SimpleNamespace

    from harpy_wbc.metrics import lateral_drift

    s = np.linspace(0.0, 1.0, 201)
    for heading in (0.0, math.radians(90.0), math.radians(-30.0)):
        along, across = np.array([math.cos(heading), math.sin(heading)]), np.array([-math.sin(heading), math.cos(heading)])
        path = np.outer(s, along) + np.outer(0.1 * np.sin(2 * np.pi * s), across) + np.array([2.0, -1.0])
        before = path[0] + np.array([0.5, 0.5])  # where it stood before the walk: not counted
        q = np.zeros((202, 7))
        q[0, :2], q[1:, :2] = before, path
        assert lateral_drift(SimpleNamespace(q=q), along, start=1) == pytest.approx(0.1, rel=1e-3)


def test_a_replay_floor_covers_the_whole_path():
    """A run that travels far (here a short stand whose logged base is moved 25 m along x) is drawn on a floor that
    reaches past both ends of its path (it used to be a fixed 20 m, shorter than a 20 s walk at 1 m/s)."""
    from harpy_wbc.viz.replay import replay_scene

    result = scenarios.run("stand", duration=0.2)
    q = result.log.q
    q[:, 0] += np.linspace(0.0, 25.0, len(q))
    (x_low, y_low), (x_high, y_high) = replay_scene(result, fps=5.0).ground_bounds
    assert x_low <= q[:, 0].min() - 1.0 and x_high >= q[:, 0].max() + 1.0
    assert y_low <= q[:, 1].min() - 1.0 and y_high >= q[:, 1].max() + 1.0

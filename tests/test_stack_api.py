"""The public stack's contracts: tasks and weights by name, a task added in Python, drive modes, the examples."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harpy_wbc.errors import DriveModeError, ParameterError, UnknownNameError
from harpy_wbc.model.robot import ACTUATED_JOINTS, load_harpy
from harpy_wbc.scenarios.base import ScenarioSetup
from harpy_wbc.scenarios.runner import run_setup
from harpy_wbc.sim import HarpyPlant, ImuNoise, PlantConfig
from harpy_wbc.types import Command
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc import References, RobotState, StandingReference, WbcBuilder, WbcConfig
from harpy_wbc.wbc.solve import WbcSolver

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def robot():
    return load_harpy()


def _standing_problem(robot, builder):
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    return state, builder.build(state, References(com=state.com.copy(), posture=robot.q_neutral.copy()))


def test_an_unknown_weight_or_task_name_is_refused_by_name(robot):
    with pytest.raises(UnknownNameError, match="'cmo'"):
        WbcConfig(weights={"cmo": 1.0})
    config = WbcConfig(weights={"com": 50.0})  # a partial dict: the defaults for the rest
    assert config.weights["com"] == 50.0 and config.weights["contact"] > 0
    with pytest.raises(UnknownNameError, match="'torsoo'"):
        config.weights["torsoo"] = 1.0
    with pytest.raises(ParameterError, match="'com'"):
        config.weights["com"] = float("nan")
    builder = WbcBuilder(robot, config)
    with pytest.raises(UnknownNameError, match="'foot_yaw'"):
        builder.set_weight("foot_yaw", 1.0)
    with pytest.raises(UnknownNameError, match="'foot_yaw'"):
        builder.remove_task("foot_yaw")


def test_a_weight_changed_at_run_time_reaches_the_next_build(robot):
    builder = WbcBuilder(robot, WbcConfig())
    _, first = _standing_problem(robot, builder)
    H_before = first.H.copy()
    builder.set_weight("com", 0.0)
    builder.config.weights["posture"] = 30.0
    _, changed = _standing_problem(robot, builder)
    _, fresh = _standing_problem(robot, WbcBuilder(robot, WbcConfig(weights={"com": 0.0, "posture": 30.0})))
    assert not np.allclose(changed.H, H_before)
    np.testing.assert_allclose(changed.H, fresh.H, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(changed.g, fresh.g, rtol=1e-12, atol=1e-12)
    assert changed.tasks["com"][1] == 0.0 and changed.tasks["posture"][1] == 30.0


class _KneeAcceleration:
    """Ask one joint for a given acceleration (rad/s^2): one row over the joint accelerations."""

    def __init__(self, robot, joint, target, weight):
        self.name, self.weight, self.target = "knee_acceleration", weight, target
        self.column = robot.v_index[joint]

    def rows(self, state, refs, layout):
        A = np.zeros((1, layout.nv))
        A[0, self.column] = 1.0
        return A, np.array([self.target])


def test_a_python_task_moves_the_solution_to_its_target(robot):
    builder = WbcBuilder(robot, WbcConfig())
    solver = WbcSolver("daqp", max_thrust=robot.params.thruster.max_thrust, gimbal_range=builder.gimbal)
    knee = robot.v_index["left_knee"]
    _, problem = _standing_problem(robot, builder)
    free = solver.solve(problem)
    task = _KneeAcceleration(robot, "left_knee", target=free.x[knee] + 20.0, weight=1e5)
    builder.add_task(task)
    _, problem = _standing_problem(robot, builder)
    held = solver.solve(problem)
    assert free.ok and held.ok and "knee_acceleration" in problem.tasks
    # the KKT point of the weighted cost: the heavy row is met to within what the other tasks pull back
    assert abs(held.x[knee] - task.target) < 0.05 * 20.0
    builder.set_weight("knee_acceleration", 0.0)
    _, problem = _standing_problem(robot, builder)
    np.testing.assert_allclose(solver.solve(problem).x[knee], free.x[knee], atol=1e-6)
    assert builder.remove_task("knee_acceleration") is task
    with pytest.raises(ParameterError, match="already has a task named 'com'"):
        builder.add_task(type("T", (), {"name": "com", "weight": 1.0, "rows": lambda *a: None})())


def test_a_task_with_rows_of_the_wrong_shape_is_refused_by_name(robot):
    builder = WbcBuilder(robot, WbcConfig())
    bad = type("Bad", (), {"name": "bad", "weight": 1.0, "rows": lambda self, s, r, layout: (np.zeros((2, 3)), np.zeros(2))})()
    builder.add_task(bad)
    with pytest.raises(ParameterError, match="task 'bad'"):
        _standing_problem(robot, builder)


def test_a_position_plant_refuses_a_torque_controller_before_it_runs(robot):
    plant = HarpyPlant(PlantConfig(drive_mode="position", imu_noise=ImuNoise.perfect()), robot)
    m = plant.reset()
    com = RobotState(robot).update(m.q, m.v).com.copy()
    controller = WbcController(robot, StandingReference(com=com, posture=robot.q_neutral.copy()), WbcConfig())
    setup = ScenarioSetup(plant, controller, lambda log, metrics: True, float(robot.q_neutral[2]))
    with pytest.raises(DriveModeError, match="drive_mode='torque'"):
        run_setup(setup, "t", {}, duration=0.1, seed=0)
    with pytest.raises(DriveModeError):
        plant.step(Command(joint_torque=np.zeros(len(ACTUATED_JOINTS)), mode="torque"))
    torque_plant = HarpyPlant(PlantConfig(drive_mode="torque", control_dt=0.004), robot)
    torque_plant.reset()
    with pytest.raises(ParameterError, match="0.004"):
        run_setup(ScenarioSetup(torque_plant, controller, lambda log, metrics: True, 0.5), "t", {}, duration=0.1, seed=0)


def _example(name):
    done = subprocess.run([sys.executable, str(ROOT / "examples" / name)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_stand_from_parts_example_stands():
    assert len((ROOT / "examples" / "stand_from_parts.py").read_text().splitlines()) <= 40
    out = _example("stand_from_parts.py")
    assert out["success"] and not out["fell"] and out["limit_violations"] == 0 and out["qp_failures"] == 0


def test_the_custom_task_example_turns_the_foot_toward_its_target():
    out = _example("custom_task.py")
    assert not out["fell"] and out["error_start"] > 0.09
    assert out["error_end"] < 0.8 * out["error_start"]


def test_a_contacts_friction_changed_at_run_time_bounds_the_next_solution(robot):
    """Ground tilted 20 deg under both feet (the contact frames'): holding the weight takes a tangential force of
    tan 20 deg = 0.36 of the normal one, inside mu 0.7's pyramid (0.45 per axis), outside mu 0.3's (0.19), where the
    pyramid binds."""
    import math

    import pinocchio as pin

    from harpy_wbc.wbc.problem import inscribed_friction

    builder = WbcBuilder(robot, WbcConfig(use_thrusters=False))
    margin = builder.config.friction_margin
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    tilt = pin.exp3(np.array([0.0, math.radians(20.0), 0.0]))
    refs = References(com=state.com.copy(), posture=robot.q_neutral, contact_rotation={"left": tilt, "right": tilt})
    ratios = {}
    for mu in (0.7, 0.3):
        for contact in builder.contacts.values():
            contact.set_friction(mu)
        sol = WbcSolver().solve(builder.build(state, refs))
        assert sol.ok, sol.diagnosis
        local = sol.forces @ tilt  # each foot's force in its contact frame (rows: feet)
        ratios[mu] = float(np.max(np.abs(local[:, :2]) / local[:, 2:3]))
        assert ratios[mu] <= inscribed_friction(mu, margin) + 1e-6
    assert ratios[0.7] == pytest.approx(math.tan(math.radians(20.0)), abs=0.05)
    assert ratios[0.3] == pytest.approx(inscribed_friction(0.3, margin), rel=1e-3)
    with pytest.raises(ParameterError, match="friction"):
        builder.contacts["left"].set_friction(float("nan"))


def test_a_contact_switched_off_carries_nothing_and_ramps_back_in(robot):
    builder = WbcBuilder(robot, WbcConfig(use_thrusters=False))
    left = builder.contacts["left"]
    left.ramp_time = 4 * builder.config.dt
    left.deactivate()
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    refs = References(com=state.com.copy(), posture=robot.q_neutral)
    sol = WbcSolver().solve(builder.build(state, refs))
    assert sol.ok and np.allclose(sol.forces[0], 0.0) and sol.forces[1, 2] > 5.0  # the right foot alone pushes
    left.activate()
    caps = []
    for _ in range(6):
        p = builder.build(state, refs)
        caps.append(p.u[p.in_rows["friction_left"]][4])  # the normal force's upper bound: weight x max_normal_force
    top = builder.config.max_normal_force
    np.testing.assert_allclose(caps[1:5], np.array([0.25, 0.5, 0.75, 1.0]) * top)
    assert caps[0] > 1e19 and caps[5] == top  # the first build after switching on: weight 0, the foot still out


def test_a_thrusters_lag_and_flag_are_read_each_build(robot):
    import math

    builder = WbcBuilder(robot, WbcConfig())
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    refs = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=np.array([[0.0, 10.0], [0.0, 10.0]]))
    builder.thrusters[1].time_constant = 0.2  # the right fan believed slower
    p = builder.build(state, refs)
    lower = p.l[p.in_rows["thrust_right"]][-1]  # along its previous direction it keeps at least beta |T_prev|
    assert lower == pytest.approx(math.exp(-builder.config.dt / 0.2) * 10.0, rel=1e-12)
    assert p.l[p.in_rows["thrust_left"]][-1] == pytest.approx(math.exp(-builder.config.dt / 0.1) * 10.0, rel=1e-12)
    builder.thrusters[0].enabled = False
    sol = WbcSolver().solve(builder.build(state, refs))
    assert sol.ok and np.allclose(sol.thrust[0], 0.0)


def test_a_normal_force_margin_moves_the_pyramids_apex(robot):
    """On 20 deg ground (tangential 0.36 of the normal force to hold the weight) with mu 0.7 (0.45 per axis): the
    pyramid does not bind without a margin; with 5 N it binds, at mu_eff (f_n - 5 N)."""
    import math

    import pinocchio as pin

    from harpy_wbc.wbc.problem import inscribed_friction

    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    tilt = pin.exp3(np.array([0.0, math.radians(20.0), 0.0]))
    refs = References(com=state.com.copy(), posture=robot.q_neutral, contact_rotation={"left": tilt, "right": tilt})
    tangential = {}
    for margin in (0.0, 5.0):
        builder = WbcBuilder(robot, WbcConfig(use_thrusters=False, friction_normal_margin=margin))
        sol = WbcSolver().solve(builder.build(state, refs))
        assert sol.ok, sol.diagnosis
        local = sol.forces @ tilt  # rows: feet, in their contact frames
        mu = inscribed_friction(robot.params.contact.friction, builder.config.friction_margin)
        tangential[margin] = np.max(np.abs(local[:, :2]), axis=1)
        assert np.all(tangential[margin] <= mu * (local[:, 2] - margin) + 1e-6)
        if margin > 0:
            np.testing.assert_allclose(tangential[margin], mu * (local[:, 2] - margin), rtol=1e-3)
    assert np.all(tangential[5.0] < tangential[0.0])
    with pytest.raises(ParameterError, match="friction_normal_margin"):
        WbcConfig(friction_normal_margin=-1.0)

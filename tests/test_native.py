"""The C++ tick (harpy_wbc.native) against the Python reference: the same state, the same QP, the same command."""

import os

import numpy as np
import pinocchio as pin
import pytest

from harpy_wbc import native
from harpy_wbc.errors import ParameterError
from harpy_wbc.model.robot import load_harpy
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc.controller import StandingReference
from harpy_wbc.wbc.problem import References, WbcBuilder, WbcConfig
from harpy_wbc.wbc.state import RobotState

RNG = np.random.default_rng(11)


@pytest.fixture(scope="module")
def built():
    """The compiled module: installed by ``pip install`` (a missing one fails here, unless HARPY_WBC_NATIVE=0)."""
    if os.environ.get("HARPY_WBC_NATIVE", "1") == "0":
        pytest.skip("the C++ tick is switched off (HARPY_WBC_NATIVE=0)")
    return native.load(required=True)


def _random(robot, spring=(0.004, 0.0)):
    q = robot.q_neutral.copy()
    q[7:] += RNG.uniform(-0.08, 0.08, size=q.size - 7)
    q[[robot.q_index["left_ankle_spring"], robot.q_index["right_ankle_spring"]]] = spring
    q[:3] += RNG.normal(scale=0.05, size=3)
    q[3:7] = pin.Quaternion(pin.exp3(RNG.normal(scale=0.2, size=3))).coeffs()
    return q, RNG.normal(scale=0.5, size=robot.model.nv)


def _random_refs(robot, state, variant):
    yaw = RNG.uniform(-0.5, 0.5)
    tilt = pin.exp3(np.array([0.1, -0.15, 0.0]))
    refs = References(
        com=state.com + RNG.normal(scale=0.02, size=3), com_velocity=RNG.normal(scale=0.2, size=3),
        com_acceleration=RNG.normal(scale=0.5, size=3), base_rotation=pin.exp3(np.array([0.0, 0.0, yaw])),
        base_angular_velocity=RNG.normal(scale=0.3, size=3), posture=robot.q_neutral,
        contact={"left": 1.0, "right": 0.4} if variant % 3 else {"left": 1.0},
        thrust_prev=np.array([[1.0, 8.0], [-0.5, 12.0]]) if variant % 2 else np.zeros((2, 2)))
    if variant % 3 == 0:
        refs.swing = {"right": (state.foot["right_foot"]["position"] + [0.02, 0.0, 0.03], np.ones(3) * 0.1, np.zeros(3))}
    if variant % 4 == 1:
        refs.contact_rotation = {"left": tilt, "right": tilt}
        refs.thrust_ref = np.array([[0.5, 6.0], [0.0, 9.0]])
        refs.max_thrust_fraction = 0.3
        refs.thrust_effort = 0.02
    if variant % 5 == 2:
        refs.posture = None
    refs.hold_gimbals = variant % 4 == 3
    if variant % 2:  # one foot toward a load above the preload, the other (if down) toward one below it
        refs.spring_load = {"left": 30.0, "right": 5.0} if variant % 3 else {"left": 40.0}
    if variant % 4 == 2:
        refs.force_regularization = 0.1
    return refs


def test_the_cpp_state_matches_pinocchio_in_python(built):
    robot = load_harpy()
    py_state, cpp_state = RobotState(robot, native=False), RobotState(robot, native=True)
    for _ in range(5):
        q, v = _random(robot)
        a, b = py_state.update(q, v), cpp_state.update(q, v)
        for name in ("M", "h", "J_com", "A_g", "com", "com_velocity", "com_drift", "momentum", "momentum_drift",
                     "base_rotation", "base_position"):
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), atol=1e-10, err_msg=name)
        for frame in a.foot:
            for key in ("position", "J", "drift", "Jc", "contact_drift"):
                np.testing.assert_allclose(b.foot[frame][key], a.foot[frame][key], atol=1e-10, err_msg=f"{frame} {key}")
        for frame in a.thruster:
            for key in ("J", "R", "position"):
                np.testing.assert_allclose(b.thruster[frame][key], a.thruster[frame][key], atol=1e-10, err_msg=key)


@pytest.mark.parametrize("variant", range(8))
def test_the_cpp_builder_writes_the_python_builders_qp(built, variant):
    """Same state, same references: every matrix, bound and task row agrees (contacts ramped, a swing foot,
    tilted contact frames, a thrust plan, a failed fan, springs on and off their stops, spring loads asked for, this
    tick's own weight on the feet's forces)."""
    robot = load_harpy()
    config = WbcConfig(min_collective_thrust=5.0 if variant % 2 else 0.0, gimbal_hold_slew=5.0 if variant == 7 else 0.0,
                       torso_yaw_share=0.1 if variant % 3 == 2 else 1.0)
    config.weights = dict(config.weights, spring_damping=1.0 if variant % 3 == 1 else 0.0,
                          thrust_net_horizontal=0.5 if variant % 2 else 0.0)
    py_builder, cpp_builder = WbcBuilder(robot, config, native=False), WbcBuilder(robot, config)
    for fan in (py_builder, cpp_builder):
        fan.fan_enabled[1] = variant != 5
    q, v = _random(robot, spring=(0.004, 0.0) if variant % 2 else (0.0, 0.003))
    py_state, cpp_state = RobotState(robot, native=False).update(q, v), RobotState(robot, native=True).update(q, v)
    refs = _random_refs(robot, py_state, variant)
    a = py_builder.build(py_state, refs)
    a = {k: np.array(getattr(a, k)) for k in ("H", "g", "G", "glo", "gup", "lb", "ub")} | {
        "K": a.task_rows[0].copy(), "k": a.task_rows[1].copy(), "t0": a.torque_map[1].copy(), "tasks": a.tasks,
        "mags": a.thrust_lag[1].copy()}
    b = cpp_builder.build(cpp_state, refs)
    for key in ("H", "g", "G", "glo", "gup", "lb", "ub"):
        np.testing.assert_allclose(getattr(b, key), a[key], atol=1e-9, rtol=1e-12, err_msg=key)
    np.testing.assert_allclose(b.task_rows[0], a["K"], atol=1e-9, err_msg="K")
    np.testing.assert_allclose(b.task_rows[1], a["k"], atol=1e-9, err_msg="k")
    np.testing.assert_allclose(b.torque_map[1], a["t0"], atol=1e-9)
    np.testing.assert_allclose(b.thrust_lag[1], a["mags"], atol=1e-12)
    assert b.tasks == a["tasks"]


def test_the_cpp_and_python_controllers_send_the_same_command(built):
    """A pushed stand's measurements through both paths give the same torques and thrust (to solver accuracy)."""
    from harpy_wbc.bench import record_states

    robot = load_harpy()
    com = RobotState(robot, native=False).update(robot.q_neutral, np.zeros(robot.model.nv)).com.copy()
    ref = StandingReference(com=com, posture=robot.q_neutral.copy())
    py, cpp = WbcController(robot, ref), WbcController(robot, ref)
    py.state, py.builder = RobotState(robot, native=False), WbcBuilder(robot, py.config, native=False)
    assert cpp.state.native is not None and py.state.native is None
    for m in record_states(200)[::10]:
        a, b = py(m), cpp(m)
        np.testing.assert_allclose(b.joint_torque, a.joint_torque, atol=1e-5)
        np.testing.assert_allclose(b.thrust, a.thrust, atol=1e-5)


def test_a_model_changed_in_python_is_not_run_in_cpp(built):
    robot = load_harpy()
    robot.model.inertias[1].mass += 0.5  # the torso, heavier than its URDF says
    with pytest.warns(UserWarning, match="changed"):
        assert RobotState(robot).native is None
    with pytest.raises(ParameterError, match="changed"):
        RobotState(robot, native=True)


def test_the_cpp_solve_matches_daqp_from_python_and_diagnoses_an_infeasible_qp(built):
    from harpy_wbc.wbc.solve import WbcSolver

    robot = load_harpy()
    q, v = _random(robot)
    state = RobotState(robot, native=True).update(q, v)
    builder = WbcBuilder(robot)
    refs = References(com=state.com + [0.01, 0.0, 0.0], posture=robot.q_neutral,
                      thrust_prev=np.array([[0.0, 3.0], [0.5, 4.0]]))
    problem = builder.build(state, refs)
    assert problem.native is not None
    cpp = WbcSolver("daqp").solve(problem)
    problem.native = None  # the same buffers, solved through daqp's Python module
    python = WbcSolver("daqp").solve(problem)
    assert cpp.ok and python.ok
    for key in ("x", "torque", "thrust_command", "gimbal"):
        np.testing.assert_allclose(getattr(cpp, key), getattr(python, key), atol=1e-7, err_msg=key)
    # a normal force that must exceed what the torque limits allow: infeasible, and said so
    builder.config.min_normal_force = 1e4
    builder._native_builder = None  # the config is read at the first build: read it again
    bad = builder.build(state, refs)
    sol = WbcSolver("daqp").solve(bad)
    assert not sol.ok and "infeasible" in sol.diagnosis and np.all(np.isfinite(sol.torque))

"""The compiled tick (harpy_wbc.native) against independent checks: Pinocchio's Python bindings for the state, the
rigid-body dynamics and the limits for the QP's rows, a second solver for its minimum."""

import math

import numpy as np
import pinocchio as pin
import pytest

from harpy_wbc import native
from harpy_wbc.errors import ParameterError
from harpy_wbc.model.robot import ACTUATED_JOINTS, SPRING_JOINTS, load_harpy
from harpy_wbc.wbc.problem import References, WbcBuilder, WbcConfig, inscribed_friction
from harpy_wbc.wbc.solve import WbcSolver
from harpy_wbc.wbc.state import RobotState

RNG = np.random.default_rng(11)


@pytest.fixture(scope="module")
def built():
    """The compiled module: installed by ``pip install`` (a missing one fails here)."""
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


def test_the_compiled_state_matches_pinocchio_in_python(built):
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


def _dynamics_residual(robot, q, v, sol):
    """M dv + h - (S^T tau + Jc^T f + J_t^T R t + tau_passive + E lambda), every term from Pinocchio's Python
    bindings and the parameter file: the solution's rigid-body dynamics, independent of the compiled rows."""
    model, data = robot.model, robot.model.createData()
    lhs = pin.rnea(model, data, q, v, sol.dv)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    offset = np.array([0.0, 0.0, -robot.params.geometry.foot_radius])
    rhs = np.zeros(model.nv)
    for i, side in enumerate(("left", "right")):
        jac = pin.getFrameJacobian(model, data, robot.frame_ids[f"{side}_foot"], lwa)
        rhs += (jac[:3] + np.cross(jac[3:].T, offset).T).T @ sol.forces[i]  # the force at the sphere's bottom
        fid = robot.frame_ids[f"{side}_thruster"]
        force = data.oMf[fid].rotation @ np.array([sol.thrust[i, 0], 0.0, sol.thrust[i, 1]])
        rhs += pin.getFrameJacobian(model, data, fid, lwa)[:3].T @ force
    act = [robot.v_index[n] for n in ACTUATED_JOINTS]
    rhs[act] += sol.torque - robot.params.drive.joint_damping * v[act]
    spring = robot.params.ankle_spring
    for k, name in enumerate(SPRING_JOINTS):
        vi, qi = robot.v_index[name], robot.q_index[name]
        rhs[vi] += -(spring.preload + spring.stiffness * q[qi]) - spring.damping * v[vi] + sol.stop_forces[k]
    return lhs - rhs


@pytest.mark.parametrize("variant", range(8))
def test_every_row_of_the_compiled_build_holds_in_its_solution(built, variant):
    """Ramped contacts, a swing foot, tilted contact frames, a thrust plan, a failed fan, springs on and off their
    stops, spring loads asked for, this tick's own weight on the feet's forces: the solution obeys the rigid-body
    dynamics (Pinocchio's RNEA), its contacts' friction pyramids and ramps, the torque, thrust and gimbal limits,
    and a failed fan is held at zero; a second solver (proxsuite) finds the same minimum."""
    robot = load_harpy()
    config = WbcConfig(min_collective_thrust=5.0 if variant % 2 else 0.0, gimbal_hold_slew=5.0 if variant == 7 else 0.0,
                       torso_yaw_share=0.1 if variant % 3 == 2 else 1.0)
    config.weights = dict(config.weights, spring_damping=1.0 if variant % 3 == 1 else 0.0,
                          thrust_net_horizontal=0.5 if variant % 2 else 0.0)
    builder = WbcBuilder(robot, config)
    builder.thrusters[1].enabled = variant != 5
    q, v = _random(robot, spring=(0.004, 0.0) if variant % 2 else (0.0, 0.003))
    v *= 0.3
    state = RobotState(robot, native=True).update(q, v)
    refs = _random_refs(robot, state, variant)
    problem = builder.build(state, refs)
    sol = WbcSolver("daqp").solve(problem)
    assert sol.ok, sol.diagnosis
    np.testing.assert_allclose(_dynamics_residual(robot, q, v, sol), 0.0, atol=1e-6)
    mu = inscribed_friction(robot.params.contact.friction, config.friction_margin)
    for i, side in enumerate(("left", "right")):
        alpha = refs.contact.get(side, 0.0)
        if alpha == 0.0:
            np.testing.assert_allclose(sol.forces[i], 0.0, atol=1e-9)
            continue
        rotation = np.eye(3) if refs.contact_rotation is None else refs.contact_rotation[side]
        f = rotation.T @ sol.forces[i]  # in the contact frame
        assert alpha * config.min_normal_force - 1e-6 <= f[2] <= alpha * config.max_normal_force + 1e-6
        assert abs(f[0]) <= mu * f[2] + 1e-6 and abs(f[1]) <= mu * f[2] + 1e-6
    assert np.all(np.abs(sol.torque) <= builder.tau_max + 1e-6)
    gamma, t_max = robot.params.thruster.gimbal_range, robot.params.thruster.max_thrust
    assert np.all(sol.thrust[:, 1] >= -1e-9) and np.all(np.abs(sol.thrust[:, 0]) <= math.tan(gamma) * sol.thrust[:, 1] + 1e-6)
    assert np.all(np.linalg.norm(sol.thrust, axis=1) <= t_max + 1e-6)
    if variant == 5:
        np.testing.assert_allclose(sol.thrust[1], 0.0, atol=1e-9)
    assert np.all(sol.stop_forces >= -1e-9)
    other = WbcSolver("proxsuite").solve(problem)
    assert other.ok

    def cost(x):
        return 0.5 * x @ problem.H @ x + problem.g @ x

    assert abs(cost(sol.x) - cost(other.x)) <= 1e-4 * max(1.0, abs(cost(other.x)))


def test_a_model_changed_in_python_is_refused_by_the_qp(built):
    robot = load_harpy()
    robot.model.inertias[1].mass += 0.5  # the torso, heavier than its URDF says
    with pytest.warns(UserWarning, match="changed"):
        assert RobotState(robot).native is None
    with pytest.raises(ParameterError, match="changed"):
        RobotState(robot, native=True)
    with pytest.raises(ParameterError, match="changed"):
        WbcBuilder(robot)


def test_the_compiled_solve_matches_daqp_from_python_and_diagnoses_an_infeasible_qp(built):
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

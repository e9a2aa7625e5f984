"""The whole-body QP: physics of its solutions, limits, Jacobians against finite differences, the ERG,
failure handling, and standing in MuJoCo."""

import math

import numpy as np
import pinocchio as pin
import pytest

from harpy_wbc import ParameterError, scenarios
from harpy_wbc.governor.erg import ComGovernor
from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig
from harpy_wbc.types import Measurement
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc.controller import StandingReference
from harpy_wbc.wbc.problem import References, WbcBuilder, WbcConfig
from harpy_wbc.wbc.solve import WbcSolver, constraint_violation
from harpy_wbc.wbc.state import RobotState

RNG = np.random.default_rng(7)


def _random_state(robot, scale=0.3):
    q = robot.q_neutral.copy()
    q[7:] += RNG.uniform(-0.05, 0.05, size=q.size - 7)
    q[[robot.q_index["left_ankle_spring"], robot.q_index["right_ankle_spring"]]] = [0.004, 0.006]
    quat = pin.Quaternion(pin.exp3(RNG.normal(scale=0.05, size=3)))
    q[3:7] = quat.coeffs()
    v = RNG.normal(scale=scale, size=robot.model.nv)
    return q, v


def _solve(robot, q, v, refs=None, config=None, solver="daqp"):
    state = RobotState(robot).update(q, v)
    refs = refs or References(com=state.com + np.array([0.01, -0.01, 0.0]), posture=robot.q_neutral,
                              thrust_prev=np.array([[0.0, 3.0], [0.5, 4.0]]))
    builder = WbcBuilder(robot, config or WbcConfig())
    problem = builder.build(state, refs)
    solution = WbcSolver(solver).solve(problem)
    return state, problem, solution


def test_solution_satisfies_the_floating_base_dynamics(robot):
    """Independent check with Pinocchio's RNEA: M dv + h = S^T tau + Jc^T f + B t + tau_passive + E lambda."""
    for _ in range(5):
        q, v = _random_state(robot)
        state, problem, sol = _solve(robot, q, v)
        assert sol.ok, sol.diagnosis
        lhs = pin.rnea(robot.model, robot.model.createData(), q, v, sol.dv)
        rhs = np.zeros(robot.model.nv)
        for i, side in enumerate(("left", "right")):
            rhs += state.foot[f"{side}_foot"]["Jc"].T @ sol.forces[i]
            th = state.thruster[f"{side}_thruster"]
            rhs += th["J"].T @ (th["R"] @ np.array([sol.thrust[i, 0], 0.0, sol.thrust[i, 1]]))
        act = [robot.v_index[n] for n in ("left_hip_frontal", "left_hip_sagittal", "left_knee",
                                         "right_hip_frontal", "right_hip_sagittal", "right_knee")]
        rhs[act] += sol.torque - robot.params.drive.joint_damping * v[act]
        p = robot.params.ankle_spring
        for k, name in enumerate(("left_ankle_spring", "right_ankle_spring")):
            vi, qi = robot.v_index[name], robot.q_index[name]
            rhs[vi] += -(p.preload + p.stiffness * q[qi]) - p.damping * v[vi] + sol.stop_forces[k]
        np.testing.assert_allclose(lhs, rhs, atol=1e-6)


def test_forces_thrust_and_torques_within_their_limits(robot, params):
    config = WbcConfig()
    mu_eff = params.contact.friction * (1 - config.friction_margin) / math.sqrt(2)
    for _ in range(10):
        q, v = _random_state(robot, scale=1.0)
        _, problem, sol = _solve(robot, q, v, config=config)
        assert sol.ok, sol.diagnosis
        assert constraint_violation(problem, sol.x) < 1e-6
        for f in sol.forces:
            assert f[2] >= config.min_normal_force - 1e-6
            assert abs(f[0]) <= mu_eff * f[2] + 1e-6 and abs(f[1]) <= mu_eff * f[2] + 1e-6
            assert math.hypot(f[0], f[1]) <= params.contact.friction * f[2]  # inside the true cone
        assert np.all(np.abs(sol.torque) <= params.drive.peak_torque + 1e-6)
        assert np.all(np.linalg.norm(sol.thrust, axis=1) <= params.thruster.max_thrust + 1e-6)
        assert np.all(sol.thrust[:, 1] >= -1e-9)
        assert np.all(np.abs(sol.gimbal) <= params.thruster.gimbal_range + 1e-9)
        assert np.all((sol.thrust_command >= 0) & (sol.thrust_command <= params.thruster.max_thrust))


def test_thrust_follows_the_fans_spin_up_lag(robot):
    """From 3 N, one tick can only reach what the first-order lag allows."""
    q, v = _random_state(robot, scale=0.0)
    state = RobotState(robot).update(q, v)
    refs = References(com=state.com + np.array([0.0, 0.0, 0.2]), thrust_prev=np.array([[0.0, 3.0], [0.0, 3.0]]))
    builder = WbcBuilder(robot)
    sol = WbcSolver().solve(builder.build(state, refs))
    assert sol.ok
    beta = builder.beta
    top = beta * 3.0 + (1 - beta) * robot.params.thruster.max_thrust
    assert np.all(np.linalg.norm(sol.thrust, axis=1) <= top + 1e-6)
    assert np.all(np.linalg.norm(sol.thrust, axis=1) >= beta * 3.0 - 1e-6)


def test_task_jacobians_and_drifts_against_finite_differences(robot):
    def _fd(f, q, v, eps=1e-6):  # d/dt f(q(t)) along q_dot = v, central differences on the manifold
        return (f(pin.integrate(robot.model, q, v * eps)) - f(pin.integrate(robot.model, q, -v * eps))) / (2 * eps)

    q, v = _random_state(robot, scale=0.5)
    state = RobotState(robot).update(q, v)
    data = robot.model.createData()

    def contact_point_at(qq, side, d):  # the body point that sits at the bottom of the sphere at q
        pin.framesForwardKinematics(robot.model, data, qq)
        frame = data.oMf[robot.frame_ids[f"{side}_foot"]]
        return frame.translation + frame.rotation @ d

    for side in ("left", "right"):
        foot = state.foot[f"{side}_foot"]
        pin.framesForwardKinematics(robot.model, data, q)
        d_local = data.oMf[robot.frame_ids[f"{side}_foot"]].rotation.T @ np.array([0, 0, -robot.params.geometry.foot_radius])
        np.testing.assert_allclose(foot["Jc"] @ v, _fd(lambda qq: contact_point_at(qq, side, d_local), q, v), atol=1e-6)
        # rolling contact: d stays world-vertical, so the drift is d/dt (Jc(q) v) at constant v
        jc = lambda qq: RobotState(robot).update(qq, v).foot[f"{side}_foot"]["Jc"] @ v  # noqa: E731
        np.testing.assert_allclose(foot["contact_drift"], _fd(jc, q, v), atol=1e-5)
    com = lambda qq: pin.centerOfMass(robot.model, data, qq)  # noqa: E731
    np.testing.assert_allclose(state.J_com @ v, _fd(com, q, v), atol=1e-7)
    jcom_v = lambda qq: pin.jacobianCenterOfMass(robot.model, data, qq) @ v  # noqa: E731
    np.testing.assert_allclose(state.com_drift, _fd(jcom_v, q, v), atol=1e-5)
    ag_v = lambda qq: pin.computeCentroidalMap(robot.model, data, qq)[3:6] @ v  # noqa: E731
    np.testing.assert_allclose(state.momentum_drift[3:6], _fd(ag_v, q, v), atol=1e-5)
    np.testing.assert_allclose(state.A_g @ v, state.momentum, atol=1e-10)


def test_mass_matrix_matches_mujoco(robot):
    """Pinocchio's M (with armature, mimic tarsus) equals MuJoCo's projected through tarsus = -knee."""
    import mujoco

    plant = HarpyPlant(PlantConfig(imu_noise=ImuNoise.perfect()), robot)
    q, _ = _random_state(robot, scale=0.0)
    plant.reset(q)
    model, data = plant.model, plant.data
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, full)
    T = np.zeros((model.nv, robot.model.nv))  # MuJoCo v = T @ Pinocchio v
    T[0:3, 0:3] = data.xmat[plant._base_id].reshape(3, 3)  # world linear velocity from the local one
    T[3:6, 3:6] = np.eye(3)
    for name in robot.q_index:
        T[model.joint(name).dofadr[0], robot.v_index[name]] = 1.0
    for side in ("left", "right"):
        T[model.joint(f"{side}_tarsus_joint").dofadr[0], robot.v_index[f"{side}_knee"]] = -1.0
    M_pin = pin.crba(robot.model, robot.model.createData(), plant.configuration()[0])
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    np.testing.assert_allclose(T.T @ full @ T, M_pin, atol=1e-9)


def test_backends_agree(robot):
    q, v = _random_state(robot)
    _, _, ref = _solve(robot, q, v, solver="daqp")
    for solver in ("proxsuite", "qpsolvers:proxqp"):
        _, _, sol = _solve(robot, q, v, solver=solver)
        assert sol.ok
        np.testing.assert_allclose(sol.torque, ref.torque, atol=1e-3)
        np.testing.assert_allclose(sol.forces, ref.forces, atol=1e-3)
    with pytest.raises(ParameterError, match="unknown QP solver"):
        WbcSolver("gurobi9000")


def test_contact_ramp_bounds_the_normal_force(robot):
    q, v = _random_state(robot, scale=0.0)
    state = RobotState(robot).update(q, v)
    config = WbcConfig()
    refs = References(com=state.com.copy(), posture=robot.q_neutral, contact={"left": 0.1, "right": 1.0})
    sol = WbcSolver().solve(WbcBuilder(robot, config).build(state, refs))
    assert sol.ok
    assert 0.1 * config.min_normal_force - 1e-6 <= sol.forces[0, 2] <= 0.1 * config.max_normal_force + 1e-6
    refs.contact = {"left": 0.0, "right": 1.0}
    sol = WbcSolver().solve(WbcBuilder(robot, config).build(state, refs))
    assert sol.ok and np.all(np.abs(sol.forces[0]) < 1e-9)  # a swing foot gets no force


def test_a_contact_weight_within_rounding_of_zero_is_a_foot_out(robot):
    """A double support's ramp ends at 1e-13 in floating point, not at 0: that foot is out of contact, the same QP as
    at 0 (an active foot held to 2e-11 N made DAQP find the QP infeasible: 10 ticks in 10 000 stepping in place)."""
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    builder = WbcBuilder(robot)
    built = []
    for weight in (0.0, 1e-13):
        refs = References(com=state.com.copy(), posture=robot.q_neutral, contact={"left": 1.0, "right": weight})
        p = builder.build(state, refs)
        built.append([np.array(a, copy=True) for a in (p.H, p.g, p.l, p.u, p.lb, p.ub)])
        sol = WbcSolver().solve(p)
        assert sol.ok and np.all(np.abs(sol.forces[1]) < 1e-9)
    for a, b in zip(*built):
        np.testing.assert_array_equal(a, b)


def test_infeasible_qp_is_diagnosed_and_the_command_stays_safe(robot):
    """A knee racing into its stop needs more torque to stop than the drive has: the QP is infeasible."""
    q, v = _random_state(robot, scale=0.0)
    q[robot.q_index["left_knee"]] = robot.model.upperPositionLimit[robot.q_index["left_knee"]] - 0.01
    v[robot.v_index["left_knee"]] = 25.0  # rad/s, toward the stop
    state = RobotState(robot).update(q, v)
    problem = WbcBuilder(robot).build(state, References(com=state.com.copy()))
    sol = WbcSolver().solve(problem)
    assert not sol.ok
    assert "joint_limits" in sol.diagnosis or "torque_limits" in sol.diagnosis
    ctl = WbcController(robot, StandingReference(com=state.com.copy(), posture=robot.q_neutral.copy()))
    meas = Measurement(t=0.0, q=q, v=v, imu_rpy=np.zeros(3), imu_gyro=np.zeros(3), foot_forces={}, thrust=np.array([2.0, 2.0]))
    for bad in (meas, Measurement(**{**meas.__dict__, "q": np.full_like(q, np.nan)})):
        command = ctl(bad)
        assert np.all(np.isfinite(command.joint_torque)) and np.all(np.abs(command.joint_torque) <= 8.5)
        assert np.all(np.isfinite(command.thrust)) and np.all((command.thrust >= 0) & (command.thrust <= 53.0))
        if not np.all(np.isfinite(bad.q)):  # no solve at all: the fans are held, never spun up
            assert np.all(command.thrust <= 2.0 + 1e-12)
        assert np.all(np.isfinite(command.gimbal))
    assert ctl.qp_failures == 2 and ctl.last_diagnosis


class _StepReference(StandingReference):
    """Stand, then ask for the CoM 2.5 cm to the left and 8 cm lower at once (a sideways crouch)."""

    step = np.array([0.0, 0.025, -0.08])

    def __call__(self, t, state):
        refs = super().__call__(t, state)
        if t >= 0.2:
            refs.com = refs.com + self.step
        return refs


def _step_run(robot, governed: bool):
    config = WbcConfig()
    plant = HarpyPlant(PlantConfig(drive_mode="torque", imu_noise=ImuNoise.perfect()), robot)
    m = plant.reset()
    state = RobotState(robot).update(m.q, m.v)
    governor = ComGovernor.for_robot(robot, config) if governed else None
    ctl = WbcController(robot, _StepReference(com=state.com.copy(), posture=robot.q_neutral.copy()), config,
                        governor=governor)
    ratios, coms = [], []
    while m.t < 2.0:
        m = plant.step(ctl(m))
        if m.t >= 0.2:  # from the step on
            f = ctl.last_solution.forces
            ratios.append(max(max(abs(fi[0]), abs(fi[1])) / fi[2] for fi in f if fi[2] > 1.0))
            coms.append(plant.center_of_mass()[0])
    return np.array(ratios), np.array(coms), ctl, robot.params.contact.friction * (1 - config.friction_margin) / math.sqrt(2)


def test_erg_keeps_the_friction_margin_that_an_ungoverned_step_breaks(robot):
    ratios, _, _, mu_eff = _step_run(robot, governed=False)
    assert ratios.max() >= mu_eff - 1e-6  # the ungoverned QP saturates the friction pyramid
    ratios_g, coms_g, ctl, _ = _step_run(robot, governed=True)
    assert ratios_g.max() <= 0.85 * mu_eff  # the governed one keeps its margin (the ERG's is 20 %)
    moved = coms_g[-1] - coms_g[0]  # and still gets there
    assert moved[1] == pytest.approx(_StepReference.step[1], abs=0.005)
    assert moved[2] == pytest.approx(_StepReference.step[2], abs=0.015)
    assert ctl.qp_failures == 0


def test_stand_recovers_a_2ns_push_in_mujoco():
    result = scenarios.run("stand", {"push_ns": 2.0, "push_time": 0.5}, duration=2.5)
    m = result.metrics
    assert m["success"] and not m["fell"], m
    assert m["limit_violations"] == 0 and m["max_foot_slip_m"] < 0.02
    assert m["end_height_m"] > 0.5
    assert np.all(np.abs(result.log.joint_cmd) <= 8.5 + 1e-9)  # torques sent within the drive's limit


def test_a_thrust_plan_is_tracked(robot):
    """With a thrust plan (the MPC's), the QP's thrust moves toward it; without one, it stays near zero."""
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    prev = np.array([[0.0, 10.0], [0.0, 10.0]])
    base = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=prev)
    free = WbcSolver().solve(WbcBuilder(robot).build(state, base))
    planned = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=prev,
                         thrust_ref=np.array([[0.0, 12.0], [0.0, 12.0]]))
    tracked = WbcSolver().solve(WbcBuilder(robot).build(state, planned))
    assert free.ok and tracked.ok
    assert np.all(tracked.thrust[:, 1] > free.thrust[:, 1] + 0.05)


def test_thrust_share_cap_holds_and_respects_the_lag(robot):
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    builder = WbcBuilder(robot, WbcConfig(max_thrust_fraction=0.3))
    cap = 0.3 * robot.mass * 9.81
    want = np.array([[0.0, 30.0], [0.0, 30.0]])
    for prev in (0.0, 5.0, 20.0):
        refs = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=np.array([[0.0, prev], [0.0, prev]]),
                          thrust_ref=want)
        sol = WbcSolver().solve(builder.build(state, refs))
        assert sol.ok
        floor = float(np.sum(builder.beta * prev))  # the fans cannot spin down faster (vertical previous thrust)
        assert sol.thrust[:, 1].sum() <= max(cap, floor) * 1.001 + 1e-6


def test_the_thrust_share_cap_never_cuts_below_what_the_lag_leaves(robot):
    """The cap on the fans' collective t_z is never below the smallest collective the lag rows allow (found here
    independently by a linear program over the thrust rows alone), and never forces the gimbals to tilt: it
    admits the spin-down along the previous directions. The landing of the 0.5 m jump had the fans at 17 N
    each with the gimbals near 0: the old floor assumed a tilt the magnitude bound forbids, and 63 ticks were
    infeasible."""
    from scipy.optimize import linprog

    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    builder = WbcBuilder(robot, WbcConfig(max_thrust_fraction=0.3))
    cases = [((16.95, 0.0), (17.27, 0.0246))] + [
        tuple((float(RNG.uniform(0.0, 50.0)), float(RNG.uniform(-0.5, 0.5))) for _ in range(2)) for _ in range(12)]
    for (m_l, g_l), (m_r, g_r) in cases:
        prev = np.array([[m_l * math.sin(g_l), m_l * math.cos(g_l)], [m_r * math.sin(g_r), m_r * math.cos(g_r)]])
        refs = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=prev)
        p = builder.build(state, refs)
        rows = [r for side in ("left", "right") for r in range(*p.in_rows[f"thrust_{side}"].indices(p.C.shape[0]))]
        A, lo, hi = p.C[rows][:, 20:24], p.l[rows], p.u[rows]
        finite_hi, finite_lo = hi < 1e19, lo > -1e19
        lp = linprog([0, 1, 0, 1], A_ub=np.vstack([A[finite_hi], -A[finite_lo]]),
                     b_ub=np.concatenate([hi[finite_hi], -lo[finite_lo]]),
                     bounds=[(None, None), (0, None), (None, None), (0, None)])
        assert lp.status == 0
        cap = p.u[p.in_rows["thrust_share"]][0]
        assert cap >= lp.fun * (1 - 1e-9), (m_l, g_l, m_r, g_r)
        assert cap >= float(builder.beta @ prev[:, 1])  # the untilted spin-down fits under it
        assert WbcSolver().solve(p).ok


def test_a_fan_out_of_use_is_held_at_zero_whatever_it_still_makes(robot):
    """A fan found failed (or weak) may still spin: the QP holds it at zero and stays feasible."""
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    builder = WbcBuilder(robot, WbcConfig(max_thrust_fraction=0.3))
    builder.thrusters[0].enabled = False
    refs = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=np.array([[0.0, 12.0], [0.0, 6.0]]))
    sol = WbcSolver().solve(builder.build(state, refs))
    assert sol.ok, sol.diagnosis
    assert np.allclose(sol.thrust[0], 0.0) and sol.thrust[1, 1] >= builder.beta[1] * 6.0 - 1e-6


def test_held_gimbals_let_the_horizontal_thrust_only_decay(robot):
    """``hold_gimbals``: a thrust plan asking for more tilt (6 N horizontal each way) gets it without the hold; with it, each
    fan's horizontal thrust stays within what its lag leaves of the previous one, beta |t_x,prev|, and the QP stays
    feasible."""
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    config = WbcConfig()
    config.weights = dict(config.weights, thrust_tracking=100.0)  # the plan outweighs the tasks it disturbs
    builder = WbcBuilder(robot, config)
    prev = np.array([[2.0, 12.0], [0.0, 10.0]])
    for hold in (False, True):
        refs = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=prev,
                          thrust_ref=np.array([[6.0, 12.0], [-6.0, 10.0]]), hold_gimbals=hold)
        sol = WbcSolver().solve(builder.build(state, refs))
        assert sol.ok, sol.diagnosis
        bound = builder.beta * np.abs(prev[:, 0]) + 1e-6
        if hold:
            assert np.all(np.abs(sol.thrust[:, 0]) <= bound + 1e-9), sol.thrust
        else:
            assert np.all(np.abs(sol.thrust[:, 0]) > bound + 0.05), sol.thrust
    # with a slew the tilt may grow, by at most gimbal_hold_slew dt a tick
    config.gimbal_hold_slew = 20.0
    builder = WbcBuilder(robot, config)
    refs.hold_gimbals = True
    sol = WbcSolver().solve(builder.build(state, refs))
    assert sol.ok, sol.diagnosis
    bound = builder.beta * np.abs(prev[:, 0]) + 20.0 * config.dt + 1e-6
    assert np.all(np.abs(sol.thrust[:, 0]) <= bound + 1e-9) and np.abs(sol.thrust[1, 0]) > 0.5 * bound[1], sol.thrust
    with pytest.raises(ParameterError, match="gimbal_hold_slew"):
        WbcConfig(gimbal_hold_slew=-1.0)


def test_the_thrust_turns_no_faster_than_the_gimbal_servo(robot):
    """With the gimbals' angles now (``gimbal_prev``), a plan asking each fan for a tilt far from them gets at most
    ``gimbal_rate dt`` of turn this tick: the thrust's direction and the gimbal command stay in that wedge (and inside
    the range at a stop); without ``gimbal_prev`` the whole cone is open. A fan with no thrust turns toward 0."""
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    config = WbcConfig()
    config.weights = dict(config.weights, thrust_tracking=100.0)
    builder = WbcBuilder(robot, config)
    th = robot.params.thruster
    step = th.gimbal_rate * config.dt
    prev_angle = np.array([0.1, th.gimbal_range - 0.5 * step])
    prev = 10.0 * np.column_stack([np.sin(prev_angle), np.cos(prev_angle)])
    want = 10.0 * np.array([[math.sin(-0.4), math.cos(-0.4)], [math.sin(0.6), math.cos(0.6)]])  # far off, past the stop
    refs = References(com=state.com.copy(), posture=robot.q_neutral, thrust_prev=prev, thrust_ref=want,
                      gimbal_prev=prev_angle)
    sol = WbcSolver().solve(builder.build(state, refs))
    assert sol.ok, sol.diagnosis
    angle = np.arctan2(sol.thrust[:, 0], sol.thrust[:, 1])
    lo = np.maximum(prev_angle - step, -th.gimbal_range)
    hi = np.minimum(prev_angle + step, th.gimbal_range)
    assert np.all(angle >= lo - 1e-6) and np.all(angle <= hi + 1e-6), (angle, lo, hi)
    assert angle[0] == pytest.approx(lo[0], abs=1e-4) and angle[1] == pytest.approx(hi[1], abs=1e-4)  # as far as it can
    np.testing.assert_allclose(sol.gimbal, angle, atol=1e-6)
    refs.gimbal_prev = None
    free = WbcSolver().solve(builder.build(state, refs))
    assert free.ok and np.abs(np.arctan2(free.thrust[0, 0], free.thrust[0, 1]) - 0.1) > 3 * step, free.thrust
    idle = References(com=state.com.copy(), posture=robot.q_neutral, gimbal_prev=np.array([0.3, -0.3]),
                      max_thrust_fraction=0.0)  # (fans asleep)
    sol = WbcSolver().solve(builder.build(state, idle))
    assert sol.ok and np.all(np.abs(sol.thrust) < 1e-3), sol.thrust
    np.testing.assert_allclose(sol.gimbal, [0.3 - step, -0.3 + step], atol=1e-9)


def test_a_softer_yaw_share_weighs_only_the_torsos_yaw_row(robot):
    """``torso_yaw_share`` scales the torso task's yaw row (base z) by its square root in the stacked task rows, and
    leaves its roll and pitch rows as they are; out of [0, 1] it is refused by name."""
    state = RobotState(robot, native=False).update(robot.q_neutral, np.zeros(robot.model.nv))
    refs = References(com=state.com.copy(), posture=robot.q_neutral,
                      base_rotation=pin.exp3(np.array([0.05, -0.03, 0.2])))
    rows = {}
    for share in (1.0, 0.1):
        p = WbcBuilder(robot, WbcConfig(torso_yaw_share=share)).build(state, refs)
        K, k = p.task_rows
        torso = p.tasks["torso"][0]
        rows[share] = (K[torso].copy(), k[torso].copy())
    np.testing.assert_allclose(rows[0.1][0][:2], rows[1.0][0][:2])
    np.testing.assert_allclose(rows[0.1][1][:2], rows[1.0][1][:2])
    np.testing.assert_allclose(rows[0.1][0][2], math.sqrt(0.1) * rows[1.0][0][2])
    np.testing.assert_allclose(rows[0.1][1][2], math.sqrt(0.1) * rows[1.0][1][2])
    assert abs(rows[1.0][1][2]) > 1.0  # (a yaw error to weigh)
    with pytest.raises(ParameterError, match="torso_yaw_share"):
        WbcConfig(torso_yaw_share=1.5)


def test_a_foot_in_the_air_stays_on_its_spring_stop(robot):
    """The stop force may hold the swing foot's spring on its preload stop, never push it off it."""
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    foot = state.foot["right_foot"]["position"]
    refs = References(com=state.com.copy(), posture=robot.q_neutral, contact={"left": 1.0, "right": 0.0},
                      swing={"right": (foot + np.array([0.0, 0.0, 0.05]), np.zeros(3), np.zeros(3))})
    sol = WbcSolver().solve(WbcBuilder(robot).build(state, refs))
    assert sol.ok
    assert abs(sol.dv[robot.v_index["right_ankle_spring"]]) < 1e-6
    assert sol.stop_forces[1] >= -1e-9


def test_a_reused_state_recomputes_the_mass_matrix_each_update(robot):
    """One RobotState updated tick after tick gives the same M as a fresh one (Pinocchio 3.8's crba with
    mimic joints accumulates into data.M's lower triangle, which a reused state had symmetrized)."""
    state = RobotState(robot)
    for _ in range(3):
        q, v = _random_state(robot)
        state.update(q, v)
        fresh = pin.crba(robot.model, robot.model.createData(), q)
        fresh = np.triu(fresh) + np.triu(fresh, 1).T
        np.testing.assert_allclose(state.M, fresh, atol=1e-12)
        np.testing.assert_allclose(state.M, state.M.T, atol=1e-12)


def test_a_spring_load_asked_for_compresses_one_spring_and_relaxes_the_other(robot):
    """A foot's load along its tarsus is its passive spring's F0 + k s: to move load from the right foot to the left,
    the QP must compress the left spring relative to the right one (the ``spring_load`` task, a nudge at its
    default weight), and the mirror image for the mirrored request."""
    q = robot.q_neutral.copy()
    q[[robot.q_index["left_ankle_spring"], robot.q_index["right_ankle_spring"]]] = [0.002, 0.002]  # 21 N each
    state = RobotState(robot).update(q, np.zeros(robot.model.nv))
    left, right = robot.v_index["left_ankle_spring"], robot.v_index["right_ankle_spring"]

    def spread(load):  # s_ddot left - right (m/s^2)
        refs = References(com=state.com.copy(), posture=robot.q_neutral, spring_load=load)
        sol = WbcSolver().solve(WbcBuilder(robot).build(state, refs))
        assert sol.ok
        return sol.dv[left] - sol.dv[right]

    plain = spread(None)
    assert abs(plain) < 1e-6  # a symmetric stand: nothing to tell the springs apart
    assert spread({"left": 35.0, "right": 5.0}) > plain + 0.5
    assert spread({"left": 5.0, "right": 35.0}) < plain - 0.5


def test_a_spring_load_that_is_not_a_force_is_refused_by_name(robot):
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    for load in ({"left": float("nan")}, {"left": -3.0}, {"middle": 10.0}, {"left": "20 N"}):
        refs = References(com=state.com.copy(), posture=robot.q_neutral, spring_load=load)
        with pytest.raises(ParameterError, match="spring_load"):
            WbcBuilder(robot).build(state, refs)


def test_a_force_weight_that_is_not_a_weight_is_refused_by_name(robot):
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    for weight in (float("nan"), -1e-2, "1e-2"):
        refs = References(com=state.com.copy(), posture=robot.q_neutral, force_regularization=weight)
        with pytest.raises(ParameterError, match="force_regularization"):
            WbcBuilder(robot).build(state, refs)

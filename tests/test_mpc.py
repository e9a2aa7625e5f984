"""The thruster-augmented LIP, its extended capture point, and the CasADi MPC on it."""

import math

import numpy as np
import pytest

from harpy_wbc import ParameterError
from harpy_wbc.mpc.lip_mpc import LipMpc, MpcConfig
from harpy_wbc.reduced.capture_point import capture_point_offset
from harpy_wbc.reduced.lip import ThrusterLip

LIP = ThrusterLip(mass=4.0, z_c=0.535, arm=0.265)


def _simulate(lip, state, foot, T, f_l=0.0, f_r=0.0, dt=0.001):
    s = np.asarray(state, float)
    for _ in range(int(round(T / dt))):
        s = lip.step(s, foot, dt, f_l, f_r)
    return s


def test_zero_thrust_is_the_thesis_lip():
    c, foot = np.array([0.03, -0.02]), np.array([0.0, 0.01])
    np.testing.assert_allclose(LIP.acceleration(c, foot), 9.81 / 0.535 * (c - foot))
    cdot = np.array([0.4, -0.3])
    np.testing.assert_allclose(LIP.capture_point(c, cdot) - c, capture_point_offset(cdot, 0.535))  # xdot sqrt(z_c/g)
    # the exact step agrees with integrating xddot = (g/z_c) (x - p) by RK4
    s = np.array([0.03, -0.02, 0.4, -0.3])
    w2 = 9.81 / 0.535
    y = s.copy()
    h = 1e-4
    for _ in range(2000):
        def f(v):
            return np.concatenate([v[2:], w2 * (v[:2] - foot)])
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(LIP.step(s, foot, 0.2), y, atol=1e-9)


def test_thrust_lowers_gravity_and_shifts_the_pivot():
    assert LIP.g_eff(10.0, 10.0) == pytest.approx(9.81 - 20.0 / 4.0)
    assert LIP.omega(10.0, 10.0) == pytest.approx(math.sqrt((9.81 - 5.0) / 0.535))
    # the thesis's lateral equation: yddot = (g_eff / z_c) y - tau_r / (m z_c), tau_r = (f_L - f_R) d
    a = LIP.acceleration([0.0, 0.02], [0.0, 0.0], 12.0, 4.0)
    tau = (12.0 - 4.0) * 0.265
    assert a[1] == pytest.approx(LIP.g_eff(12.0, 4.0) / 0.535 * 0.02 - tau / (4.0 * 0.535))
    with pytest.raises(ParameterError, match="lifts the robot"):
        LIP.g_eff(30.0, 30.0)


def test_the_mpcs_rollout_is_the_lips_exact_step():
    """The MPC's CasADi rollout (pivots, thrust and a disturbance per sample) is :meth:`ThrusterLip.step` sample by
    sample: the roll torque's pivot shift has one sign in both (a flip in either fails here)."""
    lip = ThrusterLip(mass=4.0, z_c=0.5, arm=0.2, fan_x=-0.03)
    mpc = LipMpc(lip, MpcConfig())
    N, dt = mpc.N, mpc.cfg.dt
    rng = np.random.default_rng(3)
    x0 = np.array([0.02, -0.03, 0.3, 0.2, 0.4, -0.5])  # x, y, xdot, ydot, disturbance acceleration (m/s^2)
    pivots = rng.uniform(-0.1, 0.1, size=2 * N)
    thrust = rng.uniform(0.0, 12.0, size=2 * N)
    out = np.array(mpc._rollout(x0, pivots, thrust)).ravel()
    s = x0[:4].copy()
    for k in range(N):
        f_l, f_r = thrust[k], thrust[N + k]
        w2 = lip.omega(f_l, f_r) ** 2
        foot = np.array([pivots[k], pivots[N + k]]) - x0[4:6] / w2  # a disturbance is a pivot moved by -d / omega^2
        s = lip.step(s, foot, dt, f_l, f_r)
        np.testing.assert_allclose([out[k], out[N + k], out[2 * N + k], out[3 * N + k]], s, atol=1e-12)


@pytest.mark.parametrize("thrust", [(0.0, 0.0), (9.0, 3.0), (2.0, 14.0)])
def test_extended_capture_point_brings_the_pendulum_to_rest(thrust):
    c, cdot = np.array([0.0, 0.0]), np.array([0.25, -0.35])
    foot = LIP.capture_foothold(c, cdot, *thrust)
    end = _simulate(LIP, np.concatenate([c, cdot]), foot, 3.0, *thrust)
    np.testing.assert_allclose(end[2:], 0.0, atol=2e-3)
    np.testing.assert_allclose(end[:2], foot + LIP.pivot_shift(*thrust), atol=2e-3)
    # a foothold 2 cm off falls away
    off = _simulate(LIP, np.concatenate([c, cdot]), foot + np.array([0.0, 0.02]), 3.0, *thrust)
    assert abs(off[3]) > 0.3


def test_differential_thrust_alone_stops_a_lateral_drift():
    c, cdot, foot = np.array([0.0, 0.0]), np.array([0.0, 0.2]), np.array([0.0, 0.0])
    f_l, f_r = LIP.capture_thrust(c, cdot, foot, collective=16.0)
    assert f_l + f_r == pytest.approx(16.0) and f_l > f_r  # the left fan lifts the left side... and shifts the pivot left
    end = _simulate(LIP, np.concatenate([c, cdot]), foot, 3.0, f_l, f_r)
    assert abs(end[3]) < 2e-3


def _walk_in_place(lip, push_mps, controller_form="nonlinear", T=4.0, dt=0.01, step=0.4):
    """Reduced-model closed loop: LIP stepping in place (0.4 s steps), a lateral push at t = 0."""
    s = np.array([0.0, 0.0, 0.0, -0.44 + push_mps])  # -0.44 m/s: the periodic sway toward the right stance foot
    foot, side, t, t_step = np.array([0.0, -0.15]), "right", 0.0, 0.0
    # a budget no solve reaches: failures then count solves that fail, not ones a loaded machine ran past 10 ms
    # (a clean CI run counted 2 of 400 over budget); speed is benchmarks/'s to measure
    mpc = LipMpc(lip, MpcConfig(form=controller_form, control_dt=dt, budget_s=10.0))
    thrust = np.zeros(2)
    log = []
    while t < T:
        plan = mpc.solve(s, foot, side, step - t_step, (0.0, 0.0), thrust)
        new_thrust = plan.thrust[0].copy()
        log.append({"t": t, "s": s.copy(), "foot": foot.copy(), "thrust": new_thrust, "rate": np.abs(new_thrust - thrust) / dt,
                    "landing": None})
        thrust = new_thrust
        s = lip.step(s, foot, dt, thrust[0], thrust[1])
        t += dt
        t_step += dt
        if t_step >= step - 1e-9:
            foot = plan.footholds[0].copy()
            log[-1]["landing"] = foot - s[:2]  # where the foot lands, from the CoM at touchdown
            side = "left" if side == "right" else "right"
            t_step = 0.0
        if abs(s[1] - foot[1]) > 1.0:
            break
    return log, mpc


def test_mpc_stops_a_push_the_legs_alone_cannot():
    legs_only = ThrusterLip(mass=4.0, z_c=0.535, arm=0.265, max_thrust=0.0)
    log, _ = _walk_in_place(legs_only, push_mps=0.8)
    assert log[-1]["t"] < 3.0  # without the fans the pendulum falls away from its feet
    log, mpc = _walk_in_place(LIP, push_mps=0.8)
    assert log[-1]["t"] > 3.9 and mpc.failures == 0
    last = [r for r in log if r["t"] > 3.0]
    assert max(abs(r["s"][3]) for r in last) < 0.2  # back to the gait's own sway (0.15 m/s)
    thrust = np.array([r["thrust"] for r in log])
    assert thrust.min() >= -1e-6 and thrust.max() <= 53.0 + 1e-6
    assert max(r["rate"].max() for r in log) <= 300.0 + 1e-3  # N/s
    assert thrust.max() > 5.0  # the fans did the work
    landings = [r["landing"] for r in log if r["landing"] is not None]
    assert len(landings) >= 9
    for d in landings:  # every foothold taken was reachable from the CoM where it landed
        assert abs(d[0]) <= 0.25 + 1e-3 and 0.05 - 1e-3 <= abs(d[1]) <= 0.35 + 1e-3


@pytest.mark.parametrize("form", ["qp", "nonlinear"])
def test_forms_solve_and_hand_references_down(form):
    mpc = LipMpc(LIP, MpcConfig(form=form))
    plan = mpc.solve([0.0, 0.0, 0.3, 0.2], [0.0, -0.15], "right", 0.2, (0.3, 0.0), (4.0, 4.0))
    assert plan.ok and plan.footholds.shape[1] == 2 and plan.footholds.shape[0] >= 3  # at least 3 steps planned
    assert plan.footholds[0, 1] > 0.0  # the next step is the left foot
    com, vel = plan.com_reference(0.535)
    assert com.shape == (3,) and com[2] == 0.535 and vel.shape == (3,)
    if form == "qp":  # the collective is held in the QP form
        np.testing.assert_allclose(plan.thrust.sum(axis=1), 8.0, atol=1e-5)


def test_ctrl_c_inside_casadi_stops_the_run_and_a_solver_error_falls_back(monkeypatch):
    """CasADi reports Ctrl-C during its evaluation as a RuntimeError; it must reach the user as KeyboardInterrupt."""
    mpc = LipMpc(LIP, MpcConfig())
    args = ([0.0, 0.0, 0.3, 0.2], [0.0, -0.15], "right", 0.2, (0.3, 0.0), (4.0, 4.0))

    def interrupted(*_):
        raise RuntimeError('.../casadi_interrupt.hpp failed.\nInterrupted by user')

    monkeypatch.setattr(mpc, "_solve", interrupted)
    with pytest.raises(KeyboardInterrupt):
        mpc.solve(*args)

    def broken(*_):
        raise RuntimeError("a solver's own error")

    monkeypatch.setattr(mpc, "_solve", broken)
    plan = mpc.solve(*args)
    assert not plan.ok and mpc.failures == 1 and "solver's own error" in plan.info["reason"]


def test_a_late_solve_falls_back_to_the_capture_point_law():
    mpc = LipMpc(LIP, MpcConfig(budget_s=1e-7))
    s = [0.0, 0.0, 0.2, 0.3]
    plan = mpc.solve(s, [0.0, -0.15], "right", 0.2, (0.0, 0.0), (3.0, 1.0))
    assert not plan.ok and mpc.failures == 1 and "over budget" in plan.info["reason"]
    expected = LIP.capture_foothold(np.array(s[:2]), np.array(s[2:]), 3.0, 1.0)
    np.testing.assert_allclose(plan.footholds[0], np.clip(expected, [-0.25, 0.05], [0.25, 0.35]), atol=1e-12)
    np.testing.assert_allclose(plan.thrust[0], [3.0, 1.0])


def test_bad_configuration_is_refused():
    with pytest.raises(ParameterError, match="form"):
        MpcConfig(form="sqp")
    with pytest.raises(ParameterError, match="plugin"):
        MpcConfig(plugin="gurobi")
    with pytest.raises(ParameterError, match="stance_side"):
        LipMpc(LIP).solve([0, 0, 0, 0], [0, 0], "middle", 0.2)


def test_plan_feeds_the_layers_below(robot):
    from harpy_wbc.wbc.problem import WbcBuilder
    from harpy_wbc.wbc.solve import WbcSolver
    from harpy_wbc.wbc.state import RobotState

    mpc = LipMpc(ThrusterLip.for_robot(robot))
    plan = mpc.solve([0.0, 0.0, 0.1, 0.0], [0.0, -0.15], "right", 0.2, (0.1, 0.0), (2.0, 2.0))
    assert plan.ok
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    refs = plan.references(state.com[2], posture=robot.q_neutral)
    refs.thrust_prev = np.array([[0.0, 2.0], [0.0, 2.0]])
    solution = WbcSolver().solve(WbcBuilder(robot).build(state, refs))  # the whole-body QP takes it
    assert solution.ok
    offset = plan.foot_offset([0.0, 0.15])  # the baseline's capture offset for the left foot
    np.testing.assert_allclose(offset, plan.footholds[0] - [0.0, 0.15])


def test_thrust_above_weight_never_makes_nan_plans():
    """A measured thrust that would lift the robot is scaled into the model's domain (g_eff > 0)."""
    for form in ("qp", "nonlinear"):
        mpc = LipMpc(LIP, MpcConfig(form=form))
        plan = mpc.solve([0.0, 0.0, 0.0, 0.2], [0.0, -0.15], "right", 0.2, (0.0, 0.0), (40.0, 30.0))
        assert np.all(np.isfinite(plan.thrust)) and np.all(np.isfinite(plan.footholds))
        assert plan.thrust.sum(axis=1).max() <= LIP.mass * LIP.g - 5.0 + 1e-6 or not plan.ok

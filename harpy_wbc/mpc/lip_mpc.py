r"""CasADi MPC on the thruster-augmented 3D LIP: footholds of the coming steps and the fans' thrust.

**Horizon.** ``N`` samples of ``dt`` (default 15 x 0.1 s = 1.5 s, about 3.75 steps of 0.4 s). The gait
schedule fixes the timing: the current stance foot ``p_0`` (measured) carries the samples until its
step ends after ``t_remaining``, then foothold ``P_1``, ``P_2``, ... each for ``step_time``; a sample is carried by
the foothold under its middle, so a pivot change is rounded to a sample boundary (by at most ``dt / 2``).

**Decision variables** ``z = [P_1 .. P_n (2 each), f_{L,k}, f_{R,k} for k < N]``: footholds and thrust
per fan, piecewise constant per sample.

**Model.** Exact per-sample propagation of :class:`~harpy_wbc.reduced.lip.ThrusterLip` (the pivot
shifted by the roll torque, the pendulum slowed by the collective thrust), built once as a CasADi
function ``rollout(x0, pivots, thrust)`` with its Jacobians.

**Two forms.**

* ``form="qp"``: the thrust-gravity coupling is held fixed over the horizon: the collective thrust
  of each sample is that of the previous plan (``f_L + f_R = T_k``, an equality), so the dynamics are
  linear in ``z`` and one QP is exact.
* ``form="nonlinear"``: the collective is free and changes ``g_eff``; solved by real-time iterations:
  one QP per tick, linearized at the previous (shifted) solution, warm-started.

**Costs** (least squares): CoM velocity against the command; the extended capture point at the end of
the horizon against where the steady gait has it relative to the last foothold (sagittally ahead by the
speed's offset, laterally inside the foot by the alternating steps' ``2 w / (e^{wT} + 1)``, both grown over the
time the foothold has carried the pendulum; a capture point on the foothold would be a stop); thrust effort; thrust smoothness
(including against the thrust acting now); footholds against the nominal ones (under the hip, half a
step ahead). **Constraints**: ``0 <= f <= 53 N``; ``|f_k - f_{k-1}| <= rate dt`` (the first sample against the
thrust acting now, over one control period); each foothold
reachable from the CoM where it lands (``|P_x - c_x| <= reach_x``, lateral offset on its own side within
``[min_width, max_width]``); the feet keep pushing, ``f_L + f_R <= m g - f_min``; the collective within
``[min_collective_fraction, max_collective_fraction] m g``; optionally (``lean_window``) the CoM's lead over its pivot,
``x_k - p_k``, bounded at the end of every sample a planned foothold carries: on a slope the friction cone of the
pendulum's foot force (see :class:`~harpy_wbc.locomotion.walker.Walker`). A plan that cannot meet the window is
solved again without it (counted in ``lean_relaxed``).

**Failure.** A solve that fails or runs past ``budget_s`` returns the extended capture point law's
plan for that tick (step to ``xi - (p' - p)``, hold the thrust) and counts it in ``failures``.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from harpy_wbc.errors import ParameterError
from harpy_wbc.reduced.lip import ThrusterLip

PLUGINS = ("daqp", "osqp", "proxqp", "qpoases", "hpipm")


BUDGET_ENV = "HARPY_WBC_MPC_BUDGET_S"
REALTIME_BUDGET = 0.01  # s: a solve that takes longer than the 10 ms re-plan period is not used


def default_budget() -> float:
    """The MPC's solve budget (s): :data:`REALTIME_BUDGET`, or the environment's ``HARPY_WBC_MPC_BUDGET_S``.

    The budget is wall clock, so with it a closed loop's outcome depends on the machine's load: a solve past 10 ms
    falls back to the capture-point law, and one fallback at the wrong tick can decide a push at the edge. The tests
    (``tests/conftest.py``) and comparisons that must be reproducible set a budget no solve reaches; the real-time
    figures are the benchmarks' to measure."""
    value = os.environ.get(BUDGET_ENV)
    if value is None:
        return REALTIME_BUDGET
    try:
        budget = float(value)
    except ValueError:
        budget = float("nan")
    if not (math.isfinite(budget) and budget > 0):
        raise ParameterError(f"{BUDGET_ENV} must be a number of seconds > 0, got {value!r}")
    return budget


@dataclass
class MpcConfig:
    """Horizon, weights and limits of the LIP MPC (SI units)."""

    horizon: int = 15
    dt: float = 0.1
    step_time: float = 0.4
    form: str = "qp"
    plugin: str = "daqp"
    w_velocity: float = 1.0
    w_velocity_lateral: float | None = None  # the lateral velocity's weight (None: w_velocity)
    w_capture: float = 50.0
    w_thrust: float = 1e-3
    w_thrust_rate: float = 1e-3
    w_foothold: float = 1.0
    w_lane: float = 0.0  # keep the CoM's lateral position (heading frame) near the lane (0: free to drift)
    nominal_width: float = 0.15  # m, foot lateral offset from the CoM
    min_width: float = 0.05
    max_width: float = 0.35
    reach_x: float = 0.25
    thrust_rate: float = 300.0  # N/s
    control_dt: float = 0.01  # s: how often the plan is re-solved (bounds the first thrust change)
    min_normal_force: float = 5.0  # N, the feet keep at least this (no flight)
    max_collective_fraction: float = 1.0  # the fans may carry at most this fraction of the weight
    min_collective_fraction: float = 0.0  # ... and at least this one (e.g. for the gimbals to push forward)
    budget_s: float = field(default_factory=default_budget)  # s: a solve past this falls back (see default_budget)
    lateral_gait_offset: bool = True  # the terminal capture target is the steady lateral gait's, not a stop

    def __post_init__(self):
        if self.form not in ("qp", "nonlinear"):
            raise ParameterError(f"MPC form must be 'qp' or 'nonlinear', got {self.form!r}")
        if self.plugin not in PLUGINS:
            raise ParameterError(f"MPC solver plugin must be one of {PLUGINS}, got {self.plugin!r}")
        if self.horizon < 4 or not self.dt > 0 or not self.step_time >= self.dt:
            raise ParameterError("MPC needs horizon >= 4, dt > 0 and step_time >= dt")


@dataclass
class MpcPlan:
    """What the MPC hands to the layers below (world frame, SI units).

    Attributes:
        footholds: the coming footholds (n x 2, m), the first is where the swing foot lands next.
        thrust: per sample, [f_L, f_R] (N x 2, N); ``thrust[0]`` is the command for now.
        com, com_velocity: predicted CoM position and velocity per sample (N x 2).
        dcm: the extended capture point now (2,).
        ok: solved (False: the capture-point fallback made this plan); solve_us: the solve's time.
    """

    footholds: np.ndarray
    thrust: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    dcm: np.ndarray
    ok: bool = True
    solve_us: float = 0.0
    iterations: int = 1
    info: dict = field(default_factory=dict)

    def com_reference(self, height: float) -> tuple[np.ndarray, np.ndarray]:
        """The next sample's CoM position and velocity as 3-vectors at ``height`` (for the whole-body QP)."""
        return np.array([self.com[0, 0], self.com[0, 1], height]), np.array([self.com_velocity[0, 0], self.com_velocity[0, 1], 0.0])

    def references(self, height: float, posture=None, contact=None):
        """The plan as the whole-body QP's :class:`~harpy_wbc.wbc.problem.References` (CoM, thrust now)."""
        from harpy_wbc.wbc.problem import References

        com, velocity = self.com_reference(height)
        refs = References(com=com, com_velocity=velocity, posture=posture)
        if contact is not None:
            refs.contact = contact
        return refs

    def foot_offset(self, hip_xy) -> np.ndarray:
        """The next foothold relative to a hip's ground point (m): what the baseline controller's swing
        retargeting takes as its capture offset."""
        return self.footholds[0] - np.asarray(hip_xy, float)


class LipMpc:
    """The MPC. Call :meth:`solve` each tick with the measured state.

    The whole QP (linearization, costs, constraints) and its solver are one CasADi function of a few
    small numeric parameters, so each tick makes one call and no large array crosses the Python/CasADi
    boundary (converting a dense 66 x 66 matrix alone costs about 200 us here).
    """

    def __init__(self, lip: ThrusterLip, config: MpcConfig | None = None):
        self.lip = lip
        self.cfg = config or MpcConfig()
        c = self.cfg
        self.N = c.horizon
        self.n = int(math.ceil(c.horizon * c.dt / c.step_time)) + 1  # footholds carried in the problem
        self.nz = 2 * self.n + 2 * self.N
        self._rollout = self._build_rollout()
        self._function = self._build_function()
        # evaluated through CasADi's buffers: the packed parameters and the outputs are this object's own arrays,
        # read and written in place (no conversion to and from CasADi's matrices at each call)
        f = self._function
        self._params = np.zeros(f.nnz_in(0))
        self._outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]  # z, violation, rollout
        self._buffer, self._evaluate = f.buffer()
        self._buffer.set_arg(0, memoryview(self._params))
        for i, out in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(out))
        self._layouts: dict = {}  # (schedule, stance side) -> what they decide (_schedule_layout)
        # the thrust the fans can reach at each sample from the thrust acting now, both fans (N, without it)
        self._rate_reach = 0.9 * 2 * c.thrust_rate * (c.control_dt + c.dt * np.arange(self.N))
        self._z_prev: np.ndarray | None = None
        self.fan_max = np.full(2, lip.max_thrust)  # N per fan [left, right]: 0 for a fan known to have failed
        self.failures = 0
        self.lean_relaxed = 0  # solves that dropped their lean window to be feasible
        self.last_plan: MpcPlan | None = None

    # ---------------------------------------------------------------------------------------------
    def _build_rollout(self) -> ca.Function:
        N, dt, lip = self.N, self.cfg.dt, self.lip
        x0 = ca.SX.sym("x0", 6)  # [x, y, xdot, ydot] and a constant disturbance acceleration [d_x, d_y] (m/s^2)
        piv = ca.SX.sym("pivots", 2 * N)  # [x of every sample, y of every sample]
        thr = ca.SX.sym("thrust", 2 * N)  # [f_L of every sample, f_R of every sample]
        x = x0
        states = []
        for k in range(N):
            f_l, f_r = thr[k], thr[N + k]
            g_eff = lip.g - (f_l + f_r) / lip.mass
            w = ca.sqrt(g_eff / lip.z_c)
            # a disturbance acceleration d acts like a pivot shifted by -d / omega^2
            px = piv[k] + (f_l + f_r) * lip.fan_x / (lip.mass * g_eff) - x0[4] / (w * w)
            py = piv[N + k] + lip.roll_term * (f_l - f_r) * lip.arm / (lip.mass * g_eff) - x0[5] / (w * w)
            ch, sh = ca.cosh(w * dt), ca.sinh(w * dt)
            ex, ey = x[0] - px, x[1] - py
            x = ca.vertcat(px + ch * ex + sh / w * x[2], py + ch * ey + sh / w * x[3], w * sh * ex + ch * x[2], w * sh * ey + ch * x[3])
            states.append(x)
        X = ca.horzcat(*states)  # 4 x N
        out = ca.vertcat(X[0, :].T, X[1, :].T, X[2, :].T, X[3, :].T)  # [x_k..., y_k..., xdot_k..., ydot_k...]
        return ca.Function("rollout", [x0, piv, thr], [out])

    def _build_function(self) -> ca.Function:
        """One CasADi function per tick: linearize the rollout, form the QP, solve it.

        The rollout and its Jacobian are an SX function (CasADi's fast scalar VM); the QP's matrices are
        dense MX products of that Jacobian with constant selection matrices, and the conic solver is
        called inside the same graph. Only small vectors cross into Python.
        """
        c, lip, N, n, nz = self.cfg, self.lip, self.N, self.n, self.nz
        # SX: rollout and Jacobians at the linearization point
        x0s, pivs, thrs = ca.SX.sym("x0", 6), ca.SX.sym("piv", 2 * N), ca.SX.sym("thr", 2 * N)
        Xs = self._rollout(x0s, pivs, thrs)
        lin_fun = ca.Function("lin", [x0s, pivs, thrs], [Xs, ca.jacobian(Xs, pivs), ca.jacobian(Xs, thrs)])

        MX = ca.MX
        x0 = MX.sym("x0", 6)
        S = MX.sym("S", 2 * N, 2 * n)
        e0 = MX.sym("e0", 2 * N)
        z_bar = MX.sym("z_bar", nz)
        # [vx, vy, lane y, capture offset b at the horizon end (x, y), max f_L, max f_R, reach shift]
        v_ref = MX.sym("v_ref", 8)
        f_now = MX.sym("f_now", 2)
        T_sel = MX.sym("T_sel", n, N)
        widths = MX.sym("widths", n)
        lat_lo = MX.sym("lat_lo", n)
        lat_hi = MX.sym("lat_hi", n)
        active = MX.sym("active", n)
        held = MX.sym("held", N)
        held_hi = MX.sym("held_hi", N)
        lean_lo, lean_hi = MX.sym("lean_lo", N), MX.sym("lean_hi", N)  # bounds of x_k - pivot_k (friction, m)
        params = [x0, S, e0, z_bar, v_ref, f_now, T_sel, widths, lat_lo, lat_hi, active, held, held_hi, lean_lo, lean_hi]

        X_bar, J_piv, J_thr = lin_fun(x0, ca.mtimes(S, z_bar[:2 * n]) + e0, z_bar[2 * n:])
        J = ca.horzcat(ca.mtimes(J_piv, S), J_thr)  # d states / d z, 4N x nz
        x_aff = X_bar - ca.mtimes(J, z_bar)  # states ~= J z + x_aff

        Z = np.zeros
        Px = np.zeros((n, nz))
        Px[np.arange(n), 2 * np.arange(n)] = 1.0
        Py = np.zeros((n, nz))
        Py[np.arange(n), 2 * np.arange(n) + 1] = 1.0
        F = np.zeros((2 * N, nz))
        F[:, 2 * n:] = np.eye(2 * N)
        Drate = np.zeros((2 * N, nz))
        for fan in range(2):
            for k in range(N):
                r = fan * N + k
                Drate[r, 2 * n + r] = 1.0
                if k > 0:
                    Drate[r, 2 * n + r - 1] = -1.0
        Tot = np.zeros((N, nz))
        Tot[np.arange(N), 2 * n + np.arange(N)] = 1.0
        Tot[np.arange(N), 2 * n + N + np.arange(N)] = 1.0
        Px, Py, F, Drate, Tot = (ca.DM(ca.sparsify(ca.DM(m))) for m in (Px, Py, F, Drate, Tot))
        rate_prev = ca.vertcat(f_now[0], Z(N - 1), f_now[1], Z(N - 1))  # the thrust acting now enters the first rate

        f_end = z_bar[2 * n + N - 1] + z_bar[2 * n + 2 * N - 1]
        w_end = ca.sqrt((lip.g - f_end / lip.mass) / lip.z_c)
        sel_last = (active - ca.vertcat(active[1:], 0)).T  # 1 x n: the last foothold in the horizon
        # row blocks of J by slicing (CasADi's dense products are naive loops: keep them small)
        J_x, J_y, J_vx, J_vy = J[0:N, :], J[N:2 * N, :], J[2 * N:3 * N, :], J[3 * N:4 * N, :]
        a_x, a_y, a_vx, a_vy = x_aff[0:N], x_aff[N:2 * N], x_aff[2 * N:3 * N], x_aff[3 * N:4 * N]
        J_cx = J_x[N - 1, :] + J_vx[N - 1, :] / w_end
        J_cy = J_y[N - 1, :] + J_vy[N - 1, :] / w_end
        TJ_x, TJ_y = ca.mtimes(T_sel, J_x), ca.mtimes(T_sel, J_y)  # n x nz: the CoM where each foothold lands
        sw = {k: math.sqrt(getattr(c, k)) for k in ("w_velocity", "w_capture", "w_thrust", "w_thrust_rate", "w_foothold",
                                                 "w_lane")}
        sw["w_velocity_lateral"] = sw["w_velocity"] if c.w_velocity_lateral is None else math.sqrt(c.w_velocity_lateral)
        R = ca.vertcat(
            sw["w_velocity"] * J_vx,
            sw["w_velocity_lateral"] * J_vy,
            sw["w_capture"] * (J_cx - ca.mtimes(sel_last, Px)),
            sw["w_capture"] * (J_cy - ca.mtimes(sel_last, Py)),
            sw["w_foothold"] * (Px - TJ_x),
            sw["w_foothold"] * (Py - TJ_y),
            sw["w_lane"] * J_y,
        )
        r0 = ca.vertcat(
            sw["w_velocity"] * (a_vx - v_ref[0]),
            sw["w_velocity_lateral"] * (a_vy - v_ref[1]),
            sw["w_capture"] * (a_x[N - 1] + a_vx[N - 1] / w_end - v_ref[3]),
            sw["w_capture"] * (a_y[N - 1] + a_vy[N - 1] / w_end - v_ref[4]),
            sw["w_foothold"] * (-ca.mtimes(T_sel, a_x) - 0.5 * c.step_time * v_ref[0]),
            sw["w_foothold"] * (-ca.mtimes(T_sel, a_y) - widths - 0.5 * c.step_time * v_ref[1]),
            sw["w_lane"] * (a_y - v_ref[2]),
        )
        # the thrust terms are constant: effort F'F and smoothness D'D, with the present thrust in D's first rows
        H_const = ca.DM(c.w_thrust * (np.asarray(F).T @ np.asarray(F)) + c.w_thrust_rate * (np.asarray(Drate).T @ np.asarray(Drate))
                        + 1e-8 * np.eye(nz))
        H = ca.mtimes(R.T, R) + H_const
        g = ca.mtimes(R.T, r0) - c.w_thrust_rate * ca.mtimes(Drate.T, rate_prev)
        pivot_x = ca.horzcat(S[0:N, :], MX.zeros(N, 2 * N))  # d pivot_x / d z (the pivots are S z + e0)
        A = ca.vertcat(Drate, Tot, active * (Px - TJ_x), active * (Py - TJ_y), J_x - pivot_x)
        a0 = ca.vertcat(-rate_prev, MX.zeros(N), -active * ca.mtimes(T_sel, a_x), -active * ca.mtimes(T_sel, a_y),
                        a_x - e0[0:N])
        # thrust rate per sample; the first sample's step is taken within one control period
        rate = np.full(N, c.thrust_rate * c.dt)
        rate[0] = c.thrust_rate * c.control_dt
        rate = ca.DM(np.concatenate([rate, rate]))
        lba = ca.vertcat(-rate, held, (-c.reach_x - v_ref[7]) * active, lat_lo * active, lean_lo) - a0
        uba = ca.vertcat(rate, held_hi, (c.reach_x - v_ref[7]) * active, lat_hi * active, lean_hi) - a0
        lbx = ca.vertcat(-1e3 * ca.DM.ones(2 * n), ca.DM.zeros(2 * N))
        ubx = ca.vertcat(1e3 * ca.DM.ones(2 * n), v_ref[5] * ca.DM.ones(N), v_ref[6] * ca.DM.ones(N))
        opts = {"error_on_fail": False}
        plugin = c.plugin
        if plugin == "osqp":
            opts["osqp"] = {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polish": True}
            opts["warm_start_primal"] = True
        elif plugin == "qpoases":
            opts["printLevel"] = "none"
        elif plugin == "proxqp":
            opts["proxqp"] = {"eps_abs": 1e-7}
        n_cons = 2 * N + N + 2 * n + N
        self.solver = ca.conic("lip_mpc", plugin, {"h": ca.Sparsity.dense(nz, nz), "a": ca.Sparsity.dense(n_cons, nz)}, opts)
        sol = self.solver(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx, x0=z_bar)
        z = sol["x"]
        cons = ca.mtimes(A, z)
        viol = ca.mmax(ca.vertcat(cons - uba, lba - cons, z - ubx, lbx - z))
        X = self._rollout(x0, ca.mtimes(S, z[:2 * n]) + e0, z[2 * n:])
        # one flat input vector (the parameters column-major, in order): converting 15 numpy arrays into CasADi's
        # matrices at each call cost more than the solve (about 500 us); one vector converts in a few
        flat = MX.sym("params", sum(p.numel() for p in params))
        parts, offset, self._param_slices = [], 0, []  # each parameter's place in the packed vector
        for p in params:
            parts.append(ca.reshape(flat[offset:offset + p.numel()], p.size1(), p.size2()))
            self._param_slices.append(slice(offset, offset + p.numel()))
            offset += p.numel()
        tick = ca.Function("lip_mpc_tick", params, [z, viol, X])
        return ca.Function("lip_mpc_tick_flat", [flat], tick.call(parts))

    # ---------------------------------------------------------------------------------------------
    def schedule(self, t_remaining: float) -> np.ndarray:
        """Index of the foothold carrying each sample (0 = the current stance foot)."""
        dt, step = self.cfg.dt, self.cfg.step_time
        return np.array([0 if t < t_remaining else 1 + math.floor((t - t_remaining) / step)
                         for t in ((k + 0.5) * dt for k in range(self.N))], dtype=int)

    def solve(self, state, stance_foot, stance_side: str, t_remaining: float, velocity_ref=(0.0, 0.0),
              thrust_now=(0.0, 0.0), lane: float | None = None, disturbance=(0.0, 0.0), reach_shift: float = 0.0,
              lean_window: tuple | None = None) -> MpcPlan:
        """Plan from ``state = [x, y, xdot, ydot]`` (m, m/s) with ``stance_foot`` (x, y) on ``stance_side``
        for another ``t_remaining`` seconds, to walk at ``velocity_ref`` (m/s); ``thrust_now`` (N) acts now;
        ``lane`` (m) is the lateral CoM position the ``w_lane`` cost pulls toward (None: where it is now);
        ``disturbance`` (m/s^2) is a horizontal acceleration the model does not explain, held over the horizon
        (an observer's estimate makes the plan offset-free); ``reach_shift`` (m) moves the footholds' reach window
        ``[-reach_x, reach_x]`` about the CoM back by this much (footholds that are pivots ahead of the feet);
        ``lean_window = (lo, hi)`` (m) bounds the CoM's lead over its pivot, ``x_k - p_k``, at the end of every sample
        a future foothold carries: the friction cone of the pendulum's foot force (see the walker; None: free)."""
        t0 = time.perf_counter()
        if stance_side not in ("left", "right"):
            raise ParameterError(f"stance_side must be 'left' or 'right', got {stance_side!r}")
        state = np.asarray(state, float)
        thrust_now = np.minimum(np.maximum(np.asarray(thrust_now, float), 0.0), self.lip.max_thrust)
        try:
            args = (state, np.asarray(stance_foot, float), stance_side, float(t_remaining), np.asarray(velocity_ref, float)[:2],
                    state[1] if lane is None else lane, thrust_now, np.asarray(disturbance, float).reshape(2), float(reach_shift))
            plan = self._solve(*args, lean_window)
            if not plan.ok and lean_window is not None:  # the friction window cannot be met from here: plan without it
                self.lean_relaxed += 1
                plan = self._solve(*args, None)
            reason = plan.info.get("status", "")
        except (RuntimeError, ValueError, np.linalg.LinAlgError, ParameterError) as exc:
            if "Interrupted by user" in str(exc):  # CasADi turns Ctrl-C into a RuntimeError: it is the user's, not ours
                raise KeyboardInterrupt from None
            plan, reason = None, f"{type(exc).__name__}: {exc}"
        elapsed = time.perf_counter() - t0
        if plan is None or not plan.ok or elapsed > self.cfg.budget_s:
            self.failures += 1
            self._z_prev = None
            plan = self.fallback(state, stance_foot, stance_side, t_remaining, thrust_now, reach_shift=float(reach_shift),
                                 reason=reason if plan is None or not plan.ok else f"over budget: {elapsed * 1e3:.1f} ms")
        plan.solve_us = elapsed * 1e6
        self.last_plan = plan
        return plan

    def fallback(self, state, stance_foot, stance_side, t_remaining, thrust_now, reason: str = "",
                 reach_shift: float = 0.0) -> MpcPlan:
        """The extended capture point law: step to ``xi - (p' - p)`` with the present thrust held."""
        lip, c = self.lip, self.cfg
        s = np.asarray(state, float)
        f = np.clip(np.asarray(thrust_now, float), 0.0, lip.max_thrust)
        try:
            target = lip.capture_foothold(s[:2], s[2:], f[0], f[1])
            dcm = lip.capture_point(s[:2], s[2:], f[0], f[1])
        except ParameterError:
            f = np.zeros(2)
            target = lip.capture_foothold(s[:2], s[2:])
            dcm = lip.capture_point(s[:2], s[2:])
        swing_sign = -1.0 if stance_side == "left" else 1.0  # the swing foot is on the other side
        target[1] = s[1] + swing_sign * min(max(swing_sign * (target[1] - s[1]), c.min_width), c.max_width)
        target[0] = min(max(target[0], s[0] - c.reach_x - reach_shift), s[0] + c.reach_x - reach_shift)
        return MpcPlan(footholds=target[None, :], thrust=np.tile(f, (self.N, 1)), com=np.tile(s[:2], (self.N, 1)),
                       com_velocity=np.tile(s[2:], (self.N, 1)), dcm=dcm, ok=False, info={"status": "fallback", "reason": reason})

    def _schedule_layout(self, sched: np.ndarray, side: str) -> dict:
        """What a schedule and the stance side decide (cached: a walk has a few of them): the selection of each
        sample's pivot ``S``, the samples the stance foot carries, the footholds in use, the sample each lands at
        (``T_sel``), and each foothold's nominal width and lateral bounds (m)."""
        key = (sched.tobytes(), side)
        lay = self._layouts.get(key)
        if lay is not None:
            return lay
        c, N, n = self.cfg, self.N, self.n
        S = np.zeros((2 * N, 2 * n))
        k = np.arange(N)
        carried = sched > 0
        S[k[carried], 2 * (sched[carried] - 1)] = 1.0
        S[N + k[carried], 2 * (sched[carried] - 1) + 1] = 1.0
        n_used = int(sched.max())
        active = (np.arange(n) < n_used).astype(float)
        T_sel = np.zeros((n, N))
        other = "right" if side == "left" else "left"
        widths, lat_lo, lat_hi = np.zeros(n), np.zeros(n), np.zeros(n)
        for j in range(n):
            foot_side = other if j % 2 == 0 else side
            if j < n_used:
                T_sel[j, max(int(np.argmax(sched == j + 1)) - 1, 0)] = 1.0
            sign = 1.0 if foot_side == "left" else -1.0
            widths[j] = sign * c.nominal_width
            lat_lo[j], lat_hi[j] = (c.min_width, c.max_width) if sign > 0 else (-c.max_width, -c.min_width)
        lay = {"carried": carried, "free": k[~carried], "n_used": n_used, "active": active, "widths": widths,
               "lat_lo": lat_lo, "lat_hi": lat_hi,
               "S_columns": S.T.reshape(-1), "T_sel_columns": T_sel.T.reshape(-1)}  # column-major, as CasADi's
        for value in lay.values():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)  # shared by every tick with this schedule
        self._layouts[key] = lay
        return lay

    def _solve(self, s0, p0, side, t_rem, v_ref, lane, f_now, disturbance, reach_shift=0.0, lean_window=None) -> MpcPlan:
        c, lip, N, n, nz = self.cfg, self.lip, self.N, self.n, self.nz
        sched = self.schedule(t_rem)
        # the terminal capture cost asks for the steady gait's capture offset, not for a stop: walking at v with
        # steps of T, the capture point leads the stance foot by b0 = v T / (e^{wT} - 1) at touchdown, growing
        # as b0 e^{w tau} over the tau the last foothold has carried the pendulum by the horizon's end
        w0 = lip.omega()
        last_start = t_rem + (max(int(sched.max()), 1) - 1) * c.step_time if sched.max() > 0 else -t_rem
        tau = min(max(N * c.dt - last_start, 0.0), c.step_time) if sched.max() > 0 else N * c.dt
        b = v_ref * c.step_time / math.expm1(w0 * c.step_time) * math.exp(w0 * tau)
        if c.lateral_gait_offset:
            # laterally the steady gait alternates its feet +/- w about the CoM's path: the capture point lands
            # 2 w / (e^{wT} + 1) inside each new stance foot (toward the other foot) and grows from there
            n_last = int(sched.max())
            last_side = side if n_last == 0 or (n_last - 1) % 2 == 1 else ("right" if side == "left" else "left")
            inward = -1.0 if last_side == "left" else 1.0
            b = b + np.array([0.0, inward * 2.0 * c.nominal_width / (math.exp(w0 * c.step_time) + 1.0) * math.exp(w0 * tau)])
        v_ref = np.concatenate([v_ref, [lane], b, self.fan_max, [reach_shift]])
        lay = self._schedule_layout(sched, side)
        carried, n_used, active = lay["carried"], lay["n_used"], lay["active"]
        widths, lat_lo, lat_hi = lay["widths"], lay["lat_lo"], lay["lat_hi"]
        e0 = np.zeros(2 * N)
        e0[lay["free"]] = p0[0]
        e0[N + lay["free"]] = p0[1]
        if self._z_prev is not None:
            z_bar = self._z_prev
        else:
            z_bar = np.zeros(nz)
            z_bar[0:2 * n:2] = s0[0]
            z_bar[1:2 * n:2] = s0[1] + widths
            z_bar[2 * n:2 * n + N] = f_now[0]
            z_bar[2 * n + N:] = f_now[1]
        top = min(lip.mass * lip.g - c.min_normal_force, c.max_collective_fraction * lip.mass * lip.g)
        # keep the linearization point where the model is defined (the feet keep pushing: g_eff > 0)
        z_bar = z_bar.copy()
        np.minimum(z_bar[2 * n:2 * n + N], self.fan_max[0], out=z_bar[2 * n:2 * n + N])
        np.minimum(z_bar[2 * n + N:], self.fan_max[1], out=z_bar[2 * n + N:])
        total = z_bar[2 * n:2 * n + N] + z_bar[2 * n + N:]
        scale = np.where(total > top, top / np.maximum(total, 1e-9), 1.0)
        z_bar[2 * n:2 * n + N] *= scale
        z_bar[2 * n + N:] *= scale
        if f_now.sum() > top:
            f_now = f_now * (top / f_now.sum())
        if c.form == "qp":  # the thrust-gravity coupling held: the collective is the linearization's
            held = np.minimum(z_bar[2 * n:2 * n + N] + z_bar[2 * n + N:], top)
            held_hi = held
        else:
            floor = min(c.min_collective_fraction * lip.mass * lip.g, top, float(self.fan_max.sum()))
            # reachable from the thrust acting now within the rate limit (two fans), else the QP is infeasible
            reach = float(f_now.sum()) + self._rate_reach
            held, held_hi = np.minimum(floor, reach), np.full(N, top)
        lean_lo, lean_hi = np.full(N, -1e3), np.full(N, 1e3)
        if lean_window is not None:  # the present stance foot's samples are what they are: only the footholds' are bounded
            lean_lo[carried], lean_hi[carried] = lean_window
        t0 = time.perf_counter()
        packed = self._params
        x0 = self._param_slices[0]
        packed[x0.start:x0.start + 4], packed[x0.start + 4:x0.stop] = s0, disturbance
        for sl, a in zip(self._param_slices[1:], (lay["S_columns"], e0, z_bar, v_ref, f_now, lay["T_sel_columns"], widths,
                                                  lat_lo, lat_hi, active, held, held_hi, lean_lo, lean_hi)):
            packed[sl] = a  # column-major, as CasADi stores a matrix
        self._evaluate()
        qp_us = (time.perf_counter() - t0) * 1e6
        z, viol, X = self._outputs[0].copy(), float(self._outputs[1][0]), self._outputs[2]  # (com, com_velocity copy X)
        viol = viol if math.isfinite(float(z.sum())) else math.inf  # a NaN or inf anywhere in z makes the sum one
        ok = viol < 1e-4  # the solution meets every constraint (a failed solve does not)
        info = {"status": "solved" if ok else f"violates its constraints by {viol:.2e}", "qp_us": qp_us,
                "n_steps": n_used, "violation": viol}
        if not ok:
            return MpcPlan(np.zeros((0, 2)), np.zeros((N, 2)), np.zeros((N, 2)), np.zeros((N, 2)), np.zeros(2), ok=False, info=info)
        self._z_prev = z
        thrust = np.ascontiguousarray(z[2 * n:].reshape(2, N).T)
        dcm = lip.capture_point(s0[:2], s0[2:], *thrust[0])
        return MpcPlan(footholds=z[:2 * n].reshape(n, 2)[:max(n_used, 1)], thrust=thrust,
                       com=np.ascontiguousarray(X[:2 * N].reshape(2, N).T),
                       com_velocity=np.ascontiguousarray(X[2 * N:].reshape(2, N).T),
                       dcm=dcm, ok=True, info=info)

    def reset(self) -> None:
        self._z_prev = None

"""Solving the whole-body QP: DAQP (direct) by default, proxsuite (warm-started), or any qpsolvers backend.

The default was chosen by measurement (``benchmarks/qp_solvers.py``, on thousands of QPs from a
pushed stand): DAQP's dual active set solves these 26-variable problems in about 3 us plus about
15 us of set-up, proxsuite's dense solver (warm-started, equilibration kept) takes about 65 us.

A solve is accepted when the solver reports success, the solution is finite, and it satisfies every
constraint to ``tolerance``. Otherwise the solution is marked failed and :func:`diagnose` names the
constraint set that could not be met: it re-solves with one set relaxed at a time, and the first set
whose relaxation makes the problem solvable is the one reported.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import proxsuite
import qpsolvers

from harpy_wbc.errors import ParameterError
from harpy_wbc.wbc.problem import BIG, WbcProblem

SOLVERS = ("daqp", "proxsuite") + tuple(f"qpsolvers:{name}" for name in qpsolvers.available_solvers)
_DAQP_EQUALITY = 5  # DAQP's sense flag for an equality (active and immutable)


@dataclass
class WbcSolution:
    """The QP's answer, in physical quantities (SI units).

    Attributes:
        ok: the solve succeeded and satisfies every constraint.
        dv: joint-space accelerations; forces: ground force per foot (2 x 3, world, N);
        thrust: per thruster (t_x, t_z) in its frame (N); torque: the six joint torques (N m);
        thrust_command: per fan the command (N) that makes the lagged fan produce ``|thrust|``;
        gimbal: per fan the tilt about its y axis (rad); diagnosis: why a failed solve failed.
        Per-task residuals: :func:`task_residuals`.
    """

    ok: bool
    status: str
    x: np.ndarray
    dv: np.ndarray = field(default_factory=lambda: np.zeros(0))
    forces: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    thrust: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(6))
    thrust_command: np.ndarray = field(default_factory=lambda: np.zeros(2))
    gimbal: np.ndarray = field(default_factory=lambda: np.zeros(2))
    stop_forces: np.ndarray = field(default_factory=lambda: np.zeros(2))
    diagnosis: str | None = None
    tasks: dict = field(default_factory=dict)
    solve_us: float = 0.0


def constraint_violation(problem: WbcProblem, x: np.ndarray) -> float:
    """Largest violation of any constraint by ``x`` (in the constraints' own units)."""
    if problem.G is not None:
        r = problem.G @ x
        return float(max((problem.glo - r).max(), (r - problem.gup).max(), (problem.lb - x).max(),
                         (x - problem.ub).max(), 0.0))
    eq = np.abs(problem.A @ x - problem.b).max(initial=0.0)
    cx = problem.C @ x
    ineq = max(np.max(problem.l - cx, initial=0.0), np.max(cx - problem.u, initial=0.0))
    box = max(np.max(problem.lb - x, initial=0.0), np.max(x - problem.ub, initial=0.0))
    return float(max(eq, ineq, box))


def _finite(a: np.ndarray) -> np.ndarray:
    return np.clip(a, -BIG, BIG)


class WbcSolver:
    """Solves :class:`WbcProblem` s; keeps proxsuite's workspace for warm starts.

    Args:
        solver: ``"proxsuite"`` (direct, warm-started) or a qpsolvers backend name (``"proxqp"``,
            ``"daqp"``, ``"osqp"``, ...).
        tolerance: accepted constraint violation.
        max_thrust: the fans' largest thrust command (N).
        gimbal_range: the gimbals' largest tilt (rad).
        tau_max: the joint torques' clip (N m; none when None).
    """

    def __init__(self, solver: str = "daqp", tolerance: float = 1e-5, max_thrust: float = 53.0,
                 gimbal_range: float = 0.5, tau_max: float | None = None):
        if solver in qpsolvers.available_solvers and solver not in ("daqp", "proxsuite"):
            solver = f"qpsolvers:{solver}"
        if solver not in SOLVERS:
            raise ParameterError(f"unknown QP solver {solver!r} (available: {', '.join(SOLVERS)})")
        self.solver = solver
        self.tolerance = tolerance
        self.max_thrust = max_thrust
        self.tau_max = tau_max  # the joint torques' clip (N m; the compiled solve clips to the builder's own)
        self.gimbal_range = gimbal_range
        self._qp = None

    def _solve_native(self, p: WbcProblem) -> WbcSolution:
        """DAQP called from C++ on the builder's own buffers, the command unpacked there too."""
        n = p.H.shape[0]
        out = np.empty(n + 12)  # a fresh record each tick: x, then [torque, thrust command, gimbal, violation, iterations]
        x, sol = out[:n], out[n:]
        t0 = time.perf_counter()
        flag = p.native[0].solve(x, sol, self.max_thrust, self.gimbal_range)
        solve_us = (time.perf_counter() - t0) * 1e6
        if flag != 1:
            status = f"daqp exit flag {flag}"
        elif not sol[10] <= self.tolerance:  # NaN-safe
            status = f"solved, but the solution violates its constraints by {sol[10]:.2e}"
        else:  # the torque, thrust and gimbal commands come clipped to their limits
            return _solved(p, x, sol[0:6], sol[6:8], sol[8:10], "solved", solve_us)
        return WbcSolution(ok=False, status=status, x=x, diagnosis=diagnose(p, self), solve_us=solve_us)

    def _proxsuite(self, p: WbcProblem) -> tuple[np.ndarray, bool, str]:
        n, n_eq, n_in = p.H.shape[0], p.A.shape[0], p.C.shape[0]
        args = (p.H, p.g, p.A, p.b, p.C, _finite(p.l), _finite(p.u), _finite(p.lb), _finite(p.ub))
        if self._qp is None or self._qp.model.dim != n or self._qp.model.n_eq != n_eq or self._qp.model.n_in != n_in:
            self._qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in, True)
            self._qp.settings.eps_abs = 1e-7
            self._qp.settings.eps_rel = 0.0
            self._qp.settings.max_iter = 200
            self._qp.settings.primal_infeasibility_solving = False
            self._qp.init(*args)
            self._qp.solve()  # the first solve starts cold: proxsuite crashes warm-starting from no result
            self._qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        else:
            # keep the first tick's equilibration: recomputing it costs ~190 us of a ~30 us solve
            self._qp.update(*args, update_preconditioner=False)
            self._qp.solve()
        status = self._qp.results.info.status
        return self._qp.results.x.copy(), status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED, str(status)

    def _daqp(self, p: WbcProblem) -> tuple[np.ndarray, bool, str]:
        import daqp

        if p.G is not None:
            G, lo, up = p.G, p.glo, p.gup
        else:
            G = np.vstack([p.A, p.C])
            lo = _finite(np.concatenate([p.b, p.l]))
            up = _finite(np.concatenate([p.b, p.u]))
        n, n_eq = p.H.shape[0], p.A.shape[0]
        bu = np.concatenate([p.ub, up])
        bl = np.concatenate([p.lb, lo])
        sense = np.zeros(bu.size, dtype=np.int32)
        sense[n:n + n_eq] = _DAQP_EQUALITY
        x, _, flag, _ = daqp.solve(p.H, p.g, G, bu, bl, sense)
        return np.asarray(x, dtype=float), flag == 1, "solved" if flag == 1 else f"daqp exit flag {flag}"

    def _qpsolvers(self, p: WbcProblem, solver: str) -> tuple[np.ndarray, bool, str]:
        real_l, real_u = p.l > -BIG / 2, p.u < BIG / 2
        G = np.vstack([p.C[real_u], -p.C[real_l]])
        h = np.concatenate([p.u[real_u], -p.l[real_l]])
        lb = np.where(p.lb > -BIG / 2, p.lb, -np.inf)
        ub = np.where(p.ub < BIG / 2, p.ub, np.inf)
        problem = qpsolvers.Problem(p.H, p.g, G, h, p.A, p.b, lb, ub)
        options = {"eps_abs": 1e-7, "eps_rel": 0.0} if solver == "osqp" else {}
        try:
            sol = qpsolvers.solve_problem(problem, solver=solver, **options)
        except Exception as exc:  # a backend's own error: report it, never raise in the loop
            return np.full(p.H.shape[0], np.nan), False, f"{solver} raised {type(exc).__name__}: {exc}"
        if not sol.found or sol.x is None:
            return np.full(p.H.shape[0], np.nan), False, f"{solver}: no solution found"
        return np.asarray(sol.x, dtype=float), True, "solved"

    def _raw(self, p: WbcProblem, solver: str | None = None) -> tuple[np.ndarray, bool, str]:
        solver = solver or self.solver
        if solver == "daqp":
            return self._daqp(p)
        if solver == "proxsuite":
            return self._proxsuite(p)
        return self._qpsolvers(p, solver.split(":", 1)[1])

    def solve(self, p: WbcProblem) -> WbcSolution:
        native = p.native
        if native is not None and self.solver == "daqp":
            G, glo, gup, lb, ub, H, g = native[1]  # solved in place only if the record still holds the buffers
            if p.G is G and p.glo is glo and p.gup is gup and p.lb is lb and p.ub is ub and p.H is H and p.g is g:
                return self._solve_native(p)
        t0 = time.perf_counter()
        x, ok, status = self._raw(p)
        solve_us = (time.perf_counter() - t0) * 1e6
        if ok:
            violation = constraint_violation(p, x)  # NaN-safe: a NaN makes it NaN, which fails the test
            if not violation <= self.tolerance:
                ok, status = False, f"{status}, but the solution violates its constraints by {violation:.2e}"
        if not ok:
            self._qp = None  # do not warm-start from a failed solve
            return WbcSolution(ok=False, status=status, x=x, diagnosis=diagnose(p, self), solve_us=solve_us)
        return self.unpack(p, x, status, solve_us)

    def unpack(self, p: WbcProblem, x: np.ndarray, status: str = "solved", solve_us: float = 0.0) -> WbcSolution:
        T, t0 = p.torque_map
        thrust = x[p.layout.thrusts].reshape(2, 2)
        beta, prev = p.thrust_lag
        magnitude = np.sqrt((thrust * thrust).sum(axis=1))
        beta = np.asarray(beta, dtype=float)
        command = np.where(beta < 1.0, (magnitude - beta * prev) / np.where(beta < 1.0, 1.0 - beta, 1.0), magnitude)
        g_max, t_max = self.gimbal_range, self.max_thrust
        # the gimbal commands are kept in the angles the servos reach this tick (``p.gimbal_bounds``): a fan under
        # 1 mN of thrust, whose direction the QP leaves free, turns toward 0 as far as it can (as the compiled solve)
        reach = [(-g_max, g_max)] * 2 if p.gimbal_bounds is None else p.gimbal_bounds.tolist()
        gimbal = [min(max(min(max(math.atan2(tx, tz), -g_max), g_max) if tz > 1e-3 else 0.0, lo), hi)
                  for (tx, tz), (lo, hi) in zip(thrust.tolist(), reach)]
        torque = T @ x + t0 if self.tau_max is None else np.clip(T @ x + t0, -self.tau_max, self.tau_max)
        return _solved(p, x, torque, np.array([min(max(c, 0.0), t_max) for c in command]), np.array(gimbal), status,
                       solve_us)


def _solved(p: WbcProblem, x: np.ndarray, torque, thrust_command, gimbal, status: str, solve_us: float) -> WbcSolution:
    """A successful solution record: ``x`` split by the problem's layout, with the command it makes."""
    L = p.layout  # (the record's fields positional: this runs every tick)
    return WbcSolution(True, status, x, x[L.dv], x[L.forces].reshape(2, 3), x[L.thrusts].reshape(2, 2), torque,
                       thrust_command, gimbal, x[L.stop(0):L.stop(1) + 1], None, {}, solve_us)


def task_residuals(p: WbcProblem, x: np.ndarray) -> dict:
    """Per task, the weighted residual norm ``sqrt(w) |A x - b|`` of a solution (for logs and tests)."""
    K, k = p.task_rows
    L = p.layout
    r = K @ x[L.dv] - k
    out = {name: float(np.linalg.norm(r[rows])) for name, (rows, _) in p.tasks.items() if rows is not None}
    f = x[L.force(0).start:L.force(1).stop]
    t = x[L.thrust(0).start:L.thrust(1).stop]
    out["force_regularization"] = float(math.sqrt(p.tasks["force_regularization"][1]) * np.linalg.norm(f))
    out["thrust_effort"] = float(math.sqrt(p.tasks["thrust_effort"][1]) * np.linalg.norm(t))
    return out


def relaxed(p: WbcProblem, name: str) -> WbcProblem:
    """A copy of ``p`` without the constraint set ``name`` (a key of eq_rows or in_rows, "joint_limits", "bounds")."""
    import copy

    q = copy.copy(p)
    q.A, q.b, q.C, q.l, q.u, q.lb, q.ub = p.A.copy(), p.b.copy(), p.C.copy(), p.l.copy(), p.u.copy(), p.lb.copy(), p.ub.copy()
    q.H, q.g = p.H.copy(), p.g.copy()
    q.G = q.glo = q.gup = None  # the relaxed copy is solved from A, b, C, l, u
    q.native = None
    if name in p.eq_rows:
        rows = p.eq_rows[name]
        q.A[rows] = 0.0
        q.b[rows] = 0.0
    elif name in p.in_rows:
        rows = p.in_rows[name]
        q.l[rows] = -BIG
        q.u[rows] = BIG
    elif name == "joint_limits":
        q.lb[p.layout.dv] = -BIG
        q.ub[p.layout.dv] = BIG
    elif name == "bounds":
        q.lb[:] = -BIG
        q.ub[:] = BIG
    else:
        raise ParameterError(f"no constraint set {name!r} in the problem")
    return q


def diagnose(p: WbcProblem, solver: WbcSolver) -> str:
    """Name the constraint set whose relaxation makes ``p`` solvable (or say none does)."""
    groups = list(p.in_rows) + ["joint_limits"] + [k for k in p.eq_rows if k != "dynamics"] + ["bounds"]
    for name in groups:
        q = relaxed(p, name)
        x, ok, _ = WbcSolver(solver.solver)._raw(q)
        if ok and np.all(np.isfinite(x)) and constraint_violation(q, x) <= solver.tolerance:
            return f"infeasible: the '{name}' constraints cannot be met together with the rest"
    return "infeasible even with any one constraint set relaxed (the dynamics cannot be met)"

"""Solving the whole-body QP: proxsuite (warm-started) by default, any qpsolvers backend by name.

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
from harpy_wbc.wbc.problem import WbcProblem

BIG = 1e20
SOLVERS = ("proxsuite",) + tuple(qpsolvers.available_solvers)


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
    """

    def __init__(self, solver: str = "proxsuite", tolerance: float = 1e-5, max_thrust: float = 53.0,
                 gimbal_range: float = 0.5):
        if solver not in SOLVERS:
            raise ParameterError(f"unknown QP solver {solver!r} (available: {', '.join(SOLVERS)})")
        self.solver = solver
        self.tolerance = tolerance
        self.max_thrust = max_thrust
        self.gimbal_range = gimbal_range
        self._qp = None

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

    def _qpsolvers(self, p: WbcProblem, solver: str) -> tuple[np.ndarray, bool, str]:
        finite_l, finite_u = np.isfinite(p.l), np.isfinite(p.u)
        G = np.vstack([p.C[finite_u], -p.C[finite_l]])
        h = np.concatenate([p.u[finite_u], -p.l[finite_l]])
        problem = qpsolvers.Problem(p.H, p.g, G, h, p.A, p.b, _finite(p.lb), _finite(p.ub))
        try:
            sol = qpsolvers.solve_problem(problem, solver=solver)
        except Exception as exc:  # a backend's own error: report it, never raise in the loop
            return np.full(p.H.shape[0], np.nan), False, f"{solver} raised {type(exc).__name__}: {exc}"
        if not sol.found or sol.x is None:
            return np.full(p.H.shape[0], np.nan), False, f"{solver}: no solution found"
        return np.asarray(sol.x, dtype=float), True, "solved"

    def _raw(self, p: WbcProblem, solver: str | None = None) -> tuple[np.ndarray, bool, str]:
        solver = solver or self.solver
        return self._proxsuite(p) if solver == "proxsuite" else self._qpsolvers(p, solver)

    def solve(self, p: WbcProblem) -> WbcSolution:
        t0 = time.perf_counter()
        x, ok, status = self._raw(p)
        solve_us = (time.perf_counter() - t0) * 1e6
        if ok and (not np.all(np.isfinite(x)) or constraint_violation(p, x) > self.tolerance):
            ok, status = False, f"{status}, but the solution violates its constraints by {constraint_violation(p, x):.2e}"
        if not ok:
            self._qp = None  # do not warm-start from a failed solve
            return WbcSolution(ok=False, status=status, x=x, diagnosis=diagnose(p, self), solve_us=solve_us)
        return self.unpack(p, x, status, solve_us)

    def unpack(self, p: WbcProblem, x: np.ndarray, status: str = "solved", solve_us: float = 0.0) -> WbcSolution:
        L = p.layout
        T, t0 = p.torque_map
        thrust = np.array([x[L.thrust(0)], x[L.thrust(1)]])
        beta, prev = p.thrust_lag
        magnitude = np.linalg.norm(thrust, axis=1)
        command = (magnitude - beta * prev) / (1.0 - beta) if beta < 1.0 else magnitude
        gimbal = np.array([math.atan2(tx, tz) if tz > 1e-9 else 0.0 for tx, tz in thrust])
        return WbcSolution(
            ok=True, status=status, x=x, dv=x[L.dv].copy(),
            forces=np.array([x[L.force(0)], x[L.force(1)]]), thrust=thrust, torque=T @ x + t0,
            thrust_command=np.clip(command, 0.0, self.max_thrust),
            gimbal=np.clip(gimbal, -self.gimbal_range, self.gimbal_range),
            stop_forces=np.array([x[L.stop(0)], x[L.stop(1)]]), solve_us=solve_us)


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
    if name in p.eq_rows:
        rows = p.eq_rows[name]
        q.A[rows] = 0.0
        q.b[rows] = 0.0
    elif name in p.in_rows:
        rows = p.in_rows[name]
        q.l[rows] = -np.inf
        q.u[rows] = np.inf
    elif name == "joint_limits":
        q.lb[p.layout.dv] = -np.inf
        q.ub[p.layout.dv] = np.inf
    elif name == "bounds":
        q.lb[:] = -np.inf
        q.ub[:] = np.inf
    else:
        raise ParameterError(f"no constraint set {name!r} in the problem")
    return q


def diagnose(p: WbcProblem, solver: WbcSolver) -> str:
    """Name the constraint set whose relaxation makes ``p`` solvable (or say none does)."""
    groups = list(p.in_rows) + ["joint_limits"] + [k for k in p.eq_rows if k != "dynamics"] + ["bounds"]
    for name in groups:
        q = relaxed(p, name)
        x, ok, _ = WbcSolver(solver.solver if solver.solver != "proxsuite" else "proxsuite")._raw(q)
        if ok and np.all(np.isfinite(x)) and constraint_violation(q, x) <= solver.tolerance:
            return f"infeasible: the '{name}' constraints cannot be met together with the rest"
    return "infeasible even with any one constraint set relaxed (the dynamics cannot be met)"

#!/usr/bin/env python3
"""Which QP backend for the whole-body QP: time each on the same QPs of a pushed stand.

    .venv/bin/python benchmarks/qp_solvers.py [N]
"""

import sys
import time

import numpy as np

from harpy_wbc.bench import _wbc_controller, record_states
from harpy_wbc.model.robot import load_harpy
from harpy_wbc.wbc.solve import WbcSolver


def main(n: int) -> None:
    robot = load_harpy()
    states = record_states(n)
    controller = _wbc_controller(robot, True)
    problems = []
    for m in states:
        controller(m)
        state = controller.state
        refs = controller.reference(m.t, state)
        refs = controller.governor(m.t, state, refs)
        refs.thrust_prev = np.column_stack([np.zeros(2), m.thrust])
        problem = controller.builder.build(state, refs)
        problems.append({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in problem.__dict__.items()})
    from harpy_wbc.wbc.problem import WbcProblem

    for name in ("daqp", "proxsuite", "qpsolvers:proxqp", "qpsolvers:daqp", "qpsolvers:osqp"):
        solver = WbcSolver(name)
        times, fails = [], 0
        for fields in problems:
            p = WbcProblem(**fields)
            t0 = time.perf_counter()
            sol = solver.solve(p)
            times.append(time.perf_counter() - t0)
            fails += not sol.ok
        t = np.array(times) * 1e6
        print(f"{name:18s} median {np.median(t):8.1f} us  p99 {np.percentile(t, 99):8.1f} us  failures {fails}/{len(problems)}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1000)

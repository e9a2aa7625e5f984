#!/usr/bin/env python3
"""How smooth the fans' commands are: tick-to-tick command change, and the share of ticks at the bounds.

    .venv/bin/python benchmarks/thrust_command_smoothness.py        # walk, slope 30 deg, jump, lunar: about 40 s

The QP chooses the thrust each fan makes one tick later; the command is what makes the lagged fan produce it,
``(|t| - beta |t_prev|) / (1 - beta)`` (beta = 0.98 per 2 ms tick), so a 0.5 N change of thrust in a tick asks for a
command 25 N away. Prints, per scenario: the rms and the 99th percentile of ``|cmd_k - cmd_{k-1}|`` (N), the
share of ticks with a fan commanded at 0 or at 53 N while it makes 1-52 N (slewing at the lag's rate), the share
of ticks whose command change reverses the last one's by more than 5 N both ways (a tick-to-tick chatter), and the
success metric.

Measured walking: 9.3 N rms and 10 % of the ticks at a bound, mostly spin-downs at the lag's rate
(command 0) after the MPC's thrust plan steps down; the thrust itself moves smoothly. A command-rate cost in the QP
(``((u.t - T_hold) / (1 - beta))^2``, tried at weights 1e-4 to 1e-2) took the rms to 7.7 N at most and was not kept.
"""

from __future__ import annotations

import numpy as np

from harpy_wbc import scenarios

CASES = (("walk", {}, 6.0), ("slope", {"slope_deg": 30}, None), ("jump", {}, None), ("lunar", {}, 6.0))


def smoothness(log, max_thrust: float = 53.0) -> dict:
    cmd, thrust = log.thrust_cmd, log.thrust
    step = np.abs(np.diff(cmd, axis=0))
    middle = (thrust[1:] > 1.0) & (thrust[1:] < max_thrust - 1.0)
    at_bound = middle & ((cmd[1:] <= 1e-6) | (cmd[1:] >= max_thrust - 1e-6))
    change = np.diff(cmd, axis=0)
    reversal = (np.abs(change[1:]) > 5.0) & (np.abs(change[:-1]) > 5.0) & (np.sign(change[1:]) != np.sign(change[:-1]))
    return {"rms_step_n": float(np.sqrt(np.mean(step ** 2))), "p99_step_n": float(np.percentile(step, 99)),
            "bang_share": float(at_bound.sum() / max(middle.sum(), 1)), "reversal_share": float(reversal.mean())}


def main() -> None:
    print("| scenario | rms step (N) | p99 step (N) | ticks at 0 or 53 N while making 1-52 N | reversals > 5 N | success |")
    print("|---|---|---|---|---|---|")
    for name, params, duration in CASES:
        result = scenarios.run(name, params, duration=duration)
        s = smoothness(result.log)
        print(f"| {name} {params or ''} | {s['rms_step_n']:.2f} | {s['p99_step_n']:.1f} | {100 * s['bang_share']:.0f} % | "
              f"{100 * s['reversal_share']:.1f} % | {result.metrics['success']} |")


if __name__ == "__main__":
    main()

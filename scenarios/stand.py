#!/usr/bin/env python3
"""Torque-controlled standing under the whole-body QP, with a 2 N s push (``harpy-wbc run stand``).

    .venv/bin/python scenarios/stand.py                # writes out/stand/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/stand")
result = scenarios.run("stand", {"push_ns": 2.0, "push_time": 1.0, "push_direction_deg": 0.0}, duration=4.0)
m = result.metrics
print(f"success {m['success']}, peak thrust {m['thrust_max_n']} N, max foot slip {m['max_foot_slip_m']} m")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

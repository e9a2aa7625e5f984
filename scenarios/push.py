#!/usr/bin/env python3
"""Walking in place, a 2 N s push forward, thrusters and legs together (``harpy-wbc run push``).

    .venv/bin/python scenarios/push.py                # writes out/push/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/push")
result = scenarios.run("push", {"impulse_ns": 2.0, "direction_deg": 0.0, "thrusters": True}, duration=7.0)
m = result.metrics
print(f"recovered {m['recovered']}, max foot slip {m['max_foot_slip_m']} m, peak thrust {m['thrust_max_n']} N")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

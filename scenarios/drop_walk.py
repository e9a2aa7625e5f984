#!/usr/bin/env python3
"""The thesis's Simscape result in MuJoCo: Harpy dropped from 0.5 m, walking from 0.1 s.

Same as ``harpy-wbc run drop-walk``, through the Python API. Pitch and yaw are held by a gantry as in
the thesis's Simscape model; the roll PID drives the thrusters.

    .venv/bin/python scenarios/drop_walk.py            # writes out/drop-walk/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/drop-walk")
result = scenarios.run("drop-walk", {"step_length": 0.08, "period": 0.6}, duration=5.0)  # m, s; 5 s simulated
m = result.metrics
print(f"success {m['success']}, fell {m['fell']}, distance {m['distance_m']} m")
print(f"steady thrust per fan {m['steady_thrust_mean_n']} N (thesis: about {m['thesis_thrust_n']} N)")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

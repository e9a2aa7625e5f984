#!/usr/bin/env python3
"""Walk at 0.5 m/s for 20 s on flat ground, the full stack MPC -> ERG -> whole-body QP (``harpy-wbc run walk``).

    .venv/bin/python scenarios/walk.py                # writes out/walk/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/walk")
result = scenarios.run("walk", {"speed": 0.5}, duration=20.0)
m = result.metrics
print(f"success {m['success']}, mean speed {m['mean_speed_mps']} m/s, thrust energy {m['thrust_energy_j']} J, CoT {m['cost_of_transport']}")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

#!/usr/bin/env python3
"""Walk up a 15 deg slope (``harpy-wbc run slope``).

    .venv/bin/python scenarios/slope.py                # writes out/slope/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/slope")
result = scenarios.run("slope", {"slope_deg": 15.0}, duration=14.0)
m = result.metrics
print(f"success {m['success']}, {m['distance_along_slope_m']} m along the slope, thrust energy {m['thrust_energy_j']} J")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

#!/usr/bin/env python3
"""Walk up a 30 deg slope, the fans pushing uphill past the friction angle (``harpy-wbc run slope``).

    .venv/bin/python scenarios/slope.py                # writes out/slope/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/slope")
result = scenarios.run("slope", {"slope_deg": 30.0}, duration=14.0)
m = result.metrics
print(f"success {m['success']}, {m['distance_along_slope_m']} m along the slope, fans pushing up to {m['fan_push_deg']} deg, thrust energy {m['thrust_energy_j']} J")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

#!/usr/bin/env python3
"""Walk up to a 0.5 m box, jump over it with the fans and the legs, land, walk on (``harpy-wbc run jump``).

    .venv/bin/python scenarios/jump.py                # writes out/jump/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/jump")
result = scenarios.run("jump", {"obstacle_height_m": 0.5})
m = result.metrics
print(f"success {m['success']}, cleared {m['cleared']}, landed at {m['landing_time_s']} s, "
      f"landing peak GRF {m['landing_peak_grf_n']} N, fan energy {m['thrust_energy_j']} J")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

#!/usr/bin/env python3
"""Walking with the fans cancelling 83 % of the weight (the LLRV's share) (``harpy-wbc run lunar``).

    .venv/bin/python scenarios/lunar.py                # writes out/lunar/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/lunar")
result = scenarios.run("lunar", {"gravity_fraction": 0.17}, duration=10.0)
m = result.metrics
print(f"effective gravity {m['effective_gravity_mps2']} m/s^2 (target {m['target_gravity_mps2']}), thrust energy {m['thrust_energy_j']} J")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

#!/usr/bin/env python3
"""The thesis's rig experiment in MuJoCo: trot in place, a lateral push, capture-point footholds.

Same as ``harpy-wbc run trot-capture``, through the Python API.

    .venv/bin/python scenarios/trot_capture.py         # writes out/trot-capture/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/trot-capture")
push = {"push_ns": 1.5, "push_time": 2.0, "push_direction_deg": 90.0}  # N s, s, deg (90 = to the left)
result = scenarios.run("trot-capture", push, duration=5.0)
m = result.metrics
print(f"recovered {m['recovered']}, fell {m['fell']}, largest capture offset {m['max_capture_offset_m']} m")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

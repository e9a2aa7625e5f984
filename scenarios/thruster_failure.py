#!/usr/bin/env python3
"""The left fan stops at 3 s while walking (``harpy-wbc run thruster-failure``).

    .venv/bin/python scenarios/thruster_failure.py                # writes out/thruster-failure/{metrics.json, replay.html, *.png}
"""

import json
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

out = Path("out/thruster-failure")
result = scenarios.run("thruster-failure", {"fail": "left", "fail_time": 3.0}, duration=10.0)
m = result.metrics
print(f"success {m['success']}, failure found after {m['detected_after_s']} s, walked {m['distance_after_failure_m']} m after it")

write_plots(result, out)
write_replay(result, out / "replay.html")
(out / "metrics.json").write_text(json.dumps(m, indent=2))

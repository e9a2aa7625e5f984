#!/usr/bin/env python3
"""Regenerate the figures and replays the docs show (docs/figures/NAME/*.png, docs/replays/NAME.html).

Usage: python scripts/make_doc_figures.py [NAME ...]   (default: every documented run)
"""

import contextlib
import io
import json
import sys
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

DOCS = Path(__file__).resolve().parents[1] / "docs"
RUNS = {
    "drop-walk": ("drop-walk", {}),
    "trot-capture": ("trot-capture", {"push_ns": 1.5}),
    "stand": ("stand", {"push_ns": 2.0}),
}


def main(names) -> int:
    for name in names or RUNS:
        scenario, overrides = RUNS[name]
        result = scenarios.run(scenario, overrides)
        write_plots(result, DOCS / "figures" / name)
        with contextlib.redirect_stdout(io.StringIO()):
            write_replay(result, DOCS / "replays" / f"{name}.html")
        metrics = {k: v for k, v in result.metrics.items() if k not in ("wall_time_s", "realtime_factor", "controller_tick_us")}
        (DOCS / "figures" / name / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        print(f"{name}: success {result.metrics['success']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

#!/usr/bin/env python3
"""Whole-body QP timing with its breakdown (the same figures as ``harpy-wbc bench``).

    .venv/bin/python benchmarks/wbc_tick.py [TICKS]
"""

import json
import sys

from harpy_wbc.bench import run_bench

if __name__ == "__main__":
    ticks = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    print(json.dumps(run_bench(ticks, progress=True), indent=2))

"""A campaign's results: a Parquet dataset under ``DIR/runs/``, one row per run, written as runs finish.

Each flush writes one part file under a temporary name and renames it, so the dataset is valid whenever the
sweep stops (Ctrl-C included). Columns: ``run_key``, ``scenario``, ``seed``, ``duration_s``, each key as
``param_<key>``, every metric flattened to a named column (``thrust_max_n_left``, ``controller_tick_us_median``,
``provenance_version``), and ``error`` (the exception of a run that raised, or None).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from harpy_wbc.world import SIDES

RUNS_DIR = "runs"


def flatten(prefix: str, value, out: dict) -> None:
    """Nested metrics as flat named columns: dicts by key, pairs by side, other lists as JSON text."""
    if isinstance(value, dict):
        for key, item in value.items():
            flatten(f"{prefix}_{key}" if prefix else str(key), item, out)
    elif isinstance(value, (list, tuple)):
        if len(value) == 2 and all(isinstance(v, (int, float)) or v is None for v in value):
            for side, item in zip(SIDES, value):
                out[f"{prefix}_{side}"] = item
        else:
            out[prefix] = json.dumps(value)
    else:
        out[prefix] = value


def run_row(run, metrics: dict | None, error: str | None, wall_time_s: float) -> dict:
    """The table's row of one run."""
    row = {"run_key": run.key, "scenario": run.scenario, "seed": run.seed, "duration_s": run.duration,
           "error": error, "run_wall_time_s": round(wall_time_s, 3)}
    for key, value in run.params.items():
        row[f"param_{key}"] = value
    if metrics is not None:
        flatten("", {k: v for k, v in metrics.items() if k not in ("params", "scenario", "seed")}, row)
    else:
        row.update(success=False, fell=None, failure_reason=f"error: {error}")
    return row


def done_keys(directory: str | Path) -> set[str]:
    """The run keys the table under ``directory`` holds already."""
    import pyarrow.parquet as pq

    keys: set[str] = set()
    for part in sorted((Path(directory) / RUNS_DIR).glob("part-*.parquet")):
        keys.update(pq.read_table(part, columns=["run_key"]).column("run_key").to_pylist())
    return keys


def write_part(directory: str | Path, rows: list[dict]) -> Path | None:
    """Append ``rows`` to the table as one part file (written under a temporary name, then renamed)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not rows:
        return None
    folder = Path(directory) / RUNS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    names = list(dict.fromkeys(name for row in rows for name in row))
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) or v is None for v in values) and any(
                isinstance(v, float) for v in values):
            values = [None if v is None else float(v) for v in values]  # ints and floats mixed: one float column
        columns[name] = values
    table = pa.table(columns)
    index = len(list(folder.glob("part-*.parquet")))
    while (folder / f"part-{index:05d}.parquet").exists():
        index += 1
    final = folder / f"part-{index:05d}.parquet"
    temporary = folder / f".part-{index:05d}.{os.getpid()}.partial"
    pq.write_table(table, temporary)
    os.replace(temporary, final)
    return final


def read_table(directory: str | Path):
    """The whole table (a ``pyarrow.Table``; parts with different columns are unified, missing cells null)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = sorted((Path(directory) / RUNS_DIR).glob("part-*.parquet"))
    if not parts:
        return pa.table({})
    return pa.concat_tables([pq.read_table(p) for p in parts], promote_options="permissive")

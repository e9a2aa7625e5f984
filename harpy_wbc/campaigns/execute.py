"""Run a campaign on Dask: a local cluster of one worker process per core, or a running scheduler.

Runs already in the table are skipped (the first line printed says how many); every finished run is a row,
a run that raised or killed its worker included; rows are flushed every few seconds, and on Ctrl-C, so the
table stays valid. The MPC's budget is deterministic (``HARPY_WBC_MPC_BUDGET_S`` = 10 s) unless the campaign
asks for the wall-clock one: a row then does not depend on the machine's load.

The local cluster's scheduler listens on 127.0.0.1 only, has no dashboard, ends itself after ten idle minutes,
and is closed with its workers when the sweep ends.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from pathlib import Path

from harpy_wbc.campaigns.spec import Campaign, RunSpec
from harpy_wbc.campaigns.table import done_keys, run_row, write_part
from harpy_wbc.errors import ParameterError

FLUSH_EVERY_S = 5.0
DETERMINISTIC_BUDGET_S = "10"


def run_one(run: RunSpec, deterministic: bool = True) -> dict:
    """One run as a table row; an exception is the row's ``error``, never raised."""
    if deterministic:
        os.environ["HARPY_WBC_MPC_BUDGET_S"] = DETERMINISTIC_BUDGET_S
    start = time.perf_counter()
    try:
        from harpy_wbc import scenarios

        metrics = scenarios.run(run.scenario, run.params, duration=run.duration, seed=run.seed).metrics
        return run_row(run, metrics, None, time.perf_counter() - start)
    except Exception as exc:  # noqa: BLE001 - a broken run is a row, the sweep goes on
        return run_row(run, None, f"{type(exc).__name__}: {exc}", time.perf_counter() - start)


def dask_client(scheduler: str | None, workers: int | None):
    """A Dask client on ``scheduler``, or on a new local cluster (returned to be closed)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=logging.CRITICAL, scheduler_kwargs={"idle_timeout": "600s"},
                           death_timeout=60, env={"HARPY_WBC_MPC_BUDGET_S": DETERMINISTIC_BUDGET_S})
    return Client(cluster), cluster


def execute(campaign: Campaign, out: str | Path, scheduler: str | None = None, workers: int | None = None,
            deterministic: bool = True, progress: bool = True, version: str | None = None) -> dict:
    """Run what the table under ``out`` lacks; returns counts ``{"total", "done_before", "ran", "failed"}``."""
    from harpy_wbc import __version__

    out = Path(out)
    runs = campaign.runs(version or __version__)
    have = done_keys(out) if (out / "runs").is_dir() else set()
    todo = [r for r in runs if r.key not in have]
    print(f"{len(todo)} to run, {len(runs) - len(todo)} done already", flush=True)
    counts = {"total": len(runs), "done_before": len(runs) - len(todo), "ran": 0, "failed": 0}
    if not todo:
        return counts
    out.mkdir(parents=True, exist_ok=True)
    client, cluster = dask_client(scheduler, workers)
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="run", file=sys.stderr)
    pending: list[dict] = []
    last_flush = time.monotonic()
    try:
        from distributed import as_completed

        futures = {client.submit(run_one, run, deterministic, key=f"run-{run.key}", pure=False): run for run in todo}
        for future in as_completed(futures):
            run = futures[future]
            try:
                row = future.result()
            except Exception as exc:  # noqa: BLE001 - the worker died under the run (KilledWorker), say
                row = run_row(run, None, f"{type(exc).__name__}: {exc}", 0.0)
            pending.append(row)
            counts["ran"] += 1
            counts["failed"] += int(row["error"] is not None or not row.get("success"))
            if bar is not None:
                bar.set_postfix(failed=counts["failed"], left=len(todo) - counts["ran"])
                bar.update(1)
            if time.monotonic() - last_flush > FLUSH_EVERY_S:
                write_part(out, pending)
                pending, last_flush = [], time.monotonic()
    finally:
        write_part(out, pending)
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return counts

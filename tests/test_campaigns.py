"""Campaigns on Dask: a sweep writes a row per run, resumes, survives a broken run, and runs on a remote scheduler."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harpy_wbc.campaigns.spec import Campaign, parse_axis
from harpy_wbc.campaigns.table import done_keys, read_table, write_part
from harpy_wbc.errors import ParameterError

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ["sweep", "push", "--grid", "impulse_ns=1:4:2", "--grid", "direction_deg=0:180:2", "--duration", "4"]


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "harpy_wbc.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    done = _cli(*SWEEP, "--workers", "2", "--out", str(out))
    assert done.returncode == 0, done.stderr[-2000:]
    return out, done


def _rows(out):
    return sorted(read_table(out).to_pylist(), key=lambda r: r["run_key"])


def test_a_sweep_writes_a_row_per_run_and_resumes(local_sweep):
    out, first = local_sweep
    assert first.stdout.splitlines()[0] == "4 to run, 0 done already"
    rows = _rows(out)
    assert len(rows) == 4
    assert {(r["param_impulse_ns"], r["param_direction_deg"]) for r in rows} == {(1.0, 0.0), (1.0, 180.0), (4.0, 0.0),
                                                                                  (4.0, 180.0)}
    for r in rows:
        assert r["error"] is None and isinstance(r["recovered"], bool) and r["success"] == r["recovered"]
        assert r["provenance_version"] and r["provenance_wbc_tick_backend"] == "compiled"
    again = _cli(*SWEEP, "--out", str(out))
    assert again.returncode == 0 and again.stdout.splitlines()[0] == "0 to run, 4 done already"
    assert len(_rows(out)) == 4


def test_the_same_sweep_on_a_dask_scheduler_writes_the_same_rows(local_sweep, tmp_path):
    """A scheduler and two workers started by hand on 127.0.0.1, stopped by their process ids."""
    local, _ = local_sweep
    address_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(address_file), "--idle-timeout", "300"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=env)]
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        import json

        address = json.loads(address_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                           "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "60"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                                          env=env))
        remote = tmp_path / "remote"
        done = _cli(*SWEEP, "--scheduler", address, "--out", str(remote))
        assert done.returncode == 0, done.stderr[-2000:]
    finally:
        for proc in reversed(procs):
            os.killpg(proc.pid, signal.SIGTERM)
        for proc in procs:
            proc.wait(timeout=30)
    ignore = {"wall_time_s", "realtime_factor", "run_wall_time_s", "controller_tick_us_median", "controller_tick_us_p99",
              "mpc_solve_us_median", "mpc_solve_us_p99"}
    for a, b in zip(_rows(local), _rows(remote), strict=True):
        assert {k: v for k, v in a.items() if k not in ignore} == {k: v for k, v in b.items() if k not in ignore}


def test_a_run_that_raises_is_a_row_and_the_report_counts_it(tmp_path):
    """A push set after the run's end is refused by the scenario: that run is a row with its error, the other runs."""
    out = tmp_path / "sweep"
    done = _cli("sweep", "push", "--grid", "push_time=1.5,5", "--set", "impulse_ns=0.5", "--duration", "2.5",
                "--workers", "1", "--out", str(out))
    assert done.returncode == 0, done.stderr[-2000:]
    rows = {r["param_push_time"]: r for r in read_table(out).to_pylist()}
    assert rows[5.0]["error"].startswith("ParameterError") and "push_time" in rows[5.0]["error"]
    assert rows[1.5]["error"] is None
    report = _cli("report", str(out))
    assert report.returncode == 0 and "2 runs" in report.stdout and "1 errors" in report.stdout
    assert (out / "report.md").is_file()


def test_the_table_is_valid_whenever_the_sweep_stops(tmp_path):
    """Parts are renamed into place: a half-written part (a killed sweep) is not part of the table."""
    write_part(tmp_path, [{"run_key": "a", "success": True, "x": 1.0}])
    write_part(tmp_path, [{"run_key": "b", "success": False, "x": None, "error": "boom"}])
    (tmp_path / "runs" / ".part-00002.123.partial").write_bytes(b"half a file")
    assert done_keys(tmp_path) == {"a", "b"}
    assert read_table(tmp_path).num_rows == 2


def test_the_push_ratio_campaign_file_is_the_scripts_set_of_runs():
    campaign = Campaign.from_file(ROOT / "campaigns" / "push_ratio.toml")
    runs = campaign.runs("test")
    assert len(runs) == 8 * 4 * (5 + 4)
    fans = sorted({r.params["impulse_ns"] for r in runs if r.params["thrusters"]})
    legs = sorted({r.params["impulse_ns"] for r in runs if not r.params["thrusters"]})
    assert fans == [1.0, 2.0, 3.0, 4.0, 6.0] and legs == [0.5, 1.0, 2.0, 3.0]
    assert all(r.duration == r.params["push_time"] + 4.0 for r in runs)


@pytest.mark.parametrize("path", sorted((ROOT / "campaigns").glob("*.toml")), ids=lambda p: p.stem)
def test_every_campaign_file_names_known_keys_and_expands(path):
    campaign = Campaign.from_file(path)
    campaign.check()
    runs = campaign.runs("test")
    assert runs and len({r.key for r in runs}) == len(runs)  # no run twice


def test_campaign_files_and_options_are_refused_by_name(tmp_path):
    with pytest.raises(ParameterError, match="no_such_key"):
        Campaign(scenario="push", grid={"no_such_key": ["1"]}).check()
    with pytest.raises(ParameterError, match="impulse_ns"):
        Campaign(scenario="push", grid={"impulse_ns": ["99"]}).check()
    with pytest.raises(ParameterError, match="N must be at least 1"):
        parse_axis("impulse_ns=1:2:0")
    bad = tmp_path / "bad.toml"
    bad.write_text('scenario = "push"\nsurprise = 1\n')
    with pytest.raises(ParameterError, match="surprise"):
        Campaign.from_file(bad)


def test_check_fuzzes_states_and_refuses_bad_inputs():
    """The reliability campaign without its closed-loop faults: no NaN, no limit violation, no exception."""
    from harpy_wbc.campaigns.check import check
    from harpy_wbc.cli import main

    report = check(states_per_controller=60, with_faults=False, cli_main=main)
    assert report["states_tried"] == 180 and report["inputs_tried"] >= 100
    assert report["nan_outputs"] == 0 and report["limit_violations"] == 0 and report["exceptions"] == 0, report["failures"]
    assert report["inputs_refused"] == report["inputs_tried"], report["failures"]
    assert report["passed"]

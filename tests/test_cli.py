"""The command line: figures printed, bad input exits 2 with a message and no traceback."""

import json
import subprocess
import sys


def _run(*args):
    return subprocess.run([sys.executable, "-m", "harpy_wbc.cli", *args], capture_output=True, text=True, timeout=120)


def test_info_json():
    out = _run("info", "--json", "-")
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout.strip().splitlines()[-1])
    assert abs(figures["mass_kg"] - 4.0) < 0.1
    assert figures["thrust_to_weight"] > 2.5
    assert "left_knee" in figures["joint_limits"]


def test_info_text():
    out = _run("info")
    assert out.returncode == 0
    assert "thrust-to-weight" in out.stdout


def test_bad_urdf_exits_2_without_traceback(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'></robot>")
    out = _run("info", "--urdf", str(bad))
    assert out.returncode == 2
    assert "bad.urdf" in out.stderr and "Traceback" not in out.stderr


def test_unknown_command_exits_2():
    out = _run("fly")
    assert out.returncode == 2 and "invalid choice" in out.stderr


def test_version():
    import harpy_wbc

    out = _run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"harpy-wbc {harpy_wbc.__version__}"


def _one_line_exit_2(out, *words):
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_bad_run_arguments_exit_2_naming_the_problem(tmp_path):
    _one_line_exit_2(_run("run", "walk", "--seed", "-1"), "seed")
    _one_line_exit_2(_run("run", "walk", "--duration", "0.001"), "control period")
    _one_line_exit_2(_run("run", "walk", "--json", ""), "--json")
    _one_line_exit_2(_run("run", "push", "--set", "push_time=3", "--duration", "2"), "push_time")
    _one_line_exit_2(_run("run", "thruster-failure", "--set", "fail_time=5", "--duration", "4"), "fail_time")
    _one_line_exit_2(_run("run", "walk", "--log", str(tmp_path / "log.csv")), ".parquet")
    _one_line_exit_2(_run("run", "walk", "--realtime", "--view"), "--realtime")
    _one_line_exit_2(_run("run", "jump", "--realtime", "--duration", "1"), "monitor")


def test_unwritable_output_fails_before_the_run_and_writes_nothing(tmp_path):
    """An output that cannot be written is refused before any simulation; the other outputs are not started."""
    import time

    blocked = tmp_path / "blocked"
    blocked.write_text("a file, not a directory")
    start = time.perf_counter()
    out = _run("run", "walk", "--json", str(tmp_path / "m.json"), "--plots", str(blocked / "plots"))
    _one_line_exit_2(out, "--plots")
    assert time.perf_counter() - start < 30.0  # no 6 s walk ran (the import alone takes seconds)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocked"]  # no m.json, no partial file left


def test_check_makes_a_failed_scenario_exit_1_with_its_reason(tmp_path):
    """A walk too short to show its speed fails its criterion: exit 1 under --check, with the reason in the JSON."""
    out = _run("run", "walk", "--duration", "0.3", "--check", "--json", "-")
    assert out.returncode == 1, out.stderr
    metrics = json.loads(out.stdout.strip().splitlines()[-1])
    assert metrics["success"] is False and "mean speed" in metrics["failure_reason"]
    assert metrics["provenance"]["version"] and metrics["provenance"]["plant"]["control_dt"] == 0.002
    without = _run("run", "walk", "--duration", "0.3", "--quiet")
    assert without.returncode == 0


def test_ctrl_c_exits_130_with_one_line(tmp_path):
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-m", "harpy_wbc.cli", "run", "walk", "--duration", "120", "--quiet",
                             "--json", str(tmp_path / "m.json")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # (a test run started in the background inherits SIGINT ignored, and so would the CLI: it gets Ctrl-C's default)
    time.sleep(12.0)  # imported and running (a loaded machine imports slowly; 120 s of walking takes 30 s or more)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip() == "harpy-wbc: interrupted"
    assert list(tmp_path.iterdir()) == []  # the temporary output is removed


def test_broken_pipe_is_quiet():
    shell = f"{sys.executable} -m harpy_wbc.cli list -v | head -c 10"
    out = subprocess.run(["bash", "-o", "pipefail", "-c", shell], capture_output=True, text=True, timeout=120)
    assert "Traceback" not in out.stderr and "BrokenPipe" not in out.stderr, out.stderr
    assert len(out.stdout) == 10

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

"""TSID as a benchmark peer, in its own environment (``.venv-tsid``), built on request.

TSID needs another boost than pin 3.8.0 (which placo needs), and a plain ``pip install tsid`` gives
bindings that crash. What works here: a separate venv with ``pin==4.0.0``, ``libtsid`` built from
source against it without build isolation (about 3 minutes; its CMake needs jrl-cmakemodules,
Eigen and urdfdom_headers from their cmeel packages, and cmeel's build extra), then the ``tsid``
bindings built from source the same way (the bindings' wheel, beside a libtsid built here, crashes:
"to-Python converter ... already registered", then a segmentation fault). ``benchmarks/tsid_peer.py`` runs there on recorded states.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from harpy_wbc.errors import HarpyError
from harpy_wbc.model.plain_layout import plain_layout

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".venv-tsid"
STEPS = (
    ["pin==4.0.0", "cmeel[build]", "packaging", "cmake", "ninja", "cmeel-eigen", "cmeel-urdfdom-headers",
     "jrl-cmakemodules", "eiquadprog", "proxsuite", "eigenpy"],
)


def _python() -> Path:
    return VENV / "bin" / "python"


def tsid_available() -> bool:
    exe = _python()
    if not exe.exists():
        return False
    done = subprocess.run([str(exe), "-c", "import tsid"], capture_output=True, text=True)
    return done.returncode == 0


def build_tsid_env(say=print) -> None:
    """Create ``.venv-tsid`` with TSID (minutes). Raises HarpyError naming the step that failed."""
    def run(cmd, env=None):
        done = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if done.returncode != 0:
            raise HarpyError(f"building TSID's environment failed at: {' '.join(map(str, cmd))}\n{done.stderr[-2000:]}")

    say(f"building TSID's environment in {VENV} (several minutes: libtsid and its bindings compile) ...")
    run([sys.executable, "-m", "venv", str(VENV)])
    pip = [str(_python()), "-m", "pip", "install", "--quiet"]
    run(pip + ["--upgrade", "pip"])
    run(pip + list(STEPS[0]))
    site = subprocess.run([str(_python()), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True).stdout.strip()
    env = dict(os.environ, CMAKE_PREFIX_PATH=str(Path(site) / "cmeel.prefix"))
    run(pip + ["--no-build-isolation", "--no-binary", "libtsid", "libtsid==1.10.0"], env=env)
    run(pip + ["--no-build-isolation", "--no-deps", "--no-binary", "tsid", "tsid==1.10.0"], env=env)
    if not tsid_available():
        raise HarpyError(f"TSID's environment was built in {VENV} but 'import tsid' fails there")


def time_tsid(states, robot, say=print) -> dict:
    """TSID's tick on the peer task set over ``states`` (measurements in our layout)."""
    import pinocchio as pin

    if not tsid_available():
        build_tsid_env(say)
    plain = pin.buildModelFromUrdf(str(robot.urdf_path), pin.JointModelFreeFlyer())  # no mimic: TSID's layout
    convert = plain_layout(robot, plain)
    qs, vs = zip(*(convert(m.q, m.v) for m in states))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "states.npz"
        np.savez(path, q=np.array(qs), v=np.array(vs), mu=robot.params.contact.friction,
                 tau_max=robot.params.drive.peak_torque)
        done = subprocess.run([str(_python()), str(ROOT / "benchmarks" / "tsid_peer.py"), str(robot.urdf_path), str(path)],
                              capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        return {"tick_us": None, "note": f"TSID's run failed (exit {done.returncode}): {done.stderr.strip()[-400:]}"}
    return {"tick_us": json.loads(done.stdout.strip().splitlines()[-1]), "note": "pin 4.0.0 + libtsid 1.10.0 in .venv-tsid"}

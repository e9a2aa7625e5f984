"""The whole-body tick's compiled hot path: build it, load it, and say whether it is in use.

``wbc_tick.cpp`` mirrors :meth:`harpy_wbc.wbc.state.RobotState.update` (the Pinocchio quantities) and the
per-tick part of :meth:`harpy_wbc.wbc.problem.WbcBuilder.build`, in C++ against the Pinocchio headers
and libraries that the ``pin`` wheel ships (its ``cmeel.prefix``), Eigen from ``cmeel-eigen`` and
pybind11. The Python code stays the reference: ``tests/test_native.py`` checks both give the same QP.

Build: ``python -m harpy_wbc.native`` (``make`` runs it at set-up; about a minute, one core). The
library lands in ``harpy_wbc/native/_build/``, named by a hash of the source and the Python version, so
an edited source is rebuilt, never silently reused. Without it (no compiler), the Python path runs and
``harpy-wbc bench`` and ``harpy-wbc info`` say so.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from harpy_wbc.errors import HarpyError

SOURCE = Path(__file__).with_name("wbc_tick.cpp")
DAQP = Path(__file__).with_name("daqp")  # DAQP's C sources (MIT licence), the solver the Python path calls too
BUILD_DIR = Path(__file__).with_name("_build")
MODULE = "_wbc_tick"

_loaded = None


class NativeBuildError(HarpyError):
    """The C++ tick could not be compiled (the compiler's message is attached)."""


def _sources() -> list[Path]:
    return sorted((DAQP / "src").glob("*.c"))


def _arch() -> str:
    """The target CPU flag: the library is compiled on the machine that runs it (at set-up), so by default it
    uses all of that machine's instructions; ``HARPY_WBC_NATIVE_ARCH`` overrides (e.g. ``-march=x86-64-v2``)."""
    return os.environ.get("HARPY_WBC_NATIVE_ARCH", "-march=native")


def library_path() -> Path:
    digest = hashlib.sha256()
    for path in [SOURCE, *_sources(), *sorted((DAQP / "include").glob("*.h"))]:
        digest.update(path.read_bytes())
    digest.update(_arch().encode())
    digest = digest.hexdigest()[:12]
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return BUILD_DIR / f"{MODULE}-{digest}{suffix}"


def _prefix() -> Path:
    """The ``cmeel.prefix`` holding Pinocchio's and Eigen's headers and libraries."""
    import pinocchio

    for parent in Path(pinocchio.__file__).resolve().parents:
        candidate = parent / "cmeel.prefix"
        if (candidate / "include" / "pinocchio").is_dir():
            return candidate
    raise NativeBuildError("cannot find Pinocchio's headers (cmeel.prefix/include/pinocchio) next to the pin package")


def compile_commands(output: Path, objects: Path) -> list[list[str]]:
    """The compiler calls: DAQP's C files to objects, then the C++ tick linked with them."""
    import pybind11

    prefix = _prefix()
    include = prefix / "include"
    if not (include / "eigen3" / "Eigen" / "Dense").is_file():
        raise NativeBuildError(f"Eigen headers missing in {include / 'eigen3'} (the cmeel-eigen package provides them)")
    cc, cxx = os.environ.get("CC", "cc"), os.environ.get("CXX", "c++")
    daqp_include = f"-I{DAQP / 'include'}"
    arch = _arch()
    compile_c = [[cc, "-O3", arch, "-DNDEBUG", "-fPIC", "-fvisibility=hidden", daqp_include, "-c", str(src), "-o",
                  str(objects / (src.stem + ".o"))] for src in _sources()]
    return compile_c + [[cxx, "-O3", arch, "-DNDEBUG", "-std=c++17", "-shared", "-fPIC", "-fvisibility=hidden",
            "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DPINOCCHIO_WITH_URDFDOM",
            f"-I{include}", f"-I{include / 'eigen3'}", f"-I{pybind11.get_include()}",
            f"-I{sysconfig.get_paths()['include']}", daqp_include, str(SOURCE),
            *(str(objects / (src.stem + ".o")) for src in _sources()), "-o", str(output),
            f"-L{prefix / 'lib'}", "-lpinocchio_parsers", "-lpinocchio_default", f"-Wl,-rpath,{prefix / 'lib'}"]]


def build(verbose: bool = False) -> Path:
    """Compile the C++ tick (if the current source has not been built yet); returns the library's path."""
    out = library_path()
    if out.is_file():
        return out
    BUILD_DIR.mkdir(exist_ok=True)
    # per-process scratch names: two builds at once (a test and a make, say) must not write the same files
    tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
    objects = BUILD_DIR / f"obj-{os.getpid()}"
    objects.mkdir(exist_ok=True)
    for cmd in compile_commands(tmp, objects):
        if verbose:
            print("building the C++ tick:", " ".join(cmd), file=sys.stderr, flush=True)
        try:
            run = subprocess.run(cmd, capture_output=True, text=True)
        except FileNotFoundError as exc:
            raise NativeBuildError(f"no compiler: {exc}") from None
        if run.returncode != 0:
            raise NativeBuildError(f"compiling {Path(cmd[-1]).name if '-c' in cmd else SOURCE.name} failed:\n{run.stderr[-4000:]}")
    tmp.replace(out)
    shutil.rmtree(objects, ignore_errors=True)
    for old in BUILD_DIR.glob(f"{MODULE}-*"):
        if old != out and not old.name.endswith(".tmp"):
            old.unlink(missing_ok=True)
    return out


def load(build_if_missing: bool = False):
    """The compiled module, or None when it has not been built (and ``build_if_missing`` is False)."""
    global _loaded
    if _loaded is not None:
        return _loaded
    if os.environ.get("HARPY_WBC_NATIVE", "1") == "0":
        return None
    path = library_path()
    if not path.is_file():
        if not build_if_missing:
            return None
        build()
    spec = importlib.util.spec_from_file_location(MODULE, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    _loaded = module
    return module


def available() -> bool:
    return load() is not None

"""The whole-body tick's compiled hot path: load it and say whether it is in use.

``wbc_tick.cpp`` computes the Pinocchio quantities of :meth:`harpy_wbc.wbc.state.RobotState.update` and the
per-tick rows of :meth:`harpy_wbc.wbc.problem.WbcBuilder.build`, and solves the QP with DAQP;
``measurement_check.cpp`` holds the measurement gate's bounds check. Both are C++ against
the Pinocchio headers and libraries that the ``pin`` wheel ships (its ``cmeel.prefix``) and Eigen from
``cmeel-eigen``, compiled at ``pip install`` by the package's build backend (scikit-build-core running
``CMakeLists.txt``; DAQP's C sources come from its published source package, checked by SHA-256) into the
module ``harpy_wbc.native._wbc_tick``. It is the only implementation of those rows: the whole-body QP needs it
(:class:`NativeBuildError` at construction when it is missing). ``tests/test_native.py`` checks what it computes
against Pinocchio's Python bindings, finite differences and the rigid-body dynamics of its solutions.
"""

from __future__ import annotations

import importlib

from harpy_wbc.errors import HarpyError

MODULE = "harpy_wbc.native._wbc_tick"

_loaded = None


class NativeBuildError(HarpyError):
    """The compiled tick is required but not installed (the package was installed without its compiled part)."""


def load(required: bool = False):
    """The compiled module, or None when it is not installed (``required``: raise :class:`NativeBuildError`
    instead of returning None)."""
    global _loaded
    if _loaded is not None:
        return _loaded
    try:
        _loaded = importlib.import_module(MODULE)
    except ImportError as exc:
        if required:
            raise NativeBuildError(f"{MODULE} is not installed ({exc}); reinstall with `pip install -e .` "
                                   "(needs a C++17 compiler)") from None
        return None
    return _loaded


def available() -> bool:
    return load() is not None

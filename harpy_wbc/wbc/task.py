"""A task a user adds to the whole-body QP at run time, written in Python.

A task has a ``name``, a ``weight`` and, each tick, rows ``A x = b`` that it asks of the decision vector ``x``
(:class:`~harpy_wbc.wbc.problem.Layout`): ``A`` has either ``nv`` columns (the joint accelerations, Pinocchio
layout) or all of the layout's. The QP adds ``weight |A x - b|^2`` to its cost. Add one with
:meth:`~harpy_wbc.wbc.problem.WbcBuilder.add_task`; re-weight it by name with
:meth:`~harpy_wbc.wbc.problem.WbcBuilder.set_weight`. The built-in tasks are the builder's own (compiled) rows; a
Python task costs its own evaluation time only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from harpy_wbc.wbc.problem import Layout, References
    from harpy_wbc.wbc.state import RobotState


@runtime_checkable
class Task(Protocol):
    """What the builder needs of a task: a name, a weight (>= 0, dimensionless) and its rows this tick."""

    name: str
    weight: float

    def rows(self, state: "RobotState", refs: "References", layout: "Layout") -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)``: ``A`` is ``k x nv`` or ``k x layout.size``, ``b`` has ``k`` entries (SI units of ``A x``)."""
        ...

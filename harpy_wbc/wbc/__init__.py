"""The whole-body QP: Pinocchio dynamics allocate ground reaction forces and thruster forces.

The public pieces: :class:`WholeBodyQp` (one tick's QP: state and references -> command), its :class:`WbcConfig`
(weights by name, gains, margins), the :class:`References` it tracks (a :class:`StandingReference` for standing),
the :class:`RobotState` it reads, the :class:`Contact` and :class:`Thruster` data it reads each build, and
:class:`Task`, the protocol of a task a user adds in Python. The stack
that runs a tick's stages in order is :class:`harpy_wbc.stack.WbcController`.
"""

from harpy_wbc.wbc.contact import Contact
from harpy_wbc.wbc.controller import FanMonitor, StandingReference, WholeBodyQp
from harpy_wbc.wbc.problem import Layout, References, TaskWeights, WbcBuilder, WbcConfig, WbcProblem
from harpy_wbc.wbc.state import RobotState
from harpy_wbc.wbc.task import Task
from harpy_wbc.wbc.thruster import Thruster

__all__ = ["Contact", "FanMonitor", "Layout", "References", "RobotState", "StandingReference", "Task", "TaskWeights",
           "Thruster", "WbcBuilder", "WbcConfig", "WbcProblem", "WholeBodyQp"]

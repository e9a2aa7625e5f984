"""harpy_wbc: optimization-based whole-body control for Harpy, a thruster-assisted biped.

Start here::

    import harpy_wbc
    robot = harpy_wbc.load_harpy()          # Pinocchio model, parameters, ids, standing pose
    q = harpy_wbc.leg_ik("left", [0.05, 0.10, -0.50])   # closed-form IK (rad)
"""

from harpy_wbc.errors import HarpyError, ModelError, ParameterError, UnreachableError
from harpy_wbc.kinematics.leg import LegGeometry, leg_fk, leg_ik
from harpy_wbc.model.parameters import HarpyParameters, load_parameters
from harpy_wbc.model.robot import HarpyModel, load_harpy

__version__ = "0.1.0"

__all__ = [
    "HarpyError", "ModelError", "ParameterError", "UnreachableError",
    "LegGeometry", "leg_fk", "leg_ik",
    "HarpyParameters", "load_parameters",
    "HarpyModel", "load_harpy",
]

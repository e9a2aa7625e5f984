"""The gate every measurement passes before a filter or a plan sees it: non-finite or physically impossible data
is rejected, and the last good measurement (at the new time) stands in for it.

A robot's sensors drop samples and glitch. One NaN that reaches a filter, an observer or a governor stays in
its state for good; a measured thrust of 200 N from a 53 N fan would be trusted by the QP. The gate checks each
field against bounds no real state can cross (a unit quaternion, joints within their range and a margin,
speeds, forces and thrusts within a few times what the robot can make); a sample that fails is counted in
``rejected`` with its reason in ``last_reason``, and the controller runs on the last good one. Good data
restores the normal path at the next tick. The bounds are this module's constants; the check itself runs in
compiled code (``harpy_wbc/native/measurement_check.cpp``), one pass over the sample's arrays.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from harpy_wbc import native
from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.types import Measurement

JOINT_MARGIN_RAD = 0.35  # beyond the URDF's range by more than this, an encoder reading is a glitch
MAX_BASE_SPEED_MPS = 20.0
MAX_BASE_RATE_RADPS = 60.0
MAX_JOINT_RATE_RADPS = 200.0
MAX_FOOT_FORCE_N = 2000.0
THRUST_MARGIN = 1.2  # a measured thrust above this share of the fan's maximum is a glitch
QUATERNION_TOLERANCE = 0.05  # a base quaternion whose norm is further from 1 is a glitch

# the compiled check's codes (harpy_wbc/native/measurement_check.cpp), in the order it checks
_PROBLEMS = {2: "non-finite time, configuration or velocity", 3: "the base quaternion is not a unit quaternion",
             4: "a joint reading beyond its range", 5: "a velocity no body of this robot reaches",
             6: "non-finite imu_rpy", 7: "non-finite imu_gyro", 8: "non-finite imu_accel",
             10: f"the left foot's force is non-finite or over {MAX_FOOT_FORCE_N:.0f} N",
             11: f"the right foot's force is non-finite or over {MAX_FOOT_FORCE_N:.0f} N"}
_NO_ACCEL = np.zeros(0)
_NOT_SENSED = np.zeros(3)  # a foot force the source does not report


class MeasurementGate:
    """Rejects non-finite or out-of-bounds measurements; ``gate(m)`` returns ``m`` or the last good one at ``m.t``.

    Args:
        robot: the model (joint ranges, the fans' maximum).
    """

    def __init__(self, robot: HarpyModel):
        model = robot.model
        self.lower = model.lowerPositionLimit[7:] - JOINT_MARGIN_RAD
        self.upper = model.upperPositionLimit[7:] + JOINT_MARGIN_RAD
        self.max_thrust = THRUST_MARGIN * robot.params.thruster.max_thrust
        self.nq, self.nv = model.nq, model.nv
        self._bounds = native.load(required=True).MeasurementBounds(
            self.lower, self.upper, self.max_thrust, MAX_BASE_SPEED_MPS, MAX_BASE_RATE_RADPS, MAX_JOINT_RATE_RADPS,
            MAX_FOOT_FORCE_N, QUATERNION_TOLERANCE)
        self.last_good: Measurement | None = None
        self.rejected = 0
        self.last_reason: str | None = None

    def problem(self, m: Measurement) -> str | None:
        """What is wrong with ``m`` (None: nothing); the check runs in compiled code (about 3 us)."""
        try:
            forces = m.foot_forces
            code = self._bounds.check(m.t, m.q, m.v, m.imu_rpy, m.imu_gyro, _NO_ACCEL if m.imu_accel is None else m.imu_accel,
                                      m.thrust, forces.get("left", _NOT_SENSED), forces.get("right", _NOT_SENSED))
        except (TypeError, AttributeError):
            return "a field that is not an array"
        if code == 0:
            return None
        if code == 1:
            return f"q and v must have {self.nq} and {self.nv} entries, got {len(m.q)} and {len(m.v)}"
        if code == 9:
            return f"a measured thrust outside 0 .. {self.max_thrust:.0f} N"
        return _PROBLEMS[code]

    def __call__(self, m: Measurement) -> Measurement:
        reason = self.problem(m)
        if reason is None:
            self.last_good = m
            return m
        self.rejected += 1
        self.last_reason = reason
        if self.last_good is None:  # nothing to stand in yet: the controller's own guards take it
            return m
        t = m.t if isinstance(m.t, (int, float)) and math.isfinite(m.t) else self.last_good.t
        return dataclasses.replace(self.last_good, t=t)

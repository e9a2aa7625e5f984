"""The gate every measurement passes before a filter or a plan sees it: non-finite or physically impossible data
is rejected, and the last good measurement (at the new time) stands in for it.

A robot's sensors drop samples and glitch. One NaN that reaches a filter, an observer or a governor stays in
its state for good; a measured thrust of 200 N from a 53 N fan would be trusted by the QP. The gate checks each
field against bounds no real state can cross (a unit quaternion, joints within their range and a margin,
speeds, forces and thrusts within a few times what the robot can make); a sample that fails is counted in
``rejected`` with its reason in ``last_reason``, and the controller runs on the last good one. Good data
restores the normal path at the next tick.
"""

from __future__ import annotations

import dataclasses
import math

from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.types import Measurement

JOINT_MARGIN_RAD = 0.35  # beyond the URDF's range by more than this, an encoder reading is a glitch
MAX_BASE_SPEED_MPS = 20.0
MAX_BASE_RATE_RADPS = 60.0
MAX_JOINT_RATE_RADPS = 200.0
MAX_FOOT_FORCE_N = 2000.0
THRUST_MARGIN = 1.2  # a measured thrust above this share of the fan's maximum is a glitch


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
        self._bounds = list(zip(self.lower.tolist(), self.upper.tolist()))
        self.last_good: Measurement | None = None
        self.rejected = 0
        self.last_reason: str | None = None

    def problem(self, m: Measurement) -> str | None:
        """What is wrong with ``m`` (None: nothing). On Python floats: a few microseconds, it runs every tick."""
        try:
            q, v, thrust = m.q.tolist(), m.v.tolist(), m.thrust.tolist()
            imu = {"imu_rpy": m.imu_rpy.tolist(), "imu_gyro": m.imu_gyro.tolist(),
                   "imu_accel": [] if m.imu_accel is None else m.imu_accel.tolist()}
            forces = {side: f.tolist() for side, f in m.foot_forces.items()}
        except AttributeError:
            return "a field that is not an array"
        if len(q) != self.nq or len(v) != self.nv:
            return f"q and v must have {self.nq} and {self.nv} entries, got {len(q)} and {len(v)}"
        if not math.isfinite(m.t + sum(q) + sum(v)):  # (a NaN or an infinity anywhere carries through the sum)
            return "non-finite time, configuration or velocity"
        if abs(math.sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]) - 1.0) > 0.05:
            return "the base quaternion is not a unit quaternion"
        if not all(lo <= x <= hi for x, (lo, hi) in zip(q[7:], self._bounds)):
            return "a joint reading beyond its range"
        if v[0] * v[0] + v[1] * v[1] + v[2] * v[2] > MAX_BASE_SPEED_MPS ** 2 \
                or v[3] * v[3] + v[4] * v[4] + v[5] * v[5] > MAX_BASE_RATE_RADPS ** 2 \
                or not all(-MAX_JOINT_RATE_RADPS <= x <= MAX_JOINT_RATE_RADPS for x in v[6:]):
            return "a velocity no body of this robot reaches"
        for name, values in imu.items():
            if not math.isfinite(sum(values)):
                return f"non-finite {name}"
        if not all(-1.0 <= x <= self.max_thrust for x in thrust):  # (a NaN fails every comparison)
            return f"a measured thrust outside 0 .. {self.max_thrust:.0f} N"
        for side, f in forces.items():
            if not f[0] * f[0] + f[1] * f[1] + f[2] * f[2] <= MAX_FOOT_FORCE_N ** 2:
                return f"the {side} foot's force is non-finite or over {MAX_FOOT_FORCE_N:.0f} N"
        return None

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

"""Joint saturation as in the thesis's Simulink chain (IK -> saturation -> encoder counts).

Commands are clamped to each joint's range and, given the previous command and the time step, to the
drive's speed (``drive.max_velocity``, 29.7 rad/s for the CSF-11-30). The hip frontal ranges keep the
legs off each other: the inner limit is where a fully stretched leg's foot sphere comes within
``saturation.midplane_clearance`` of the robot's mid-plane (:func:`hip_frontal_inner_limit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from harpy_wbc.errors import ParameterError
from harpy_wbc.kinematics.leg import LegGeometry
from harpy_wbc.world.constants import side_sign
from harpy_wbc.model.parameters import HarpyParameters, load_parameters
from harpy_wbc.model.urdf_builder import hip_frontal_limits


def hip_frontal_inner_limit(params: HarpyParameters) -> float:
    r"""Smallest left hip frontal angle (rad) that keeps the foot sphere ``clearance`` off the mid-plane.

    The foot's lateral position is :math:`y = w + l_2\cos q + L\sin q` (``w`` the hip frontal joint's
    offset, ``L`` the leg length below the sagittal joint). For ``q < 0`` it falls with ``L``, so the worst
    case is the full reach ``L = l3 + l4 + l5``. Solving :math:`y - r_{foot} = c` gives
    :math:`q = \arcsin\big((c + r_{foot} - w)/R\big) - \operatorname{atan2}(l_2, L)`, :math:`R = \sqrt{l_2^2 + L^2}`.
    The right leg's limit is the mirror, ``-q``.
    """
    g = LegGeometry.from_parameters(params)
    reach = g.max_reach
    radius = math.hypot(g.hip_lateral_offset, reach)
    target = params.saturation.midplane_clearance + params.geometry.foot_radius - g.hip_frontal_offset_y
    return math.asin(target / radius) - math.atan2(g.hip_lateral_offset, reach)


@dataclass(frozen=True)
class JointSaturation:
    """Clamps leg joint commands ``[hip_frontal, hip_sagittal, knee]`` (rad) to range and speed."""

    lower: dict[str, np.ndarray]
    upper: dict[str, np.ndarray]
    max_velocity: float  # rad/s

    @classmethod
    def from_parameters(cls, params: HarpyParameters | None = None) -> "JointSaturation":
        p = params if params is not None else load_parameters()
        lim = p.joint_limits
        lower, upper = {}, {}
        for side in ("left", "right"):
            hf = hip_frontal_limits(p, side)
            lower[side] = np.array([hf[0], lim.hip_sagittal[0], lim.knee[0]])
            upper[side] = np.array([hf[1], lim.hip_sagittal[1], lim.knee[1]])
        return cls(lower, upper, p.drive.max_velocity)

    def __call__(self, side: str, angles: ArrayLike, previous: ArrayLike | None = None,
                 dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Saturated angles and a boolean mask of the joints that were clamped.

        Args:
            side: ``"left"`` or ``"right"``.
            angles: the wanted ``[hip_frontal, hip_sagittal, knee]`` (rad).
            previous: the previous command (rad); with ``dt`` it limits the step to ``max_velocity * dt``.
            dt: time since ``previous`` (s).
        """
        side_sign(side)
        q = np.asarray(angles, dtype=float).reshape(3)
        if not np.all(np.isfinite(q)):
            raise ParameterError(f"joint command for the {side} leg is not finite: {q.tolist()}")
        out = np.clip(q, self.lower[side], self.upper[side])
        if previous is not None:
            if dt is None or not dt > 0:
                raise ParameterError(f"dt must be > 0 s when a previous command is given, got {dt!r}")
            prev = np.asarray(previous, dtype=float).reshape(3)
            step = self.max_velocity * dt
            out = np.clip(out, prev - step, prev + step)
        return out, ~np.isclose(out, q, rtol=0.0, atol=1e-12)

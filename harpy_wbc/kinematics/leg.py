r"""Closed-form leg kinematics of Harpy's pantograph leg (thesis, section "Inverse kinematics").

Geometry (docs/kinematics.md has the figure in words):

* ``O``: the hip frontal joint (axis base x), at ``(0, +/-hip_frontal_offset_y, 0)`` in the base frame.
* ``H``: the hip sagittal joint, at the lateral offset ``l2`` from ``O``, with ``OH`` perpendicular
  to the leg plane (the thesis's right triangle ``OHP``).
* Femur ``HK`` (``l3``), tibia ``KA`` (``l4``), tarsus ``AP`` (``l5``). The pantograph keeps the
  tarsus parallel to the femur, so the tibia crosses the hip-foot line ``HP`` at ``D`` and the
  triangles ``HDK`` and ``PDA`` are similar: ``l3/l5 = l_HD/l_DP = l_KD/l_DA``. Hence the foot is

  .. math:: P - H = (l_3 + l_5)\,e(\varphi_H) + l_4\,e(\varphi_H - q_K),
            \qquad e(\varphi) = (\sin\varphi, 0, -\cos\varphi)

  in the leg plane, a two-link leg with a virtual thigh ``l3 + l5``.

Joint conventions (URDF): ``hip_frontal`` about +x (both legs), ``hip_sagittal`` about -y (positive
swings the femur forward: ``q = varphi_H``, the femur's angle from the downward vertical), ``knee``
about +y (``q = pi - phi_K``, zero is the straight leg). The thesis's angles map to these by

* left:  ``psi_H = alpha + beta``,        ``q_hip_frontal = psi_H - pi/2``
* right: ``psi_H = pi - alpha + beta``,   ``q_hip_frontal = 3 pi/2 - psi_H``
* both:  ``phi_H = gamma + delta = q_hip_sagittal``, ``phi_K = pi - q_knee``

with ``alpha = atan(P_y/P_z)``, ``beta = acos(l2/sqrt(P_y^2+P_z^2))``, ``delta = atan(P_x/P_z)`` and
``P_z`` measured downward as in the thesis (evaluated with ``atan2``).

All positions are the foot frame (the centre of the foot sphere) relative to ``O``, in the base
frame, with the ankle spring at rest, in metres; angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.errors import ParameterError, UnreachableError
from harpy_wbc.model.parameters import HarpyParameters, load_parameters
from harpy_wbc.world.constants import side_sign

@dataclass(frozen=True)
class LegGeometry:
    """Lengths of one pantograph leg, in metres (thesis names in brackets)."""

    hip_frontal_offset_y: float  # |y| of O in the base frame
    hip_lateral_offset: float  # l2, O to H
    femur: float  # l3, H to K
    tibia: float  # l4, K to A
    tarsus: float  # l5, A to P

    @classmethod
    def from_parameters(cls, params: HarpyParameters | None = None) -> "LegGeometry":
        p = params if params is not None else load_parameters()
        g = p.geometry
        return cls(g.hip_frontal_offset_y, g.hip_lateral_offset, g.femur_length, g.tibia_length, g.tarsus_length)

    @property
    def virtual_thigh(self) -> float:
        """Femur plus tarsus: the leg is a two-link leg of this thigh and the tibia (m)."""
        return self.femur + self.tarsus

    @property
    def max_reach(self) -> float:
        """Largest hip-sagittal-joint-to-foot distance, leg straight (m)."""
        return self.virtual_thigh + self.tibia

    @property
    def min_reach(self) -> float:
        """Smallest hip-sagittal-joint-to-foot distance, leg folded (m)."""
        return abs(self.virtual_thigh - self.tibia)

    def hip_origin(self, side: str) -> np.ndarray:
        """Position of O (the hip frontal joint) in the base frame (m)."""
        return np.array([0.0, side_sign(side) * self.hip_frontal_offset_y, 0.0])


_DEFAULT_GEOMETRY: LegGeometry | None = None


def default_geometry() -> LegGeometry:
    """The leg geometry of the default parameter file (read once)."""
    global _DEFAULT_GEOMETRY
    if _DEFAULT_GEOMETRY is None:
        _DEFAULT_GEOMETRY = LegGeometry.from_parameters()
    return _DEFAULT_GEOMETRY


def _as_vector3(name: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,):
        raise ParameterError(f"{name} must have 3 entries, got shape {np.shape(value)}")
    if not np.all(np.isfinite(v)):
        raise ParameterError(f"{name} must be finite, got {v.tolist()}")
    return v


def leg_fk(side: str, angles, geometry: LegGeometry | None = None) -> np.ndarray:
    """Foot position relative to O, in the base frame (m), for ``[hip_frontal, hip_sagittal, knee]`` (rad)."""
    g = geometry or default_geometry()
    s = side_sign(side)
    q_hf, q_hs, q_k = _as_vector3("angles", angles)
    x = g.virtual_thigh * math.sin(q_hs) + g.tibia * math.sin(q_hs - q_k)
    z = -(g.virtual_thigh * math.cos(q_hs) + g.tibia * math.cos(q_hs - q_k))
    y = s * g.hip_lateral_offset
    c, sn = math.cos(q_hf), math.sin(q_hf)
    return np.array([x, c * y - sn * z, sn * y + c * z])


def thesis_angles(side: str, foot, geometry: LegGeometry | None = None) -> dict[str, float]:
    """The thesis's intermediate angles for a foot target: alpha, beta, psi_H, gamma, delta, phi_H, phi_K (rad).

    Raises:
        UnreachableError: the target is outside the workspace; ``distance`` says by how much (m).
    """
    g = geometry or default_geometry()
    s = side_sign(side)
    px, py, pz = _as_vector3("foot", foot)
    r = math.hypot(py, pz)
    if r < g.hip_lateral_offset:
        raise UnreachableError(
            f"{side} foot target {[px, py, pz]} is {g.hip_lateral_offset - r:.4g} m inside the hip's lateral "
            f"offset: its distance to the hip frontal axis is {r:.4g} m < l2 = {g.hip_lateral_offset} m",
            g.hip_lateral_offset - r,
        )
    alpha = math.atan2(py, -pz)  # thesis: atan(P_y / P_z), P_z downward
    beta = math.acos(g.hip_lateral_offset / r)
    psi_h = alpha + beta if s > 0 else math.pi - alpha + beta
    vertical = math.sqrt(max(r * r - g.hip_lateral_offset**2, 0.0))  # |HP| projected on the leg plane's vertical
    d = math.hypot(px, vertical)
    if d > g.max_reach:
        raise UnreachableError(
            f"{side} foot target {[px, py, pz]} is {d - g.max_reach:.4g} m beyond the leg's reach "
            f"(hip-to-foot distance {d:.4g} m > {g.max_reach:.4g} m)",
            d - g.max_reach,
        )
    if d < g.min_reach:
        raise UnreachableError(
            f"{side} foot target {[px, py, pz]} is {g.min_reach - d:.4g} m too close to the hip "
            f"(hip-to-foot distance {d:.4g} m < {g.min_reach:.4g} m, leg fully folded)",
            g.min_reach - d,
        )
    scale = g.femur / g.virtual_thigh  # l3 / (l3 + l5): triangle HDK over the virtual triangle
    l_hd = d * scale
    l_kd = g.tibia * scale
    l3 = g.femur

    def _acos(value: float) -> float:
        return math.acos(min(1.0, max(-1.0, value)))

    phi_k = _acos((l3**2 + l_kd**2 - l_hd**2) / (2.0 * l3 * l_kd))
    gamma = _acos((l3**2 + l_hd**2 - l_kd**2) / (2.0 * l3 * l_hd))
    delta = math.atan2(px, vertical)  # thesis: atan(P_x / P_z), P_z downward
    return {"alpha": alpha, "beta": beta, "psi_H": psi_h, "gamma": gamma, "delta": delta,
            "phi_H": gamma + delta, "phi_K": phi_k}


def leg_ik(side: str, foot, geometry: LegGeometry | None = None) -> np.ndarray:
    """Joint angles ``[hip_frontal, hip_sagittal, knee]`` (rad) that put the foot at ``foot``.

    The workspace is the walking one: the foot below the hip sagittal joint in the leg plane, at a
    distance from it between the folded and the straight leg, and at least ``l2`` from the frontal axis.

    ``foot`` is the foot point relative to O (the hip frontal joint), in the base frame, with the ankle
    spring at rest (m). The knee-forward branch is returned (the pantograph cannot invert the knee).

    Raises:
        UnreachableError: the target is outside the workspace; the message says by how much.
    """
    a = thesis_angles(side, foot, geometry)
    q_hf = a["psi_H"] - math.pi / 2 if side == "left" else 1.5 * math.pi - a["psi_H"]
    q_hf = math.remainder(q_hf, 2.0 * math.pi)
    return np.array([q_hf, a["phi_H"], math.pi - a["phi_K"]])

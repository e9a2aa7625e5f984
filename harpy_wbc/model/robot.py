"""Harpy's rigid-body model: the URDF loaded in Pinocchio, with ids, parameters and a standing pose.

The pantograph's tarsus joints are URDF ``<mimic>`` joints, loaded with ``mimic=True``: Pinocchio
makes them ``JointModelMimic`` (no configuration or velocity entries of their own), which ``rnea``,
``crba``, Jacobians and the centroidal map accept; ``aba`` and ``computeAllTerms`` refuse them, so
forward dynamics is left to the simulator (MuJoCo) and the whole-body QP uses ``crba`` + ``rnea``.

Configuration layout (Pinocchio order): ``q = [base xyz (m), base quaternion (x, y, z, w),
left hip_frontal, hip_sagittal, knee (rad), left ankle_spring (m), right ... ]`` (nq = 15, nv = 14).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from harpy_wbc.errors import ModelError
from harpy_wbc.kinematics.leg import LegGeometry, leg_ik
from harpy_wbc.world.constants import SIDES, side_sign
from harpy_wbc.model.parameters import DEFAULT_URDF, HarpyParameters, load_parameters

LEG_JOINTS = ("hip_frontal", "hip_sagittal", "knee")
ACTUATED_JOINTS = tuple(f"{side}_{joint}" for side in SIDES for joint in LEG_JOINTS)
SPRING_JOINTS = tuple(f"{side}_ankle_spring" for side in SIDES)
FOOT_FRAMES = tuple(f"{side}_foot" for side in SIDES)
THRUSTER_FRAMES = tuple(f"{side}_thruster" for side in SIDES)
BASE_FRAME = "base_link"


@dataclass
class HarpyModel:
    """Harpy in Pinocchio: model and data, parameters, ids and the neutral standing configuration.

    Attributes:
        model, data: Pinocchio's model (free-flyer root, mimic tarsus joints) and a data for it.
        params: the parameter file's numbers.
        geometry: the leg lengths used by the closed-form kinematics.
        urdf_path: the URDF that was loaded.
        joint_ids: Pinocchio joint id of each actuated and spring joint, by name.
        q_index, v_index: index of each actuated and spring joint in q and in v.
        frame_ids: frame id of ``base_link``, the feet and the thrusters, by name.
        q_neutral: standing configuration: feet under the hips at ``stance.leg_length``, springs at rest,
            soles on the ground z = 0.
    """

    model: pin.Model
    data: pin.Data
    params: HarpyParameters
    geometry: LegGeometry
    urdf_path: Path
    joint_ids: dict[str, int] = field(default_factory=dict)
    q_index: dict[str, int] = field(default_factory=dict)
    v_index: dict[str, int] = field(default_factory=dict)
    frame_ids: dict[str, int] = field(default_factory=dict)
    q_neutral: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def mass(self) -> float:
        """Total mass from the URDF, in kg."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def leg_angles(self, q: np.ndarray, side: str) -> np.ndarray:
        """``[hip_frontal, hip_sagittal, knee]`` of one leg read from a configuration (rad)."""
        return np.array([q[self.q_index[f"{side}_{j}"]] for j in LEG_JOINTS])

    def set_leg_angles(self, q: np.ndarray, side: str, angles) -> None:
        """Write ``[hip_frontal, hip_sagittal, knee]`` (rad) of one leg into ``q`` in place."""
        for joint, value in zip(LEG_JOINTS, angles):
            q[self.q_index[f"{side}_{joint}"]] = value

    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position of a frame for configuration ``q`` (m)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_ids[frame]].translation.copy()

    def foot_in_base(self, q: np.ndarray, side: str) -> np.ndarray:
        """Foot frame position relative to the hip frontal joint O, in the base frame (m): the IK's input."""
        pin.framesForwardKinematics(self.model, self.data, q)
        base = self.data.oMf[self.frame_ids[BASE_FRAME]]
        foot = self.data.oMf[self.frame_ids[f"{side}_foot"]]
        return base.rotation.T @ (foot.translation - base.translation) - self.geometry.hip_origin(side)


def _check_xml(path: Path) -> None:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"malformed URDF {path}: XML error: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"malformed URDF {path}: the root element is <{root.tag}>, expected <robot>")


def load_harpy(urdf_path: str | Path | None = None, parameters: HarpyParameters | str | Path | None = None) -> HarpyModel:
    """Load Harpy's URDF in Pinocchio with a free-flyer base.

    Args:
        urdf_path: the URDF; defaults to ``robots/harpy_urdf/harpy.urdf``.
        parameters: a :class:`HarpyParameters` or the path of a parameter file; defaults to the project's.

    Raises:
        ModelError: the URDF is missing, is not valid XML or URDF, or lacks a joint or frame Harpy needs.
    """
    path = Path(urdf_path) if urdf_path is not None else DEFAULT_URDF
    if not path.is_file():
        raise ModelError(f"URDF not found: {path}")
    _check_xml(path)
    params = parameters if isinstance(parameters, HarpyParameters) else load_parameters(parameters)
    try:
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), mimic=True)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"malformed URDF {path}: Pinocchio could not build it: {exc}") from None

    harpy = HarpyModel(model=model, data=model.createData(), params=params,
                       geometry=LegGeometry.from_parameters(params), urdf_path=path)
    for name in ACTUATED_JOINTS + SPRING_JOINTS:
        if not model.existJointName(name):
            raise ModelError(f"URDF {path} has no joint {name!r} (Harpy needs {', '.join(ACTUATED_JOINTS + SPRING_JOINTS)})")
        jid = model.getJointId(name)
        harpy.joint_ids[name] = jid
        harpy.q_index[name] = model.joints[jid].idx_q
        harpy.v_index[name] = model.joints[jid].idx_v
    for name in (BASE_FRAME,) + FOOT_FRAMES + THRUSTER_FRAMES:
        if not model.existFrame(name):
            raise ModelError(f"URDF {path} has no frame {name!r}")
        harpy.frame_ids[name] = model.getFrameId(name)
    # the drives' reflected rotor inertia, as the plant has it (crba adds model.armature to M's diagonal)
    armature = params.drive.rotor_inertia * params.drive.gear_ratio**2
    for name in ACTUATED_JOINTS:
        model.armature[harpy.v_index[name]] = armature
    harpy.q_neutral = neutral_configuration(harpy)
    return harpy


def neutral_configuration(harpy: HarpyModel) -> np.ndarray:
    """Standing pose: each foot under its hip sagittal joint at ``stance.leg_length``, soles at z = 0."""
    p = harpy.params
    q = pin.neutral(harpy.model)
    for side in SIDES:
        foot = np.array([0.0, side_sign(side) * p.geometry.hip_lateral_offset, -p.stance.leg_length])
        harpy.set_leg_angles(q, side, leg_ik(side, foot, harpy.geometry))
    q[2] = p.stance.leg_length + p.geometry.foot_radius
    return q

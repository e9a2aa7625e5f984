"""The data that passes between layers: measurements from the plant, commands to it.

These small dataclasses are the only thing the plant, the estimators, the controllers and the
scenarios share, so any layer can be swapped (MuJoCo for hardware, the QP for the IK position path).
Joint vectors follow ``harpy_wbc.model.robot.ACTUATED_JOINTS`` (left hip_frontal, hip_sagittal,
knee, then right); thruster vectors are ``[left, right]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DRIVE_MODES = ("position", "torque")


@dataclass
class Measurement:
    """What the plant reports after a control period.

    Attributes:
        t: time (s).
        q: configuration in Pinocchio's layout (nq = 15): base position (world, m), base quaternion
            (x, y, z, w), joint angles (rad), ankle springs (m).
        v: velocity in Pinocchio's layout (nv = 14): base linear and angular velocity in the base frame
            (m/s, rad/s), joint rates.
        imu_rpy: IMU roll, pitch, yaw (rad), with the sensor's noise and spikes.
        imu_gyro: IMU angular rate in the base frame (rad/s), noisy.
        foot_forces: ground reaction force on each foot, world frame (N), from the simulator's contacts.
        thrust: thrust each fan produces now (N), after its spin-up lag and any failure.
        imu_accel: the IMU's accelerometer, specific force in the base frame (m/s^2, ``R^T (a - g)``: +9.81 along
            the base's z at rest), averaged over the control period, noisy; None from a source without one.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    imu_rpy: np.ndarray
    imu_gyro: np.ndarray
    foot_forces: dict
    thrust: np.ndarray
    imu_accel: np.ndarray | None = None


@dataclass
class Command:
    """What a controller sends to the plant for the next control period.

    Attributes:
        joint_position: position-servo targets (rad), used in ``position`` drive mode.
        joint_torque: joint torques (N m), used in ``torque`` drive mode.
        thrust: wanted thrust per fan (N), one-way, at most the fan's maximum.
        gimbal: thrust-vector tilt about each thruster's y axis (rad), within the gimbal range.
        mode: the drive mode the command is for, ``"position"`` or ``"torque"`` (None: either; the plant reads the
            field of its own mode). A plant refuses a command for the other mode.
    """

    joint_position: np.ndarray = field(default_factory=lambda: np.zeros(6))
    joint_torque: np.ndarray = field(default_factory=lambda: np.zeros(6))
    thrust: np.ndarray = field(default_factory=lambda: np.zeros(2))
    gimbal: np.ndarray = field(default_factory=lambda: np.zeros(2))
    mode: str | None = None

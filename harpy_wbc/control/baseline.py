r"""The thesis's baseline controller: IMU filter -> capture point (deadband) -> Bezier gait -> IK ->
saturation -> position commands, and thrust from a PID on roll (thesis ch. 4-6).

Per control tick:

1. Filter the IMU's roll, pitch and rates (low-pass, then moving average).
2. The capture point gives the swing foot's offset. ``capture_source="imu"`` is the thesis's hardware
   law: x from pitch, y from roll, nothing inside +/-3 deg. ``"velocity"`` applies the thesis's
   formula ``x_cap = xdot sqrt(z_c/g)`` to the base velocity (the T265 tracking camera's on the robot,
   the simulator's here), for runs where pitch is free and no longer measures the CoM's lean.
3. The gait schedule says which foot stands and which swings. A stance foot moves back by
   ``step_length`` over its stance (the body walks forward) and returns from its capture offset to
   the nominal foothold; a swing foot follows the thesis's 4th-order Bezier from lift-off to
   ``+step_length/2`` plus the capture offset, retargeted mid-swing whenever the offset moves.
   With ``level_frame`` the targets are gravity-aligned and rotated into the base frame by the
   filtered roll and pitch; otherwise they are in the base frame as on the thesis's robot.
4. Closed-form IK of each foot target (relative to the hip frontal joint), then joint saturation
   (range and speed): position commands for the drives' PD servos. With ``pitch_kp``/``pitch_kd``
   the stance hips also servo the torso's pitch (Raibert's stance attitude servo, through the
   position command: ``q_hip_sagittal -= (k_p theta + k_d theta_dot) / n_stance``).
5. Roll PID: the wanted differential thrust :math:`u = f_R - f_L = k_p \phi + k_i \int\phi + k_d \dot\phi`
   (a positive roll lowers the right side, so the right fan pushes). Fans push one way only, so the fan on
   the side that must rise adds :math:`|u|` to the collective term ``collective_n``; both are clipped to
   ``[0, max_thrust]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harpy_wbc.estimation.measurement_gate import MeasurementGate
from harpy_wbc.errors import HarpyError, ParameterError
from harpy_wbc.estimation.imu_filter import ImuFilter
from harpy_wbc.gait.schedule import GaitSchedule, walk
from harpy_wbc.gait.swing import SwingTrajectory
from harpy_wbc.kinematics.leg import leg_ik
from harpy_wbc.kinematics.saturation import JointSaturation
from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.reduced.capture_point import ThesisCapturePointLaw, lip_omega
from harpy_wbc.types import Command, Measurement
from harpy_wbc.world.constants import GRAVITY, SIDES, side_sign

CAPTURE_SOURCES = ("imu", "velocity")
COM_ABOVE_HIP = 0.05  # m: the CoM's height above the hip joints in the standing pose (model figure)


def tilt_matrix(roll: float, pitch: float) -> np.ndarray:
    """``R_y(pitch) R_x(roll)``: base-frame vectors to the gravity-aligned heading frame."""
    c, s = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return np.array([[c, s * sr, s * cr], [0.0, cr, -sr], [-s, c * sr, c * cr]])


@dataclass
class BaselineConfig:
    """Settings of the thesis's baseline controller (SI units, angles in rad).

    Attributes:
        gait: the gait schedule (timing, step length and height).
        leg_length: stance foot depth below the hip sagittal joint (m), in (0.1, 0.59).
        foot_width: lateral foot offset beyond the hip lateral offset l2 (m).
        imu_cutoff_hz, imu_ema_weight: the IMU filter.
        capture_source: ``"imu"`` (the thesis's hardware law) or ``"velocity"``.
        capture_deadband: half-width of the hardware law's band (rad); thesis 3 deg.
        capture_gain: scale of the capture offset (1 = the LIP's capture point).
        max_capture_offset: largest foot offset the capture law may ask (m).
        retarget_threshold: capture offset change that retargets a swing (m).
        stance_return: stance feet return from their capture offset to the nominal foothold.
        level_frame: foot targets gravity-aligned (rotated into the base frame by roll and pitch).
        pitch_kp, pitch_kd: stance attitude servo (rad of hip command per rad, per rad/s); 0 = off.
        roll_kp, roll_ki, roll_kd: roll PID gains on the differential thrust (N/rad, N/(rad s), N s/rad).
        collective_n: thrust both fans give before the PID adds its differential (N).
    """

    gait: GaitSchedule
    leg_length: float = 0.46
    foot_width: float = 0.0
    imu_cutoff_hz: float = 25.0
    imu_ema_weight: float = 0.5
    capture_source: str = "imu"
    capture_deadband: float = math.radians(3.0)
    capture_gain: float = 1.0
    max_capture_offset: float = 0.12
    retarget_threshold: float = 0.005
    stance_return: bool = True
    level_frame: bool = False
    pitch_kp: float = 0.0
    pitch_kd: float = 0.0
    roll_kp: float = 150.0
    roll_ki: float = 50.0
    roll_kd: float = 30.0
    collective_n: float = 0.0
    thrust_cap_n: float | None = None  # N: the most either fan is commanded (None: the fan's own maximum)

    def __post_init__(self):
        if not 0.1 < self.leg_length < 0.59:
            raise ParameterError(f"leg_length must be in (0.1, 0.59) m, got {self.leg_length!r}")
        if self.capture_source not in CAPTURE_SOURCES:
            raise ParameterError(f"capture_source must be one of {CAPTURE_SOURCES}, got {self.capture_source!r}")
        for name in ("roll_kp", "roll_ki", "roll_kd", "collective_n", "capture_gain", "max_capture_offset",
                     "pitch_kp", "pitch_kd", "capture_deadband"):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.thrust_cap_n is not None and not (isinstance(self.thrust_cap_n, (int, float)) and 0.0 <= self.thrust_cap_n):
            raise ParameterError(f"thrust_cap_n must be a thrust >= 0 N or None, got {self.thrust_cap_n!r}")


class ThesisBaselineController:
    """The thesis's position-control pipeline with the roll PID for the thrusters.

    Args:
        robot: the model (geometry, limits, parameters).
        config: the controller's settings.
        dt: control period (s); the thesis ran 500 Hz.
    """

    drive_mode = "position"

    def __init__(self, robot: HarpyModel, config: BaselineConfig | None = None, dt: float = 0.002):
        self.robot = robot
        self.gate = MeasurementGate(robot)  # no non-finite or impossible sample reaches the filters
        self.config = config or BaselineConfig(gait=walk())
        self.dt = dt
        p = robot.params
        self.saturation = JointSaturation.from_parameters(p)
        cap = self.config.thrust_cap_n
        self.max_thrust = p.thruster.max_thrust if cap is None else min(float(cap), p.thruster.max_thrust)
        self.imu_filter = ImuFilter(dt, self.config.imu_cutoff_hz, self.config.imu_ema_weight)
        self.gyro_filter = ImuFilter(dt, self.config.imu_cutoff_hz, self.config.imu_ema_weight)
        z_c = self.config.leg_length + COM_ABOVE_HIP
        self.capture_law = ThesisCapturePointLaw(z_c, self.config.capture_deadband)
        self.omega = lip_omega(z_c, GRAVITY)
        self.reset()

    def reset(self) -> None:
        self.imu_filter.reset()
        self.gyro_filter.reset()
        self._roll_integral = 0.0
        self._swings: dict[str, SwingTrajectory | None] = {s: None for s in SIDES}
        self._landing_offset = {s: np.zeros(2) for s in SIDES}
        self._last_cmd: dict[str, np.ndarray | None] = {s: None for s in SIDES}
        self.ik_failures = 0
        self.imu_dropouts = 0
        self.log = {"pitch": 0.0, "roll": 0.0, "capture_x": 0.0, "capture_y": 0.0, "thrust_cmd": np.zeros(2)}

    def nominal_foot(self, side: str, x: float = 0.0) -> np.ndarray:
        """Stance foot target relative to the hip frontal joint (m), x forward."""
        g = self.robot.geometry
        return np.array([x, side_sign(side) * (g.hip_lateral_offset + self.config.foot_width), -self.config.leg_length])

    def standing_angles(self, side: str) -> np.ndarray:
        """Joint angles of the nominal stance (rad)."""
        return leg_ik(side, self.nominal_foot(side), self.robot.geometry)

    def _capture_offset(self, m: Measurement, roll, pitch, roll_rate, pitch_rate) -> np.ndarray:
        cfg = self.config
        if cfg.capture_source == "imu":
            offset = self.capture_law(pitch, roll, pitch_rate, roll_rate)
        else:
            v_level = tilt_matrix(roll, pitch) @ m.v[0:3]
            offset = v_level[:2] / self.omega  # the thesis's x_cap = xdot sqrt(z_c / g)
        return np.clip(cfg.capture_gain * offset, -cfg.max_capture_offset, cfg.max_capture_offset)

    def _foot_target(self, side: str, t: float, capture: np.ndarray) -> np.ndarray:
        gait, cfg = self.config.gait, self.config
        half = 0.5 * gait.step_length
        if gait.in_stance(side, t):
            self._swings[side] = None
            if t < gait.t_start:
                return self.nominal_foot(side)
            phase = gait.phase(side, t) / gait.duty_factor  # 0 at touchdown, 1 at lift-off
            offset = self._landing_offset[side] * ((1.0 - phase) if cfg.stance_return else 1.0)
            return self.nominal_foot(side, half - gait.step_length * phase) + np.array([offset[0], offset[1], 0.0])
        landing = self.nominal_foot(side, half) + np.array([capture[0], capture[1], 0.0])
        swing = self._swings[side]
        if swing is None:
            start = gait.swing_start(side, t)
            lift_off = self.nominal_foot(side, -half) + np.append(self._landing_offset[side] * (0.0 if cfg.stance_return else 1.0), 0.0)
            swing = SwingTrajectory(lift_off, landing, gait.step_height, start, gait.swing_time)
            self._swings[side] = swing
            self._landing_offset[side] = capture.copy()
        elif np.linalg.norm(capture - self._landing_offset[side]) > cfg.retarget_threshold and t < swing.t_end - 0.02:
            swing.retarget(t, landing)
            self._landing_offset[side] = capture.copy()
        return swing.sample(t)[0]

    def __call__(self, m: Measurement) -> Command:
        cfg = self.config
        m = self.gate(m)
        rpy, gyro = np.asarray(m.imu_rpy, float), np.asarray(m.imu_gyro, float)
        if not (np.all(np.isfinite(rpy)) and np.all(np.isfinite(gyro))):
            # a dropped IMU sample: hold the filters' last output rather than feed NaN through the chain
            self.imu_dropouts += 1
            rpy = self.imu_filter.average.state if self.imu_filter.average.state is not None else np.zeros(3)
            gyro = self.gyro_filter.average.state if self.gyro_filter.average.state is not None else np.zeros(3)
        roll, pitch, _ = self.imu_filter(rpy)
        roll_rate, pitch_rate, _ = self.gyro_filter(gyro)
        capture = self._capture_offset(m, roll, pitch, roll_rate, pitch_rate)
        tilt = tilt_matrix(roll, pitch) if cfg.level_frame else None
        started = m.t >= cfg.gait.t_start
        stance = [started and cfg.gait.in_stance(side, m.t) for side in SIDES]
        joints = np.zeros(6)
        for i, side in enumerate(SIDES):
            target = self._foot_target(side, m.t, capture)
            if tilt is not None:
                target = tilt.T @ target
            try:
                angles = leg_ik(side, target, self.robot.geometry)
            except HarpyError:
                self.ik_failures += 1
                last = self._last_cmd[side]
                angles = last.copy() if last is not None else self.standing_angles(side)
            if stance[i] and (cfg.pitch_kp or cfg.pitch_kd):
                angles[1] -= (cfg.pitch_kp * pitch + cfg.pitch_kd * pitch_rate) / sum(stance)
            last = self._last_cmd[side]
            angles, _ = self.saturation(side, angles, last, self.dt if last is not None else None)
            self._last_cmd[side] = angles
            joints[3 * i:3 * i + 3] = angles
        self._roll_integral = float(np.clip(self._roll_integral + roll * self.dt, -0.5, 0.5))
        u = cfg.roll_kp * roll + cfg.roll_ki * self._roll_integral + cfg.roll_kd * roll_rate
        thrust = np.clip([cfg.collective_n + max(-u, 0.0), cfg.collective_n + max(u, 0.0)], 0.0, self.max_thrust)
        self.log = {"pitch": pitch, "roll": roll, "capture_x": capture[0], "capture_y": capture[1], "thrust_cmd": thrust}
        return Command(joint_position=joints, thrust=thrust, mode="position")

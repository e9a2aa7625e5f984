"""The plant: MuJoCo built from ``robots/harpy_urdf/harpy.urdf`` through ``mujoco.MjSpec``.

What the spec adds to the URDF (never a second robot description):

* a free joint on ``base_link`` or, in gantry mode, slides x, y, z and a roll hinge, so pitch and yaw
  are held as in the thesis's Simscape model;
* elliptic friction cones, with friction constraints ``impratio`` (100) times stiffer than MuJoCo's default, so a
  foot held below its friction limit stays put instead of creeping (``PlantConfig.impratio``);
* the floor (a plane), an optional slope and boxes, all with ``contact.friction``; robot collision
  geoms touch terrain but not each other (contype 2 / conaffinity 1 against the terrain's 1 / 2);
* the ankle springs as stiff spring-dampers with preload: ``stiffness`` k and ``springref = -preload/k``
  so the joint force is ``-(preload + k s)`` for a compression ``s`` in ``[0, stroke]``;
* drive armature ``rotor_inertia * gear^2`` on the six leg joints, the URDF damping;
* six joint actuators, either torque motors (``ctrl`` = torque) or position servos with the PD inside
  the drive (``tau = kp (q_ref - q) - kd qdot``), both clipped to the drive's 8.5 N m;
* the pantograph's mimic as MuJoCo's joint equality (from the URDF import), with a stiff solref;
* the IMU: a site at the base frame's origin with MuJoCo's accelerometer on it (specific force, base frame),
  averaged over the control period's physics steps (a sensor's anti-alias filter), then given its noise.

Thrust is applied each physics step as an external force at each thruster frame (``ThrusterBank``).
Physics runs at ``physics_dt`` (1 kHz by default); ``step`` advances one control period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from harpy_wbc.errors import DriveModeError, ParameterError
from harpy_wbc.model.robot import ACTUATED_JOINTS, SPRING_JOINTS, HarpyModel, load_harpy
from harpy_wbc.sim.imu import ImuNoise, ImuSensor
from harpy_wbc.world.terrain import Terrain
from harpy_wbc.sim.thrusters import ThrusterBank
from harpy_wbc.types import DRIVE_MODES, Command, Measurement

_ROBOT_CONTYPE, _ROBOT_CONAFFINITY = 2, 1
_TERRAIN_CONTYPE, _TERRAIN_CONAFFINITY = 1, 2


def check_drive_mode(wanted: str | None, drive_mode: str) -> None:
    """Refuse a controller's commands for the other drive mode (``wanted`` None: a command for either)."""
    if wanted is not None and wanted != drive_mode:
        raise DriveModeError(f"a {wanted}-mode controller on a plant with {drive_mode} drives: its commands would be "
                             f"ignored; build the plant with PlantConfig(drive_mode={wanted!r})")


@dataclass
class PlantConfig:
    """How the simulated plant is built and run.

    Attributes:
        physics_dt: physics time step (s), 0.0005 .. 0.002.
        control_dt: control period (s): one ``step`` call; a multiple of ``physics_dt``.
        drive_mode: ``"position"`` (PD in the drive) or ``"torque"``.
        kp, kd: position-servo gains (N m/rad, N m s/rad).
        gantry: hold pitch and yaw (the thesis's Simscape set-up).
        terrain: flat ground, a slope, boxes.
        imu_noise: the IMU's noise model; ``ImuNoise.perfect()`` for a perfect sensor.
        thruster_time_constant: fan spin-up lag (s); None takes the parameter file's.
        seed: seed of the sensor noise.
        impratio: MuJoCo's ``option.impratio``, how much stiffer the friction constraints are than the normal ones,
            1 .. 1000. MuJoCo's default of 1 lets a foot loaded below its friction limit creep like a viscous
            contact (measured on the gantry: 6 mm/s at 0.29 of the limit, 13 mm/s at 0.57); 100, MuJoCo Menagerie's
            legged robots' value, holds it to 0.2 mm/s without changing the friction coefficient.
        nan_at_s: one measurement, the first at or after this time (s), is all NaN: a sensor glitch (None: none).
        drive_friction_nm: Coulomb friction in each leg drive (N m; MuJoCo's ``frictionloss``), unknown to the
            controller; the thesis's harmonic drive back-drives at ``drive.backdrive_torque`` (1.3 N m).
        latency_ms: sensing to actuation (ms, whole control periods): each command acts this much later.
        imu_tilt_bias_deg: a constant bias on the IMU's roll and pitch (deg).
        gyro_bias_rad_s: a constant bias on each gyro axis (rad/s).
        accel_bias_mps2: a constant bias on each accelerometer axis (m/s^2).
        imu_stale_ms: from 1 s on, every 2 s the IMU (angles, rates, accelerometer) holds its last value this long (ms).
        payload_kg: a mass on the base at its origin, unknown to the controller (kg).
        mu: the ground's friction coefficient (None: the parameter file's, which the controller assumes).
    """

    physics_dt: float = 0.001
    control_dt: float = 0.002
    drive_mode: str = "position"
    kp: float = 120.0
    kd: float = 1.5
    gantry: bool = False
    terrain: Terrain = field(default_factory=Terrain)
    imu_noise: ImuNoise = field(default_factory=ImuNoise)
    thruster_time_constant: float | None = None
    seed: int = 0
    impratio: float = 100.0
    nan_at_s: float | None = None
    drive_friction_nm: float = 0.0
    latency_ms: float = 0.0
    imu_tilt_bias_deg: float = 0.0
    gyro_bias_rad_s: float = 0.0
    accel_bias_mps2: float = 0.0
    imu_stale_ms: float = 0.0
    payload_kg: float = 0.0
    mu: float | None = None

    def __post_init__(self):
        if not 0.0005 <= self.physics_dt <= 0.002:
            raise ParameterError(f"physics_dt must be in [0.0005, 0.002] s, got {self.physics_dt!r}")
        ratio = self.control_dt / self.physics_dt
        if self.control_dt < self.physics_dt or abs(ratio - round(ratio)) > 1e-9:
            raise ParameterError(f"control_dt {self.control_dt} s must be a multiple of physics_dt {self.physics_dt} s")
        if self.drive_mode not in DRIVE_MODES:
            raise ParameterError(f"drive_mode must be one of {DRIVE_MODES}, got {self.drive_mode!r}")
        if not (isinstance(self.impratio, (int, float)) and 1.0 <= self.impratio <= 1000.0):
            raise ParameterError(f"impratio must be a number in [1, 1000], got {self.impratio!r}")
        if self.nan_at_s is not None and not (isinstance(self.nan_at_s, (int, float)) and self.nan_at_s >= 0.0):
            raise ParameterError(f"nan_at_s must be a time >= 0 s or None, got {self.nan_at_s!r}")
        for name, low, high in (("drive_friction_nm", 0.0, 8.5), ("latency_ms", 0.0, 100.0), ("imu_tilt_bias_deg", -20.0, 20.0),
                                ("gyro_bias_rad_s", -1.0, 1.0), ("accel_bias_mps2", -5.0, 5.0), ("imu_stale_ms", 0.0, 1000.0),
                                ("payload_kg", 0.0, 4.0)):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
                raise ParameterError(f"{name} must be a number in [{low}, {high}], got {value!r}")
        if self.mu is not None and not (isinstance(self.mu, (int, float)) and 0.05 <= self.mu <= 3.0):
            raise ParameterError(f"mu must be a friction coefficient in [0.05, 3] or None, got {self.mu!r}")


def build_mj_spec(robot: HarpyModel, config: PlantConfig) -> mujoco.MjSpec:
    """The MuJoCo spec of Harpy on its terrain, from the robot's URDF and parameters."""
    p = robot.params
    spec = mujoco.MjSpec.from_file(str(robot.urdf_path))
    spec.option.timestep = config.physics_dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = config.impratio  # stiff friction: no creep below the friction limit (PlantConfig)
    base = spec.body("base_link")
    if config.gantry:
        for name, axis in (("gantry_x", (1, 0, 0)), ("gantry_y", (0, 1, 0)), ("gantry_z", (0, 0, 1))):
            base.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis))
        base.add_joint(name="gantry_roll", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1, 0, 0])
    else:
        base.add_freejoint(name="root")
    mu = p.contact.friction if config.mu is None else config.mu
    if config.payload_kg > 0:  # a solid 10 cm cube's inertia at the base's origin
        side = 0.1
        inertia = config.payload_kg * side * side / 6.0
        base.add_body(name="payload", mass=config.payload_kg, inertia=[inertia] * 3)
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:  # collision geoms (the URDF's visuals come with 0 / 0)
            geom.contype, geom.conaffinity = _ROBOT_CONTYPE, _ROBOT_CONAFFINITY
            geom.friction = [mu, 0.005, 0.0001]
            geom.solref = [0.005, 1.0]
    terrain_geoms = []
    floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                                    rgba=[0.8, 0.8, 0.75, 1])
    terrain_geoms.append(floor)
    t = config.terrain
    if t.slope_deg != 0.0:
        angle = math.radians(t.slope_deg)
        length = 20.0
        cx = t.slope_start_x + 0.5 * length * math.cos(angle)
        cz = 0.5 * length * math.sin(angle)
        half_thickness = 0.05
        slope = spec.worldbody.add_geom(
            name="slope", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * length, 2.0, half_thickness],
            pos=[cx + half_thickness * math.sin(angle), 0, cz - half_thickness * math.cos(angle)],
            quat=[math.cos(-angle / 2), 0, math.sin(-angle / 2), 0], rgba=[0.7, 0.75, 0.7, 1])
        terrain_geoms.append(slope)
    for i, box in enumerate(t.boxes):
        terrain_geoms.append(spec.worldbody.add_geom(
            name=f"{box.name}_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * s for s in box.size],
            pos=list(box.center), rgba=[0.6, 0.45, 0.3, 1]))
    for geom in terrain_geoms:
        geom.contype, geom.conaffinity = _TERRAIN_CONTYPE, _TERRAIN_CONAFFINITY
        geom.friction = [mu, 0.005, 0.0001]
    spring = p.ankle_spring
    for name in SPRING_JOINTS:
        joint = spec.joint(name)
        joint.stiffness = [spring.stiffness, 0.0, 0.0]  # MuJoCo 4: polynomial coefficients, linear first
        joint.springref = -spring.preload / spring.stiffness
        joint.damping = [spring.damping, 0.0, 0.0]
    armature = p.drive.rotor_inertia * p.drive.gear_ratio**2
    for name in ACTUATED_JOINTS:
        spec.joint(name).armature = armature
        spec.joint(name).frictionloss = config.drive_friction_nm
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.forcelimited = True
        act.forcerange = [-p.drive.peak_torque, p.drive.peak_torque]
        if config.drive_mode == "position":
            act.set_to_position(kp=config.kp, kv=config.kd)
        else:
            act.set_to_motor()
            act.ctrllimited = True
            act.ctrlrange = [-p.drive.peak_torque, p.drive.peak_torque]
    for eq in spec.equalities:
        eq.solref = [0.004, 1.0]
    base.add_site(name="imu", pos=[0.0, 0.0, 0.0])
    spec.add_sensor(name="imu_accel", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="imu")
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8])
    return spec


def _quat_wxyz_to_rpy(w: float, x: float, y: float, z: float) -> np.ndarray:
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


class HarpyPlant:
    """Harpy in MuJoCo: build, reset, step one control period, measure.

    Args:
        config: how to build and run it.
        robot: the Pinocchio model whose URDF and parameters the plant uses (loaded when None).
    """

    def __init__(self, config: PlantConfig | None = None, robot: HarpyModel | None = None):
        self.config = config or PlantConfig()
        self.robot = robot or load_harpy()
        self.spec = build_mj_spec(self.robot, self.config)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        p = self.robot.params.thruster
        tau = p.time_constant if self.config.thruster_time_constant is None else self.config.thruster_time_constant
        self.thrusters = ThrusterBank(p.max_thrust, tau, p.gimbal_range, p.min_thrust, p.gimbal_rate)
        self.imu = ImuSensor(self.config.imu_noise, self.config.seed)
        self._glitched = False
        self._latency_ticks = int(round(self.config.latency_ms * 1e-3 / self.config.control_dt))
        self._pending: list[Command] = []
        self._imu_held = None  # (rpy, gyro, accel) while the IMU is stale
        self.substeps = int(round(self.config.control_dt / self.config.physics_dt))
        m = self.model
        self._act_ids = [m.actuator(n).id for n in ACTUATED_JOINTS]
        self._base_id = m.body("base_link").id
        self._thruster_body = [m.body(f"{s}_thruster").id for s in ("left", "right")]
        self._foot_body = {s: m.body(f"{s}_foot").id for s in ("left", "right")}
        self._terrain_geoms = {i for i in range(m.ngeom) if m.geom_contype[i] == _TERRAIN_CONTYPE}
        self._robot_collision = {i for i in range(m.ngeom) if m.geom_contype[i] == _ROBOT_CONTYPE}
        self._named_terrain: dict[str, set] = {}  # robot_touches: geom-name prefix -> terrain geoms
        self._foot_geoms = {s: {g for g in self._robot_collision if m.geom_bodyid[g] == b} for s, b in self._foot_body.items()}
        # Pinocchio index <-> MuJoCo address for every joint the two share
        names = list(ACTUATED_JOINTS) + list(SPRING_JOINTS)
        self._pin_q = np.array([self.robot.q_index[n] for n in names])
        self._pin_v = np.array([self.robot.v_index[n] for n in names])
        self._mj_q = np.array([m.joint(n).qposadr[0] for n in names])
        self._mj_v = np.array([m.joint(n).dofadr[0] for n in names])
        self._mimic = [(m.joint(f"{s}_tarsus_joint"), m.joint(f"{s}_knee")) for s in ("left", "right")]
        self._impulses: list[tuple[float, np.ndarray]] = []
        self._command = Command()
        self._other_contact: tuple[float, bool] | None = None
        self._accel_adr = m.sensor("imu_accel").adr[0]
        self._specific_force = np.zeros(3)  # the accelerometer's true reading, averaged over the last control period

    # --- set-up -----------------------------------------------------------------------------------
    def reset(self, q: np.ndarray | None = None, v: np.ndarray | None = None) -> Measurement:
        """Put the robot at Pinocchio configuration ``q`` (default: standing) with velocity ``v``."""
        q = self.robot.q_neutral.copy() if q is None else np.asarray(q, dtype=float)
        mujoco.mj_resetData(self.model, self.data)
        self._other_contact = None
        self._glitched = False  # the nan_at_s measurement has not been made yet
        self._imu_held = None
        d = self.data
        d.qpos[self._mj_q] = q[self._pin_q]
        for tarsus, knee in self._mimic:
            d.qpos[tarsus.qposadr[0]] = -d.qpos[knee.qposadr[0]]
        x, y, z, w = q[3:7]
        if self.config.gantry:
            rpy = _quat_wxyz_to_rpy(w, x, y, z)
            d.qpos[0:3] = q[0:3]
            d.qpos[3] = rpy[0]
        else:
            d.qpos[0:3] = q[0:3]
            d.qpos[3:7] = [w, x, y, z]  # MuJoCo's quaternion order is (w, x, y, z)
        if v is not None:
            v = np.asarray(v, dtype=float)
            d.qvel[self._mj_v] = v[self._pin_v]
            if not self.config.gantry:
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, d.qpos[3:7])
                d.qvel[0:3] = rot.reshape(3, 3) @ v[0:3]  # MuJoCo: world linear velocity
                d.qvel[3:6] = v[3:6]  # both: angular velocity in the base frame
        self.thrusters.thrust[:] = 0.0
        self.thrusters.gimbal[:] = 0.0
        self._command = Command(joint_position=self.actuated_positions())
        self._apply_command(self._command)
        self._pending = [self._command] * self._latency_ticks  # what acts while the first commands are in flight
        mujoco.mj_forward(self.model, self.data)
        self._specific_force = self._accelerometer()
        return self.measure()

    def _accelerometer(self) -> np.ndarray:
        return self.data.sensordata[self._accel_adr:self._accel_adr + 3].copy()

    def add_impulse(self, time: float, impulse) -> None:
        """Push the base with ``impulse`` (N s, world frame) at ``time`` (s), spread over one physics step."""
        impulse = np.asarray(impulse, dtype=float).reshape(3)
        if not np.all(np.isfinite(impulse)):
            raise ParameterError(f"impulse must be finite, got {impulse.tolist()}")
        self._impulses.append((float(time), impulse))

    def set_thrust_state(self, thrust) -> None:
        """Set the fans' present thrust (N), as if they had spun up already."""
        self.thrusters.thrust = np.array(self.thrusters.clip_command(thrust))

    # --- running ----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def actuated_positions(self) -> np.ndarray:
        return self.data.qpos[self._mj_q[:6]].copy()

    def _apply_command(self, command: Command) -> None:
        check_drive_mode(command.mode, self.config.drive_mode)
        ctrl = command.joint_position if self.config.drive_mode == "position" else command.joint_torque
        ctrl = np.asarray(ctrl, dtype=float)
        if not np.all(np.isfinite(ctrl)):
            raise ParameterError(f"joint command is not finite: {ctrl.tolist()}")
        self.data.ctrl[self._act_ids] = ctrl

    def step(self, command: Command) -> Measurement:
        """Apply ``command`` for one control period and return the measurement at its end."""
        if self._latency_ticks:  # each command acts latency_ms later (before the first arrives: the idle command)
            self._pending.append(command)
            command = self._pending.pop(0)
        self._command = command
        self._apply_command(command)
        d, dt = self.data, self.config.physics_dt
        specific_force = np.zeros(3)
        for _ in range(self.substeps):
            d.xfrc_applied[:] = 0.0
            thrust = self.thrusters.step(command.thrust, d.time, dt)
            gimbal = self.thrusters.step_gimbal(command.gimbal, dt)
            for i, body in enumerate(self._thruster_body):
                direction = self.thrusters.direction(d.xmat[body].reshape(3, 3), gimbal[i])
                d.xfrc_applied[body, :3] = thrust[i] * direction
            tick = int(round(d.time / dt))
            for t_imp, impulse in self._impulses:
                if tick == int(round(t_imp / dt)):  # exactly one physics step, free of float drift
                    d.xfrc_applied[self._base_id, :3] += impulse / dt
            mujoco.mj_step(self.model, d)
            specific_force += self._accelerometer()  # (computed by mj_step's forward pass, before it integrates)
        self._specific_force = specific_force / self.substeps
        return self.measure()

    # --- measuring --------------------------------------------------------------------------------
    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Base position (m) and rotation matrix, world frame."""
        return self.data.xpos[self._base_id].copy(), self.data.xmat[self._base_id].reshape(3, 3).copy()

    def configuration(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in Pinocchio's layout (see :class:`harpy_wbc.types.Measurement`)."""
        d = self.data
        q = np.zeros(self.robot.model.nq)
        v = np.zeros(self.robot.model.nv)
        pos, rot = self.base_pose()
        q[0:3] = pos
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.reshape(-1))
        q[3:7] = [quat[1], quat[2], quat[3], quat[0]]
        # [angular, linear] of the base in its own frame, at the frame's origin as Pinocchio's free flyer has it: mjOBJ_XBODY.
        # (mjOBJ_BODY is centred at the body's centre of mass, 7 cm above the origin: read there, the
        # base velocity would be off by w x 0.07 m, 0.058 m/s pitching at 0.8 rad/s in a jump's flight)
        vel6 = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_XBODY, self._base_id, vel6, 1)
        v[0:3] = vel6[3:6]
        v[3:6] = vel6[0:3]
        q[self._pin_q] = d.qpos[self._mj_q]
        v[self._pin_v] = d.qvel[self._mj_v]
        return q, v

    def contact_forces(self) -> tuple[dict, bool]:
        """Ground reaction force on each foot (world frame, N) and whether another robot body touches terrain."""
        m, d = self.model, self.data
        forces = {"left": np.zeros(3), "right": np.zeros(3)}
        other = False
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if g1 in self._terrain_geoms and g2 in self._robot_collision:
                robot_geom, sign = g2, 1.0
            elif g2 in self._terrain_geoms and g1 in self._robot_collision:
                robot_geom, sign = g1, -1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            world = c.frame.reshape(3, 3).T @ f6[:3]  # the force geom1 exerts on geom2
            for side, geoms in self._foot_geoms.items():
                if robot_geom in geoms:
                    forces[side] += sign * world
                    break
            else:
                other = True
        return forces, other

    def measure(self) -> Measurement:
        q, v = self.configuration()
        _, rot = self.base_pose()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.reshape(-1))
        rpy = _quat_wxyz_to_rpy(*quat)
        rpy_meas, gyro_meas = self.imu.read(rpy, v[3:6])
        accel = self.imu.read_accel(self._specific_force)
        c = self.config
        if c.imu_tilt_bias_deg or c.gyro_bias_rad_s or c.accel_bias_mps2:
            rpy_meas = rpy_meas + np.radians([c.imu_tilt_bias_deg, c.imu_tilt_bias_deg, 0.0])
            gyro_meas = gyro_meas + c.gyro_bias_rad_s
            accel = accel + c.accel_bias_mps2
        if c.imu_stale_ms > 0:
            phase = self.time - 1.0
            if phase >= 0.0 and phase % 2.0 < c.imu_stale_ms * 1e-3:
                if self._imu_held is None:
                    self._imu_held = (rpy_meas, gyro_meas, accel)
                rpy_meas, gyro_meas, accel = (x.copy() for x in self._imu_held)
            else:
                self._imu_held = None
        forces, other = self.contact_forces()
        self._other_contact = (self.time, other)  # the same scan answers other_body_on_ground at this time
        m = Measurement(t=self.time, q=q, v=v, imu_rpy=rpy_meas, imu_gyro=gyro_meas, foot_forces=forces,
                        thrust=self.thrusters.thrust.copy(), imu_accel=accel)
        if self.config.nan_at_s is not None and not self._glitched and self.time >= self.config.nan_at_s - 1e-9:
            self._glitched = True
            nan = (lambda a: np.full_like(np.asarray(a, dtype=float), np.nan))
            m = Measurement(t=m.t, q=nan(q), v=nan(v), imu_rpy=nan(rpy_meas), imu_gyro=nan(gyro_meas),
                            foot_forces={k: nan(f) for k, f in forces.items()}, thrust=nan(m.thrust),
                            imu_accel=nan(m.imu_accel) if m.imu_accel is not None else None)
        return m

    def center_of_mass(self) -> tuple[np.ndarray, np.ndarray]:
        """Whole-body CoM position (m) and velocity (m/s), world frame, from MuJoCo."""
        d = self.data
        mujoco.mj_subtreeVel(self.model, d)
        root = self.model.body_rootid[self._base_id]
        return d.subtree_com[root].copy(), d.subtree_linvel[root].copy()

    def foot_positions(self) -> np.ndarray:
        """World positions of the two foot frames (2 x 3, m), [left, right]."""
        return np.array([self.data.xpos[self._foot_body[s]] for s in ("left", "right")])

    def joint_torques(self) -> np.ndarray:
        """Torques the six drives apply now (N m), after their saturation."""
        return self.data.actuator_force[self._act_ids].copy()

    def joint_velocities(self) -> np.ndarray:
        """Rates of the six actuated joints (rad/s)."""
        return self.data.qvel[self._mj_v[:6]].copy()

    def other_body_on_ground(self) -> bool:
        """True when a robot body other than a foot touches the terrain (from the last measurement's
        contact scan when it is of the present time, so a tick scans the contacts once)."""
        cached = self._other_contact
        if cached is not None and cached[0] == self.time:
            return cached[1]
        return self.contact_forces()[1]

    def robot_touches(self, geom_prefix: str) -> bool:
        """True when a robot geom touches a terrain geom whose name starts with ``geom_prefix`` (a box, say)."""
        targets = self._named_terrain.get(geom_prefix)
        if targets is None:  # the geoms a prefix names, found once
            m = self.model
            targets = self._named_terrain[geom_prefix] = {g for g in self._terrain_geoms
                                                          if (m.geom(g).name or "").startswith(geom_prefix)}
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 in targets and c.geom2 in self._robot_collision) or \
                    (c.geom2 in targets and c.geom1 in self._robot_collision):
                return True
        return False

    def true_rpy(self) -> np.ndarray:
        """The base's roll, pitch, yaw (rad) from the simulator, without sensor noise."""
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.xmat[self._base_id])
        return _quat_wxyz_to_rpy(*quat)

"""The MuJoCo plant against physics: free fall, hover, springs, thrust lag and failure, impulses, gantry."""

import math

import mujoco
import numpy as np
import pytest

from harpy_wbc import ParameterError
from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig
from harpy_wbc.world.terrain import Box, Terrain
from harpy_wbc.sim.thrusters import ThrusterBank
from harpy_wbc.types import Command

G = 9.81
QUIET = ImuNoise.perfect()


@pytest.fixture(scope="module")
def plant(robot):
    return HarpyPlant(PlantConfig(imu_noise=QUIET), robot)


def _hold(plant, thrust=(0.0, 0.0)):
    return Command(joint_position=plant.robot.q_neutral[[7, 8, 9, 11, 12, 13]], thrust=np.array(thrust, float))


def _lifted(plant, height=2.0):
    q = plant.robot.q_neutral.copy()
    q[2] = height
    plant.reset(q)
    return plant


def test_dropped_body_falls_as_free_fall_predicts(plant):
    _lifted(plant)
    c0, _ = plant.center_of_mass()
    cmd = _hold(plant)
    for _ in range(150):
        plant.step(cmd)
    t = plant.time
    c, v = plant.center_of_mass()
    assert c[2] == pytest.approx(c0[2] - 0.5 * G * t * t, abs=2e-3)
    assert v[2] == pytest.approx(-G * t, abs=1e-2)
    np.testing.assert_allclose(c[:2], c0[:2], atol=1e-3)


def test_thrust_equal_to_weight_holds_a_hovering_body(plant):
    _lifted(plant)
    weight = plant.robot.mass * G
    plant.set_thrust_state([weight / 2, weight / 2])
    cmd = _hold(plant, [weight / 2, weight / 2])
    c0, _ = plant.center_of_mass()
    for _ in range(150):
        plant.step(cmd)
    c, v = plant.center_of_mass()
    t = plant.time
    assert abs(c[2] - c0[2]) < 0.01 * 0.5 * G * t * t  # under 1 % of the free-fall drop (0.44 m)
    assert abs(v[2]) < 0.01 * G * t  # the small rest: the thrust line is 3 cm off the CoM and tilts it


def test_ankle_spring_preload_and_stiffness(plant, params):
    k, preload = params.ankle_spring.stiffness, params.ankle_spring.preload
    model, data = plant.model, plant.data
    joint = model.joint("left_ankle_spring")
    for s in (0.0, 0.005, 0.015):
        plant.reset()
        data.qpos[joint.qposadr[0]] = s
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        assert data.qfrc_spring[joint.dofadr[0]] == pytest.approx(-(preload + k * s), rel=1e-9)
    assert model.jnt_range[joint.id].tolist() == pytest.approx([0.0, params.ankle_spring.stroke])


def test_standing_on_the_gantry_the_feet_carry_the_weight(robot):
    plant = HarpyPlant(PlantConfig(gantry=True, imu_noise=QUIET), robot)
    plant.reset()
    cmd = _hold(plant)
    for _ in range(500):
        m = plant.step(cmd)
    total = m.foot_forces["left"] + m.foot_forces["right"]
    assert total[2] == pytest.approx(robot.mass * G, rel=0.01)
    assert abs(m.imu_rpy[1]) < 1e-6 and abs(m.imu_rpy[2]) < 1e-6  # pitch and yaw held
    for side in ("left", "right"):
        f = m.foot_forces[side]
        assert math.hypot(f[0], f[1]) <= robot.params.contact.friction * f[2] + 1e-6


def test_thrust_lag_and_failure(robot):
    plant = HarpyPlant(PlantConfig(imu_noise=QUIET), robot)
    _lifted(plant)
    tau = robot.params.thruster.time_constant
    plant.thrusters.fail("left", 0.3)
    cmd = _hold(plant, [20.0, 20.0])
    while plant.time < tau - 1e-9:
        m = plant.step(cmd)
    assert m.thrust[1] == pytest.approx(20.0 * (1 - math.exp(-1)), rel=0.02)
    while plant.time < 0.35:
        m = plant.step(cmd)
    assert m.thrust[0] == 0.0 and m.thrust[1] > 19.0
    assert np.all(plant.data.xfrc_applied[plant._thruster_body[0]] == 0.0)  # a failed fan gives no force
    over = _hold(plant, [500.0, -5.0])
    m = plant.step(over)
    assert m.thrust[1] <= robot.params.thruster.max_thrust and m.thrust[0] == 0.0


def test_the_gimbal_servo_turns_the_thrust_at_its_rate(robot):
    """A gimbal commanded to its stop at once turns toward it at ``gimbal_rate``: after ``n`` control periods the
    thrust (MuJoCo's applied force) is tilted ``min(n rate dt, range)`` from the fan's axis; a non-finite command
    holds it."""
    plant = HarpyPlant(PlantConfig(imu_noise=QUIET), robot)
    _lifted(plant)
    th = robot.params.thruster
    dt = plant.config.control_dt
    plant.set_thrust_state([2.0, 2.0])
    cmd = _hold(plant, [2.0, 2.0])
    cmd.gimbal = np.array([th.gimbal_range, -th.gimbal_range])
    for n in range(1, 40):
        plant.step(cmd)
        force = plant.data.xfrc_applied[plant._thruster_body[0], :3]
        axis = plant.data.xmat[plant._thruster_body[0]].reshape(3, 3)
        local = axis.T @ force  # in the fan's frame: (T sin g, 0, T cos g)
        expected = min(n * th.gimbal_rate * dt, th.gimbal_range)
        assert math.atan2(local[0], local[2]) == pytest.approx(expected, abs=1e-4)  # (the body turns a little in a step)
        np.testing.assert_allclose(plant.thrusters.gimbal, [expected, -expected], atol=1e-12)
    cmd.gimbal = np.array([np.nan, 0.0])
    plant.step(cmd)
    assert plant.thrusters.gimbal[0] == pytest.approx(th.gimbal_range)
    assert plant.thrusters.gimbal[1] == pytest.approx(-th.gimbal_range + th.gimbal_rate * dt)
    with pytest.raises(ParameterError, match="gimbal rate"):
        ThrusterBank(53.0, 0.1, 0.5, gimbal_rate=0.0)


def test_impulse_changes_momentum_by_its_value(plant):
    _lifted(plant)
    plant._impulses.clear()
    plant.add_impulse(0.05, [2.0, -1.0, 0.0])
    cmd = _hold(plant)
    _, v0 = plant.center_of_mass()
    for _ in range(50):
        plant.step(cmd)
    _, v1 = plant.center_of_mass()
    dv = v1 - v0
    assert dv[0] == pytest.approx(2.0 / plant.robot.mass, rel=1e-3)
    assert dv[1] == pytest.approx(-1.0 / plant.robot.mass, rel=1e-3)
    plant._impulses.clear()


def test_gantry_holds_pitch_and_yaw_under_a_push(robot):
    plant = HarpyPlant(PlantConfig(gantry=True, imu_noise=QUIET), robot)
    plant.reset()
    plant.add_impulse(0.02, [1.0, 1.0, 0.0])
    cmd = _hold(plant)
    for _ in range(100):
        m = plant.step(cmd)
    assert abs(m.imu_rpy[1]) < 1e-9 and abs(m.imu_rpy[2]) < 1e-9
    assert abs(m.v[1]) > 0.01 or abs(m.imu_rpy[0]) > 1e-4  # the push did move the free directions


def test_feet_pushed_along_the_ground_below_their_friction_limit_stay_put(robot):
    """On the gantry (pitch held), the fans' gimbals push the body along x at 0.4 of the feet's normal force, 0.57 of
    the friction coefficient: the feet must not slide. With MuJoCo's default impratio of 1 they creep 13 mm/s."""
    plant = HarpyPlant(PlantConfig(gantry=True, imu_noise=QUIET), robot)
    plant.reset()
    thrust, weight = 10.0, robot.mass * G
    gimbal = 0.44  # rad: 2 T sin(g) / (m g - 2 T cos(g)) = 0.40
    cmd = _hold(plant, (thrust, thrust))
    cmd.gimbal = np.array([gimbal, gimbal])
    feet = []
    for _ in range(1500):
        m = plant.step(cmd)
        feet.append(plant.foot_positions()[:, :2].copy())
    total = m.foot_forces["left"] + m.foot_forces["right"]
    ratio = math.hypot(total[0], total[1]) / total[2]
    assert ratio == pytest.approx(2 * thrust * math.sin(gimbal) / (weight - 2 * thrust * math.cos(gimbal)), rel=0.05)
    assert ratio > 0.5 * robot.params.contact.friction
    drift = np.linalg.norm(feet[-1] - feet[499], axis=1)  # over the last 2 s
    assert np.all(drift < 1e-3), f"feet crept {drift * 1e3} mm in 2 s"


def test_slope_and_box_terrain_where_the_terrain_says(robot):
    terrain = Terrain(slope_deg=20.0, slope_start_x=0.5, boxes=[Box((2.0, 3.0, 0.1), (0.2, 0.4, 0.2))])
    plant = HarpyPlant(PlantConfig(terrain=terrain, imu_noise=QUIET), robot)
    plant.reset()
    geomid = np.zeros(1, dtype=np.int32)
    for x in (0.2, 1.0, 1.8):
        dist = mujoco.mj_ray(plant.model, plant.data, np.array([x, 1.5, 5.0]), np.array([0, 0, -1.0]), None, 1, -1, geomid)
        assert 5.0 - dist == pytest.approx(terrain.height(x), abs=1e-6)
    dist = mujoco.mj_ray(plant.model, plant.data, np.array([2.0, 3.0, 5.0]), np.array([0, 0, -1.0]), None, 1, -1, geomid)
    assert 5.0 - dist == pytest.approx(0.2, abs=1e-6)


def test_imu_noise_and_spikes(robot):
    noise = ImuNoise(angle_noise=0.01, rate_noise=0.05, spike_probability=0.05, spike_magnitude=0.5)
    plant = HarpyPlant(PlantConfig(gantry=True, imu_noise=noise, seed=3), robot)
    plant.reset()
    readings = np.array([plant.measure().imu_rpy[0] for _ in range(4000)])
    spikes = np.abs(readings) > 0.06
    assert 0.02 < spikes.mean() < 0.06
    assert np.std(readings[~spikes]) == pytest.approx(0.01, rel=0.1)


def test_bad_configuration_is_refused():
    with pytest.raises(ParameterError, match="physics_dt"):
        PlantConfig(physics_dt=0.01)
    with pytest.raises(ParameterError, match="multiple"):
        PlantConfig(physics_dt=0.001, control_dt=0.0015)
    with pytest.raises(ParameterError, match="drive_mode"):
        PlantConfig(drive_mode="voltage")
    with pytest.raises(ParameterError, match="impratio"):
        PlantConfig(impratio=0.0)


def test_nan_command_never_reaches_the_actuators(plant):
    plant.reset()
    with pytest.raises(ParameterError, match="not finite"):
        plant.step(Command(joint_position=np.full(6, np.nan)))


def test_the_measured_base_velocity_is_the_base_frame_origins(robot):
    """Pinocchio's free flyer moves the base frame's origin: the plant's measured ``v[0:3]`` is that point's velocity
    (base frame), the free joint's own, not the base body's centre of mass's (7 cm above it) as MuJoCo's ``mjOBJ_BODY``
    would give; checked spinning, where the two differ by w x r, and against the origin's finite difference."""
    plant = HarpyPlant(PlantConfig(drive_mode="torque", imu_noise=QUIET), robot)
    q = robot.q_neutral.copy()
    q[2] = 1.5  # in the air: nothing touches
    v = np.zeros(robot.model.nv)
    v[0:3], v[3:6] = [0.1, -0.2, 0.3], [0.4, 0.8, -0.3]
    m = plant.reset(q, v)
    _, R = plant.base_pose()
    assert np.allclose(R @ m.v[0:3], plant.data.qvel[0:3], atol=1e-12)
    assert np.allclose(m.v, v, atol=1e-9)  # what reset was given comes back
    before = plant.data.qpos[0:3].copy()  # (the free joint's position: the base frame's origin)
    world_velocity = R @ m.v[0:3]
    m = plant.step(Command())
    moved = (plant.data.qpos[0:3] - before) / plant.config.control_dt
    assert np.allclose(moved, world_velocity + np.array([0, 0, -9.81]) * plant.config.control_dt / 2, atol=2e-2)

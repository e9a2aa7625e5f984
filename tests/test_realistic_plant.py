"""The robot as it is: the plant's imperfections, each measured in MuJoCo, and the controller's answers to them."""

import dataclasses
import math

import numpy as np
import pytest

from harpy_wbc.scenarios import get_scenario
from harpy_wbc.scenarios.runner import run_setup
from harpy_wbc.sim import HarpyPlant, ImuNoise, PlantConfig
from harpy_wbc.types import Command


def _lifted(config, robot):
    plant = HarpyPlant(config, robot)
    q = robot.q_neutral.copy()
    q[2] += 1.0  # in the air: only the fans and gravity act
    plant.reset(q)
    return plant


def test_latency_delays_each_command_by_whole_control_periods(robot):
    for latency, ticks in ((0.0, 0), (8.0, 4)):
        plant = _lifted(PlantConfig(drive_mode="torque", latency_ms=latency, imu_noise=ImuNoise.perfect()), robot)
        thrust = [plant.step(Command(thrust=np.array([20.0, 20.0]), mode="torque")).thrust[0] for _ in range(8)]
        assert np.count_nonzero(np.array(thrust) < 1e-9) == ticks, (latency, thrust)


def test_a_payload_adds_its_mass_and_the_ground_its_friction(robot):
    plant = HarpyPlant(PlantConfig(payload_kg=0.8, mu=0.5), robot)
    assert plant.model.body_mass.sum() == pytest.approx(robot.mass + 0.8, abs=1e-9)
    floor = plant.model.geom("floor").id
    assert plant.model.geom_friction[floor, 0] == pytest.approx(0.5)


def test_imu_biases_and_a_stale_imu(robot):
    plant = HarpyPlant(PlantConfig(imu_noise=ImuNoise.perfect(), imu_tilt_bias_deg=2.0, gyro_bias_rad_s=0.05), robot)
    truth = HarpyPlant(PlantConfig(imu_noise=ImuNoise.perfect()), robot)
    m, t = plant.reset(), truth.reset()
    assert np.allclose(m.imu_rpy[:2] - t.imu_rpy[:2], math.radians(2.0)) and np.allclose(m.imu_gyro - t.imu_gyro, 0.05)
    stale = HarpyPlant(PlantConfig(imu_noise=ImuNoise(), imu_stale_ms=100.0), robot)  # noisy: no two fresh readings agree
    stale.reset()
    hold = Command(joint_position=stale.actuated_positions())
    readings = {}
    for _ in range(600):  # 1.2 s: the first stale burst is 1.0 .. 1.1 s
        m = stale.step(hold)
        readings[round(m.t, 3)] = m.imu_accel.copy()
    assert np.array_equal(readings[1.0], readings[1.098])
    assert not np.array_equal(readings[0.9], readings[0.902]) and not np.array_equal(readings[1.1], readings[1.102])


def _walk(overrides, duration=8.0, tweak=None):
    scenario = get_scenario("walk")
    params = scenario.resolve({"speed": 0.5, **overrides})
    setup = scenario.build(params, 0)
    if tweak is not None:
        tweak(setup)
    return run_setup(setup, "walk", params, duration, 0).metrics


def test_drive_friction_falls_the_walk_and_its_feed_forward_holds_it():
    """1.3 N m of Coulomb friction per drive (the thesis's back-driving torque): the walk falls within 3 s;
    with the friction fed forward it walks."""
    assert _walk({"drive_friction_nm": 1.3}, duration=4.0)["fell"]
    m = _walk({"drive_friction_nm": 1.3, "friction_comp_nm": 1.3})
    assert m["success"] and m["limit_violations"] == 0


def test_a_gyro_bias_is_learnt_and_without_the_estimate_the_walk_falls():
    """0.05 rad/s on each gyro axis, on the estimate: the estimator learns the bias and the walk goes on; with the
    bias estimate off it falls."""
    m = _walk({"estimator": True, "gyro_bias_rad_s": 0.05})
    assert m["success"]

    def no_bias_estimate(setup):
        estimator = setup.controller.estimator
        estimator.config = dataclasses.replace(estimator.config, gyro_bias_time_constant=0.0)

    assert _walk({"estimator": True, "gyro_bias_rad_s": 0.05}, tweak=no_bias_estimate)["fell"]


def _fan_trace(tau, commands, dead_from=None, dt=0.002):
    """Measured thrust of a first-order fan (time constant ``tau``) under ``commands``, dead from tick ``dead_from``."""
    thrust, out = 0.0, []
    beta = math.exp(-dt / tau)
    for k, command in enumerate(commands):
        out.append(0.0 if dead_from is not None and k >= dead_from else thrust)
        thrust = beta * thrust + (1.0 - beta) * command
    return out


def test_a_slow_fan_is_not_taken_for_a_dead_one_and_a_dead_one_is_found():
    """The monitor's model has the parameter file's 0.1 s lag. A healthy fan of 0.2 s under bang-bang commands (53 N
    and 0, as the QP sends them through the lag) is never flagged; a dead one is found within 50 ms."""
    from harpy_wbc.wbc.controller import FanMonitor

    rng = np.random.default_rng(0)
    commands = np.repeat(rng.choice([0.0, 8.0, 53.0], size=200), 5)  # 2 s of commands held 10 ms each
    beta = math.exp(-0.002 / 0.1)
    for tau, dead_from in ((0.2, None), (0.1, None), (0.1, 300), (0.2, 300)):
        monitor = FanMonitor(beta)
        measured = _fan_trace(tau, commands, dead_from)
        for k, (m, c) in enumerate(zip(measured, commands)):
            monitor.update(k * 0.002, np.array([m, 0.0]), np.array([c, 0.0]))
        if dead_from is None:
            assert not monitor.failed[0], tau
        else:
            assert monitor.failed[0] and monitor.failure_time[0] - dead_from * 0.002 < 0.05, (tau, monitor.failure_time)


def test_with_a_slower_fan_than_it_believes_the_walk_goes_on():
    """The plant's fans lag 0.2 s, the controller's model 0.1 s: no fan is taken for failed and the walk goes on."""
    scenario = get_scenario("walk")
    params = scenario.resolve({"speed": 0.5, "fan_lag_s": 0.2})
    setup = scenario.build(params, 0)
    m = run_setup(setup, "walk", params, 8.0, 0).metrics
    assert setup.controller.fans.failed == [False, False]
    assert m["success"]


def test_an_imu_tilt_bias_is_levelled_out_and_without_the_levelling_the_walk_falls():
    """A 2 deg bias on the IMU's roll and pitch, on the estimate: the accelerometer levels it out over the first
    0.4 s (standing) and the walk goes on; without the levelling it falls."""
    m = _walk({"estimator": True, "imu_tilt_bias_deg": 2.0})
    assert m["success"] and m["estimator"]["tilt_error_deg"]["max"] < 0.5

    def no_levelling(setup):
        estimator = setup.controller.estimator
        estimator.config = dataclasses.replace(estimator.config, level_time=0.0)

    assert _walk({"estimator": True, "imu_tilt_bias_deg": 2.0}, tweak=no_levelling)["fell"]

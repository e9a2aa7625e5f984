"""The floating-base estimator and the IMU's accelerometer, against closed forms and the simulator's state."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from harpy_wbc import scenarios
from harpy_wbc.errors import ParameterError
from harpy_wbc.estimation.base_state import BaseStateEstimator, EstimatorConfig
from harpy_wbc.metrics.estimate import estimate_errors
from harpy_wbc.model.robot import load_harpy
from harpy_wbc.sim.imu import ImuNoise, ImuSensor

DT = 0.002
UP = np.array([0.0, 0.0, 9.81])  # the specific force at rest, level
PLANTED = {"left": 1.0, "right": 1.0}
AIRBORNE = {"left": 0.0, "right": 0.0}


@pytest.fixture(scope="module")
def robot():
    return load_harpy()


def test_the_accelerometer_reads_the_bases_specific_force(robot):
    """MuJoCo's accelerometer, averaged over a control period, against the base velocity's finite difference,
    ``R^T (dv/dt - g)``, tick by tick through a walk's first steps (impacts included)."""
    setup = scenarios.get_scenario("walk").build(scenarios.get_scenario("walk").resolve({}), 0)
    plant, controller = setup.plant, setup.controller
    m = plant.measure()
    previous = plant.data.qvel[0:3].copy()  # MuJoCo's free joint: world linear velocity of the base origin
    errors, sizes = [], []
    for _ in range(600):
        m = plant.step(controller(m))
        velocity = plant.data.qvel[0:3].copy()
        _, R = plant.base_pose()
        expected = R.T @ ((velocity - previous) / DT + UP)
        previous = velocity
        errors.append(np.linalg.norm(m.imu_accel - expected))
        sizes.append(np.linalg.norm(expected - R.T @ UP))
    assert max(sizes) > 2.0  # the walk did accelerate the base
    assert np.median(errors) < 0.02 and max(errors) < 0.1 * max(sizes)


def test_accelerometer_noise_leaves_the_angles_noise_as_it_was():
    """The accelerometer draws from its own stream: the angles and rates read the same with or without it."""
    rpy, gyro = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -0.5])
    quiet, noisy = ImuSensor(ImuNoise(accel_noise=0.0), 3), ImuSensor(ImuNoise(accel_noise=0.06), 3)
    for _ in range(50):
        noisy.read_accel(UP)
        a, b = quiet.read(rpy, gyro), noisy.read(rpy, gyro)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    readings = np.array([noisy.read_accel(UP) for _ in range(4000)])
    assert np.std(readings, axis=0) == pytest.approx([0.06] * 3, rel=0.1)


def _level(robot, z=0.6):
    q = robot.q_neutral.copy()
    q[2] = z
    return q


def test_with_no_foot_down_the_base_flies_the_accelerometers_parabola(robot):
    """Airborne, the estimate is the ballistic closed form p0 + v0 t + (R f + g) t^2 / 2 (here f = 0: free fall)."""
    q0 = _level(robot)
    v0 = np.zeros(robot.model.nv)
    v0[0:3] = [0.4, -0.1, 1.5]
    est = BaseStateEstimator(robot, DT)
    est.reset(q0, v0)
    n = 250
    for _ in range(n):
        q, v = est.update(np.zeros(3), np.zeros(3), np.zeros(3), q0, v0, AIRBORNE)
    t = n * DT
    expected = q0[0:3] + v0[0:3] * t + 0.5 * np.array([0, 0, -9.81]) * t * t
    assert np.allclose(q[0:3], expected, atol=1e-9)
    assert np.allclose(v[0:3], v0[0:3] + np.array([0, 0, -9.81]) * t, atol=1e-9)


def test_planted_feet_bring_a_wrong_velocity_to_rest(robot):
    """Standing still with a wrong start velocity (0.6 m/s), the filter sure of it: the feet's
    innovations fail the contact test (the filter thinks they move), so they are rejected until ``relock_time``, then
    taken again and the estimate comes to the truth within another 0.2 s."""
    q_true = robot.q_neutral.copy()
    v_true = np.zeros(robot.model.nv)
    est = BaseStateEstimator(robot, DT)
    q_start = q_true.copy()
    v_start = v_true.copy()
    v_start[0:3] = [0.6, 0.0, 0.0]
    est.reset(q_start, v_start)
    relock = int(round(est.config.relock_time / DT))
    for _ in range(relock - 5):
        q, v = est.update(np.zeros(3), np.zeros(3), UP, q_true, v_true, PLANTED)
    assert np.linalg.norm(v[0:3]) == pytest.approx(0.6) and est.contacts_rejected == 2 * (relock - 5)
    for _ in range(105):
        q, v = est.update(np.zeros(3), np.zeros(3), UP, q_true, v_true, PLANTED)
    assert np.linalg.norm(v[0:3]) < 0.01


def test_after_a_flight_a_foot_counts_once_its_spring_is_loaded(robot):
    """0.5 s airborne (held up: the accelerometer reads g), then both feet planned down while their springs read no load and their velocity would pass the
    contact test: the estimate flies on as if no foot were down (a jump's walker lands by estimated clearance, which may
    be early); without the flight rule the same feet would count; with a loaded spring they do."""
    q0 = _level(robot)
    v0 = np.zeros(robot.model.nv)
    v0[0:3] = [0.05, 0.0, -0.02]  # slow enough that the no-slip row's innovation passes the test
    flying, landing = BaseStateEstimator(robot, DT), BaseStateEstimator(robot, DT)
    no_rule = BaseStateEstimator(robot, DT, config=EstimatorConfig(flight_time=100.0))
    for est in (flying, landing, no_rule):
        est.reset(q0, v0)
        for _ in range(250):
            est.update(np.zeros(3), np.zeros(3), UP, q0, v0, AIRBORNE)
    q_free, _ = flying.update(np.zeros(3), np.zeros(3), UP, q0, v0, AIRBORNE)
    q_planned, _ = landing.update(np.zeros(3), np.zeros(3), UP, q0, v0, PLANTED)
    assert np.allclose(q_planned[0:3], q_free[0:3], atol=1e-12) and landing.contacts_rejected == 2
    q_no_rule, _ = no_rule.update(np.zeros(3), np.zeros(3), UP, q0, v0, PLANTED)
    assert np.abs(q_no_rule[0:3] - q_free[0:3]).max() > 1e-4 and no_rule.contacts_rejected == 0
    loaded = q0.copy()
    loaded[[robot.q_index["left_ankle_spring"], robot.q_index["right_ankle_spring"]]] = 0.005
    q_down, v_down = landing.update(np.zeros(3), np.zeros(3), UP, loaded, v0, PLANTED)
    assert abs(q_down[2] - flying.update(np.zeros(3), np.zeros(3), UP, loaded, v0, AIRBORNE)[0][2]) > 1e-3


def test_an_imu_spike_is_ignored_and_a_lasting_offset_is_taken(robot):
    """A 15 deg spike for one sample moves the attitude by nothing; an offset held ``gate_ticks`` is accepted."""
    q0 = robot.q_neutral.copy()
    v0 = np.zeros(robot.model.nv)
    config = EstimatorConfig(gate_ticks=10, level_time=0.0)  # (levelling, the gyro alone: no spike to gate)
    est = BaseStateEstimator(robot, DT, config=config)
    est.reset(q0)
    zero = np.zeros(3)
    spike = np.array([math.radians(15.0), 0.0, 0.0])
    est.update(spike, zero, UP, q0, v0, PLANTED)
    assert est.spikes == 1 and pin.log3(est.rotation).dot(pin.log3(est.rotation)) < 1e-12
    for _ in range(config.gate_ticks):
        est.update(spike, zero, UP, q0, v0, PLANTED)
    roll = pin.rpy.matrixToRpy(est.rotation)[0]
    assert roll == pytest.approx(math.radians(15.0), abs=1e-6)


def test_the_contact_tests_mahalanobis_length_is_numpys():
    from harpy_wbc.estimation.base_state import _mahalanobis3

    rng = np.random.default_rng(4)
    for _ in range(20):
        A = rng.normal(size=(3, 3))
        S, nu = A @ A.T + 0.1 * np.eye(3), rng.normal(size=3)
        assert _mahalanobis3(S, nu) == pytest.approx(nu @ np.linalg.solve(S, nu), rel=1e-9)


def test_the_estimator_refuses_bad_input(robot):
    with pytest.raises(ParameterError, match="before reset"):
        BaseStateEstimator(robot, DT).update(np.zeros(3), np.zeros(3), UP, robot.q_neutral, np.zeros(14), PLANTED)
    est = BaseStateEstimator(robot, DT)
    est.reset(robot.q_neutral)
    with pytest.raises(ParameterError, match="not finite"):
        est.update(np.array([np.nan, 0, 0]), np.zeros(3), UP, robot.q_neutral, np.zeros(14), PLANTED)
    from harpy_wbc.types import Measurement

    no_accelerometer = Measurement(t=0.0, q=robot.q_neutral, v=np.zeros(14), imu_rpy=np.zeros(3), imu_gyro=np.zeros(3),
                                   foot_forces={}, thrust=np.zeros(2))
    with pytest.raises(ParameterError, match="accelerometer"):
        est(no_accelerometer, PLANTED)
    with pytest.raises(ParameterError, match="slip_noise"):
        EstimatorConfig(slip_noise=0.0)
    with pytest.raises(ParameterError, match="dt"):
        BaseStateEstimator(robot, 0.0)


def test_walking_on_the_estimate_walks_and_the_estimate_tracks_the_simulator(tmp_path):
    """The walk with ``estimator=on``: the controller sees only the noisy IMU (spikes too), the encoders and its
    planned contacts; it walks (the scenario's own criterion, from MuJoCo's state), and its view of the base stays
    within a few cm/s and a tenth of a degree of the simulator's; the plots show it against MuJoCo's."""
    from harpy_wbc.viz.plots import write_plots

    result = scenarios.run("walk", {"estimator": True}, duration=4.0)
    m = result.metrics
    assert m["success"] and not m["fell"] and m["limit_violations"] == 0
    e = m["estimator"]
    assert e["imu_spikes_ignored"] > 0  # the thesis's spikes were there, and gated
    assert e["velocity_error_mps"]["rms"] < 0.03 and e["velocity_error_mps"]["max"] < 0.15
    assert e["tilt_error_deg"]["max"] < 0.5 and e["height_error_m"]["max"] < 0.01
    assert e["horizontal_drift_m"]["max"] < 0.05
    errors = estimate_errors(result.log)  # the log's estimate, row for row against the state at its own time
    assert len(errors["t"]) == len(result.log.t) - 1 and np.all(np.diff(errors["t"]) > 0)
    assert (tmp_path / "state_estimate.png") in write_plots(result, tmp_path)


def test_the_seed_sets_the_sensor_noise_only_with_the_estimator():
    """On the simulator's state the seed changes nothing (a noiseless IMU nobody reads); on the estimate it does."""
    def speed(estimator, seed):
        return scenarios.run("walk", {"estimator": estimator}, duration=1.5, seed=seed).metrics["mean_speed_mps"]

    assert speed(False, 0) == speed(False, 1)
    assert speed(True, 0) != speed(True, 1)


def test_a_gyro_bias_is_learnt_from_fresh_readings_and_not_from_an_imu_holding_one(robot):
    """A 0.05 rad/s roll-rate bias on a robot at rest: learnt to within 10 % in 8 s from noisy readings; readings
    repeated exactly (an IMU holding its last value) teach the bias nothing."""
    q0, v0 = robot.q_neutral.copy(), np.zeros(robot.model.nv)
    rng = np.random.default_rng(0)
    fresh, held = (BaseStateEstimator(robot, DT, config=EstimatorConfig(level_time=0.0)) for _ in range(2))
    for est in (fresh, held):
        est.reset(q0)
    bias = np.array([0.05, 0.0, 0.0])
    reading = (np.zeros(3), bias.copy())
    for k in range(4000):
        noisy = (rng.normal(scale=1e-3, size=3), bias + rng.normal(scale=1e-3, size=3))
        fresh.update(*noisy, UP, q0, v0, PLANTED)
        if k == 0:
            reading = noisy
        held.update(*reading, UP, q0, v0, PLANTED)  # the same sample, over and over
    assert fresh.gyro_bias[0] == pytest.approx(0.05, rel=0.1)
    assert np.all(np.abs(held.gyro_bias) < 1e-5)  # (the first reading alone, before it was seen twice)

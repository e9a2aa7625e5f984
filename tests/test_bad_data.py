"""Non-finite and impossible measurements never enter a filter or a plan; the controller runs on through them."""

import dataclasses

import numpy as np
import pytest

from harpy_wbc import scenarios
from harpy_wbc.estimation.measurement_gate import MeasurementGate
from harpy_wbc.scenarios import get_scenario
from harpy_wbc.scenarios.runner import run_setup
from harpy_wbc.sim import HarpyPlant, PlantConfig


@pytest.fixture(scope="module")
def start(robot):
    return HarpyPlant(PlantConfig(), robot).reset()


def test_a_good_measurement_passes_the_gate_unchanged(robot, start):
    gate = MeasurementGate(robot)
    assert gate(start) is start and gate.rejected == 0


@pytest.mark.parametrize("field, index, value, reason", [
    ("q", 9, np.nan, "non-finite"),
    ("q", 3, 0.9, "unit quaternion"),
    ("q", 9, 4.0, "beyond its range"),
    ("v", 0, 40.0, "velocity"),
    ("thrust", 0, 200.0, "thrust"),
    ("imu_gyro", 1, np.inf, "imu_gyro"),
    ("imu_rpy", 0, np.nan, "imu_rpy"),
    ("imu_accel", 2, np.nan, "imu_accel"),
    ("v", 4, 100.0, "velocity"),  # a base rate over 60 rad/s
    ("v", 10, -300.0, "velocity"),  # a joint rate over 200 rad/s
    ("thrust", 1, -5.0, "thrust"),
])
def test_a_bad_sample_is_replaced_by_the_last_good_one_and_named(robot, start, field, index, value, reason):
    gate = MeasurementGate(robot)
    gate(start)
    bad = getattr(start, field).copy()
    bad[index] = value
    out = gate(dataclasses.replace(start, t=start.t + 0.002, **{field: bad}))
    assert gate.rejected == 1 and reason in gate.last_reason
    assert out.t == start.t + 0.002 and np.array_equal(out.q, start.q) and np.array_equal(out.thrust, start.thrust)


def test_a_bad_foot_force_a_wrong_size_and_a_missing_array_are_named(robot, start):
    gate = MeasurementGate(robot)
    forces = dict(start.foot_forces, right=np.array([0.0, 0.0, 5000.0]))
    assert "right foot" in gate.problem(dataclasses.replace(start, foot_forces=forces))
    assert "15 and 14 entries" in gate.problem(dataclasses.replace(start, q=start.q[:-1]))
    assert "not an array" in gate.problem(dataclasses.replace(start, imu_gyro=None))
    assert gate.problem(dataclasses.replace(start, foot_forces={})) is None  # a source without force sensing


def test_the_plant_glitches_one_measurement_when_asked(robot):
    plant = HarpyPlant(PlantConfig(nan_at_s=0.004), robot)
    plant.reset()
    from harpy_wbc.types import Command

    hold = Command(joint_position=plant.actuated_positions())
    finite = [bool(np.all(np.isfinite(plant.step(hold).q))) for _ in range(5)]
    assert finite == [True, False, True, True, True]  # the measurement at 4 ms only


def _walk(params, gate=True):
    scenario = get_scenario("walk")
    resolved = scenario.resolve(params)
    setup = scenario.build(resolved, 0)
    if not gate:  # the ablation: every sample reaches the filters and the plan
        setup.controller.gate = lambda m: m
    return run_setup(setup, "walk", resolved, 4.0, 0).metrics, setup


def test_one_nan_sample_does_not_end_the_walk_and_without_the_gate_it_does():
    m, setup = _walk({"speed": 0.5, "nan_at_s": 2.0})
    assert m["success"] and m["mpc_failures"] == 0 and m["limit_violations"] == 0
    assert setup.controller.gate.rejected == 1
    ablated, _ = _walk({"speed": 0.5, "nan_at_s": 2.0}, gate=False)
    assert ablated["mpc_failures"] > 100  # the disturbance observer holds the NaN: every later plan fails
    assert not ablated["success"]


def test_on_the_estimate_one_nan_sample_is_ridden_through():
    m = scenarios.run("walk", {"speed": 0.5, "nan_at_s": 2.0, "estimator": True}, duration=4.0).metrics
    assert m["success"] and m["rejected_samples"] == 1
    with pytest.raises(Exception, match="not finite"):  # without the gate the estimator refuses the sample
        _walk({"speed": 0.5, "nan_at_s": 2.0, "estimator": True}, gate=False)


def test_the_governor_holds_its_reference_through_a_non_finite_margin(robot):
    from harpy_wbc.governor.erg import ComGovernor
    from harpy_wbc.wbc import RobotState, StandingReference, WbcConfig

    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    governor = ComGovernor.for_robot(robot, WbcConfig())
    refs = StandingReference(com=state.com.copy(), posture=robot.q_neutral.copy())(0.0, state)
    governor(0.0, state, refs)
    governor.safety_margin = lambda s: float("nan")
    out = governor(0.002, state, StandingReference(com=state.com + [0.0, 0.05, 0.0], posture=robot.q_neutral)(0.0, state))
    assert np.all(np.isfinite(out.com)) and np.all(np.isfinite(governor.v))

"""The drives' friction, learnt from the swing legs in MuJoCo, is the plant's; the feed-forward direction is the plan's."""

import numpy as np
import pytest

from harpy_wbc import scenarios
from harpy_wbc.errors import ParameterError
from harpy_wbc.wbc.friction import LOOKAHEAD_S, FrictionObserver, feed_forward


@pytest.mark.parametrize("plant_friction", [0.0, 2.0])
def test_the_observer_learns_the_plants_drive_friction_walking(plant_friction):
    """MuJoCo's frictionloss is the truth: from 0 (a belief of 1.3 N m reserved in the QP) the estimate goes to it."""
    result = scenarios.run("walk", {"drive_friction_nm": plant_friction, "friction_comp_nm": 1.3}, duration=6.0)
    observer = result.setup.controller.qp.friction
    assert not result.metrics["fell"]
    assert observer.samples.min() > 20  # every joint learnt from its swings (a hip's frontal joint moves little)
    busy = observer.samples > 400
    assert busy.sum() >= 4 and np.all(np.abs(observer.value[busy] - plant_friction) < 0.3), observer.value
    if plant_friction > 0:  # from 0 every estimate has gone most of the way
        assert np.all(observer.value > 0.5 * plant_friction), observer.value
    else:
        assert np.all(observer.value < 0.1), observer.value


def test_the_feed_forward_follows_the_planned_motion_at_rest():
    friction = np.full(2, 1.3)
    at_rest = feed_forward(friction, np.zeros(2), np.array([20.0, -20.0]))  # asked to move, not moving yet
    assert at_rest[0] == pytest.approx(1.3 * np.tanh(LOOKAHEAD_S * 20.0 / 0.1)) and at_rest[1] < -1.2
    assert np.allclose(feed_forward(friction, np.array([1.0, -1.0]), np.zeros(2)), [1.3, -1.3], atol=1e-4)


def test_a_grounded_leg_and_a_slow_joint_teach_nothing():
    M, h = np.eye(14), np.zeros(14)
    observer = FrictionObserver(0.5, act_v=np.arange(6, 12), legs=["left"] * 3 + ["right"] * 3, damping=0.0, dt=0.002)
    v = np.zeros(14)
    v[6:12] = [1.0, 1.0, 0.1, 1.0, 1.0, 1.0]
    observer.remember(M, h, v, torque=np.full(6, 2.0), contact={"right": 1.0})  # the left leg swings
    observer.learn(v)  # no acceleration: the 2 N m went into friction
    assert observer.value[:2] == pytest.approx(0.5 + 0.02 * 1.5)  # the swinging, moving joints learn toward 2 N m
    assert observer.value[2] == 0.5 and np.all(observer.value[3:] == 0.5)  # a slow joint, a grounded leg: not


def test_bad_gains_are_refused():
    with pytest.raises(ParameterError):
        FrictionObserver(1.0, act_v=np.arange(6), legs=["left"] * 6, damping=0.0, dt=0.002, gain=0.0)

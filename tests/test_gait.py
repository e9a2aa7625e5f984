"""Bezier curves, the thesis's swing curve, gait schedules and retargetable swings."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from harpy_wbc import ParameterError
from harpy_wbc.gait.bezier import BezierCurve, swing_curve
from harpy_wbc.gait.schedule import GaitSchedule, trot_in_place, walk
from harpy_wbc.gait.swing import SwingTrajectory

points_strategy = st.integers(1, 7).flatmap(
    lambda n: arrays(float, (n + 1, 3), elements=st.floats(-1, 1, allow_nan=False))
)


@settings(max_examples=100, deadline=None)
@given(points=points_strategy, duration=st.floats(0.1, 2.0), s=st.floats(0.05, 0.95))
def test_derivatives_match_finite_differences(points, duration, s):
    curve = BezierCurve(points, duration)
    t = s * duration
    h = 1e-6 * duration
    fd = (curve.at_time(t + h) - curve.at_time(t - h)) / (2 * h)
    np.testing.assert_allclose(curve.derivative().at_time(t), fd, atol=1e-5)
    vel = curve.derivative()
    fd2 = (vel.at_time(t + h) - vel.at_time(t - h)) / (2 * h)
    np.testing.assert_allclose(vel.derivative().at_time(t), fd2, atol=1e-4 / duration**2)


@settings(max_examples=50, deadline=None)
@given(points=points_strategy)
def test_endpoints_and_partition_of_unity(points):
    curve = BezierCurve(points)
    np.testing.assert_allclose(curve.evaluate(0.0), points[0], atol=1e-12)
    np.testing.assert_allclose(curve.evaluate(1.0), points[-1], atol=1e-12)
    s = np.linspace(0, 1, 11)
    np.testing.assert_allclose(curve.basis(s).sum(axis=1), 1.0, atol=1e-12)


def test_bernstein_against_de_casteljau():
    rng = np.random.default_rng(1)
    points = rng.normal(size=(6, 2))
    for s in np.linspace(0, 1, 7):
        p = points.copy()
        while len(p) > 1:
            p = (1 - s) * p[:-1] + s * p[1:]
        np.testing.assert_allclose(BezierCurve(points).evaluate(s), p[0], atol=1e-12)


def test_thesis_swing_curve():
    start, end = np.array([0.0, 0.15, 0.02]), np.array([0.1, 0.15, 0.02])
    curve = swing_curve(start, end, height=0.08, duration=0.3)
    assert curve.order == 4
    np.testing.assert_allclose(curve.points[1], start)
    np.testing.assert_allclose(curve.points[3], end)
    np.testing.assert_allclose(curve.points[2], [0.05, 0.15, 0.1])
    vel = curve.derivative()
    np.testing.assert_allclose(vel.at_time(0.0), 0.0, atol=1e-12)  # lifts off and lands at rest
    np.testing.assert_allclose(vel.at_time(0.3), 0.0, atol=1e-12)
    assert curve.at_time(0.15)[2] == pytest.approx(0.02 + 6 / 16 * 0.08)
    apex = swing_curve(start, end, height=0.08, apex=True)
    z = apex.evaluate(np.linspace(0, 1, 1001))[:, 2]
    assert z.max() == pytest.approx(0.02 + 0.08, abs=1e-9)
    with pytest.raises(ParameterError, match="swing height"):
        swing_curve(start, end, height=-0.01)


def test_schedule_alternates_with_double_support():
    gait = walk(period=1.0, duty_factor=0.6, t_start=0.1)
    assert gait.contacts(0.05) == {"left": True, "right": True}  # standing before the start
    ts = np.linspace(0.1, 5.1, 5001)[:-1]
    left = np.array([gait.in_stance("left", t) for t in ts])
    right = np.array([gait.in_stance("right", t) for t in ts])
    assert left.mean() == pytest.approx(0.6, abs=0.002)
    assert (left & right).mean() == pytest.approx(2 * 0.6 - 1, abs=0.002)
    assert not np.any(~left & ~right)  # a walk never flies
    t = 0.1 + 0.7  # left is 70 % through its cycle: in swing, 25 % through it
    assert gait.swing_progress("left", t) == pytest.approx(0.25)
    assert gait.swing_start("left", t) == pytest.approx(0.1 + 0.6)
    assert gait.next_touchdown("left", t) == pytest.approx(0.1 + 1.0)
    trot = trot_in_place(period=0.5)
    assert trot.step_length == 0.0 and trot.swing_time == pytest.approx(0.25)


def test_schedule_rejects_bad_parameters():
    with pytest.raises(ParameterError, match="period"):
        GaitSchedule(period=0.0, duty_factor=0.5)
    with pytest.raises(ParameterError, match="duty_factor"):
        GaitSchedule(period=0.5, duty_factor=1.0)
    with pytest.raises(ParameterError, match="double support"):
        walk(duty_factor=0.5)


def test_retarget_mid_swing_is_continuous_and_lands_on_the_new_target():
    swing = SwingTrajectory([0, 0.15, 0.02], [0.08, 0.15, 0.02], height=0.06, t_start=1.0, duration=0.3)
    t = 1.12
    p_before, v_before, _ = swing.sample(t)
    new_target = np.array([0.14, 0.19, 0.02])
    swing.retarget(t, new_target)
    p_after, v_after, _ = swing.sample(t)
    np.testing.assert_allclose(p_after, p_before, atol=1e-12)
    np.testing.assert_allclose(v_after, v_before, atol=1e-12)
    p_end, v_end, _ = swing.sample(1.3)
    np.testing.assert_allclose(p_end, new_target, atol=1e-12)
    np.testing.assert_allclose(v_end, 0.0, atol=1e-12)
    # the retargeted curve's velocity still matches finite differences of its position
    h = 1e-6
    fd = (swing.sample(1.2 + h)[0] - swing.sample(1.2 - h)[0]) / (2 * h)
    np.testing.assert_allclose(swing.sample(1.2)[1], fd, atol=1e-6)
    with pytest.raises(ParameterError, match="swing ends"):
        swing.retarget(1.3, new_target)

"""The IMU filter chain and the capture point, against closed forms and the simulated LIP."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from harpy_wbc import ParameterError
from harpy_wbc.estimation.imu_filter import ExponentialMovingAverage, ImuFilter, LowPassFilter
from harpy_wbc.reduced.capture_point import (
    GRAVITY,
    ThesisCapturePointLaw,
    capture_point_offset,
    instantaneous_capture_point,
    orbital_energy,
)


def test_low_pass_step_response_is_the_closed_form():
    lpf = LowPassFilter(cutoff_hz=10.0, dt=0.002)
    lpf(0.0)
    a = lpf.alpha
    out = np.array([lpf(1.0) for _ in range(200)])
    np.testing.assert_allclose(out, 1 - (1 - a) ** np.arange(1, 201), atol=1e-12)


def test_low_pass_attenuates_by_its_cutoff():
    dt, fc = 0.0005, 5.0
    lpf = LowPassFilter(fc, dt)
    t = np.arange(0, 4, dt)
    y = np.array([lpf(math.sin(2 * math.pi * fc * ti)) for ti in t])
    amplitude = np.abs(y[len(t) // 2:]).max()
    assert amplitude == pytest.approx(1 / math.sqrt(2), rel=0.03)


def test_ema_and_chain():
    ema = ExponentialMovingAverage(0.25)
    assert ema(4.0) == 4.0  # starts at the first sample
    assert ema(0.0) == pytest.approx(3.0)
    imu = ImuFilter(dt=0.002, cutoff_hz=20.0, ema_weight=0.2)
    rng = np.random.default_rng(0)
    truth = math.radians(5.0)
    samples = truth + rng.normal(scale=math.radians(1.0), size=1000)
    samples[::97] += math.radians(30.0)  # the spikes the thesis saw
    out = np.array([imu([s]) for s in samples])[:, 0]
    assert np.std(out[200:] - truth) < 0.25 * np.std(samples[200:] - truth)
    assert abs(out[200:].mean() - truth) < math.radians(1.0)
    assert imu([1.0, 2.0]).shape == (2,)
    with pytest.raises(ParameterError, match="not finite"):
        imu([float("nan"), 0.0])
    with pytest.raises(ParameterError, match="cutoff"):
        LowPassFilter(0.0, 0.002)


def test_classic_capture_point_is_the_thesis_formula():
    z_c, xdot = 0.5, 0.4
    assert capture_point_offset(xdot, z_c) == pytest.approx(xdot * math.sqrt(z_c / GRAVITY))
    # orbital energy about a foot at the capture point is zero
    x_rel = 0.0 - instantaneous_capture_point(0.0, xdot, z_c)
    assert orbital_energy(x_rel, xdot, z_c) == pytest.approx(0.0, abs=1e-12)


def test_stepping_on_the_capture_point_brings_the_lip_to_rest():
    z_c = 0.5
    omega = math.sqrt(GRAVITY / z_c)
    c0, v0 = np.array([0.02, -0.01]), np.array([0.3, -0.2])
    foot = instantaneous_capture_point(c0, v0, z_c)

    def lip(_, s):
        return np.concatenate([s[2:], omega**2 * (s[:2] - foot)])

    sol = solve_ivp(lip, (0, 3.0), np.concatenate([c0, v0]), rtol=1e-10, atol=1e-12)
    end = sol.y[:, -1]
    np.testing.assert_allclose(end[:2], foot, atol=1e-4)
    np.testing.assert_allclose(end[2:], 0.0, atol=1e-3)
    # a foot 2 cm short of it lets the pendulum fall over the foot
    short = foot - np.array([0.02, 0.0])
    sol = solve_ivp(lambda _, s: np.concatenate([s[2:], omega**2 * (s[:2] - short)]), (0, 3.0),
                    np.concatenate([c0, v0]), rtol=1e-10)
    assert sol.y[0, -1] - short[0] > 0.5


def test_thesis_law_acts_only_outside_the_band():
    law = ThesisCapturePointLaw(z_c=0.5)
    np.testing.assert_allclose(law(math.radians(2.9), math.radians(-2.9), 1.0, 1.0), [0.0, 0.0])
    pitch, rate = math.radians(6.0), 0.5
    out = law(pitch, 0.0, rate, 0.0)
    x = 0.5 * math.sin(pitch)
    xdot = 0.5 * math.cos(pitch) * rate
    assert out[0] == pytest.approx(x + xdot * math.sqrt(0.5 / GRAVITY))
    assert out[1] == 0.0  # x from pitch, y from roll, independently
    assert law(0.0, math.radians(5.0))[1] < 0  # rolling right (positive roll) steps to the right
    with pytest.raises(ParameterError, match="z_c"):
        ThesisCapturePointLaw(z_c=-0.1)

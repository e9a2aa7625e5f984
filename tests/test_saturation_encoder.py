"""Joint saturation keeps the legs in range and off each other; encoder counts round-trip."""

import math

import numpy as np
import pinocchio as pin
import pytest

from harpy_wbc import ParameterError
from harpy_wbc.kinematics.encoder import EncoderConversion
from harpy_wbc.kinematics.saturation import JointSaturation, hip_frontal_inner_limit


def test_saturation_clamps_to_the_urdf_ranges(robot):
    sat = JointSaturation.from_parameters(robot.params)
    for side in ("left", "right"):
        names = [f"{side}_{j}" for j in ("hip_frontal", "hip_sagittal", "knee")]
        lower = np.array([robot.model.lowerPositionLimit[robot.q_index[n]] for n in names])
        upper = np.array([robot.model.upperPositionLimit[robot.q_index[n]] for n in names])
        out, clamped = sat(side, [10.0, -10.0, 0.5])
        np.testing.assert_allclose(out, [upper[0], lower[1], 0.5])
        assert clamped.tolist() == [True, True, False]
        inside = 0.5 * (lower + upper)
        out, clamped = sat(side, inside)
        np.testing.assert_allclose(out, inside)
        assert not clamped.any()


def test_saturation_limits_the_speed(params):
    sat = JointSaturation.from_parameters(params)
    dt = 0.002
    out, clamped = sat("left", [0.0, 1.0, 1.0], previous=[0.0, 0.0, 1.0], dt=dt)
    assert out[1] == pytest.approx(params.drive.max_velocity * dt)
    assert clamped.tolist() == [False, True, False]
    with pytest.raises(ParameterError, match="dt must be > 0"):
        sat("left", [0, 0, 1], previous=[0, 0, 1], dt=0.0)
    with pytest.raises(ParameterError, match="not finite"):
        sat("left", [0, float("nan"), 1])


def test_inner_hip_limit_is_the_derived_clearance_limit(params):
    derived = hip_frontal_inner_limit(params)
    lower = params.joint_limits.hip_frontal_left[0]
    assert lower >= derived  # at least as safe as the derivation
    assert lower - derived < 0.01  # and not much more conservative


def test_saturated_legs_stay_off_each_other(robot):
    """Any pair of saturated commands: every point of each leg stays on its own side of the mid-plane."""
    sat = JointSaturation.from_parameters(robot.params)
    clearance = robot.params.saturation.midplane_clearance
    radius = robot.params.geometry.foot_radius
    rng = np.random.default_rng(4)
    bodies = ("knee", "tarsus_joint", "ankle_spring")
    worst = math.inf
    for _ in range(2000):
        q = robot.q_neutral.copy()
        q[:7] = [0, 0, 0, 0, 0, 0, 1]
        for side in ("left", "right"):
            wanted = rng.uniform([-1.0, -1.5, -0.5], [1.0, 2.0, 3.0])
            robot.set_leg_angles(q, side, sat(side, wanted)[0])
        pin.forwardKinematics(robot.model, robot.data, q)
        for side, sign in (("left", 1), ("right", -1)):
            for body in bodies:
                y = robot.data.oMi[robot.model.getJointId(f"{side}_{body}")].translation[1]
                margin = sign * y - (radius if body == "ankle_spring" else 0.0)
                worst = min(worst, margin)
    assert worst >= clearance - 1e-9


def test_encoder_counts_round_trip(params):
    enc = EncoderConversion.from_parameters(params)
    assert enc.to_counts(2 * math.pi) == 8192 * 30  # one joint turn = 30 motor turns
    rng = np.random.default_rng(0)
    angles = rng.uniform(-3, 3, size=1000)
    counts = enc.to_counts(angles)
    assert counts.dtype == np.int64
    assert np.max(np.abs(enc.to_angles(counts) - angles)) <= 0.5 * enc.resolution + 1e-15
    offset = EncoderConversion.from_parameters(params, offset_counts=1234)
    assert offset.to_counts(0.0) == 1234 and offset.to_angles(1234) == 0.0
    with pytest.raises(ParameterError, match="non-finite"):
        enc.to_counts([0.0, math.inf])

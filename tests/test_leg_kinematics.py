"""The thesis's closed-form leg IK and FK against Pinocchio, MuJoCo and placo, over the workspace."""

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import harpy_wbc
from harpy_wbc import ParameterError, UnreachableError, leg_fk, leg_ik
from harpy_wbc.kinematics.leg import thesis_angles
from harpy_wbc.model.parameters import DEFAULT_URDF

SIDES = ("left", "right")
angles_strategy = st.tuples(
    st.floats(-0.5, 0.5), st.floats(-0.8, 1.6), st.floats(0.15, 2.6)
)


@settings(max_examples=300, deadline=None)
@given(side=st.sampled_from(SIDES), angles=angles_strategy)
def test_fk_ik_round_trip(side, angles):
    """Over the joint ranges, wherever the foot is below the hip sagittal joint (the IK's workspace)."""
    geometry = harpy_wbc.LegGeometry.from_parameters()
    _, phi, knee = angles
    assume(geometry.virtual_thigh * math.cos(phi) + geometry.tibia * math.cos(phi - knee) > 1e-3)
    foot = leg_fk(side, angles)
    q = leg_ik(side, foot)
    np.testing.assert_allclose(q, angles, atol=1e-9)
    assert np.linalg.norm(leg_fk(side, q) - foot) < 1e-9


def _workspace_points(rng, n):
    geometry = harpy_wbc.LegGeometry.from_parameters()
    points = []
    while len(points) < n:
        side = SIDES[len(points) % 2]
        angles = [rng.uniform(-0.5, 0.5), rng.uniform(-0.8, 1.6), rng.uniform(0.15, 2.6)]
        points.append((side, angles))
    return geometry, points


def test_ik_fk_round_trip_from_targets():
    """Targets first: IK then FK gives the target back to 1e-9 m."""
    rng = np.random.default_rng(11)
    geometry, points = _workspace_points(rng, 500)
    for side, angles in points:
        target = leg_fk(side, angles) + rng.normal(scale=0.01, size=3)
        try:
            q = leg_ik(side, target)
        except UnreachableError:
            continue
        assert np.linalg.norm(leg_fk(side, q) - target) < 1e-9


def test_fk_equals_pinocchio_foot_frame(robot):
    """Any base pose, any joint angles in range: the closed form equals Pinocchio's foot frame."""
    rng = np.random.default_rng(5)
    lower, upper = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
    for _ in range(200):
        q = robot.q_neutral.copy()
        q[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(lower, upper)
        q[robot.q_index["left_ankle_spring"]] = q[robot.q_index["right_ankle_spring"]] = 0.0
        for side in SIDES:
            angles = robot.leg_angles(q, side)
            assert np.linalg.norm(robot.foot_in_base(q, side) - leg_fk(side, angles)) < 1e-9


def test_fk_equals_mujoco_body_positions(robot):
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(DEFAULT_URDF))  # base welded at the world origin
    data = mujoco.MjData(model)
    rng = np.random.default_rng(8)
    for _ in range(50):
        data.qpos[:] = 0.0
        for side in SIDES:
            angles = [rng.uniform(-0.17, 0.17), rng.uniform(-0.7, 1.5), rng.uniform(0.2, 2.5)]
            for name, value in zip(("hip_frontal", "hip_sagittal", "knee"), angles):
                data.qpos[model.joint(f"{side}_{name}").qposadr[0]] = value
            data.qpos[model.joint(f"{side}_tarsus_joint").qposadr[0]] = -angles[2]  # the mimic's equality
            mujoco.mj_kinematics(model, data)
            foot = data.xpos[model.body(f"{side}_foot").id] - robot.geometry.hip_origin(side)
            assert np.linalg.norm(foot - leg_fk(side, angles)) < 1e-9


def test_ik_agrees_with_placo_kinematics_solver(robot):
    placo = pytest.importorskip("placo")
    wrapper = placo.RobotWrapper(str(DEFAULT_URDF), placo.Flags.ignore_collisions)
    solver = placo.KinematicsSolver(wrapper)
    solver.mask_fbase(True)
    solver.enable_joint_limits(False)
    for side in SIDES:
        gear = solver.add_gear_task()
        gear.set_gear(f"{side}_tarsus_joint", f"{side}_knee", -1.0)  # placo ignores <mimic>: impose it
        gear.configure(f"{side}_pantograph", "hard", 1.0)
    springs = solver.add_joints_task()
    springs.set_joints({"left_ankle_spring": 0.0, "right_ankle_spring": 0.0})
    springs.configure("springs", "hard", 1.0)
    tasks = {side: solver.add_position_task(f"{side}_foot", np.zeros(3)) for side in SIDES}
    for task in tasks.values():
        task.configure("foot", "hard", 1.0)
    rng = np.random.default_rng(2)
    for _ in range(10):
        for side in SIDES:  # start near the standing pose (the knee-forward branch)
            for joint, value in zip(("hip_frontal", "hip_sagittal", "knee"), robot.leg_angles(robot.q_neutral, side)):
                wrapper.set_joint(f"{side}_{joint}", value)
            wrapper.set_joint(f"{side}_tarsus_joint", -wrapper.get_joint(f"{side}_knee"))
        targets = {}
        for side, sign in (("left", 1), ("right", -1)):
            targets[side] = np.array([rng.uniform(-0.15, 0.15), sign * rng.uniform(0.07, 0.2), -rng.uniform(0.35, 0.55)])
            tasks[side].target_world = robot.geometry.hip_origin(side) + targets[side]
        wrapper.update_kinematics()
        for _ in range(60):
            solver.solve(True)
            wrapper.update_kinematics()
        for side in SIDES:
            placo_angles = [wrapper.get_joint(f"{side}_{j}") for j in ("hip_frontal", "hip_sagittal", "knee")]
            np.testing.assert_allclose(leg_ik(side, targets[side]), placo_angles, atol=1e-6)


def test_thesis_hip_frontal_angle_is_oh_from_the_vertical(robot):
    """alpha + beta (left) is the angle of OH from the downward vertical, measured in Pinocchio."""
    angles = [0.2, 0.5, 1.1]
    q = robot.q_neutral.copy()
    q[3:7] = [0, 0, 0, 1]
    q[:3] = 0
    robot.set_leg_angles(q, "left", angles)
    pin.forwardKinematics(robot.model, robot.data, q)
    o = robot.data.oMi[robot.model.getJointId("left_hip_frontal")].translation
    h = robot.data.oMi[robot.model.getJointId("left_hip_sagittal")].translation
    oh = h - o
    from_down = math.atan2(oh[1], -oh[2])
    a = thesis_angles("left", leg_fk("left", angles))
    assert a["psi_H"] == pytest.approx(from_down, abs=1e-12)
    assert a["phi_H"] == pytest.approx(angles[1], abs=1e-12)
    assert a["phi_K"] == pytest.approx(math.pi - angles[2], abs=1e-12)
    right = thesis_angles("right", leg_fk("right", [-0.2, 0.5, 1.1]))
    assert 1.5 * math.pi - right["psi_H"] == pytest.approx(-0.2, abs=1e-12)  # the thesis's pi - alpha + beta


def test_similar_triangles_of_the_pantograph(robot):
    """The tibia crosses the hip-foot line HP at D with HD/DP = l3/l5 (thesis: triangles ODK, PDA)."""
    q = robot.q_neutral.copy()
    robot.set_leg_angles(q, "left", [0.0, 0.6, 1.3])
    pin.forwardKinematics(robot.model, robot.data, q)
    jid = robot.model.getJointId
    h = robot.data.oMi[jid("left_hip_sagittal")].translation
    k = robot.data.oMi[jid("left_knee")].translation
    a = robot.data.oMi[jid("left_tarsus_joint")].translation
    p = robot.frame_position(q, "left_foot")
    # intersect line H + s (P - H) with K + t (A - K) (both lie in the leg plane)
    m = np.column_stack([p - h, -(a - k)])
    s, t = np.linalg.lstsq(m, k - h, rcond=None)[0]
    g = robot.geometry
    assert s == pytest.approx(g.femur / (g.femur + g.tarsus), abs=1e-9)
    assert t == pytest.approx(g.femur / (g.femur + g.tarsus), abs=1e-9)


@pytest.mark.parametrize("side", SIDES)
def test_unreachable_targets_say_by_how_much(side):
    sign = 1 if side == "left" else -1
    with pytest.raises(UnreachableError, match="beyond the leg's reach") as far:
        leg_ik(side, [0.0, sign * 0.10, -0.70])
    assert far.value.distance == pytest.approx(math.hypot(0.0, 0.70) - 0.599, abs=1e-9)
    with pytest.raises(UnreachableError, match="too close to the hip") as near:
        leg_ik(side, [0.0, sign * 0.10, -0.02])
    assert near.value.distance == pytest.approx(0.041 - 0.02, abs=1e-9)
    with pytest.raises(UnreachableError, match="lateral offset") as inside:
        leg_ik(side, [0.0, 0.0, -0.05])
    assert inside.value.distance == pytest.approx(0.05, abs=1e-9)
    assert isinstance(inside.value, harpy_wbc.HarpyError)


def test_bad_inputs_are_named():
    with pytest.raises(ParameterError, match="side must be"):
        leg_ik("middle", [0, 0.1, -0.5])
    with pytest.raises(ParameterError, match="finite"):
        leg_ik("left", [0, float("nan"), -0.5])
    with pytest.raises(ParameterError, match="3 entries"):
        leg_fk("left", [0.0, 0.1])

"""The URDF: generated from the parameter file, physically valid, loadable by Pinocchio, MuJoCo and placo."""

import numpy as np
import pinocchio as pin
import pytest

import harpy_wbc
from harpy_wbc.model.figures import robot_figures
from harpy_wbc.model.parameters import DEFAULT_PARAMETER_FILE, DEFAULT_URDF
from harpy_wbc.model.robot import ACTUATED_JOINTS
from harpy_wbc.model.urdf_builder import build_urdf


def test_committed_urdf_matches_the_parameter_file():
    assert DEFAULT_URDF.read_text() == build_urdf(), "run: python scripts/generate_urdf.py"


def test_pinocchio_free_flyer_model(robot):
    m = robot.model
    assert m.joints[1].shortname() == "JointModelFreeFlyer"
    assert (m.nq, m.nv) == (15, 14)  # 7 + 6 leg joints + 2 springs; the mimic tarsus joints add none
    for name in ACTUATED_JOINTS:
        jid = m.getJointId(name)
        assert m.effortLimit[m.joints[jid].idx_v] == 8.5
        assert m.velocityLimit[m.joints[jid].idx_v] == 29.7
    assert robot.mass == pytest.approx(robot.params.total_mass, abs=1e-12)


def test_inertias_are_physical(robot):
    for name, inertia in zip(robot.model.names, robot.model.inertias):
        if inertia.mass == 0:
            continue
        eig = np.linalg.eigvalsh(inertia.inertia)
        assert np.all(eig > 0), name
        a, b, c = eig
        assert a + b >= c - 1e-12 and a + c >= b - 1e-12 and b + c >= a - 1e-12, name


def test_size_mass_and_thrust_axes(robot):
    figures = robot_figures(robot)
    assert figures["mass_kg"] == pytest.approx(4.0, abs=0.1)
    assert figures["standing_height_m"] == pytest.approx(0.76, abs=0.02)
    assert figures["width_m"] == pytest.approx(0.61, abs=0.02)
    assert figures["thrust_to_weight"] > 1.0
    pin.framesForwardKinematics(robot.model, robot.data, robot.q_neutral)
    for side, sign in (("left", 1), ("right", -1)):
        frame = robot.data.oMf[robot.frame_ids[f"{side}_thruster"]]
        np.testing.assert_allclose(frame.rotation[:, 2], [0, 0, 1], atol=1e-12)  # thrust along +z
        assert sign * frame.translation[1] > 0.2


def test_pantograph_keeps_tarsus_parallel_to_femur(robot):
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.q_neutral.copy()
        robot.set_leg_angles(q, "left", [rng.uniform(-0.1, 0.4), rng.uniform(-0.7, 1.5), rng.uniform(0.2, 2.5)])
        pin.forwardKinematics(robot.model, robot.data, q)
        femur = robot.data.oMi[robot.model.getJointId("left_hip_sagittal")].rotation
        tarsus = robot.data.oMi[robot.model.getJointId("left_tarsus_joint")].rotation
        np.testing.assert_allclose(femur, tarsus, atol=1e-12)


def test_mujoco_loads_the_urdf_with_the_mimic_as_equality(params):
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(DEFAULT_URDF))
    names = {model.joint(i).name for i in range(model.njnt)}
    assert set(ACTUATED_JOINTS) <= names
    assert model.neq == 2 and np.all(model.eq_type == mujoco.mjtEq.mjEQ_JOINT)
    np.testing.assert_allclose(model.eq_data[:, 1], -1.0)  # tarsus = -knee
    assert model.body_mass.sum() == pytest.approx(params.total_mass, abs=1e-9)
    for side in ("left", "right"):
        assert model.body(f"{side}_thruster").id > 0 and model.body(f"{side}_foot").id > 0


def test_placo_loads_the_urdf():
    placo = pytest.importorskip("placo")
    robot = placo.RobotWrapper(str(DEFAULT_URDF), placo.Flags.ignore_collisions)
    assert set(ACTUATED_JOINTS) <= set(robot.joint_names())
    robot.update_kinematics()
    assert robot.get_T_world_frame("left_foot")[2, 3] < -0.5


def test_a_changed_length_reaches_every_model(tmp_path):
    """Edit the femur length in a copy of the parameter file: the URDF and the IK both follow."""
    text = DEFAULT_PARAMETER_FILE.read_text().replace("femur_length = { value = 0.150", "femur_length = { value = 0.170")
    params_path = tmp_path / "params.toml"
    params_path.write_text(text)
    params = harpy_wbc.load_parameters(params_path)
    urdf_path = tmp_path / "harpy.urdf"
    urdf_path.write_text(build_urdf(params))
    robot = harpy_wbc.load_harpy(urdf_path, params)
    angles = [0.1, 0.4, 1.2]
    q = robot.q_neutral.copy()
    robot.set_leg_angles(q, "left", angles)
    np.testing.assert_allclose(robot.foot_in_base(q, "left"), harpy_wbc.leg_fk("left", angles, robot.geometry), atol=1e-12)
    default = harpy_wbc.leg_fk("left", angles)
    assert np.linalg.norm(default - harpy_wbc.leg_fk("left", angles, robot.geometry)) > 0.01

"""load_harpy: the model, its ids and standing pose; clear errors for a missing or malformed URDF."""

import numpy as np
import pytest

import harpy_wbc
from harpy_wbc import HarpyError, ModelError
from harpy_wbc.model.parameters import DEFAULT_URDF


def test_neutral_pose_stands_on_the_ground(robot):
    q = robot.q_neutral
    radius = robot.params.geometry.foot_radius
    for side, sign in (("left", 1), ("right", -1)):
        foot = robot.frame_position(q, f"{side}_foot")
        assert foot[2] == pytest.approx(radius, abs=1e-12)
        assert foot[0] == pytest.approx(0.0, abs=1e-12)
        expected_y = sign * (robot.params.geometry.hip_frontal_offset_y + robot.params.geometry.hip_lateral_offset)
        assert foot[1] == pytest.approx(expected_y, abs=1e-12)
    assert robot.model.lowerPositionLimit[7:].size == 8
    assert np.all(q[7:] >= robot.model.lowerPositionLimit[7:]) and np.all(q[7:] <= robot.model.upperPositionLimit[7:])


def test_missing_urdf_names_the_file(tmp_path):
    with pytest.raises(ModelError, match="URDF not found.*missing.urdf"):
        harpy_wbc.load_harpy(tmp_path / "missing.urdf")


def test_malformed_xml_names_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(DEFAULT_URDF.read_text()[:2000])
    with pytest.raises(ModelError, match=r"malformed URDF .*bad.urdf: XML error: .*line"):
        harpy_wbc.load_harpy(bad)


def test_not_a_robot(tmp_path):
    bad = tmp_path / "scene.urdf"
    bad.write_text("<scene/>")
    with pytest.raises(ModelError, match="root element is <scene>"):
        harpy_wbc.load_harpy(bad)


def test_urdf_without_a_harpy_joint_names_it(tmp_path):
    bad = tmp_path / "renamed.urdf"
    bad.write_text(DEFAULT_URDF.read_text().replace('"left_knee"', '"left_elbow"'))
    with pytest.raises(HarpyError, match="left_knee"):
        harpy_wbc.load_harpy(bad)


def test_invalid_urdf_structure_is_reported(tmp_path):
    bad = tmp_path / "orphan.urdf"
    bad.write_text(DEFAULT_URDF.read_text().replace('<parent link="left_femur"/>', '<parent link="no_such_link"/>'))
    with pytest.raises(ModelError, match="orphan.urdf"):
        harpy_wbc.load_harpy(bad)

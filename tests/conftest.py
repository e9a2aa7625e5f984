"""Shared fixtures: the robot model is loaded once per test session."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # MuJoCo's offscreen render, read when mujoco is first imported

import pytest  # noqa: E402

import harpy_wbc


@pytest.fixture(scope="session")
def robot():
    return harpy_wbc.load_harpy()


@pytest.fixture(scope="session")
def params():
    return harpy_wbc.load_parameters()

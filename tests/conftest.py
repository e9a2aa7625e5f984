"""Shared fixtures: the robot model is loaded once per test session."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # MuJoCo's offscreen render, read when mujoco is first imported
# the MPC's wall-clock budget made closed-loop outcomes depend on the machine's load (clean CI runs flipped three
# edge cases); the tests judge physics, so no solve is cut short (harpy_wbc.mpc.lip_mpc.default_budget)
os.environ.setdefault("HARPY_WBC_MPC_BUDGET_S", "10")

import pytest  # noqa: E402

import harpy_wbc


@pytest.fixture(scope="session")
def robot():
    return harpy_wbc.load_harpy()


@pytest.fixture(scope="session")
def params():
    return harpy_wbc.load_parameters()

"""Shared fixtures: the robot model is loaded once per test session."""

import pytest

import harpy_wbc


@pytest.fixture(scope="session")
def robot():
    return harpy_wbc.load_harpy()


@pytest.fixture(scope="session")
def params():
    return harpy_wbc.load_parameters()

"""The backend contract, run on the MuJoCo simulator for the OMX (with its gripper) and the UR5e."""

from __future__ import annotations

import pytest

import robokin
from robokin.backends.sim import SimBackend
from tests.backends.contract import BackendContract


class TestSimOMX(BackendContract):
    @pytest.fixture
    def robot(self):
        return robokin.load("omx")

    @pytest.fixture
    def make_backend(self, tmp_path):
        return lambda robot: SimBackend(robot, state_dir=tmp_path)


class TestSimUR5e(BackendContract):
    @pytest.fixture
    def robot(self):
        return robokin.load("ur5e")

    @pytest.fixture
    def make_backend(self, tmp_path):
        return lambda robot: SimBackend(robot, state_dir=tmp_path)

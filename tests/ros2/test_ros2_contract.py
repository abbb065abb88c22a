"""The backend contract on ROS 2, against the simulator served by ``python -m robokin.servers.simulator --ros2``."""

from __future__ import annotations

import pytest

import robokin
from robokin.backends.ros.ros2 import Ros2Backend
from tests.backends.contract import BackendContract
from tests.ros1.served import start_fresh


class TestRos2ThroughTrajectoryTopic(BackendContract):
    @pytest.fixture
    def robot(self):
        return robokin.load("omx")

    @pytest.fixture
    def make_backend(self, served):
        return lambda robot: Ros2Backend(robot)

    def prepare(self, backend):
        start_fresh(backend)  # one served arm for every test: put it back where a fresh one stands

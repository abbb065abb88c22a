"""The backend contract on ROS 2, against the simulator served by ``python -m robokin.ros.serve --ros2``."""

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

    @pytest.fixture
    def backend(self, robot, make_backend):
        b = make_backend(robot)
        b.connect()
        try:
            start_fresh(b)
        except BaseException:
            b.close()  # and its lock: the next test's backend may connect
            raise
        yield b
        b.close()

"""The backend contract on this run's ROS version, against the simulator served by
``python -m robokin.servers.simulator --rosN``: through JointTrajectory messages (``command="topic"``)
on both versions, and on ROS 1 through ROBOTIS's services too (``"service"``)."""

from __future__ import annotations

import pytest

import robokin
from tests.backends.contract import BackendContract
from tests.ros.served import VERSION, start_fresh


class ServedContract(BackendContract):
    COMMAND = "topic"

    @pytest.fixture
    def robot(self):
        return robokin.load("omx")

    @pytest.fixture
    def make_backend(self, served, ros):
        return lambda robot: ros.backend(robot, command=self.COMMAND)

    def prepare(self, backend):
        start_fresh(backend)  # one served arm for every test: put it back where a fresh one stands


class TestThroughTrajectoryTopic(ServedContract):
    COMMAND = "topic"


if VERSION == 1:  # ROBOTIS's Noetic controller's services: ROS 1 only

    class TestThroughRobotisServices(ServedContract):
        COMMAND = "service"

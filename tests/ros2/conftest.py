"""ROS 2 fixtures: the served simulator, inside a network namespace that has loopback alone.

These tests run only in the ROS 2 venv, from scripts/test-ros.sh (ROBOKIN_ROS_TESTS=ros2), which
starts pytest under ``unshare -n`` with ``lo`` up and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;
elsewhere (the main pytest run) nothing here is collected.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from tests.ros1.served import Served, enabled

if not enabled("ros2"):
    collect_ignore_glob = ["test_*.py"]


def pytest_configure(config) -> None:
    if not enabled("ros2"):
        return
    # rosidl's parser (lark) imports sre_parse, deprecated since Python 3.11
    config.addinivalue_line("filterwarnings", "ignore:module 'sre_:DeprecationWarning")
    interfaces = sorted(name for _, name in socket.if_nameindex())
    if interfaces != ["lo"]:
        pytest.exit(
            f"the ROS 2 tests run only in a network namespace with loopback alone (unshare -n), not with {interfaces}",
            returncode=3,
        )
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory) -> dict[str, str]:
    home = tmp_path_factory.mktemp("ros-home")
    os.environ.update(
        {
            "ROS_HOME": str(home),
            "ROS_LOG_DIR": str(home / "log"),
            # the locks of the ROS controllers (and the simulator's state) of this run, shared by its processes
            "ROBOKIN_STATE_DIR": str(tmp_path_factory.mktemp("robokin-state")),
        }
    )
    os.environ.pop("ROBOKIN_DEBUG", None)
    return dict(os.environ)


@pytest.fixture(scope="session")
def served(ros_env, tmp_path_factory):
    """``python -m robokin.servers.simulator --ros2`` for the OMX, running for the whole session."""
    server = Served(2, Path(tmp_path_factory.mktemp("served")))
    yield server
    assert server.stop() == 0, server.stderr()

"""ROS 1 fixtures: a real rosmaster on 127.0.0.1 on a free port, and the served simulator.

These tests run only in the ROS 1 venv, from scripts/test-ros.sh (ROBOKIN_ROS_TESTS=ros1);
elsewhere (the main pytest run) nothing here is collected.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.ros1.served import Served, enabled

if not enabled("ros1"):
    collect_ignore_glob = ["test_*.py"]


def pytest_configure(config) -> None:
    # rospy (Debian's 1.15) still calls Condition.notifyAll
    config.addinivalue_line("filterwarnings", "ignore:notifyAll:DeprecationWarning")


#: seconds the master may take to answer after it starts
MASTER_TIMEOUT = 20.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory) -> dict[str, str]:
    """The environment of every ROS 1 process of the run (this one included)."""
    home = tmp_path_factory.mktemp("ros-home")
    env = {
        "ROS_MASTER_URI": f"http://127.0.0.1:{free_port()}",
        "ROS_HOSTNAME": "127.0.0.1",
        "ROS_HOME": str(home),
        "ROS_LOG_DIR": str(home / "log"),
        # the locks of the ROS controllers (and the simulator's state) of this run, shared by its processes
        "ROBOKIN_STATE_DIR": str(tmp_path_factory.mktemp("robokin-state")),
    }
    os.environ.update(env)
    os.environ.pop("ROBOKIN_DEBUG", None)
    return dict(os.environ)


def start_master(env: dict[str, str], log_path: Path) -> subprocess.Popen[bytes]:
    """``rosmaster`` at ``env``'s ROS_MASTER_URI (127.0.0.1), once it answers."""
    from robokin.backends.ros.rospy_io import check_master
    from robokin.errors import BackendError

    uri = env["ROS_MASTER_URI"]
    port = uri.rsplit(":", 1)[1]
    with log_path.open("w") as log:
        process = subprocess.Popen(["rosmaster", "--core", "-p", port], env=env, stdout=log, stderr=log)
    deadline = time.monotonic() + MASTER_TIMEOUT
    while True:
        try:
            check_master(uri, 0.5)
            return process
        except BackendError:
            if process.poll() is not None or time.monotonic() > deadline:
                process.kill()
                raise
            time.sleep(0.05)  # the master is starting: ask again, until the deadline


@pytest.fixture(scope="session")
def master(ros_env, tmp_path_factory):
    process = start_master(ros_env, tmp_path_factory.mktemp("master") / "rosmaster.log")
    yield ros_env["ROS_MASTER_URI"]
    process.terminate()
    process.wait(10)


@pytest.fixture(scope="session")
def served(master, tmp_path_factory):
    """``python -m robokin.servers.simulator --ros1`` for the OMX, running for the whole session."""
    server = Served(1, Path(tmp_path_factory.mktemp("served")))
    yield server
    assert server.stop() == 0, server.stderr()

"""The ROS suite, one for both versions: each run is one version, in its own venv, from
scripts/test-ros.sh (``ROBOKIN_ROS_TESTS=ros1`` or ``ros2``); elsewhere (the main pytest run)
nothing here is collected.

- ROS 1: a real rosmaster on 127.0.0.1 on a free port (ROS_HOSTNAME=127.0.0.1), and the served simulator;
- ROS 2: the served simulator, inside a network namespace that has loopback alone (the script starts
  pytest under ``unshare -n`` with ``lo`` up and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).

The tests take the version's differences (backend class, names, timeouts) from the ``ros`` fixture,
a :class:`tests.ros.served.RosVersion`; files that hold one version's tests only are listed in
:data:`ONLY`. A test parametrised by ``command`` runs once per command mode the version has.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.ros.served import VERSION, Served, version_info

#: the files of one version's tests only: the others' are not collected in its run
ONLY = {
    1: ("test_config.py", "test_kinematics_services.py", "test_ros1_only.py", "test_ros1_actions.py"),
    2: ("test_ros2_only.py", "test_ros2_interfaces.py", "test_ros2_kinematics.py", "test_ros2_actions.py"),
}

if VERSION is None:
    collect_ignore_glob = ["test_*.py"]
else:
    collect_ignore = [name for version, names in ONLY.items() if version != VERSION for name in names]


def pytest_configure(config) -> None:
    if VERSION == 1:
        # rospy (Debian's 1.15) still calls Condition.notifyAll
        config.addinivalue_line("filterwarnings", "ignore:notifyAll:DeprecationWarning")
    if VERSION == 2:
        # rosidl's parser (lark) imports sre_parse, deprecated since Python 3.11
        config.addinivalue_line("filterwarnings", "ignore:module 'sre_:DeprecationWarning")
        interfaces = sorted(name for _, name in socket.if_nameindex())
        if interfaces != ["lo"]:
            pytest.exit(
                "the ROS 2 tests run only in a network namespace with loopback alone (unshare -n), "
                f"not with {interfaces}",
                returncode=3,
            )
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def pytest_generate_tests(metafunc) -> None:
    """``command``: each command mode of this run's version (ROS 1: auto, service, topic; ROS 2: auto, topic)."""
    if "command" in metafunc.fixturenames and VERSION is not None:
        metafunc.parametrize("command", version_info(VERSION).commands)


#: seconds the master may take to answer after it starts
MASTER_TIMEOUT = 20.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="session")
def ros():
    """This run's ROS version and what differs with it."""
    assert VERSION is not None
    return version_info(VERSION)


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory) -> dict[str, str]:
    """The environment of every ROS process of the run (this one included)."""
    home = tmp_path_factory.mktemp("ros-home")
    env = {
        "ROS_HOME": str(home),
        "ROS_LOG_DIR": str(home / "log"),
        # the locks of the ROS controllers (and the simulator's state) of this run, shared by its processes
        "ROBOKIN_STATE_DIR": str(tmp_path_factory.mktemp("robokin-state")),
    }
    if VERSION == 1:
        env.update({"ROS_MASTER_URI": f"http://127.0.0.1:{free_port()}", "ROS_HOSTNAME": "127.0.0.1"})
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
    """ROS 1's rosmaster for the whole session (its URI)."""
    assert VERSION == 1, "only ROS 1 has a master"
    process = start_master(ros_env, tmp_path_factory.mktemp("master") / "rosmaster.log")
    yield ros_env["ROS_MASTER_URI"]
    process.terminate()
    process.wait(10)


@pytest.fixture(scope="session")
def graph(request, ros_env) -> dict[str, str]:
    """A ROS graph to join: ROS 1's master started, ROS 2's namespace as it is; the environment."""
    if VERSION == 1:
        request.getfixturevalue("master")
    return ros_env


@pytest.fixture(scope="session")
def served(graph, tmp_path_factory):
    """``python -m robokin.servers.simulator --rosN`` for the OMX, running for the whole session."""
    assert VERSION is not None
    server = Served(VERSION, Path(tmp_path_factory.mktemp("served")))
    yield server
    assert server.stop() == 0, server.stderr()

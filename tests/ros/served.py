"""Test support of the ROS suite (tests/ros): which ROS version this run is and what differs with
it, the served simulator in its own process, fake ROS peers.

The ROS tests run only from ``scripts/test-ros.sh``, in their own venvs, with
``ROBOKIN_ROS_TESTS`` set to ``ros1`` or ``ros2``; elsewhere their conftest ignores them.
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from robokin.backends.ros.base import RosBackend, plan_tolerances
from robokin.backends.ros.messages import JointStateMsg
from robokin.backends.ros.ros1 import Ros1Backend
from robokin.backends.ros.ros2 import Ros2Backend
from robokin.backends.ros.transport import Transport
from robokin.backends.sim import initial_gripper
from robokin.motion import plan_joint_move

#: seconds the served simulator may take to say it is ready
READY_TIMEOUT = 60.0


#: this run's ROS version (1 or 2), None outside the ROS test runs
VERSION: int | None = {"ros1": 1, "ros2": 2}.get(os.environ.get("ROBOKIN_ROS_TESTS", ""))


@dataclass(frozen=True)
class RosVersion:
    """What differs between the ROS versions, for the tests that run on both."""

    version: int
    #: "ros1" or "ros2": the backend's name, and the reliability report's
    name: str
    backend: type[RosBackend]
    #: the backend's command modes (``command=``), the default first
    commands: tuple[str, ...]
    #: the OMX's names in the served simulator's joint states, and their values at home
    state_names: tuple[str, ...]
    home_state: tuple[float, ...]
    #: seconds a test lets a peer of this process be found (ROS 2's DDS discovery takes longer)
    discovery: float
    #: the connect timeout of a backend that must find a fake peer's topics
    peer_timeout: float


VERSIONS = {
    1: RosVersion(
        1,
        "ros1",
        Ros1Backend,
        ("auto", "service", "topic"),
        ("joint1", "joint2", "joint3", "joint4", "gripper"),
        (0.0, -1.0, 1.0, 0.0, 0.0),
        discovery=1.0,
        peer_timeout=2.0,
    ),
    2: RosVersion(
        2,
        "ros2",
        Ros2Backend,
        ("auto", "topic"),
        ("joint1", "joint2", "joint3", "joint4", "gripper_left_joint", "gripper_right_joint"),
        (0.0, -1.0, 1.0, 0.0, 0.0, 0.0),
        discovery=5.0,
        peer_timeout=5.0,
    ),
}


def version_info(version: int) -> RosVersion:
    return VERSIONS[version]


def wait_for_ready_line(process: subprocess.Popen[str], timeout: float) -> str | None:
    """The first line starting "serving " that ``process`` prints on stdout (robokin's servers
    print one when ready), or None when it ends or says nothing ready within ``timeout`` s. The
    rest of its stdout is drained in a thread so that it never blocks on a full pipe."""
    lines: queue.Queue[str | None] = queue.Queue()

    def read() -> None:
        assert process.stdout is not None
        for raw in process.stdout:
            lines.put(raw.strip())
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            return None
        if line is None or line.startswith("serving "):
            return line


class Served:
    """``python -m robokin.servers.simulator`` in a child process, ready once it prints its ready line
    (with this process's environment, or ``env``), with ideal servos unless ``sim="servo"`` (the
    suite's checks to the sub-millimetre need an arm that rests on its goal), in the simulator scene
    ``scene`` where one is named (``"pick-place"``: a cube on the table)."""

    def __init__(
        self,
        version: int,
        state_dir: Path,
        *,
        robot: str = "omx",
        rate: float = 100.0,
        env: dict[str, str] | None = None,
        sim: str = "ideal",
        scene: str | None = None,
    ) -> None:
        self.log = state_dir / f"serve-ros{version}.log"
        state_dir.mkdir(parents=True, exist_ok=True)
        self._stderr = self.log.open("w")
        command = [sys.executable, "-m", "robokin.servers.simulator", f"--ros{version}", "--robot", robot]
        command += ["--rate", str(rate), "--state-dir", str(state_dir), "--sim", sim]
        command += [] if scene is None else ["--scene", scene]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=self._stderr, text=True, env=env)
        line = wait_for_ready_line(self.process, READY_TIMEOUT)
        if line is None:
            self.stop()
            raise RuntimeError(f"the served simulator said nothing ready in {READY_TIMEOUT} s: {self.log.read_text()}")
        self.ready_line = line

    def stderr(self) -> str:
        self._stderr.flush()
        return self.log.read_text()

    def stop(self) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)
        self._stderr.close()
        return self.process.returncode


class KinematicsNode:
    """``robokin ros kinematics --rosN`` in a child process (ROS ``version``), ready once it prints
    its ready line."""

    def __init__(self, version: int, env: dict[str, str], *args: str) -> None:
        command = [sys.executable, "-c", CLI, "ros", "kinematics", f"--ros{version}", *args]
        self.process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = wait_for_ready_line(self.process, READY_TIMEOUT)
        if line is None:
            code, err = self.stop(signal.SIGKILL)
            raise RuntimeError(f"the kinematics node was not ready in {READY_TIMEOUT} s (exit {code}): {err}")
        self.ready_line = line

    def stop(self, sig: int = signal.SIGINT) -> tuple[int, str]:
        if self.process.poll() is None:
            self.process.send_signal(sig)
        try:
            _, err = self.process.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            self.process.kill()
            _, err = self.process.communicate(timeout=5)
        return self.process.returncode, err


def still(watch: RosBackend, window: float = 0.3, band: float = 5e-4, timeout: float = 10.0):
    """The joints of the backend ``watch`` once they have moved less than ``band`` over ``window`` s."""
    deadline = time.monotonic() + timeout
    while not watch.states.still(window, band):
        assert time.monotonic() < deadline, "the arm did not come to rest"
        watch.states.wait_next(None)
    return watch.read_joints()


def move_through_the_actions(b: RosBackend, watch: RosBackend):
    """Move the backend ``b``'s arm (the OMX) through the served FollowJointTrajectory action and
    check it: completed, at rest on its goal within the goal tolerance, with progress up to 1; then
    its gripper through GripperCommand, and the arm back home. Returns ``(goal, done, seconds, q)``,
    the arm at rest at ``q``, the move taking ``seconds``."""
    omx, progress = b.robot, []
    goal = np.array([0.3, -0.4, 0.6, 0.5])
    t0 = time.monotonic()
    done = b.execute(plan_joint_move(omx, b.read_joints(), goal), progress=progress.append)
    took = time.monotonic() - t0
    assert done.completed
    q = still(watch)
    _, tolerance = plan_tolerances(omx, plan_joint_move(omx, goal, goal + 0.0), b.goal_tolerance)
    assert np.all(np.abs(q - goal) <= tolerance)
    assert len(progress) >= 5 and progress == sorted(progress) and progress[-1] == 1.0
    assert b.gripper(0.012) == pytest.approx(0.012, abs=1e-3)
    assert b.gripper_via == "action" and b.last_gripper is not None and b.last_gripper.reached_goal
    b.execute(plan_joint_move(omx, b.read_joints(), omx.pose("home")))
    return goal, done, took, q


#: the bad FollowJointTrajectory goals both versions' action tests send (each file builds them)
BAD_GOALS = [
    "an unknown joint",
    "a missing joint",
    "a point outside the limits",
    "non-increasing times",
    "an illegal tolerance",
]


class FakeJointStates:
    """Publishes fixed joint states on ``topic`` at ``rate`` Hz from a thread, until stopped."""

    def __init__(self, transport: Transport, topic: str, names: tuple[str, ...], q: tuple[float, ...], rate=100.0):
        self.publisher = transport.joint_state_publisher(topic)
        self.message = JointStateMsg(names, q, (0.0,) * len(q))
        self._period = 1.0 / rate
        self._quit = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._quit.wait(self._period):
            self.publisher.publish(self.message._replace(stamp=time.time()))

    def stop(self) -> None:
        self._quit.set()
        self._thread.join(5)


def run_python(code: str, env: dict[str, str], timeout: float) -> tuple[subprocess.CompletedProcess[str], float]:
    """Run ``code`` in a fresh interpreter; returns the result and its wall time."""
    t0 = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    return done, time.monotonic() - t0


#: runs ``robokin ARGS`` (the ROS backends are robokin's own: nothing to register)
CLI = "import sys\nfrom robokin.cli.main import main\nsys.exit(main(sys.argv[1:]))\n"


def run_cli(args: list[str], env: dict[str, str], timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """``robokin ARGS`` in a child process."""
    return subprocess.run(
        [sys.executable, "-c", CLI, *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def start_fresh(backend) -> None:
    """Put the served arm where a fresh simulator stands (home, gripper at its start), as the
    contract expects of a new backend."""
    robot = backend.robot
    backend.execute(plan_joint_move(robot, backend.read_joints(), robot.pose("home")))
    g = initial_gripper(robot)
    if g is not None and abs(backend.read_gripper() - g) > 1e-4:
        backend.gripper(g)


def omx_with_ros_table(table: str) -> str:
    """The OMX's robot file with ``table`` (TOML) added at its end."""
    from importlib.resources import files

    return (files("robokin") / "robots" / "omx.toml").read_text() + "\n" + table

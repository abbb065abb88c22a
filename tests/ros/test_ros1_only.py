"""ROS 1 only: ROBOTIS's service definition, the master (missing, silent, dying mid-move), the lock
keyed by the master, and a read-only backend beside a driving one. (The tests of both versions are
tests/ros/test_backend.py and tests/ros/test_faults.py.)"""

from __future__ import annotations

import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.open_manipulator import SET_JOINT_POSITION_MD5, set_joint_position
from robokin.backends.ros.ros1 import Ros1Backend, master_key
from robokin.backends.ros.rospy_io import check_master
from robokin.locking import LockedError
from robokin.motion import plan_joint_move
from tests import _reliability
from tests.ros.conftest import free_port, start_master
from tests.ros.faults import END, GOALS, START, Robokin, args_of, farther, not_one_sentence, not_one_sentence_error
from tests.ros.served import Served, omx_with_ros_table, run_python

#: as in tests/ros/test_backend.py
SLACK = 3.0


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


# ---------------------------------------------------------------------- ROBOTIS's definitions
def test_the_built_set_joint_position_service_has_robotis_md5_sum():
    cls = set_joint_position()
    assert cls._type == "open_manipulator_msgs/SetJointPosition"
    assert cls._md5sum == SET_JOINT_POSITION_MD5
    req = cls._request_class(planning_group="arm", path_time=1.5)
    req.joint_position.joint_name = ["joint1"]
    assert req._md5sum == "ab867938df63c0b7946cf0ff4eeddfcc"
    assert cls._response_class(is_planned=True).is_planned


# ---------------------------------------------------------------------- the master
def test_a_missing_master_is_one_sentence_within_the_timeout(ros_env):
    env = dict(ros_env, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    code = (
        "import robokin\n"
        "from robokin.backends.ros.ros1 import Ros1Backend\n"
        "from robokin import BackendError\n"
        "try:\n"
        "    Ros1Backend(robokin.load('omx'), timeout=1.0).connect()\n"
        "except BackendError as e:\n"
        "    print(e)\n"
    )
    done, took = run_python(code, env, timeout=30.0)
    tracebacks = int(done.returncode != 0 or done.stderr != "") + not_one_sentence_error(done.stdout)
    _reliability.fault("ros1", "no master (connect)", tracebacks=tracebacks)
    assert tracebacks == 0
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith(f"no ROS master answers at {env['ROS_MASTER_URI']} within 1 s")
    assert "roscore" in done.stdout
    assert done.stdout.strip().count("\n") == 0
    assert took < 1.0 + 10.0  # interpreter start and imports included


def test_check_master_gives_up_within_its_timeout_on_a_silent_port():
    with socket_listening() as port:  # accepts connections, never answers
        t0 = time.monotonic()
        with pytest.raises(BackendError, match="no ROS master answers") as e:
            check_master(f"http://127.0.0.1:{port}", 0.5)
        assert time.monotonic() - t0 < 0.5 + SLACK
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros1", "a master port that never answers", tracebacks=tracebacks)
    assert tracebacks == 0


class socket_listening:
    def __enter__(self) -> int:
        import socket

        self.s = socket.socket()
        self.s.bind(("127.0.0.1", 0))
        self.s.listen(1)
        return int(self.s.getsockname()[1])

    def __exit__(self, *exc: object) -> None:
        self.s.close()


def test_the_master_dying_mid_move_neither_hangs_nor_breaks_the_move(tmp_path, ros_env):
    """ROS 1 nodes talk to each other directly: the move in progress ends at its goal without
    the master; the next robokin says in one sentence that there is no master."""
    env = dict(ros_env, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    master = start_master(env, tmp_path / "rosmaster.log")
    server = Served(1, tmp_path / "served", env=env)
    robot_file = tmp_path / "quick.toml"
    robot_file.write_text(omx_with_ros_table("[hardware.ros]\ntimeout = 1.0\n"))
    goal = GOALS[1]
    mover = Robokin(["joints", *args_of(goal), "--duration", "3", "--backend", "ros1"], env)
    try:
        mover.wait_started(START)
        time.sleep(0.5)  # a move of 3 s: well under way
        master.kill()
        master.wait(10)
        code, out, err = mover.finish(END)
        t0 = time.monotonic()
        after = Robokin(["--robot", str(robot_file), "state", "--backend", "ros1"], env).finish(END)
        took = time.monotonic() - t0
    finally:
        mover.kill()
        if master.poll() is None:
            master.kill()
        stopped = server.stop()
    joints = [line for line in out.splitlines() if line.startswith("joints ")]  # "joints    (a, b, c, d) rad"
    end = np.array([float(v) for v in joints[-1].split("(")[1].split(")")[0].split(",")]) if joints else np.nan
    tracebacks = int(err != "") + not_one_sentence(after[2])
    motions = int(not float(np.max(np.abs(end - goal))) <= 2e-3)
    _reliability.fault("ros1", "master killed mid-move", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err, after, end, goal)
    assert code == 0 and "stopped after" not in out, (code, out)
    assert after[0] == 6 and after[2].startswith(f"robokin: error: no ROS master answers at {env['ROS_MASTER_URI']}")
    assert took < 1.0 + 10.0
    assert stopped == 0, server.stderr()


# ---------------------------------------------------------------------- the lock
def lock_of(robot, **options):
    lock = Ros1Backend(robot, **options).lock
    assert lock is not None
    return lock


# ---------------------------------------------------------------------- the lock
def test_the_lock_is_keyed_by_the_master_and_the_controller(monkeypatch, omx):
    monkeypatch.setenv("ROS_MASTER_URI", "http://localhost:11311/")
    spelled_otherwise = lock_of(omx, command="service")
    monkeypatch.setenv("ROS_MASTER_URI", "http://127.0.0.1:11311")
    service, topic = lock_of(omx, command="service"), lock_of(omx, command="topic")
    # the action, and auto (which may choose it), lock the arm's controller by its topic's name
    assert lock_of(omx).path == lock_of(omx, command="action").path == topic.path
    monkeypatch.setenv("ROS_MASTER_URI", "http://127.0.0.1:11312")
    other_master = lock_of(omx, command="service")
    assert spelled_otherwise.path == service.path
    assert len({service.path, topic.path, other_master.path}) == 3
    assert service.resource == "the ROS controller /goal_joint_space_path on the master http://127.0.0.1:11311"
    assert topic.resource == "the ROS controller /arm_controller/command on the master http://127.0.0.1:11311"
    assert Ros1Backend(omx, read_only=True).lock is None
    assert master_key("http://LocalHost") == "http://127.0.0.1:11311"
    assert master_key("not a uri") == "not a uri"


def test_a_second_backend_is_refused_and_a_read_only_one_reads_but_commands_nothing(served, omx):
    with Ros1Backend(omx) as driver:
        with pytest.raises(
            LockedError, match=r"^the ROS controller /arm_controller/command on the master .* is in use"
        ):
            Ros1Backend(omx).connect()
        with Ros1Backend(omx, read_only=True) as reader:
            before = reader.read_joints()
            np.testing.assert_allclose(before, driver.read_joints(), atol=1e-3)
            refusals = []
            for command in (
                lambda: reader.execute(plan_joint_move(omx, before, farther(before))),
                lambda: reader.gripper(0.01),
            ):
                with pytest.raises(BackendError, match=r"^this ros1 backend is read-only \(read_only=True\)") as e:
                    command()
                refusals.append(str(e.value))
            reader.stop()  # sends nothing: nothing of its own moves
            s = reader.states.wait_next(None)
            for _ in range(30):  # 0.3 s of joint states
                s = reader.states.wait_next(s)
            moved = float(np.max(np.abs(reader.read_joints() - before)))
    tracebacks, motions = sum(map(not_one_sentence_error, refusals)), int(moved > 1e-6)
    _reliability.fault("ros1", "commands on a read-only backend", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (refusals, moved)

"""ROS 1: one robokin process per controller (the lock, with real processes against the served
simulator on a real rosmaster), and faults in the middle of a real ``robokin move``: Ctrl-C,
SIGTERM, kill -9 of the lock's holder, the master dying, the controller dying. Each fault is
counted for the reliability report."""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.base import STATE_TIMEOUT
from robokin.backends.ros.ros1 import Ros1Backend, master_key
from robokin.locking import LockedError, read_holder
from robokin.motion import plan_joint_move
from tests import _reliability
from tests.ros1.conftest import free_port, start_master
from tests.ros1.faults import (
    END,
    GOALS,
    START,
    WATCH_STATE_TIMEOUT,
    Robokin,
    Watch,
    args_of,
    farther,
    not_one_sentence,
    not_one_sentence_error,
    off_segment,
)
from tests.ros1.served import Served, omx_with_ros_table


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture(scope="module")
def watch(served, omx):
    """The served arm's joint states, read by a read-only backend (it needs no lock)."""
    with Ros1Backend(omx, read_only=True, state_timeout=WATCH_STATE_TIMEOUT) as b:
        yield Watch(b)


def lock_of(robot, **options):
    lock = Ros1Backend(robot, **options).lock
    assert lock is not None
    return lock


# ---------------------------------------------------------------------- the lock
def test_the_lock_is_keyed_by_the_master_and_the_controller(monkeypatch, omx):
    monkeypatch.setenv("ROS_MASTER_URI", "http://localhost:11311/")
    spelled_otherwise = lock_of(omx)
    monkeypatch.setenv("ROS_MASTER_URI", "http://127.0.0.1:11311")
    service, topic = lock_of(omx), lock_of(omx, command="topic")
    monkeypatch.setenv("ROS_MASTER_URI", "http://127.0.0.1:11312")
    other_master = lock_of(omx)
    assert spelled_otherwise.path == service.path
    assert len({service.path, topic.path, other_master.path}) == 3
    assert service.resource == "the ROS controller /goal_joint_space_path on the master http://127.0.0.1:11311"
    assert topic.resource == "the ROS controller /arm_controller/command on the master http://127.0.0.1:11311"
    assert Ros1Backend(omx, read_only=True).lock is None
    assert master_key("http://LocalHost") == "http://127.0.0.1:11311"
    assert master_key("not a uri") == "not a uri"


def test_a_second_backend_is_refused_and_a_read_only_one_reads_but_commands_nothing(served, omx):
    with Ros1Backend(omx) as driver:
        with pytest.raises(LockedError, match=r"^the ROS controller /goal_joint_space_path on the master .* is in use"):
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


def test_a_second_robokin_move_is_refused_in_use_by_pid_and_the_first_move_completes(served, ros_env, watch, omx):
    start = watch.wait_still(10.0)
    target = [0.18, -0.08 if start[0] > 0 else 0.08, 0.1]
    t0 = time.monotonic()
    first = Robokin(
        ["move", *map(str, target), "90", "--deg", "--duration", "3", "--backend", "ros1", "--json"], ros_env
    )
    try:
        watch.wait_until_away(start, 0.05, START, first)  # the first move is under way
        second = Robokin(["move", "0.2", "0", "0.05", "90", "--deg", "--backend", "ros1"], ros_env)
        code2, out2, err2 = second.finish(END)
        # reading the arm needs no lock: `robokin state` works while the move runs
        code3, out3, err3 = Robokin(["state", "--backend", "ros1", "--json"], ros_env).finish(END)
        mid_move = first.process.poll() is None
        code, out, err = first.finish(END)
    finally:
        first.kill()
    t1 = time.monotonic()
    report = json.loads(out) if code == 0 else {"q": [np.nan] * 4, "completed": False, "position": [np.nan] * 3}
    end = watch.wait_still(5.0)
    # the arm followed the first move's straight joint path, nothing else, and rests at its end
    off = off_segment(watch.between(t0, t1), start, np.array(report["q"]))
    motions = int(not (off <= 5e-3 and float(np.max(np.abs(end - report["q"]))) <= 2e-3))
    tracebacks = not_one_sentence(err2) + int(err != "")
    _reliability.fault("ros1", "second robokin move while one runs", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err2, err, off, end, report["q"])
    assert mid_move and code2 == 6 and out2 == "", (code2, err2)
    assert code3 == 0 and err3 == "", (code3, err3)
    seen = np.array(json.loads(out3)["q"])
    assert off_segment(seen[None, :], start, np.array(report["q"])) <= 5e-3, seen  # on the first move's path
    assert err2.startswith("robokin: error: the ROS controller /goal_joint_space_path on the master http://127.0.0.1:")
    assert f" is in use by PID {first.pid} (" in err2, err2
    assert code == 0 and report["completed"]
    assert np.linalg.norm(np.array(report["position"]) - target) < 2e-3
    assert not lock_of(omx).path.exists()  # released by the first process as it ended


def test_the_lock_of_a_killed_holder_is_taken_over_by_the_next_process(served, ros_env, watch, omx):
    start = watch.wait_still(10.0)
    holder = Robokin(["joints", *args_of(farther(start)), "--duration", "2", "--backend", "ros1"], ros_env)
    try:
        holder.wait_started(START)
        watch.wait_until_away(start, 0.05, 5.0)
        holder.process.kill()  # SIGKILL mid-move: no clean-up at all
        holder.process.wait(10)
    finally:
        holder.kill()
    path = lock_of(omx).path
    left = read_holder(path)[0] if path.exists() else None
    here = watch.wait_still(10.0)  # ROBOTIS's controller finishes the path it was given
    goal = here + np.array([-0.3 if here[0] > 0 else 0.3, 0.0, 0.0, 0.0])  # a short move
    code, out, err = Robokin(["joints", *args_of(goal), "--backend", "ros1", "--json"], ros_env).finish(60.0)
    report = json.loads(out) if code == 0 else {}
    end = watch.wait_still(5.0)
    tracebacks, motions = int(err != ""), int(float(np.max(np.abs(end - goal))) > 2e-3)
    _reliability.fault("ros1", "kill -9 of the lock holder mid-move", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err, end, goal)
    assert left == holder.pid  # the dead holder's lock file was there
    assert code == 0 and report["completed"]  # and the next process took it over
    assert not path.exists()


# ---------------------------------------------------------------------- signals mid-move
@pytest.mark.parametrize(
    ("sig", "code", "command"),
    [(signal.SIGINT, 130, "service"), (signal.SIGTERM, 143, "topic")],
    ids=["SIGINT", "SIGTERM"],
)
def test_a_signal_mid_move_stops_the_arm_where_it_is(served, ros_env, watch, omx, tmp_path, sig, code, command):
    robot_file = tmp_path / "omx.toml"
    robot_file.write_text(omx_with_ros_table(f'[hardware.ros.ros1]\ncommand = "{command}"\n'))
    start = watch.wait_still(10.0)
    goal = farther(start)
    t0 = time.monotonic()
    mover = Robokin(
        ["--robot", str(robot_file), "joints", *args_of(goal), "--duration", "6", "--backend", "ros1"], ros_env
    )
    try:
        mover.wait_started(START)
        watch.wait_until_away(start, 0.1, 5.0)
        mover.process.send_signal(sig)
        returned, out, err = mover.finish(END)
    finally:
        mover.kill()
    t1 = time.monotonic()
    drift = watch.drift(t1, 0.5)  # after robokin has ended: the arm holds
    held = watch.q()
    Q = watch.between(t0)
    # held where it stopped: still after robokin ended, short of the goal, every joint within its limits
    motions = int(drift > 1e-3 or float(np.max(np.abs(held - goal))) < 0.1) + watch.outside_limits(Q)
    tracebacks = int(err != "")
    name = signal.Signals(sig).name
    _reliability.fault("ros1", f"{name} mid-move ({command} mode)", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err, start, held, goal, drift)
    assert returned == code and "stopped after" in out, (returned, out)
    assert float(np.max(np.abs(held - start))) > 0.1  # it had moved, and stopped part of the way


# ---------------------------------------------------------------------- the graph failing mid-move
def test_the_controller_dying_mid_move_ends_robokin_in_one_sentence(master, ros_env, tmp_path):
    names = (
        "[hardware.ros]\n"
        'joint_states = "/crash/joint_states"\n'
        "[hardware.ros.ros1]\n"
        'joint_path_service = "/crash/goal_joint_space_path"\n'
        'tool_control_service = "/crash/goal_tool_control"\n'
        'trajectory_topic = "/crash/command"\n'
        'gripper_topic = "/crash/gripper"\n'
    )
    robot_file = tmp_path / "crash.toml"
    robot_file.write_text(omx_with_ros_table(names))
    server = Served(1, tmp_path / "crash", robot=str(robot_file))
    mover = Robokin(
        ["--robot", str(robot_file), "joints", *args_of(GOALS[0]), "--duration", "4", "--backend", "ros1"], ros_env
    )
    try:
        mover.wait_started(START)
        time.sleep(0.5)  # a move of 4 s: well under way
        server.process.kill()  # the controller and its joint states vanish
        t0 = time.monotonic()
        code, _, err = mover.finish(END)
        took = time.monotonic() - t0
    finally:
        mover.kill()
        server.stop()
    tracebacks = not_one_sentence(err)
    _reliability.fault("ros1", "controller killed mid-move", tracebacks=tracebacks)
    assert tracebacks == 0, err
    assert code == 6 and err.startswith("robokin: error: the joint states on /crash/joint_states stopped "), err
    assert took < STATE_TIMEOUT + 10.0  # the state timeout, then closing and the interpreter's exit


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

"""ROS 2: one robokin process per controller (the lock, with real processes against the served
simulator, in the loopback-only network namespace), and faults in the middle of a real
``robokin move``: Ctrl-C, SIGTERM, kill -9 of the lock's holder, the controller dying. Each
fault is counted for the reliability report."""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest

import robokin
from robokin.backends.ros.base import STATE_TIMEOUT
from robokin.backends.ros.ros2 import Ros2Backend, domain_id
from robokin.locking import read_holder
from tests import _reliability
from tests.ros1.faults import (
    END,
    START,
    WATCH_STATE_TIMEOUT,
    Robokin,
    Watch,
    args_of,
    farther,
    not_one_sentence,
    off_segment,
)
from tests.ros1.served import Served, omx_with_ros_table


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture(scope="module")
def watch(served, omx):
    """The served arm's joint states, read by a read-only backend (it needs no lock)."""
    with Ros2Backend(omx, read_only=True, state_timeout=WATCH_STATE_TIMEOUT) as b:
        yield Watch(b)


def lock_of(robot, **options):
    lock = Ros2Backend(robot, **options).lock
    assert lock is not None
    return lock


# ---------------------------------------------------------------------- the lock
def test_the_lock_is_keyed_by_the_domain_and_the_controller(monkeypatch, omx):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    unset = lock_of(omx)
    monkeypatch.setenv("ROS_DOMAIN_ID", " 00 ")
    zero = lock_of(omx)
    other_topic = lock_of(omx, trajectory_topic="/other_arm/joint_trajectory")
    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    other_domain = lock_of(omx)
    assert unset.path == zero.path and domain_id() == "7"
    assert len({zero.path, other_topic.path, other_domain.path}) == 3
    assert zero.resource == "the ROS controller /arm_controller/joint_trajectory on ROS_DOMAIN_ID 0"
    assert other_domain.resource == "the ROS controller /arm_controller/joint_trajectory on ROS_DOMAIN_ID 7"
    assert Ros2Backend(omx, read_only=True).lock is None


def test_a_second_robokin_move_is_refused_in_use_by_pid_and_the_first_move_completes(served, ros_env, watch, omx):
    start = watch.wait_still(10.0)
    target = [0.18, -0.08 if start[0] > 0 else 0.08, 0.1]
    t0 = time.monotonic()
    first = Robokin(
        ["move", *map(str, target), "90", "--deg", "--duration", "3", "--backend", "ros2", "--json"], ros_env
    )
    try:
        watch.wait_until_away(start, 0.05, START, first)  # the first move is under way
        second = Robokin(["move", "0.2", "0", "0.05", "90", "--deg", "--backend", "ros2"], ros_env)
        code2, out2, err2 = second.finish(END)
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
    _reliability.fault("ros2", "second robokin move while one runs", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err2, err, off, end, report["q"])
    assert mid_move and code2 == 6 and out2 == "", (code2, err2)
    assert err2.startswith(
        f"robokin: error: the ROS controller /arm_controller/joint_trajectory on ROS_DOMAIN_ID {domain_id()} is in use "
        f"by PID {first.pid} ("
    )
    assert code == 0 and report["completed"]
    assert np.linalg.norm(np.array(report["position"]) - target) < 2e-3
    assert not lock_of(omx).path.exists()  # released by the first process as it ended


def test_the_lock_of_a_killed_holder_is_taken_over_by_the_next_process(served, ros_env, watch, omx):
    start = watch.wait_still(10.0)
    holder = Robokin(["joints", *args_of(farther(start)), "--duration", "2", "--backend", "ros2"], ros_env)
    try:
        holder.wait_started(START)
        watch.wait_until_away(start, 0.05, 5.0)
        holder.process.kill()  # SIGKILL mid-move: no clean-up at all
        holder.process.wait(10)
    finally:
        holder.kill()
    path = lock_of(omx).path
    left = read_holder(path)[0] if path.exists() else None
    here = watch.wait_still(10.0)  # the controller follows the trajectory it was given to its end
    goal = here + np.array([-0.3 if here[0] > 0 else 0.3, 0.0, 0.0, 0.0])  # a short move
    code, out, err = Robokin(["joints", *args_of(goal), "--backend", "ros2", "--json"], ros_env).finish(60.0)
    report = json.loads(out) if code == 0 else {}
    end = watch.wait_still(5.0)
    tracebacks, motions = int(err != ""), int(float(np.max(np.abs(end - goal))) > 2e-3)
    _reliability.fault("ros2", "kill -9 of the lock holder mid-move", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err, end, goal)
    assert left == holder.pid  # the dead holder's lock file was there
    assert code == 0 and report["completed"]  # and the next process took it over
    assert not path.exists()


# ---------------------------------------------------------------------- signals mid-move
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_signal_mid_move_stops_the_arm_where_it_is(served, ros_env, watch, sig, code):
    start = watch.wait_still(10.0)
    goal = farther(start)
    t0 = time.monotonic()
    mover = Robokin(["joints", *args_of(goal), "--duration", "6", "--backend", "ros2"], ros_env)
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
    _reliability.fault(
        "ros2", f"{signal.Signals(sig).name} mid-move", tracebacks=tracebacks, unexpected_motions=motions
    )
    assert tracebacks == 0 and motions == 0, (err, start, held, goal, drift)
    assert returned == code and "stopped after" in out, (returned, out)
    assert float(np.max(np.abs(held - start))) > 0.1  # it had moved, and stopped part of the way


# ---------------------------------------------------------------------- the controller failing mid-move
def test_the_controller_dying_mid_move_ends_robokin_in_one_sentence(ros_env, tmp_path):
    names = (
        "[hardware.ros]\n"
        'joint_states = "/crash/joint_states"\n'
        "[hardware.ros.ros2]\n"
        'trajectory_topic = "/crash/arm"\n'
        'gripper_topic = "/crash/gripper"\n'
    )
    robot_file = tmp_path / "crash.toml"
    robot_file.write_text(omx_with_ros_table(names))
    server = Served(2, tmp_path / "crash", robot=str(robot_file))
    mover = Robokin(
        ["--robot", str(robot_file), "joints", "1.2", "-0.5", "0.5", "0.3", "--duration", "4", "--backend", "ros2"],
        ros_env,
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
    _reliability.fault("ros2", "controller killed mid-move", tracebacks=tracebacks)
    assert tracebacks == 0, err
    assert code == 6 and err.startswith("robokin: error: the joint states on /crash/joint_states stopped "), err
    assert took < STATE_TIMEOUT + 10.0  # the state timeout, then closing and the interpreter's exit

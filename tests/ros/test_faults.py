"""Both ROS versions: one robokin process per controller (the lock, with real processes against the
served simulator), and faults in the middle of a real ``robokin move``: Ctrl-C, SIGTERM, kill -9 of
the lock's holder, the controller dying. Each fault is counted for the reliability report, under
the version's name. (The master dying, ROS 1's alone: tests/ros/test_ros1_only.py.)"""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest

import robokin
from robokin.backends.ros.base import STATE_TIMEOUT
from robokin.locking import read_holder
from tests import _reliability
from tests.ros.faults import (
    END,
    GOALS,
    START,
    WATCH_STATE_TIMEOUT,
    Robokin,
    Watch,
    args_of,
    farther,
    not_one_sentence,
    off_segment,
)
from tests.ros.served import Served, omx_with_ros_table


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture(scope="module")
def watch(served, ros, omx):
    """The served arm's joint states, read by a read-only backend (it needs no lock)."""
    with ros.backend(omx, read_only=True, state_timeout=WATCH_STATE_TIMEOUT) as b:
        yield Watch(b)


def lock_of(ros, robot, **options):
    lock = ros.backend(robot, **options).lock
    assert lock is not None
    return lock


# ---------------------------------------------------------------------- the lock
def test_a_second_robokin_move_is_refused_in_use_by_pid_and_the_first_move_completes(served, ros, ros_env, watch, omx):
    start = watch.wait_still(10.0)
    target = [0.18, -0.08 if start[0] > 0 else 0.08, 0.1]
    t0 = time.monotonic()
    first = Robokin(
        # 8 s: the second robokin and a robokin state must both start and finish during it, on a loaded machine
        ["move", *map(str, target), "90", "--deg", "--duration", "8", "--backend", ros.name, "--json"],
        ros_env,
    )
    try:
        watch.wait_until_away(start, 0.05, START, first)  # the first move is under way
        second = Robokin(["move", "0.2", "0", "0.05", "90", "--deg", "--backend", ros.name], ros_env)
        code2, out2, err2 = second.finish(END)
        mid_move = first.process.poll() is None
        # reading the arm needs no lock: `robokin state` works while the move runs
        code3, out3, err3 = Robokin(["state", "--backend", ros.name, "--json"], ros_env).finish(END)
        state_mid_move = first.process.poll() is None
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
    _reliability.fault(
        ros.name, "second robokin move while one runs", tracebacks=tracebacks, unexpected_motions=motions
    )
    assert tracebacks == 0 and motions == 0, (err2, err, off, end, report["q"])
    assert mid_move and code2 == 6 and out2 == "", (code2, err2)
    assert code3 == 0 and err3 == "", (code3, err3)
    if ros.version == 1:  # a ROS 2 process may take longer to start and connect than the move lasts
        assert state_mid_move
    seen = np.array(json.loads(out3)["q"])
    assert off_segment(seen[None, :], start, np.array(report["q"])) <= 5e-3, seen  # on the first move's path
    # "the ROS controller /goal_joint_space_path on the master http://127.0.0.1:PORT is in use by PID n (...",
    # "the ROS controller /arm_controller/joint_trajectory on ROS_DOMAIN_ID 0 is in use by PID n (..."
    assert err2.startswith(f"robokin: error: {lock_of(ros, omx).resource} is in use by PID {first.pid} ("), err2
    assert code == 0 and report["completed"]
    assert np.linalg.norm(np.array(report["position"]) - target) < 2e-3
    assert not lock_of(ros, omx).path.exists()  # released by the first process as it ended


def test_the_lock_of_a_killed_holder_is_taken_over_by_the_next_process(served, ros, ros_env, watch, omx):
    start = watch.wait_still(10.0)
    holder = Robokin(["joints", *args_of(farther(start)), "--duration", "2", "--backend", ros.name], ros_env)
    try:
        holder.wait_started(START)
        watch.wait_until_away(start, 0.05, 5.0)
        holder.process.kill()  # SIGKILL mid-move: no clean-up at all
        holder.process.wait(10)
    finally:
        holder.kill()
    path = lock_of(ros, omx).path
    left = read_holder(path)[0] if path.exists() else None
    here = watch.wait_still(10.0)  # the controller follows the path it was given to its end
    goal = here + np.array([-0.3 if here[0] > 0 else 0.3, 0.0, 0.0, 0.0])  # a short move
    code, out, err = Robokin(["joints", *args_of(goal), "--backend", ros.name, "--json"], ros_env).finish(60.0)
    report = json.loads(out) if code == 0 else {}
    end = watch.wait_still(5.0)
    tracebacks, motions = int(err != ""), int(float(np.max(np.abs(end - goal))) > 2e-3)
    _reliability.fault(
        ros.name, "kill -9 of the lock holder mid-move", tracebacks=tracebacks, unexpected_motions=motions
    )
    assert tracebacks == 0 and motions == 0, (err, end, goal)
    assert left == holder.pid  # the dead holder's lock file was there
    assert code == 0 and report["completed"]  # and the next process took it over
    assert not path.exists()


# ---------------------------------------------------------------------- signals mid-move
def signal_cases():
    """SIGINT and SIGTERM, each in a command mode of this run's version (ROS 1: one each)."""
    from tests.ros.served import VERSION, version_info

    commands = version_info(VERSION or 1).commands
    return [
        pytest.param(signal.SIGINT, 130, commands[0], id="SIGINT"),
        pytest.param(signal.SIGTERM, 143, commands[-1], id="SIGTERM"),
    ]


@pytest.mark.parametrize(("sig", "code", "mode"), signal_cases())
def test_a_signal_mid_move_stops_the_arm_where_it_is(served, ros, ros_env, watch, tmp_path, sig, code, mode):
    robot_file = tmp_path / "omx.toml"
    robot_file.write_text(omx_with_ros_table(f'[hardware.ros.{ros.name}]\ncommand = "{mode}"\n'))
    start = watch.wait_still(10.0)
    goal = farther(start)
    t0 = time.monotonic()
    mover = Robokin(
        ["--robot", str(robot_file), "joints", *args_of(goal), "--duration", "6", "--backend", ros.name], ros_env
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
    _reliability.fault(ros.name, f"{name} mid-move ({mode} mode)", tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0 and motions == 0, (err, start, held, goal, drift)
    assert returned == code and "stopped after" in out, (returned, out)
    assert float(np.max(np.abs(held - start))) > 0.1  # it had moved, and stopped part of the way


# ---------------------------------------------------------------------- the controller failing mid-move
#: the crash test's controller names, per version
CRASH_NAMES = {
    1: "[hardware.ros.ros1]\n"
    'joint_path_service = "/crash/goal_joint_space_path"\n'
    'tool_control_service = "/crash/goal_tool_control"\n'
    'trajectory_topic = "/crash/command"\n'
    'gripper_topic = "/crash/gripper"\n'
    'trajectory_action = "/crash/follow"\n'
    'gripper_action = "/crash/gripper_cmd"\n',
    2: '[hardware.ros.ros2]\ntrajectory_topic = "/crash/arm"\ngripper_topic = "/crash/gripper"\n'
    'trajectory_action = "/crash/follow"\ngripper_action = "/crash/gripper_cmd"\n',
}


def test_the_controller_dying_mid_move_ends_robokin_in_one_sentence(graph, ros, tmp_path):
    names = '[hardware.ros]\njoint_states = "/crash/joint_states"\n' + CRASH_NAMES[ros.version]
    robot_file = tmp_path / "crash.toml"
    robot_file.write_text(omx_with_ros_table(names))
    server = Served(ros.version, tmp_path / "crash", robot=str(robot_file))
    mover = Robokin(
        ["--robot", str(robot_file), "joints", *args_of(GOALS[0]), "--duration", "4", "--backend", ros.name], graph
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
    _reliability.fault(ros.name, "controller killed mid-move", tracebacks=tracebacks)
    assert tracebacks == 0, err
    assert code == 6 and err.startswith("robokin: error: the joint states on /crash/joint_states stopped "), err
    assert took < STATE_TIMEOUT + 10.0  # the state timeout, then closing and the interpreter's exit

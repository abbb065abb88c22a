"""Teach files (a strict YAML subset: every mistake named by its line), teach mode on the
simulator, replay planning within the joints' limits, and ``robokin teach`` / ``robokin replay``."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.tasks.replay import plan_replay
from robokin.tasks.teach import TeachMode, teach
from robokin.tasks.teachfile import (
    TeachFile,
    Waypoint,
    format_teach_file,
    parse_teach_file,
    read_teach_file,
    to_si,
    write_teach_file,
)
from tests.support.servo_rest import FRICTION_BAND, rest

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]

GOOD = """\
# taught by hand
format: 1
robot: omx
joints: [joint1, joint2, joint3, joint4]
angle_unit: deg
length_unit: mm
waypoints:
  - q: [0, -60, 60, 0]
    gripper: 19
    t: 0
  - q: [30, -20, 40, 10]   # over the cube
    gripper: -5
  - q: [-30, -20, 40, 10]
    name: drop
"""


def test_a_teach_file_reads_in_si_units_and_writes_back_the_same(omx, tmp_path):
    path = tmp_path / "moves.yaml"
    path.write_text(GOOD)
    tf = read_teach_file(path, omx)
    np.testing.assert_allclose(tf.waypoints[1].q, np.radians([30, -20, 40, 10]))
    assert tf.waypoints[0].gripper == pytest.approx(0.019) and tf.waypoints[2].gripper is None
    assert tf.waypoints[2].name == "drop" and tf.waypoints[1].line == 11
    out = TeachFile("omx", omx.joint_names, tf.waypoints, "deg", "mm")
    again, lines = parse_teach_file(format_teach_file(out, omx))
    back = to_si(again, omx, "x", lines)
    for a, b in zip(tf.waypoints, back.waypoints, strict=True):
        np.testing.assert_allclose(a.q, b.q, atol=1e-7)
        assert a.gripper == (None if b.gripper is None else pytest.approx(b.gripper))


@pytest.mark.parametrize(
    ("change", "line", "words"),
    [
        (("format: 1", "format: 2"), 2, "unknown format '2'"),
        (("robot: omx", "robot omx"), 3, "expected 'key: value', got 'robot omx'"),
        (("length_unit: mm", "length_unit: mm\nspeed: 3"), 7, "unknown key 'speed'"),
        (("angle_unit: deg", "angle_unit: grad"), 5, "angle_unit must be rad or deg"),
        (("[30, -20, 40, 10]", "[30, -20, 40]"), 11, "q has 3 values but the file names 4 joints"),
        (("[30, -20, 40, 10]", "[30, x, 40, 10]"), 11, "q must be a number, got 'x'"),
        (("[30, -20, 40, 10]", "30, -20, 40, 10"), 11, "q must be a list on one line"),
        (("[30, -20, 40, 10]", "[30, -20, 140, 10]"), 11, "waypoint 2 breaks a joint limit: joint3"),
        (("gripper: -5", "gripper: 50"), 11, "waypoint 2's gripper 0.0500 m is outside its range"),
        (("    name: drop", "    colour: red"), 14, "unknown waypoint key 'colour'"),
        (("    gripper: -5", "\tgripper: -5"), 12, "tabs are not allowed"),
        (("    t: 0", "    t: -1"), 10, "t must be seconds from 0 that never decrease"),
        (("joint3, joint4]", "joint3, wrist]"), 4, "the file's joints are joint1, joint2, joint3, wrist"),
        (("robot: omx", "robot: ur5e"), 3, "the file was taught on 'ur5e', not 'omx'"),
        (("  - q: [-30, -20, 40, 10]\n    name: drop", "  - name: drop"), 13, "the waypoint has no q: [...] line"),
    ],
)
def test_a_malformed_or_out_of_limit_file_is_refused_with_its_line(omx, tmp_path, change, line, words):
    path = tmp_path / "moves.yaml"
    assert change[0] in GOOD
    path.write_text(GOOD.replace(change[0], change[1], 1))
    with pytest.raises(robokin.RobokinError) as e:
        read_teach_file(path, omx)
    assert f"moves.yaml line {line}: " in str(e.value) and words in str(e.value)


def test_a_file_without_waypoints_or_keys_is_refused(omx, tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("format: 1\nrobot: omx\njoints: [joint1, joint2, joint3, joint4]\nwaypoints:\n")
    with pytest.raises(robokin.InputError, match="line 4: the file has no waypoints"):
        read_teach_file(path, omx)
    path.write_text("format: 1\n")
    with pytest.raises(robokin.InputError, match="the teach file has no 'robot' line"):
        read_teach_file(path, omx)


def test_a_replay_of_50_waypoints_is_smooth_and_within_every_limit(omx):
    # 50 random waypoints around home (the arm up in the air: clear of the table and of itself)
    qs = omx.pose("home") + np.random.default_rng(4).uniform(-0.3, 0.3, (50, 4)) * [3.0, 0.6, 0.5, 0.6]
    tf = TeachFile("omx", omx.joint_names, [Waypoint(q) for q in qs])
    plan = plan_replay(omx, omx.pose("home"), tf)
    assert plan.smooth and len(plan.steps) == 1
    traj = plan.steps[0].plan.trajectory
    assert np.all(np.abs(traj.qd) <= omx.velocity_limits)
    qdd = np.gradient(traj.qd, traj.t, axis=0)
    assert np.all(np.abs(qdd) <= omx.acceleration_limits * 1.01)
    for q in qs:  # the spline goes through every waypoint
        assert np.min(np.max(np.abs(traj.q - q), axis=1)) < 0.02


def test_a_gripper_change_splits_the_replay_and_the_gripper_moves_there(omx, tmp_path):
    path = tmp_path / "moves.yaml"
    path.write_text(GOOD)
    with robokin.connect("sim", omx, state_dir=tmp_path) as arm:
        plan = arm.plan_replay(path)
        kinds = ["grip" if s.gripper is not None else "move" for s in plan.steps]
        assert kinds == ["grip", "move", "grip", "move"]
        arm.replay(path)
        np.testing.assert_allclose(arm.commanded, np.radians([-30, -20, 40, 10]), rtol=0, atol=1e-9)
        np.testing.assert_allclose(arm.joints, rest(omx, np.radians([-30, -20, 40, 10])), atol=FRICTION_BAND)
        assert arm.gripper_position == pytest.approx(-0.005, abs=1e-3)


def test_teach_mode_on_the_simulator_records_typed_joints_and_turns_the_torque_back_on(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as sim:
        assert isinstance(sim, TeachMode)
        start = np.degrees(sim.read_joints()).round(6).tolist()
        out = io.StringIO()
        typed = [
            "",  # records where the arm starts
            "0 -60 60 0",  # moves there and records it: one typed line, one waypoint
            "",  # ... and the next Enter does not record it again (issue 13)
            "",
            "20 -30 40 10",
            "0 100 0 0",  # refused: the arm stays and its waypoint stays the last
            "nonsense",
            "",
            "undo",  # forgets 20 -30 40 10; the arm is still there, so Enter records it again
            "",
            "-20 -30 40 10",
            "q",
            "10 0 0 0",
        ]
        tf = teach(sim, typed, out, degrees=True)
        assert sim.torque_enabled
        assert [np.degrees(w.q).round(6).tolist() for w in tf.waypoints] == [
            start,
            [0, -60, 60, 0],
            [20, -30, 40, 10],
            [-20, -30, 40, 10],
        ]
        said = out.getvalue()
        assert said.count("is recorded already (typed joints record themselves)") == 3
        assert "waypoint 2 is recorded already" in said and "waypoint 3 is recorded already" in said
        assert "error: the goal breaks a joint limit: joint2" in said
        assert "error: unknown command 'nonsense'" in said
        assert "recorded 4 waypoint(s)" in said
        write_teach_file(tmp_path / "t.yaml", tf, omx)
        assert read_teach_file(tmp_path / "t.yaml", omx).waypoints[3].q == pytest.approx(np.radians([-20, -30, 40, 10]))


def test_after_typed_joints_a_gripper_move_lets_enter_record_the_new_gripper(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as sim:
        typed = ["0 -60 60 0", "", "gripper open", "", "gripper close", "0 -60 60 0", ""]
        tf = teach(sim, typed, io.StringIO(), degrees=True, keep_gripper=True)
    assert len(tf.waypoints) == 3
    for w in tf.waypoints:
        np.testing.assert_allclose(np.degrees(w.q), [0, -60, 60, 0], atol=1e-9)
    g = omx.gripper
    assert g is not None
    assert [w.gripper for w in tf.waypoints][1:] == pytest.approx([g.upper, g.lower], abs=1e-3)


def test_with_the_torque_off_the_simulated_arm_refuses_to_execute(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as sim:
        sim.set_torque(False, keep_gripper=True)
        plan = robokin.motion.plan_joints(omx, sim.read_joints(), [0, 0, 0, 0])
        with pytest.raises(robokin.BackendError, match="the torque is off"):
            sim.execute(plan.trajectory)
        sim.gripper(0.01)  # kept
        sim.set_torque(False)
        with pytest.raises(robokin.BackendError, match="gripper's torque is off"):
            sim.gripper(0.0)
        sim.set_torque(True)
        with pytest.raises(robokin.BackendError, match="turn the torque off"):
            sim.guide([0, 0, 0, 0])
        assert sim.execute(plan.trajectory).completed


def test_continuous_recording_records_at_the_rate(omx, tmp_path):
    import threading
    import time

    guided = threading.Event()

    class Sim(SimBackend):
        def guide(self, q: object) -> np.ndarray:
            try:
                return super().guide(q)
            finally:
                guided.set()

    def typed():
        yield "10 -30 40 10"
        assert guided.wait(60)  # the first guide builds the MuJoCo model: slow on a loaded machine
        time.sleep(0.3)
        yield "q"

    with Sim(omx, state_dir=tmp_path) as sim:
        tf = teach(sim, typed(), io.StringIO(), rate=50.0, degrees=True)
    assert len(tf.waypoints) >= 3 and tf.rate == 50.0
    ts = np.array([w.t for w in tf.waypoints])
    assert np.all(np.diff(ts) >= 0.019)  # never faster than the rate, even after a stall
    np.testing.assert_allclose(np.degrees(tf.waypoints[-1].q), [10, -30, 40, 10], atol=1e-6)


@pytest.fixture
def run(tmp_path):
    env = dict(os.environ, COLUMNS="120", ROBOKIN_STATE_DIR=str(tmp_path))
    env.pop("ROBOKIN_DEBUG", None)

    def go(*args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*EXE, *args], input=stdin, capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path
        )

    return go


def test_teach_then_replay_through_real_processes(run, tmp_path):
    r = run("teach", "-o", "moves.yaml", "--deg", stdin="0 -60 60 0\n30 -20 40 10\n\n-30 -20 40 10\nq\n")
    assert r.returncode == 0, r.stderr
    assert "saved 3 waypoint(s) to moves.yaml" in r.stdout  # the Enter after typed joints records nothing more
    text = (tmp_path / "moves.yaml").read_text()
    assert "angle_unit: deg" in text and "joints: [joint1, joint2, joint3, joint4]" in text
    got = [np.degrees(w.q) for w in read_teach_file(tmp_path / "moves.yaml", robokin.load("omx")).waypoints]
    np.testing.assert_allclose(got, [[0, -60, 60, 0], [30, -20, 40, 10], [-30, -20, 40, 10]], atol=1e-6)
    run("sim", "reset")
    r = run("replay", "moves.yaml", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["completed"] and data["smooth"] and data["waypoints"] == 3
    np.testing.assert_allclose(data["q"], rest(robokin.load("omx"), np.radians([-30, -20, 40, 10])), atol=FRICTION_BAND)


def test_replay_of_a_bad_file_names_the_line_and_nothing_moves(run, tmp_path):
    (tmp_path / "bad.yaml").write_text(GOOD.replace("[-30, -20, 40, 10]", "[-30, -20, 40, 200]"))
    r = run("replay", "bad.yaml")
    assert r.returncode == 4 and r.stderr.count("\n") == 1
    assert "bad.yaml line 13: waypoint 3 breaks a joint limit: joint4 = 3.4907 rad (200.0°)" in r.stderr
    assert not (tmp_path / "sim-omx.json").exists()
    r = run("teach", "-o", "nowhere/m.yaml")
    assert r.returncode == 2 and "the folder 'nowhere' does not exist" in r.stderr
    r = run("replay", "bad.yaml", "--dry-run")
    assert r.returncode == 4 and "bad.yaml line 13: " in r.stderr


def test_waypoints_near_a_limit_replay_without_overshooting_it(omx):
    from robokin.tasks.replay import _knot_velocities, _spline

    lo = omx.lower[1]  # joint2 leant back: its upper limit would put the tool into the table
    qs = [np.array(q) for q in ([0.1, lo, 0.0, 0.0], [0.2, lo + 0.05, 0.2, 0.0], [0.8, lo + 0.6, 0.0, 0.0])]
    start = np.array([0.0, lo + 0.3, 0.0, 0.0])
    assert _spline(omx, [start, *qs], _knot_velocities, 100.0) is None  # the C2 spline would pass the limit
    plan = plan_replay(omx, start, TeachFile("omx", omx.joint_names, [Waypoint(q) for q in qs]))
    assert plan.smooth and len(plan.steps) == 1  # the shape-preserving one does not
    traj = plan.steps[0].plan.trajectory
    assert traj.q[:, 1].min() >= lo
    assert np.all(np.abs(traj.qd) <= omx.velocity_limits)

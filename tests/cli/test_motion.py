"""``robokin move``, ``joints``, ``home``, ``state``, ``gripper`` and ``sim`` through real processes,
each with its own simulator state directory."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import robokin
from robokin.backends.state import SimState, save_state
from tests.support.servo_rest import FRICTION_BAND, TOOL_BAND, rest, tool_at_rest

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]
OMX = robokin.load("omx")


@pytest.fixture
def run(tmp_path):
    env = dict(os.environ, COLUMNS="120", ROBOKIN_STATE_DIR=str(tmp_path))
    env.pop("ROBOKIN_DEBUG", None)

    def go(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=60, env=env)

    go.state_file = tmp_path / "sim-omx.json"  # type: ignore[attr-defined]
    return go


def _state(run) -> dict:
    r = run("state", "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_move_prints_where_mujoco_says_the_tool_ended_sagged_as_predicted(run):
    r = run("move", "0.2", "0", "0.1", "90", "--deg", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    sagged = tool_at_rest(OMX, data["goal"])
    np.testing.assert_allclose(data["position"], sagged, atol=TOOL_BAND)
    assert data["error"]["position"] == pytest.approx(np.linalg.norm(sagged - [0.2, 0.0, 0.1]), abs=TOOL_BAND)
    assert data["predicted_tool_drop"] == pytest.approx(0.1 - sagged[2], abs=1e-6)  # the same prediction
    r = run("move", "0.2", "0", "0.1", "90", "--deg")  # the same text: the sag printed with it
    assert r.returncode == 0, r.stderr
    x, y, z = (
        float(v) for v in re.search(r"tool at   \((\S+), (\S+), (\S+)\) m   \(MuJoCo's tool site\)", r.stdout).groups()
    )
    np.testing.assert_allclose([x, y, z], sagged, atol=TOOL_BAND)
    printed = float(re.search(r"error (\d+\.\d{3}) mm", r.stdout).group(1))
    assert printed == pytest.approx(data["error"]["position"] * 1000, abs=1000 * TOOL_BAND)
    assert "predicted sag" in r.stdout and "the tool about" in r.stdout


def test_with_ideal_servos_move_ends_on_the_target(run):
    r = run("move", "0.2", "0", "0.1", "90", "--deg", "--sim", "ideal")
    assert r.returncode == 0, r.stderr
    assert "tool at   (0.2000, 0.0000, 0.1000) m   (MuJoCo's tool site)" in r.stdout
    assert re.search(r"error 0\.00\d mm", r.stdout), r.stdout


def test_move_json_reports_mujocos_pose_where_the_servos_hold_the_line_s_end(run):
    r = run("move", "200", "50", "100", "90", "--mm", "--deg", "--line", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["completed"] and data["kind"] == "line" and data["tool_pose_source"] == "MuJoCo's tool site"
    np.testing.assert_allclose(data["target"]["position"], [0.2, 0.05, 0.1])
    assert data["target"]["pitch"] == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(OMX.fk(data["goal"])[:3, 3], [0.2, 0.05, 0.1], rtol=0, atol=1e-6)
    np.testing.assert_allclose(data["position"], tool_at_rest(OMX, data["goal"]), atol=TOOL_BAND)


def test_the_arm_stays_where_a_move_left_it_for_the_next_command(run):
    run("joints", "30", "10", "-20", "40", "--deg")
    data = _state(run)
    np.testing.assert_allclose(data["holding"], np.radians([30, 10, -20, 40]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(data["q"], rest(OMX, np.radians([30, 10, -20, 40])), atol=FRICTION_BAND)
    np.testing.assert_allclose(data["position"], robokin.load("omx").fk(data["q"])[:3, 3], atol=1e-6)
    assert run.state_file.exists()


def _place(run, q, robot="omx", gripper=0.0):
    """Put the simulated arm at ``q`` by writing its state file (no process needed)."""
    r = robokin.load(robot)
    save_state(run.state_file.with_name(f"sim-{robot}.json"), SimState(robot, r.joint_names, tuple(q), gripper))


def test_home_goes_to_the_robots_home_pose_and_home_zero_to_all_zeros(run):
    _place(run, (0.3, 0.0, 0.0, 0.0))
    r = run("home", "--json")
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(json.loads(r.stdout)["goal"], [0, -1, 1, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(json.loads(r.stdout)["q"], rest(OMX, [0, -1, 1, 0]), atol=FRICTION_BAND)
    zero = json.loads(run("home", "zero", "--json").stdout)
    np.testing.assert_allclose(zero["q"], rest(OMX, [0, 0, 0, 0]), atol=FRICTION_BAND)


def test_sim_reset_starts_over_at_the_home_pose(run):
    _place(run, (0.3, 0.0, 0.0, 0.0))
    r = run("sim", "reset")
    assert r.returncode == 0 and "simulator reset: omx stands at (0.0000, -1.0000, 1.0000, 0.0000) rad" in r.stdout
    assert not run.state_file.exists()
    np.testing.assert_allclose(_state(run)["q"], [0, -1, 1, 0], atol=1e-9)


def test_the_gripper_opens_closes_and_takes_a_width_between_the_fingers(run):
    # (words, opening between the fingers, gripper_left_joint): opening = 2 x (joint - (-0.010))
    for args, width, joint in ((("open",), 0.058, 0.019), (("close",), 0.0, -0.010), (("30", "--mm"), 0.030, 0.005)):
        r = run("gripper", *args, "--json")
        assert r.returncode == 0, r.stderr
        data = json.loads(r.stdout)
        assert data["width"] == pytest.approx(width, abs=2e-4) and data["target_width"] == pytest.approx(width)
        assert data["gripper_joint"] == pytest.approx(joint, abs=1e-4)
    assert json.loads(run.state_file.read_text())["gripper"] == pytest.approx(0.005, abs=1e-4)  # the joint value


def test_sim_mjcf_prints_the_model_mujoco_builds():
    r = subprocess.run([*EXE, "sim", "mjcf"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith('<mujoco model="omx">')
    assert 'name="joint1"' in r.stdout and 'name="tool"' in r.stdout


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (("move", "0.6", "0", "0.1", "90", "--deg"), 3, "mm beyond reach"),
        (("move", "0.2", "0", "0.1", "-90", "--deg"), 4, "break joint limits"),
        (("move", "0.2", "0", "x", "90"), 2, "Z must be a number, got 'x'"),
        (("move", "0.2", "0", "0.1", "nan"), 2, "PITCH must be a finite number"),
        (("move", "0.4", "0", "0.1", "90", "--deg", "--line"), 3, "the line leaves the workspace 53% along it"),
        (("move", "0.2", "0", "0.1", "90", "--deg", "--duration", "0.05"), 4, "too fast"),
        (("move", "0.2", "0", "0.1", "90", "--deg", "--duration", "-1"), 2, "--duration must be a positive number"),
        (("joints", "0", "2", "0", "0"), 4, "joint2 = 2.0000 rad (114.6°) is above its range"),
        (("home", "nowhere"), 2, "no pose named 'nowhere'; known poses: home, zero"),
        (("gripper", "0.07"), 2, "WIDTH 0.07 m is outside the gripper's range: 0 (closed) to 0.058 m (open)"),
        (("gripper", "70", "--mm"), 2, "WIDTH 70 mm is outside the gripper's range: 0 (closed) to 58 mm (open)"),
        (("gripper", "-1", "--mm"), 2, "WIDTH -1 mm is outside the gripper's range"),
        (("gripper", "wide"), 2, "open, close or a width in m between the fingers, got 'wide'"),
        (("--robot", "ur5e", "gripper", "open"), 8, "ur5e has no gripper"),
    ],
)
def test_bad_input_and_impossible_moves_are_one_line_nonzero_and_the_arm_does_not_move(run, args, code, words):
    _place(run, (0.1, -0.9, 0.8, 0.2))
    _place(run, (0.0,) * 6, robot="ur5e", gripper=None)
    before = run.state_file.read_bytes()
    r = run(*args)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert words in r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert run.state_file.read_bytes() == before


def test_a_move_works_for_a_robot_without_a_gripper_or_a_closed_form(run, tmp_path):
    r = run("--robot", "ur5e", "joints", "0.5", "-1.2", "1", "0", "0.3", "0", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["error"]["position"] < 1e-3
    assert (tmp_path / "sim-ur5e.json").exists()


def test_move_help_imports_neither_mujoco_nor_prompt_toolkit():
    code = (
        "import sys, contextlib, io\n"
        "from robokin.cli.main import main\n"
        "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(['move', '--help'])\n"
        "bad = [m for m in ('mujoco', 'prompt_toolkit') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_ctrl_c_stops_a_one_shot_move_with_exit_code_130_and_the_arm_where_it_stopped(tmp_path):
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path))
    proc = subprocess.Popen(
        [*EXE, "joints", "1.5", "0", "0", "0", "--duration", "20", "--realtime"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert "(Ctrl-C stops)" in proc.stdout.readline()
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "stopped after" in out and err == ""
    saved = json.loads((tmp_path / "sim-omx.json").read_text())
    # saved where it stopped, short of the goal: the servos hold the last goal streamed, and the arm
    # (lagging it, 0.3 s into a 20 s move) rests about there
    assert 0.0 <= saved["goal"][0] < 1.5
    assert -1e-6 <= saved["q"][0] < 1.5

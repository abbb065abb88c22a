"""The command line, through real subprocesses: output, JSON, exit codes, one-line errors."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import robokin

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=60, env=env)


def test_fk_json_is_the_documented_shape_and_matches_the_library():
    r = run("fk", "0", "-60", "60", "0", "--deg", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert {"q", "position", "pitch", "T"} <= set(data)
    q = [0, -math.pi / 3, math.pi / 3, 0]
    np.testing.assert_allclose(data["q"], q, atol=1e-15)
    np.testing.assert_allclose(data["T"], robokin.load("omx").fk(q), atol=1e-15)
    np.testing.assert_allclose(data["position"], np.array(data["T"])[:3, 3])
    assert data["pitch"] == pytest.approx(0.0, abs=1e-15)


def test_ik_pointing_down_prints_a_solution_that_fk_confirms():
    r = run("ik", "200", "0", "100", "90", "--mm", "--deg", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert set(data) >= {"solutions", "best", "reason"}
    assert data["reason"] is None
    assert len(data["solutions"]) == 4
    for s in data["solutions"]:
        assert set(s) >= {"q", "within_limits", "violations"}
    np.testing.assert_allclose(robokin.load("omx").fk(data["best"])[:3, 3], [0.2, 0, 0.1], atol=1e-12)


def test_ik_human_output_names_the_best_branch():
    r = run("ik", "200", "0", "100", "90", "--mm", "--deg", "--all")
    assert r.returncode == 0, r.stderr
    assert "best" in r.stdout and "front, elbow up" in r.stdout and "back, elbow down" in r.stdout
    assert "22.243°" in r.stdout  # joint2 of the best solution, in degrees


def test_fk_human_output_shows_the_pose():
    r = run("fk", "0", "0", "0", "0")
    assert r.returncode == 0, r.stderr
    assert "x = 0.286000" in r.stdout and "z = 0.204500" in r.stdout


def test_models_lists_the_built_in_robots():
    r = run("models", "--json")
    names = {m["name"]: m for m in json.loads(r.stdout)["models"]}
    assert names["omx"]["dof"] == 4 and names["omx"]["closed_form"]
    assert names["ur5e"]["dof"] == 6 and not names["ur5e"]["closed_form"]


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (("fk", "0", "nan", "0", "0"), 2, "joint2 must be a finite number"),
        (("fk", "0", "-inf", "0", "0"), 2, "joint2 must be a finite number"),
        (("fk", "0", "inf", "0", "0"), 2, "finite"),
        (("fk", "zero", "0", "0", "0"), 2, "joint1 must be a number, got 'zero'"),
        (("fk", "0", "0", "0"), 2, "expected 4 values"),
        (("fk", "0", "0", "0", "0", "0"), 2, "expected 4 values"),
        (("ik", "0.2", "0", "0.1"), 2, "a target is 4 values"),
        (("ik", "0.2", "0", "x", "0"), 2, "Z must be a number"),
        (("ik", "0.2", "0", "0.1", "nan"), 2, "PITCH must be a finite number"),
        (("ik", "0.6", "0", "0.1", "1.5708"), 3, "mm beyond reach at pitch 90.0°"),
        (("ik", "0.2", "0", "0.1", "-90", "--deg"), 4, "break joint limits"),
        (("ik", "0.2", "0", "0.1", "0", "--near", "0", "0"), 2, "expected 4 values"),
        (("--robot", "nope", "fk", "0", "0", "0", "0"), 5, "unknown robot 'nope'"),
        (("--robot", "ur5e", "ik", "0.3", "0", "0.3", "0"), 8, "no closed-form IK"),
        (("fly",), 2, "invalid choice"),
        (("--base", "0", "0", "q", "fk", "0", "0", "0", "0"), 2, "base z must be a number"),
    ],
)
def test_bad_input_gets_one_line_a_documented_exit_code_and_no_traceback(args, code, words):
    r = run(*args)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert words in r.stderr
    assert r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_a_malformed_robot_file_is_one_line_with_exit_code_5(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\naxis = [0, 0, 1]\nlower = 1\nupper = 0\nvelocity = 1\n")
    r = run("--robot", str(p), "fk", "0")
    assert r.returncode == 5
    assert str(p) in r.stderr and "must be below the upper limit" in r.stderr
    assert r.stderr.count("\n") == 1


def test_unreachable_ik_with_json_still_prints_the_reason():
    r = run("ik", "0.6", "0", "0.1", "90", "--deg", "--json")
    assert r.returncode == 3
    data = json.loads(r.stdout)
    assert data["best"] is None and "beyond reach" in data["reason"]


def test_import_robokin_and_fk_import_no_heavy_module():
    heavy = ["sympy", "matplotlib", "mujoco", "serial", "dynamixel_sdk", "rospy", "rclpy", "viser", "scipy", "rich"]
    code = (
        "import sys, robokin\n"
        "from robokin.cli.main import main\n"
        "main(['fk', '0', '0', '0', '0', '--json'])\n"
        f"bad = [m for m in {heavy!r} if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_ik_with_the_numeric_solver_agrees_with_the_closed_form():
    closed = json.loads(run("ik", "0.2", "0", "0.1", "90", "--deg", "--json").stdout)
    r = run("ik", "0.2", "0", "0.1", "90", "--deg", "--solver", "numeric", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["success"] and data["solver"] == "numeric"
    np.testing.assert_allclose(data["q"], closed["best"], atol=1e-6)


def test_ik_of_a_ur5e_pose_is_numeric_and_fk_confirms_it():
    r = run("--robot", "ur5e", "ik", "--pose", "0.4", "0.1", "0.3", "180", "0", "0", "--deg", "--json")
    assert r.returncode == 0, r.stderr
    q = json.loads(r.stdout)["q"]
    T = robokin.load("ur5e").fk(q)
    np.testing.assert_allclose(T[:3, 3], [0.4, 0.1, 0.3], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-9)


def test_position_only_ik_reaches_the_point():
    r = run("ik", "--position", "200", "50", "100", "--mm", "--json")
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(robokin.load("omx").fk(json.loads(r.stdout)["q"])[:3, 3], [0.2, 0.05, 0.1], atol=1e-9)


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (("--robot", "ur5e", "ik", "--pose", "2", "0", "0.3", "180", "0", "0", "--deg"), 3, "misses it by"),
        (("ik", "0.2", "0", "0.1"), 2, "a target is 4 values"),
        (("ik", "--position", "0.2", "0", "0.1", "--pose", "0", "0", "0", "0", "0", "0"), 2, "give one target"),
        (("ik", "--position", "0.2", "nan", "0.1"), 2, "Y must be a finite number"),
    ],
)
def test_numeric_ik_errors_are_one_line(args, code, words):
    r = run(*args)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert words in r.stderr and r.stderr.count("\n") == 1

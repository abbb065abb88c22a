"""The collision check from the command line: refusals in one line with exit code 9, the arm not
moving, JSON carrying the same fields, scene files and the clearance option."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

DESK = Path(__file__).resolve().parents[2] / "examples" / "desk.toml"


@pytest.mark.parametrize(
    ("args", "words"),
    [
        # the three examples: the tool into the table, scraping along it, the arm folded into itself
        (
            ("move", "0.2", "0", "-0.05", "90", "--deg"),
            ["every solution within the joint limits collides", "the table"],
        ),
        (("move", "0.25", "0", "0", "90", "--deg", "--line"), ["the line is blocked", "% along it", "into the table"]),
        (("joints", "0", "1.5", "1.4", "1.9"), ["collision: ", "would go", "mm into", "s of the", "with the tool at"]),
        # the gripper as open as the simulated one starts (not fully): a palm meets the base's servo
        (
            ("--no-table", "joints", "0", "1.5", "1.4", "1.9"),
            ["collision: ", "servo1 would go", "mm into finger_palm_"],
        ),
        (("--scene", str(DESK), "move", "0.1", "0.2", "0.05", "90", "--deg"), ["into mug"]),
    ],
)
def test_a_move_that_would_collide_is_one_line_exit_nine_and_the_arm_does_not_move(run, args, words):
    assert run("home").returncode == 0
    before = run.state_file.read_bytes()
    r = run(*args)
    assert r.returncode == 9, (r.returncode, r.stderr)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    for w in words:
        assert w in r.stderr, (w, r.stderr)
    assert run.state_file.read_bytes() == before


def test_json_carries_the_two_bodies_the_time_the_tool_and_the_depth(run):
    assert run("home").returncode == 0
    r = run("--no-table", "joints", "0", "1.5", "1.4", "1.9", "--json")
    assert r.returncode == 9
    data = json.loads(r.stdout)
    assert data["exit_code"] == 9 and data["error"] in r.stderr
    a, b = data["collision"]
    assert a in data["error"] and b in data["error"]
    assert data["depth"] == pytest.approx(-data["distance"]) and data["depth"] > 0
    assert data["time"] > 0 and len(data["tool"]) == 3 and data["margin"] == pytest.approx(0.005)


def test_the_clearance_option_and_the_table_switch_change_what_is_allowed(run):
    assert run("home").returncode == 0
    # the tool 45 mm above the table, pointing down: the fingertips (20.7 mm past the tool point) 24 mm
    # above it, and about 17 mm where the servos' sag settles them (7.3 mm lower)
    assert run("move", "0.2", "0", "0.045", "90", "--deg").returncode == 0
    assert run("home").returncode == 0
    r = run("--clearance", "20", "move", "0.2", "0", "0.045", "90", "--deg")
    assert r.returncode == 9 and "20 mm" in r.stderr, r.stderr
    assert run("--no-table", "move", "0.2", "0", "0.0", "90", "--deg").returncode == 0


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (("--clearance", "abc", "home"), 2, "--clearance must be a number"),
        (("--clearance", "500", "home"), 2, "--clearance is from 0 to 100 mm"),
        (("--scene", "nope.toml", "home"), 5, "no such scene file"),
    ],
)
def test_bad_scene_options_are_refused_before_anything_moves(run, args, code, words):
    r = run(*args)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert words in r.stderr and r.stderr.count("\n") == 1
    assert not run.state_file.exists()


def test_a_bad_scene_file_names_the_file_and_the_field(run, tmp_path):
    (tmp_path / "desk.toml").write_text('[[obstacle]]\nname = "box"\ntype = "box"\nsize = [0.1, -0.1, 0.1]\n')
    r = run("--scene", "desk.toml", "move", "0.2", "0", "0.1", "90", "--deg")
    assert r.returncode == 5
    assert "desk.toml: [[obstacle]] 1 (box).size[1]: must be from 0.0001 to 100 m, got -0.1" in r.stderr


def test_ik_all_flags_the_solution_that_collides(run):
    r = run("--scene", str(DESK), "ik", "0.1", "0.2", "0.05", "90", "--deg", "--all")
    assert r.returncode == 9
    assert "collides" in r.stdout and "into mug" in r.stdout
    r = run("--scene", str(DESK), "ik", "0.1", "0.2", "0.05", "90", "--deg", "--all", "--json")
    data = json.loads(r.stdout.split("\n}\n")[0] + "\n}")
    assert any(s["collision"] and "mug" in s["collision"] for s in data["solutions"])

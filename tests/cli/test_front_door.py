"""Issue 13, the front door: what a first-time user types and what robokin answers.

Help with no arguments, ``--version``, missing extras, forgotten unit flags, the word that is not a
number, the closed form's alternatives, long and non-ASCII numbers, and the gripper's opening.
In-process (``main``) unless start-up itself is measured.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin import gripper, validate
from robokin.backends.state import SimState, save_state
from robokin.cli.main import main
from robokin.errors import InputError
from robokin.model import Gripper
from robokin.tasks.teachfile import parse_teach_file

START = (0.1, -0.9, 0.8, 0.2)


@pytest.fixture
def state(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    monkeypatch.delenv("ROBOKIN_DEBUG", raising=False)
    monkeypatch.setenv("COLUMNS", "200")
    path = tmp_path / "sim-omx.json"
    save_state(path, SimState("omx", robokin.load("omx").joint_names, START, 0.0))
    return path


def robokin_(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys: pytest.CaptureFixture[str], state: Path, code: int, *argv: str) -> str:
    """Run ``argv``; it must exit ``code`` with one error line and leave the simulated arm as it was."""
    before = state.read_bytes()
    got, out, err = robokin_(capsys, *argv)
    assert got == code, (argv, got, out, err)
    assert err.startswith("robokin") and err.count("\n") == 1 and "Traceback" not in err, err
    assert state.read_bytes() == before, "the arm moved"
    return err


# ---------------------------------------------------------------------- 1. help and version
def test_robokin_alone_prints_the_help_on_stdout_and_exits_0(state, capsys):
    code, out, err = robokin_(capsys)
    assert code == 0 and err == ""
    assert out.startswith("usage: robokin") and "move" in out and "gripper" in out and "--version" in out
    _, help_out, _ = robokin_(capsys, "--help")
    assert out == help_out


def test_version_prints_the_installed_version(state, capsys):
    code, out, err = robokin_(capsys, "--version")
    assert code == 0 and out == f"robokin {version('robokin')}\n" and err == ""


def test_global_options_without_a_command_are_still_a_usage_error(state, capsys):
    err = refused(capsys, state, 2, "--robot", "ur5e")
    assert "the following arguments are required: COMMAND" in err


def test_fk_starts_without_importlib_metadata_or_heavy_modules():
    heavy = ["importlib.metadata", "mujoco", "matplotlib", "sympy", "rospy", "rclpy", "prompt_toolkit"]
    code = (
        "import sys\n"
        "from robokin.cli.main import main\n"
        "assert main(['fk', '0', '0', '0', '0']) == 0\n"
        f"bad = [m for m in {heavy!r} if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


# ---------------------------------------------------------------------- 2. missing extras
def test_gif_without_matplotlib_is_exit_7_with_the_pip_hint(state, capsys, monkeypatch, tmp_path):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith(("matplotlib.", "robokin.viz"))]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    err = refused(capsys, state, 7, "move", "0.2", "0", "0.1", "90", "--deg", "--gif", str(tmp_path / "m.gif"))
    assert "--gif and --plot needs matplotlib, which is not installed: pip install 'robokin[viz]'" in err


def test_shell_without_prompt_toolkit_is_exit_7_with_the_pip_hint(state, capsys, monkeypatch):
    for name in [m for m in sys.modules if m.startswith(("prompt_toolkit", "robokin.cli.shell"))]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "prompt_toolkit", None)
    err = refused(capsys, state, 7, "shell")
    assert "robokin shell needs prompt_toolkit, which is not installed: pip install 'robokin[sim]'" in err


# ---------------------------------------------------------------------- 3. forgotten unit flags
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (
            ("move", "0.2", "0", "0.1", "90"),
            "PITCH = 90 rad is more than a full turn (2π = 6.283 rad); did you mean --deg",
        ),
        (("ik", "0.2", "0", "0.1", "90"), "PITCH = 90 rad is more than a full turn"),
        (("joints", "30", "-20", "40", "10"), "joint1 = 30 rad is more than a full turn"),
        (("ik", "0.2", "0", "0.1", "1.5708", "--near", "0", "-60", "60", "0"), "joint2 = -60 rad"),
        (("draw", "circle", "--center", "0.2", "0", "0.05", "--size", "0.05", "--pitch", "90"), "--pitch = 90 rad"),
        (("workspace", "-o", "w.png", "--pitch", "90"), "--pitch = 90 rad"),
    ],
)
def test_an_angle_that_only_makes_sense_in_degrees_is_refused_with_did_you_mean_deg(state, capsys, argv, words):
    err = refused(capsys, state, 2, *argv)
    assert words in err and "did you mean --deg" in err


def test_the_same_angles_with_deg_are_taken(state, capsys):
    code, _, err = robokin_(capsys, "ik", "0.2", "0", "0.1", "90", "--deg", "--near", "0", "-60", "60", "0")
    assert code == 0, err


def test_a_radian_value_too_large_to_be_degrees_is_still_reduced_exactly(state, capsys):
    code, out, _ = robokin_(capsys, "ik", "0.1", "0", "0.1", "1e16", "--json")
    assert code in (0, 3, 4) and "did you mean" not in out


def test_fk_computes_degree_like_values_but_notes_the_missing_deg(state, capsys):
    code, out, err = robokin_(capsys, "fk", "0", "-60", "60", "0")
    assert code == 0 and "note: joint2 = -60 rad is more than a full turn" in out and "did you mean --deg" in out
    code, out, err = robokin_(capsys, "fk", "0", "-60", "60", "0", "--json")
    assert code == 0 and json.loads(out)["q"] == [0, -60, 60, 0] and "did you mean --deg" in err


@pytest.mark.parametrize(
    "argv",
    [
        ("move", "200", "0", "100", "90", "--deg"),
        ("ik", "200", "0", "100", "90", "--deg"),
        ("draw", "circle", "--center", "200", "0", "50", "--size", "0.05"),
        ("demo", "pick-place", "--from", "200", "0", "--to", "150", "-120"),
    ],
)
def test_a_target_reachable_only_in_millimetres_says_did_you_mean_mm(state, capsys, argv):
    err = refused(capsys, state, 3, *argv)
    assert "beyond reach" in err and "did you mean --mm? (200, 0," in err


def test_a_target_simply_out_of_reach_gets_no_unit_hint(state, capsys):
    for argv in (("move", "0.6", "0", "0.1", "90", "--deg"), ("move", "600", "0", "100", "90", "--deg", "--mm")):
        err = refused(capsys, state, 3, *argv)
        assert "beyond reach" in err and "did you mean" not in err


def test_with_mm_the_answers_are_in_millimetres(state, capsys):
    code, out, err = robokin_(capsys, "move", "200", "0", "100", "90", "--mm", "--deg")
    assert code == 0, err
    assert "target    (200.00, 0.00, 100.00) mm" in out
    # where the tool ended (sagged a few mm under the arm's weight, the servo model), in mm
    tool = re.search(r"tool at   \((-?\d+\.\d\d), (-?\d+\.\d\d), (-?\d+\.\d\d)\) mm", out)
    assert tool is not None, out
    np.testing.assert_allclose([float(v) for v in tool.groups()], [200.0, 0.0, 100.0], atol=15.0)
    code, out, err = robokin_(capsys, "ik", "200", "0", "100", "90", "--mm", "--deg")
    assert code == 0 and "target (200.00, 0.00, 100.00) mm" in out
    code, out, err = robokin_(capsys, "state", "--mm")
    assert code == 0 and tool.group(0) in out


@pytest.mark.parametrize(
    ("argv", "point", "code"),
    [
        (("move", "500", "0", "100", "90", "--mm", "--deg"), r"\(500\.00, 0\.00, 100\.00\) mm", 3),
        (("ik", "500", "0", "100", "90", "--mm", "--deg"), r"\(500\.00, 0\.00, 100\.00\) mm", 3),
        (("ik", "--position", "500", "0", "100", "--mm"), r"\(500\.00, 0\.00, 100\.00\) mm", 3),
        (
            ("draw", "circle", "--center", "500", "0", "50", "--size", "60", "--mm"),
            r"\(500\.00, -30\.00, 50\.00\) mm",
            3,
        ),
        # where the line leaves the limits depends on the start: a point with two decimals in mm
        (("move", "200", "0", "-300", "90", "--mm", "--deg", "--line"), r"at \((-?\d+\.\d\d, ){2}-?\d+\.\d\d\) mm", 4),
    ],
)
def test_with_mm_the_errors_give_points_in_millimetres(state, capsys, argv, point, code):
    err = refused(capsys, state, code, *argv)
    assert re.search(point, err), err
    assert ") m " not in err and ") m," not in err, err  # no point left in metres


def test_points_are_rewritten_in_millimetres_and_only_points():
    from robokin.cli.parse import in_millimetres

    text = "target (0.5, -0.03, 1e-05) m is 256.2 mm beyond reach; base (1e+308, 0, 0) m; 0.2 m away; (a, b) m"
    assert in_millimetres(text) == (
        "target (500.00, -30.00, 0.01) mm is 256.2 mm beyond reach; base (1e+308, 0, 0) m; 0.2 m away; (a, b) m"
    )


def test_options_may_still_split_the_values_of_move(state, capsys):
    code, out, err = robokin_(capsys, "move", "200", "0", "100", "--mm", "90", "--deg", "--json")
    assert code == 0, err
    goal = json.loads(out)["goal"]  # the joints planned for (the arm rests sagged off them)
    np.testing.assert_allclose(robokin.load("omx").fk(goal)[:3, 3], [0.2, 0.0, 0.1], rtol=0, atol=1e-9)
    assert robokin.load("omx").pitch(goal) == pytest.approx(np.pi / 2, abs=1e-9)


# ---------------------------------------------------------------------- 4. the word that is not a number
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (("move", "abc"), "X must be a number, got 'abc'"),
        (("move", "0.2", "zero"), "Y must be a number, got 'zero'"),
        (("move", "0.2", "0", "0.1", "90", "x"), "value 5 must be a number, got 'x'"),
        (("move", "0.2", "0"), "expected 4 values (X, Y, Z, PITCH)"),
        (("ik", "abc"), "X must be a number, got 'abc'"),
        (("joints", "0", "a"), "joint2 must be a number, got 'a'"),
    ],
)
def test_the_word_that_is_not_a_number_is_named_before_the_values_are_counted(state, capsys, argv, words):
    err = refused(capsys, state, 2, *argv)
    assert words in err and "required" not in err


def test_the_shell_names_the_command_typed(state, capsys, monkeypatch):
    import io

    from robokin.cli.session import Session
    from robokin.cli.shell import Shell

    monkeypatch.setattr(sys, "stdin", io.StringIO("setPos a b\nposition 1 2\n"))  # read as a script
    session = Session(robokin.load("omx"))
    try:
        assert Shell(session).run() == 0
    finally:
        session.close()
    _, err = capsys.readouterr()
    assert err.splitlines() == [
        "error: setPos: X must be a number, got 'a' (like 12.5 or -1e-3)",
        "error: position: expected 4 values (X, Y, Z, PITCH) in metres and radians, got 2",
    ]


# ---------------------------------------------------------------------- 5. no closed form
def test_ik_without_a_closed_form_points_to_pose_and_position(state, capsys):
    err = refused(capsys, state, 8, "--robot", "ur5e", "ik", "0.3", "0", "0.3", "0")
    assert "no closed-form IK" in err and "--pose X Y Z ROLL PITCH YAW" in err and "--position X Y Z" in err
    code, _, err = robokin_(capsys, "--robot", "ur5e", "ik", "--position", "0.3", "0.1", "0.3")
    assert code == 0, err  # the target the message suggests works


def test_move_without_a_closed_form_points_to_ik_and_joints(state, capsys):
    err = refused(capsys, state, 8, "--robot", "ur5e", "move", "0.3", "0", "0.3", "0")
    assert "robokin ik --pose" in err and "robokin joints" in err


# ---------------------------------------------------------------------- 6. long and odd numbers
def test_a_5000_digit_number_is_cut_in_the_message(state, capsys):
    err = refused(capsys, state, 2, "move", "0.2", "0", "0.1", "9" * 5000)
    assert "PITCH must be a finite number" in err and len(err) < 200
    err = refused(capsys, state, 2, "gripper", "x" * 5000)
    assert len(err) < 250


@pytest.mark.parametrize("word", ["١٢", "1_0", "１２"])
def test_non_ascii_digits_and_underscores_are_refused_on_the_command_line_and_in_teach_files(state, capsys, word):
    err = refused(capsys, state, 2, "fk", word, "0", "0", "0")
    assert f"joint1 must be a number, got {word!r} (ASCII digits 0-9 and no underscores" in err
    text = f"format: 1\nrobot: omx\njoints: [a]\nwaypoints:\n  - q: [{word}]\n"
    with pytest.raises(InputError) as e:
        parse_teach_file(text, "t.yaml")
    assert (
        str(e.value) == f"t.yaml line 5: q must be a number, got {word!r} (ASCII digits 0-9 and no underscores, "
        "like 12.5 or -1e-3)"
    )


def test_one_rule_for_numbers_in_text():
    assert validate.text_number(" -1.5e3 ", "x") == -1500.0 and validate.text_number("+.5", "x") == 0.5
    for bad in ("١٢", "1_0", "0x10", "½", "", "1e"):
        with pytest.raises(InputError, match="must be a number"):
            validate.text_number(bad, "x")
    for bad in ("nan", "inf", "1e400"):
        with pytest.raises(InputError, match="must be a finite number"):
            validate.text_number(bad, "x")


# ---------------------------------------------------------------------- 7. the gripper's opening
def test_the_opening_is_computed_from_the_robots_own_gripper_limits():
    g = Gripper("finger", lower=-0.02, upper=0.01, velocity=1.0)
    assert gripper.max_width(g) == pytest.approx(0.06)
    assert gripper.width(g, -0.02) == pytest.approx(0.0) and gripper.width(g, 0.01) == pytest.approx(0.06)
    assert gripper.joint(g, 0.03) == pytest.approx(-0.005)
    omx = robokin.load("omx")
    assert gripper.max_width(gripper.of(omx)) == pytest.approx(2 * (omx.gripper.upper - omx.gripper.lower))
    assert gripper.target(omx, 0.03) == pytest.approx(omx.gripper.lower + 0.015)
    assert gripper.target(omx, "close") == omx.gripper.lower and gripper.target(omx, "open") == omx.gripper.upper
    with pytest.raises(InputError, match=r"0\.07 m is outside its range: 0 \(closed\) to 0\.058 m \(open\)"):
        gripper.target(omx, 0.07)
    with pytest.raises(InputError, match="outside its range"):
        gripper.target(omx, -0.001)


def test_gripper_close_reports_an_opening_of_zero_and_takes_widths(state, capsys):
    code, out, err = robokin_(capsys, "gripper", "close")
    assert code == 0 and out.startswith("gripper   0.0") and "mm closed (gripper_left_joint at -10.00 mm)" in out
    code, out, err = robokin_(capsys, "gripper", "30", "--mm", "--json")
    data = json.loads(out)
    assert data["width"] == pytest.approx(0.030, abs=2e-4) and data["gripper_joint"] == pytest.approx(0.005, abs=1e-4)
    code, out, err = robokin_(capsys, "gripper", "0.03", "--json")
    assert json.loads(out)["target_joint"] == pytest.approx(0.005)
    err = refused(capsys, state, 2, "gripper", "59", "--mm")
    assert "WIDTH 59 mm is outside the gripper's range: 0 (closed) to 58 mm (open)" in err


def test_state_gives_the_width_and_the_joint_value(state, capsys):
    robokin_(capsys, "gripper", "30", "--mm")
    _, out, _ = robokin_(capsys, "state", "--json")
    data = json.loads(out)
    assert data["gripper_width"] == pytest.approx(0.030, abs=2e-4)
    assert data["gripper_joint"] == pytest.approx(0.005, abs=1e-4) and "gripper" not in data
    _, out, _ = robokin_(capsys, "state")
    assert "gripper   30.0" in out or "gripper   29.9" in out
    assert "mm open (gripper_left_joint at 5.00 mm)" in out


def test_the_api_takes_and_returns_the_opening(state):
    with robokin.connect("sim", state_dir=state.parent) as arm:
        assert arm.gripper(0.03) == pytest.approx(0.03, abs=2e-4)
        assert arm.gripper_width == pytest.approx(0.03, abs=2e-4)
        assert arm.gripper_position == pytest.approx(0.005, abs=1e-4)  # the joint value
        assert arm.gripper("close") == pytest.approx(0.0, abs=2e-4)
        assert arm.gripper_joint(0.019) == pytest.approx(0.019, abs=1e-4)
        assert arm.gripper_width == pytest.approx(0.058, abs=2e-4)
        with pytest.raises(InputError, match="outside its range"):
            arm.gripper(0.07)
        assert arm.gripper_width == pytest.approx(0.058, abs=2e-4)  # refused: it did not move

"""``robokin --payload KG``: the mass held in the gripper reaches the torque check of every move, a
bad value is one line and nothing moves, and ``move``/``joints``/``home`` print the sag the servos'
stiffness is predicted to give at the goal (checked against predicted_sag and by hand).

The simulated arm itself sags (the servo model): nothing here asks where it ended, only what
robokin planned and printed."""

from __future__ import annotations

import argparse
import json
import math
import re

import numpy as np
import pytest

import robokin
from robokin.cli import parse, reports
from robokin.dynamics import gravity_torques
from robokin.motion.torque import predicted_sag

G = 9.81
#: q = 0: the tool is 0.024 + 0.124 + 0.126 m in front of joint 2's axis
R2 = 0.274
SAG_LINE = re.compile(
    r"^predicted sag  \((?P<q>[^)]*)\)(?P<unit>(?: rad)?) under gravity(?P<load>(?: and the [0-9.]+ kg payload)?) "
    r"\(the servos' P-gain stiffness, no integral term\); the tool about (?P<mm>[0-9.]+) mm lower$",
    re.MULTILINE,
)


@pytest.fixture(scope="module")
def omx() -> robokin.Robot:
    return robokin.load("omx")


def _sag_line(stdout: str) -> re.Match[str]:
    m = SAG_LINE.search(stdout)
    assert m is not None, stdout
    lines = stdout.splitlines()
    joints = next(i for i, line in enumerate(lines) if line.startswith("joints    "))
    assert lines[joints + 1] == m.group(0)  # right after the joints line
    return m


def _values(m: re.Match[str]) -> np.ndarray:
    return np.array([float(v.strip().rstrip("°")) for v in m.group("q").split(",")])


# ---------------------------------------------------------------------- the flag reaches the torque check
@pytest.mark.slow
def test_a_payload_the_shoulder_cannot_hold_out_level_is_refused_with_exit_code_ten(run):
    assert run("home").returncode == 0
    before = run.state_file.read_bytes()
    # 1.2 kg at 0.274 m is 3.2 N m on joint 2 besides the arm's own 0.6 N m: more than 80% of 4.1 N m
    r = run("--payload", "1.2", "joints", "0", "0", "0", "0")
    assert r.returncode == 10, (r.returncode, r.stderr)
    assert r.stdout == "" and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert re.fullmatch(
        r"robokin: error: joint2 would need \d+\.\d\d N m just to hold the arm "
        r"(\d+\.\d\d s into the move|at the goal|at the start) with 1\.2 kg at the tool, "
        r"but its XM430-W350 has \d+\.\d\d N m at rest \(80% of \d+\.\d\d N m\); carry less\n",
        r.stderr,
    ), r.stderr
    assert run.state_file.read_bytes() == before  # nothing moved
    r = run("--payload", "1.2", "joints", "0", "0", "0", "0", "--json")
    assert r.returncode == 10
    data = json.loads(r.stdout)
    assert data["exit_code"] == 10 and data["payload"] == 1.2 and data["joint"] == "joint2"
    assert data["needed"] > data["available"] and data["error"] in r.stderr
    assert run.state_file.read_bytes() == before
    # the same move without it (and with a light one) passes
    assert run("joints", "0", "0", "0", "0").returncode == 0
    assert run("--payload", "0.1", "home").returncode == 0


@pytest.mark.slow
def test_bad_payloads_are_one_line_a_non_zero_exit_and_nothing_moves(run):
    assert run("home").returncode == 0
    before = run.state_file.read_bytes()
    for bad, words in [
        ("abc", "--payload must be a number, got 'abc'"),
        ("nan", "--payload must be a finite number, got 'nan'"),
        ("inf", "--payload must be a finite number"),
        ("-1", "--payload is from 0 to 10000 kg (the mass held in the gripper), got '-1'"),
        ("-0.001", "--payload is from 0 to 10000 kg"),
        ("1e9", "--payload is from 0 to 10000 kg (the mass held in the gripper), got '1e9'"),
        ("1_0", "--payload must be a number"),
        ("", "--payload must be a number"),
    ]:
        r = run("--payload", bad, "joints", "0", "0", "0", "0")
        assert r.returncode == 2, (bad, r.returncode, r.stderr)
        assert r.stdout == "" and r.stderr.count("\n") == 1 and words in r.stderr, (bad, r.stderr)
        assert "Traceback" not in r.stderr
    r = run("joints", "0", "0", "0", "0", "--payload", "0.3")  # a global option: before the command
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    r = run("--payload")
    assert r.returncode == 2 and "--payload" in r.stderr and r.stderr.count("\n") == 1
    assert run.state_file.read_bytes() == before


# ---------------------------------------------------------------------- the predicted sag
@pytest.mark.slow
def test_the_sag_line_agrees_with_predicted_sag_and_a_hand_calculation(run, omx):
    r = run("--payload", "0.3", "joints", "0", "0", "0", "0", "--deg")
    assert r.returncode == 0, r.stderr
    m = _sag_line(r.stdout)
    assert m.group("unit") == "" and m.group("load") == " and the 0.3 kg payload"
    shown = _values(m)  # degrees, as the joints line with --deg
    arm = omx.with_payload(0.3)
    q = np.zeros(4)
    sag = predicted_sag(arm, q)
    np.testing.assert_allclose(shown, np.degrees(sag), atol=0.005 + 1e-9)
    drop_mm = (arm.fk(q)[2, 3] - arm.fk(q + sag)[2, 3]) * 1000.0
    assert float(m.group("mm")) == pytest.approx(drop_mm, abs=0.05 + 1e-9)
    # by hand: joint 2 is a spring of K = stall torque x K_P x pulses per rad / PWM limit
    # (4.1 N m x 800/128 x 4096/2pi / 885 = 18.9 N m/rad) holding the arm's weight and m g r
    servo = omx.servos[1]
    assert servo is not None and servo.i_gain == 0
    k = servo.stall_torque * (servo.p_gain / 128.0) * (servo.pulses_per_turn / (2.0 * math.pi)) / servo.pwm_limit
    assert k == pytest.approx(18.9, abs=0.05)
    own = -float(gravity_torques(omx, q)[1])  # the arm's own weight about joint 2, out flat
    torque = own + 0.3 * G * R2
    assert -float(gravity_torques(arm, q)[1]) == pytest.approx(torque, rel=0.01)
    # the fixed point differs from the first step by the gravity stiffness over K (a few %)
    assert math.radians(shown[1]) == pytest.approx(torque / k, rel=0.06)
    assert shown[0] == 0.0 and np.all(shown[1:] > 0.0)  # joint 1 carries no gravity; the pitch joints droop
    # the tool drop by hand: mostly joint 2's turn about its axis, 0.274 m behind the tool (+ the others')
    assert float(m.group("mm")) > 0.274 * math.radians(shown[1]) * 1000.0


@pytest.mark.slow
def test_without_a_payload_the_line_is_the_arms_own_weight_in_radians(run, omx):
    r = run("home")
    assert r.returncode == 0, r.stderr
    m = _sag_line(r.stdout)
    assert m.group("unit") == " rad" and m.group("load") == ""
    np.testing.assert_allclose(_values(m), predicted_sag(omx, omx.pose("home")), atol=0.00005 + 1e-12)
    assert "predicted sag" not in run("state").stdout  # only where a move reports its goal


@pytest.mark.slow
def test_json_carries_the_predicted_sag_and_the_tool_drop(run, omx):
    r = run("--payload", "0.2", "move", "0.2", "0", "0.1", "90", "--deg", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    arm = omx.with_payload(0.2)
    goal = np.array(data["goal"])
    np.testing.assert_allclose(data["predicted_sag"], predicted_sag(arm, goal), atol=1e-12)
    drop = arm.fk(goal)[2, 3] - arm.fk(goal + np.array(data["predicted_sag"]))[2, 3]
    assert data["predicted_tool_drop"] == pytest.approx(drop, abs=1e-12) and data["predicted_tool_drop"] > 0
    # the planned goal is the target's IK: the plan is for the target, the sag a prediction about it
    np.testing.assert_allclose(arm.fk(goal)[:3, 3], [0.2, 0.0, 0.1], atol=1e-9)
    r = run("home", "--json")
    assert r.returncode == 0, r.stderr
    light = json.loads(r.stdout)
    np.testing.assert_allclose(light["predicted_sag"], predicted_sag(omx, omx.pose("home")), atol=1e-12)
    assert 0.0 < light["predicted_tool_drop"] < 0.02  # the arm's own weight at home: a few mm


@pytest.mark.slow
def test_the_help_says_the_payload_is_the_mass_in_the_gripper_in_kilograms(run):
    r = run("--help")
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    assert "--payload KG" in text and "the mass held in the gripper (kg; default 0)" in text


# ---------------------------------------------------------------------- in process: the pieces
def test_payload_from_reads_kilograms_and_robot_from_carries_them():
    def ns(payload: str | None) -> argparse.Namespace:
        return argparse.Namespace(
            robot="omx", tool=None, base=None, scene=None, no_table=False, clearance=None, payload=payload
        )

    assert parse.payload_from(ns(None)) == 0.0 and parse.robot_from(ns(None)).payload == 0.0
    assert parse.payload_from(ns(" 0.25 ")) == 0.25 and parse.robot_from(ns("0.25")).payload == 0.25
    assert parse.payload_from(ns("-0")) == 0.0 and math.copysign(1.0, parse.payload_from(ns("-0"))) == 1.0
    assert parse.payload_from(ns("10000")) == 10000.0
    for bad in ("abc", "nan", "-inf", "-1", "10000.5", "1e400", "１"):
        with pytest.raises(robokin.InputError, match=r"^--payload ") as e:
            parse.payload_from(ns(bad))
        assert "\n" not in str(e.value)


def test_no_sag_is_predicted_for_a_robot_without_servos_or_masses(omx):
    import dataclasses

    ur = robokin.load("ur5e").with_payload(1.0)  # no servos: no stiffness to predict from
    assert reports.predicted_sag(ur, np.zeros(6)) is None
    assert reports.sag_json(None) == {"predicted_sag": None, "predicted_tool_drop": None}
    bare = dataclasses.replace(omx, inertials=())  # servos, but no masses
    assert reports.predicted_sag(bare, np.zeros(4)) is None
    assert reports.predicted_sag(bare.with_payload(0.1), np.zeros(4)) is not None
    one_missing = dataclasses.replace(omx, servos=(None, *omx.servos[1:]))
    assert reports.predicted_sag(one_missing, np.zeros(4)) is None


def test_the_sag_text_says_higher_when_the_tool_rises_and_names_an_integral_term(omx):
    sag = reports.Sag(np.array([0.0, -0.01, 0.0, 0.0]), -0.0027, 0.0, False)
    text = reports.sag_text(sag, deg=True)
    assert text == (
        "predicted sag  (0.00°, -0.57°, 0.00°, 0.00°) under gravity (the servos' P-gain stiffness; a joint "
        "with an integral term settles on its goal); the tool about 2.7 mm higher"
    )
    assert reports.sag_text(reports.Sag(np.zeros(4), 0.0, 0.5, True), deg=False) == (
        "predicted sag  (0.0000, 0.0000, 0.0000, 0.0000) rad under gravity and the 0.5 kg payload "
        "(the servos' P-gain stiffness, no integral term); the tool about 0.0 mm lower"
    )

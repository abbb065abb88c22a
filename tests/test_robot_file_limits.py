"""Robot files with numbers no real arm has are refused when loaded (issue 13), through the CLI:
one line, the robot-file exit code, the file, the field and the valid range; never an internal
error. Also: missing paths, a URDF revolute joint with placeholder limits 0..0, the [tool] table
of a "dh" robot, and a non-physical base."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.chain import ACCELERATION_RANGE, MAX_ANGLE, MAX_FRAME_ANGLE, MAX_LENGTH, MAX_TRAVEL, VELOCITY_RANGE
from robokin.cli.main import main
from robokin.loader import builtin_models
from tests.conftest import DATA, golden

OMX_TOML = builtin_models()["omx"].read_text()
OMX_URDF = (DATA / "omx_x.urdf").read_text()


@pytest.fixture(autouse=True)
def _own_state(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path / "state"))
    monkeypatch.delenv("ROBOKIN_DEBUG", raising=False)
    robokin.loader.clear_cache()


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """``robokin ARGS`` in this process with NumPy's warnings as errors: (exit code, stdout, stderr)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str, code: int, expected_code: int) -> str:
    assert code == expected_code, (code, err)
    assert err.count("\n") == 1 and err.startswith("robokin: error: "), err
    assert "internal error" not in err and "Warning" not in err
    return err.strip()


def replace_once(text: str, old: str, new: str) -> str:
    assert text.count(old) >= 1, old
    return text.replace(old, new, 1)


# the cases of issue 13: each one crashed `state`, `joints`, `explain` or `ik --position` before
TOML_CASES = [
    # (what replaces what, the field named, the range named)
    (('lower = "-pi"', "lower = -1e308"), "joint 'joint1'.lower", f"within ±{MAX_ANGLE:g} rad"),
    (('upper = "pi"', "upper = 1e308"), "joint 'joint1'.upper", f"within ±{MAX_ANGLE:g} rad"),
    (("velocity = 4.8", "velocity = 1e-300"), "joint 'joint1'.velocity", f"from {VELOCITY_RANGE[0]:g} to"),
    (("velocity = 4.8", "velocity = 1e300"), "joint 'joint1'.velocity", f"to {VELOCITY_RANGE[1]:g} rad/s"),
    (("acceleration = 8.0", "acceleration = 1e-300"), "joint 'joint1'.acceleration", "rad/s^2"),
    (("acceleration = 8.0", "acceleration = 1e300"), "joint 'joint1'.acceleration", f"{ACCELERATION_RANGE[1]:g}"),
    (("xyz = [0.124, 0.0, 0.0]", "xyz = [1e300, 0.0, 0.0]"), "joint 'joint4'.xyz[0]", f"within ±{MAX_LENGTH:g} m"),
    (("xyz = [0.126, 0.0, 0.0]", "xyz = [0.126, 0.0, -101]"), "[tool].xyz[2]", f"within ±{MAX_LENGTH:g} m"),
    (("xyz = [0.0, 0.0, 0.017]", "xyz = [0.0, 1e200, 0.017]"), "[base].xyz[1]", "m (a link offset)"),
    (("xyz = [0.0, 0.0, 0.017]", "rpy = [0, 1e300, 0]"), "[base].rpy[1]", f"within ±{MAX_FRAME_ANGLE:g} rad"),
    (("d = 0.0595", "d = 1e300"), "dh.row[0].d", f"within ±{MAX_LENGTH:g} m"),
    (('alpha = "-pi/2"', "alpha = 1e300"), "dh.row[0].alpha", f"within ±{MAX_FRAME_ANGLE:g} rad"),
    (("velocity = 0.05", "velocity = 1e-300"), "[gripper].velocity", "m/s"),
    (("upper = 0.019", "upper = 1e300"), "[gripper].upper", f"within ±{MAX_TRAVEL:g} m"),
]


@pytest.mark.parametrize(("edit", "field", "valid"), TOML_CASES)
@pytest.mark.parametrize(
    "command",
    [("state",), ("joints", "0", "0", "0", "0"), ("explain",), ("ik", "--position", "0.2", "0", "0.1"), ("fk", "0")],
)
def test_non_physical_numbers_in_a_toml_file_are_refused_by_every_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: tuple[str, str], field: str, valid: str, command: tuple
) -> None:
    path = tmp_path / "arm.toml"
    path.write_text(replace_once(OMX_TOML, *edit))
    code, _, err = cli(capsys, "--robot", str(path), *command)
    msg = one_line_error(err, code, 5)
    assert f"{path}: {field}: must be " in msg, msg
    assert valid in msg, msg


def test_the_limits_of_every_builtin_robot_and_test_file_are_inside_the_ranges() -> None:
    for name in [*builtin_models(), str(DATA / "omx_x.urdf"), str(DATA / "omx_x_jazzy.urdf")]:
        arm = robokin.load(name)
        for j in arm.chain.joints:
            bound = MAX_ANGLE if j.kind == "revolute" else MAX_TRAVEL
            assert -bound <= j.lower < j.upper <= bound
            assert VELOCITY_RANGE[0] <= j.velocity <= VELOCITY_RANGE[1]
            assert ACCELERATION_RANGE[0] <= j.acceleration <= ACCELERATION_RANGE[1]


def test_the_edges_of_the_ranges_load_and_just_past_them_is_refused(tmp_path: Path) -> None:
    lo, hi = VELOCITY_RANGE
    for value, ok in ((lo, True), (hi, True), (lo * 0.999, False), (hi * 1.001, False)):
        path = tmp_path / f"v{value:g}.toml"
        path.write_text(replace_once(OMX_TOML, "velocity = 4.8", f"velocity = {value!r}"))
        if ok:
            assert robokin.load(path).chain.joints[0].velocity == value
        else:
            with pytest.raises(robokin.RobotFileError, match=re.escape("joint 'joint1'.velocity: must be from")):
                robokin.load(path)
    # a multi-turn joint of 1000 turns each way is a real arm's (ABB's axis 6 turns up to +-294 times)
    path = tmp_path / "turns.toml"
    path.write_text(
        replace_once(replace_once(OMX_TOML, 'lower = "-pi"', 'lower = "-2000*pi"'), 'upper = "pi"', 'upper = "2000*pi"')
    )
    arm = robokin.load(path)
    assert arm.lower[0] == pytest.approx(-MAX_ANGLE) and arm.upper[0] == pytest.approx(MAX_ANGLE)
    q = arm.random_configurations(50, rng=0)
    assert np.all(np.isfinite(arm.fk(q))) and np.all(arm.within_limits(q))
    path = tmp_path / "more_turns.toml"
    path.write_text(replace_once(OMX_TOML, 'lower = "-pi"', 'lower = "-2001*pi"'))
    with pytest.raises(
        robokin.RobotFileError,
        match=re.escape(
            f"more_turns.toml: joint 'joint1'.lower: must be within ±{MAX_ANGLE:g} rad (1000 turns), got -6286"
        ),
    ):
        robokin.load(path)


URDF_CASES = [
    # (old, new, where, range)
    ('lower="-3.141592653589793"', 'lower="-1e308"', "limit lower", f"within ±{MAX_ANGLE:g} rad"),
    ('velocity="4.8"', 'velocity="1e-300"', "limit velocity", f"from {VELOCITY_RANGE[0]:g} to {VELOCITY_RANGE[1]:g}"),
    ('velocity="4.8"', 'velocity="1e300"', "limit velocity", "rad/s, got 1e+300"),
    ('xyz="0.012 0.0 0.017"', 'xyz="0.012 1e300 0.017"', "origin xyz[1]", f"within ±{MAX_LENGTH:g} m"),
    ('xyz="0.012 0.0 0.017" rpy="0 0 0"', 'xyz="0.012 0.0 0.017" rpy="0 0 1e300"', "origin rpy[2]", "rad (two turns)"),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "where", "valid"), URDF_CASES)
def test_non_physical_numbers_in_a_urdf_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, where: str, valid: str
) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(replace_once(OMX_URDF, old, new))
    for command in (("state",), ("explain",), ("ik", "--position", "0.2", "0", "0.1")):
        code, _, err = cli(capsys, "--robot", str(path), *command)
        msg = one_line_error(err, code, 5)
        assert msg.startswith(f"robokin: error: {path}: joint '") and f" {where}: must be " in msg, msg
        assert valid in msg, msg


def test_a_missing_file_is_no_such_file_and_a_bare_name_is_an_unknown_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("arm.toml", "arm.URDF", str(tmp_path / "arm.toml"), str(tmp_path / "arm"), "robots/omx"):
        code, _, err = cli(capsys, "--robot", name, "fk", "0", "0", "0", "0")
        msg = one_line_error(err, code, 5)
        assert msg.startswith(f"robokin: error: no such file: {name}; "), msg
        assert "unknown robot" not in msg
        with pytest.raises(robokin.RobotFileError, match=re.escape(f"no such file: {name};")):
            robokin.load(name)
    code, _, err = cli(capsys, "--robot", "nope", "fk", "0", "0", "0", "0")
    assert "unknown robot 'nope'" in one_line_error(err, code, 5) and "(omx, ur5e)" in err
    with pytest.raises(robokin.UnknownRobotError):
        robokin.load("nope")


@pytest.mark.parametrize("base", [("1e308", "0", "0"), ("0", "-1e300", "0"), ("0", "0", "100.5")])
def test_a_non_physical_base_is_refused_in_one_sentence(capsys: pytest.CaptureFixture[str], base: tuple) -> None:
    code, _, err = cli(capsys, "--base", *base, "move", "0.2", "0", "0.1", "90", "--deg")
    msg = one_line_error(err, code, 2)
    assert "is not where an arm can stand: a base is within ±100 m of the world origin" in msg, msg
    assert "closed-form" not in msg
    with pytest.raises(robokin.InputError, match="within ±100 m"):
        robokin.load("omx", base=[float(v) for v in base])
    with pytest.raises(robokin.InputError, match="rigid transform"):
        robokin.load("omx", base=np.diag([2.0, 1.0, 1.0, 1.0]))
    T = np.eye(4)
    T[:3, 3] = [100.0, -100.0, 0.5]  # the edge of the range
    arm = robokin.load("omx", base=T)
    np.testing.assert_allclose(arm.fk([0, 0, 0, 0])[:3, 3], [100.286, -100.0, 0.5 + 0.1875], atol=1e-9)


# ---------------------------------------------------------------- URDF revolute limits 0..0

PENDULUM = """<robot name="double_pendulum">
  <link name="base_link"/><link name="link1"/><link name="link2"/><link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit effort="30" velocity="10" lower="0" upper="0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.1 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit effort="30" velocity="10" {limits}/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="0 0 0.3"/>
  </joint>
</robot>
"""


@pytest.mark.parametrize("limits", ['lower="0" upper="0"', ""])  # written as 0..0, or left to URDF's default 0
def test_a_urdf_revolute_joint_with_limits_zero_to_zero_loads_as_a_continuous_joint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], limits: str
) -> None:
    path = tmp_path / "double_pendulum.urdf"
    path.write_text(PENDULUM.format(limits=limits))
    arm = robokin.load(path)
    np.testing.assert_array_equal(arm.lower, [-math.pi, -math.pi])
    np.testing.assert_array_equal(arm.upper, [math.pi, math.pi])
    # the same arm written with continuous joints loads the same limits (how robokin models them)
    cont = tmp_path / "continuous.urdf"
    cont.write_text(PENDULUM.replace('type="revolute"', 'type="continuous"').format(limits=limits))
    np.testing.assert_array_equal(robokin.load(cont).lower, arm.lower)
    # FK by hand: two rotations about y, link lengths 0.2 and 0.3 along z
    for a, b in [(0.3, -0.7), (2.5, 1.0), (-3.0, 3.1)]:
        p = np.array([0.0, 0.1, 0.1]) + 0.2 * np.array([math.sin(a), 0, math.cos(a)])
        p += 0.3 * np.array([math.sin(a + b), 0, math.cos(a + b)])
        np.testing.assert_allclose(arm.fk([a, b])[:3, 3], p, atol=1e-12)
    # through the CLI: IK of a point the hand FK puts the tip at, then FK of the answer
    target = np.array([0.0, 0.1, 0.1]) + 0.2 * np.array([math.sin(2.0), 0, math.cos(2.0)])
    target += 0.3 * np.array([math.sin(1.2), 0, math.cos(1.2)])
    code, out, err = cli(capsys, "--robot", str(path), "ik", "--position", *map(repr, target.tolist()), "--json")
    assert code == 0, err
    import json

    q = json.loads(out)["q"]
    np.testing.assert_allclose(arm.fk(q)[:3, 3], target, atol=1e-9)
    assert np.all(np.abs(q) <= math.pi + 1e-9)


def test_a_prismatic_joint_with_limits_zero_to_zero_is_still_refused(tmp_path: Path) -> None:
    path = tmp_path / "slide.urdf"
    path.write_text(PENDULUM.format(limits='lower="0" upper="0"').replace('type="revolute"', 'type="prismatic"', 1))
    with pytest.raises(robokin.RobotFileError, match=re.escape("joint 'joint1': lower limit (0.0) must be below")):
        robokin.load(path)


# ---------------------------------------------------------------- [tool] of a "dh" robot


def dh_omx(with_tool: bool) -> str:
    """The OMX file as a "dh" robot: the chain is its [dh] table (whose tool is [dh].tool)."""
    text = replace_once(OMX_TOML, '[robot]\nname = "omx"', '[robot]\nname = "omx_dh"\nkinematics = "dh"')
    return (
        text
        if with_tool
        else replace_once(text, 'name = "end_effector_link"\nxyz = [0.126, 0.0, 0.0]', 'name = "end_effector_link"')
    )


def test_a_dh_robot_refuses_a_tool_frame_in_tool_and_names_where_it_goes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "omx_dh.toml"
    path.write_text(dh_omx(with_tool=True))
    code, _, err = cli(capsys, "--robot", str(path), "fk", "0", "0", "0", "0")
    msg = one_line_error(err, code, 5)
    assert f'{path}: [tool]: a "dh" robot\'s tool frame is [dh].tool' in msg and "move xyz and rpy to [dh].tool" in msg


def test_a_dh_robot_without_tool_xyz_is_the_same_arm_as_the_joints_and_as_pinocchio(tmp_path: Path) -> None:
    path = tmp_path / "omx_dh.toml"
    path.write_text(dh_omx(with_tool=False))
    arm = robokin.load(path)
    assert arm.chain.tool_name == "end_effector_link"
    q, T_ref = golden("omx_x_fk_golden.csv")  # pinocchio's FK of ROBOTIS's URDF
    np.testing.assert_allclose(arm.fk(q), T_ref, atol=1e-9)
    # and the joints description of the same robot (another chain, built another way)
    Q = robokin.load("omx").random_configurations(200, rng=4)
    np.testing.assert_allclose(arm.fk(Q), robokin.load("omx").fk(Q), atol=1e-12)


# ---------------------------------------------------------------- a very slow joint


@pytest.mark.slow  # the move it allows lasts 937 s, simulated
def test_a_move_longer_than_an_hour_at_a_slow_joints_limits_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "slow.toml"
    path.write_text(OMX_TOML.replace("velocity = 4.8", "velocity = 1e-6"))  # valid, but 1 rad takes ~22 days
    code, _, err = cli(capsys, "--robot", str(path), "joints", "0", "-1", "1", "0.5")
    msg = one_line_error(err, code, 4)
    # quintic: T = 15/8 * span / v for the joint that moves farthest (joint4, 0.5 rad from home)
    shortest = float(re.search(r"would take ([0-9.e+]+) s", msg).group(1))  # type: ignore[union-attr]
    assert shortest == pytest.approx(15 / 8 * 0.5 / 1e-6, rel=1e-3)
    assert "within joint4's limits (1e-06 rad/s" in msg and "a move takes at most 3600 s" in msg
    code, _, err = cli(capsys, "--robot", str(path), "joints", "0", "-1", "1", "0.0005", "--json")
    assert code == 0, err

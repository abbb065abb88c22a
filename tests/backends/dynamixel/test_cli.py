"""`robokin move --backend dynamixel` end to end: a real process, the real SDK, the emulator."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import robokin
from tests.support.dxl_emulator import DxlEmulator
from tests.support.dxl_testing import OMX_IDS, TICKS_PER_RAD, assert_every_goal_within_limits

pytestmark = pytest.mark.slow

JOINT_IDS = [OMX_IDS[f"joint{i}"] for i in range(1, 5)]


def robokin_cli(*args: str, tmp_path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path))
    return subprocess.run(
        [sys.executable, "-m", "robokin", *args], capture_output=True, text=True, timeout=120, env=env
    )


def measured_q(emu: DxlEmulator) -> np.ndarray:
    return np.array([(emu[i].get("present_position") - 2048) / TICKS_PER_RAD for i in JOINT_IDS])


def test_move_on_the_dynamixel_backend_puts_the_tool_on_the_target(tmp_path):
    omx = robokin.load("omx")
    with DxlEmulator() as emu:
        r = robokin_cli(
            "move", "0.2", "0", "0.1", "90", "--deg", "--backend", "dynamixel", "--port", emu.port, tmp_path=tmp_path
        )
        assert r.returncode == 0, r.stderr
        assert emu.wait_until(lambda: all(emu[i].get("moving") == 0 for i in JOINT_IDS), timeout=10.0)
        T = omx.fk(measured_q(emu))
        # one tick is 0.088°: a few ticks of rounding move the tool well under 2 mm
        assert np.linalg.norm(T[:3, 3] - [0.2, 0.0, 0.1]) < 2e-3
        assert abs(float(omx.pitch(measured_q(emu))) - math.pi / 2) < math.radians(0.5)
        assert_every_goal_within_limits(emu)


def test_an_unreachable_move_on_the_dynamixel_backend_does_not_move_the_arm(tmp_path):
    with DxlEmulator() as emu:
        start = {i: emu[i].get("present_position") for i in JOINT_IDS}
        args = ("move", "0.6", "0", "0.1", "90", "--deg", "--backend", "dynamixel", "--port", emu.port)
        r = robokin_cli(*args, tmp_path=tmp_path)
        assert r.returncode == 3
        assert "beyond reach" in r.stderr and r.stderr.count("\n") == 1
        # connecting holds the arm where it is (goal = present); nothing else is ever written
        for i in JOINT_IDS:
            assert set(emu.goal_writes(i)) <= {start[i]}, (i, emu.goal_writes(i)[:5])
            assert emu[i].get("present_position") == start[i]


def test_sim_only_options_are_refused_on_the_dynamixel_backend(tmp_path):
    r = robokin_cli("joints", "0", "0", "0", "0", "--backend", "dynamixel", "--realtime", tmp_path=tmp_path)
    assert r.returncode == 2 and "--realtime does not apply to the dynamixel backend" in r.stderr


def test_an_empty_or_odd_port_is_refused_in_one_line_not_replaced_by_the_default(tmp_path):
    """`--port ""` once fell back to /dev/ttyUSB0: on a machine with an arm there, it would have moved it.
    A name with a line break is shown escaped, so the error stays one line."""
    cases = (("", 2, "the serial port name is empty"), ("/dev/tty\nUSB0", 6, "serial port '/dev/tty\\nUSB0' does not"))
    for port, code, message in cases:
        r = robokin_cli("joints", "0", "0", "0", "0", "--backend", "dynamixel", "--port", port, tmp_path=tmp_path)
        assert r.returncode == code and r.stderr.startswith("robokin: error: ") and r.stderr.count("\n") == 1, r.stderr
        assert message in r.stderr and "Traceback" not in r.stderr


# ---------------------------------------------------------------------------------- nothing before the inputs
BAD_REPLAY = """# robokin teach file: waypoints for `robokin replay` (format: docs/teach-files.md)
format: 1
robot: omx
joints: [joint1, joint2, joint3, joint4]
angle_unit: deg
waypoints:
  - q: [0, -60, 60, 0]
  - q: [30, -20, 40, 10]
  - q: [30, -20, 40, x]
"""
GOOD_REPLAY = BAD_REPLAY.replace("[30, -20, 40, x]", "[-30, -20, 40, 10]\n    gripper: 10").replace(
    "angle_unit: deg", "angle_unit: deg\nlength_unit: mm"
)


@pytest.mark.parametrize(
    ("argv", "code", "message", "reads"),
    [
        (("replay", "@bad.yaml"), 2, "bad.yaml line 9: q must be a number, got 'x'", False),
        (("move", "nan", "0", "0.1", "90", "--deg"), 2, "X must be a finite number, got 'nan'", False),
        (("move", "0.6", "0", "0.1", "90", "--deg"), 3, "352.5 mm beyond reach", True),
        (("move", "0.2", "0", "-0.05", "90", "--deg"), 9, "collides", True),
        (("joints", "0", "2", "0", "0"), 4, "joint2 = 2.0000 rad (114.6°) is above its range", False),
        (("joints", "0", "0", "0"), 2, "", False),
        (("home", "nowhere"), 2, "no pose named 'nowhere'", False),
        (("gripper", "90", "--mm"), 2, "outside the gripper's range", False),
        (("draw", "circle", "--center", "0.5", "0", "0.1", "--size", "0.05"), 3, "beyond reach", True),
        (("draw", "polyline", "@missing.txt", "--center", "0.2", "0", "0.1", "--size", "0.05"), 2, "", False),
        (("teach", "-o", "@nodir/t.yaml"), 2, "does not exist", False),
    ],
)
def test_a_bad_input_writes_nothing_to_the_bus_not_even_torque_enable(tmp_path, argv, code, message, reads):
    """Every input is checked (parsed, files read, IK, planning and collisions) before anything is
    written to a servo: the emulator's write log stays empty and the error is one line."""
    (tmp_path / "bad.yaml").write_text(BAD_REPLAY)
    args = [a.replace("@", f"{tmp_path}/") for a in argv]
    with DxlEmulator(strict=True) as emu:
        r = robokin_cli(*args, "--backend", "dynamixel", "--port", emu.port, tmp_path=tmp_path)
        assert r.returncode == code, (r.returncode, r.stderr)
        assert r.stderr.startswith("robokin: error: ") and r.stderr.count("\n") == 1, r.stderr
        assert message in r.stderr and "Traceback" not in r.stderr
        assert emu.writes == [], emu.writes[:3]
        assert not any(emu[i].torque for i in OMX_IDS.values())
        if not reads:  # refused from the command line and files alone: not a byte on the bus
            assert emu.packets == 0


def test_replay_on_a_factory_fresh_arm_under_the_strict_rule(tmp_path):
    (tmp_path / "good.yaml").write_text(GOOD_REPLAY)
    with DxlEmulator(strict=True) as emu:
        r = robokin_cli("replay", str(tmp_path / "good.yaml"), "--backend", "dynamixel", "--port", emu.port,
                        tmp_path=tmp_path)  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert "done: joints" in r.stdout
        assert np.allclose(measured_q(emu), np.radians([-30, -20, 40, 10]), atol=2e-3)
        assert all(w.accepted for w in emu.writes)
        assert_every_goal_within_limits(emu)


def test_a_servo_whose_velocity_limit_bounds_a_move_says_so_in_one_sentence(tmp_path):
    with DxlEmulator(strict=True, velocity_limit={11: 100}) as emu:
        r = robokin_cli("joints", "3", "0", "0", "0", "--backend", "dynamixel", "--port", emu.port, tmp_path=tmp_path)
        assert r.returncode == 0, r.stderr
        notes = [line for line in r.stdout.splitlines() if line.startswith("note: ")]
        assert notes == [
            "note: joint1's servo (ID 11) bounds it: its Velocity Limit (address 44) of 100 units allows 2.398 rad/s, "
            "below the robot file's 4.800 rad/s (--raise-limits (raise_limits=True) writes the robot file's limits "
            "into the servo)"
        ], r.stdout
        assert "joint move of 2.3" in r.stdout  # 1.47 s at the factory Velocity Limit
        assert all(w.accepted for w in emu.writes) and emu[11].get("velocity_limit") == 100
        r = robokin_cli("joints", "0", "0", "0", "0", "--raise-limits", "--backend", "dynamixel", "--port", emu.port,
                        tmp_path=tmp_path)  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert "note:" not in r.stdout and "joint move of 1.4" in r.stdout
        assert emu[11].get("velocity_limit") == 251


def test_raise_limits_is_refused_on_the_simulator(tmp_path):
    r = robokin_cli("joints", "0", "0", "0", "0", "--raise-limits", tmp_path=tmp_path)
    assert r.returncode == 2 and "--raise-limits does not apply to the sim backend" in r.stderr

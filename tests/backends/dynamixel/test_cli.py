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

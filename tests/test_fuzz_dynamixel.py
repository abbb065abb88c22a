"""Fuzz Backend.execute and Backend.gripper on the DYNAMIXEL backend: the real ``dynamixel-sdk``
over a pseudo-terminal to the XM430 emulator of ``tests/support``. A refused command must write no
goal position to any servo (no motion), and raise a one-line RobokinError, nothing else."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robokin
from robokin.backends.dynamixel import DynamixelBackend
from robokin.locking import LockedError, ResourceLock, serial_lock
from tests import _reliability
from tests.support.dxl_emulator import DxlEmulator
from tests.support.dxl_testing import assert_every_goal_within_limits
from tests.test_fuzz_api import OMX, SETTINGS, anything, junk, number, trajectories


@pytest.fixture(scope="module")
def dxl() -> Iterator[tuple[DynamixelBackend, DxlEmulator]]:
    with DxlEmulator() as emu:
        b = DynamixelBackend(OMX, port=emu.port, retries=4)
        with b:
            yield b, emu
        assert_every_goal_within_limits(emu)


def _goals(emu: DxlEmulator) -> int:
    return sum(len(emu.goal_writes(i)) for i in emu.servos)


def _call(entry: str, dxl: tuple[DynamixelBackend, DxlEmulator], f: Any) -> None:
    backend, emu = dxl
    before = _goals(emu)
    try:
        f(backend)
    except robokin.RobokinError as e:
        moved = _goals(emu) != before
        _reliability.fuzzed(entry, unexpected_motions=int(moved))
        assert "\n" not in str(e) and not moved, (str(e), moved)
        return
    except Exception as e:
        _reliability.fuzzed(entry, tracebacks=1)
        raise AssertionError(f"{entry}: {type(e).__name__}: {e}") from e
    _reliability.fuzzed(entry)


@settings(SETTINGS, max_examples=120)
@given(traj=trajectories())
def test_fuzz_dynamixel_execute_refuses_bad_trajectories_without_writing_a_goal(
    dxl: tuple[DynamixelBackend, DxlEmulator], traj: Any
) -> None:
    q = dxl[0].read_joints()  # the emulated arm stands at 0: every generated trajectory is refused
    _call("Backend.execute (dynamixel)", dxl, lambda b: b.execute(traj, cancel=threading.Event()))
    np.testing.assert_allclose(dxl[0].read_joints(), q, atol=0.01)


@settings(SETTINGS, max_examples=60)
@given(x=st.one_of(st.sampled_from([-1.0, 1.0, 0.5, -0.011]), number, junk, anything))
def test_fuzz_dynamixel_gripper_refuses_bad_widths_without_writing_a_goal(
    dxl: tuple[DynamixelBackend, DxlEmulator], x: Any
) -> None:
    g = OMX.gripper
    assert g is not None
    try:
        inside = g.lower <= float(x) <= g.upper
    except (TypeError, ValueError, OverflowError):
        inside = False
    if inside:
        return  # a valid width moves the gripper: not this test's business
    _call("Backend.gripper (dynamixel)", dxl, lambda b: b.gripper(x))


class _LockedDynamixel(DynamixelBackend):
    """What the DYNAMIXEL backend needs to take the port's lock (one method; see robokin.locking)."""

    def _resource_lock(self) -> ResourceLock:
        return serial_lock(self.port, self.lock_dir)

    lock_dir: Path | None = None


def test_a_serial_port_lock_keeps_a_second_dynamixel_backend_off_the_bus(tmp_path: Path) -> None:
    with DxlEmulator() as emu:
        _LockedDynamixel.lock_dir = tmp_path
        first = _LockedDynamixel(OMX, port=emu.port, retries=4)
        with first:
            before = _goals(emu)
            second = _LockedDynamixel(OMX, port=emu.port, retries=4)
            with pytest.raises(LockedError, match=r"the serial port .* is in use by this process"):
                second.connect()
            _reliability.fault("dynamixel", "second backend on the same serial port (lock hook)",
                               unexpected_motions=int(_goals(emu) != before))  # fmt: skip
            assert _goals(emu) == before
        with _LockedDynamixel(OMX, port=emu.port, retries=4):  # released by close
            pass

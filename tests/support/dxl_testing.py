"""Checks and triggers shared by the DYNAMIXEL tests (independent of robokin's own conversions)."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable

from tests.support.dxl_emulator import FIELDS, DxlEmulator

OMX_IDS = {"joint1": 11, "joint2": 12, "joint3": 13, "joint4": 14, "gripper": 15}
TICKS_PER_RAD = 4096 / (2 * math.pi)


def expected_limit_ticks(lower: float, upper: float) -> tuple[int, int]:
    """The position-limit registers for joint limits ``[lower, upper]`` rad, rounded inward, one turn."""
    return max(0, 2048 + math.ceil(lower * TICKS_PER_RAD - 1e-9)), min(4095, 2048 + math.floor(upper * TICKS_PER_RAD))


def assert_every_goal_within_limits(emu: DxlEmulator, limits: dict[int, tuple[int, int]] | None = None) -> None:
    """Every goal position ever written (accepted or not) lies within the servo's limit registers
    (or ``limits``), and no goal position write was refused."""
    for dxl_id, servo in emu.servos.items():
        lo, hi = limits[dxl_id] if limits else (servo.get("min_position_limit"), servo.get("max_position_limit"))
        goals = emu.goal_writes(dxl_id)
        outside = [g for g in goals if not lo <= g <= hi]
        assert not outside, f"goal positions outside [{lo}, {hi}] written to ID {dxl_id}: {outside[:5]}"
        address = FIELDS["goal_position"].address
        refused = [w for w in emu.writes_to(dxl_id, address) if not w.accepted]
        assert not refused, f"ID {dxl_id} refused goal writes: {refused[:3]}"


def after_goal_writes(emu: DxlEmulator, dxl_id: int, count: int, action: Callable[[], None]) -> threading.Thread:
    """Run ``action`` in a thread as soon as ``dxl_id`` has received ``count`` more goal positions."""
    start = emu.servos[dxl_id].goal_writes

    def run() -> None:
        if emu.wait_until(lambda: emu.servos[dxl_id].goal_writes >= start + count, timeout=30.0):
            action()

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def goals_outside_limits(emu: DxlEmulator) -> int:
    """How many goal positions ever written lie outside their servo's position-limit registers."""
    n = 0
    for dxl_id, servo in emu.servos.items():
        lo, hi = servo.get("min_position_limit"), servo.get("max_position_limit")
        n += sum(1 for g in emu.goal_writes(dxl_id) if not lo <= g <= hi)
    return n


def motions_after(emu: DxlEmulator, packet: int, ids: Iterable[int] | None = None, *, torque: bool = True) -> int:
    """Goal positions written to ``ids`` in packets after ``packet`` that are not a hold (a hold
    is a goal at a position the servo had just reported), plus (``torque``) torque switched on."""
    goals = [w for w in emu.goal_write_log(ids, packet) if not w.is_hold]
    return len(goals) + (torque_ons_after(emu, packet, ids) if torque else 0)


def writes_after(emu: DxlEmulator, packet: int, ids: Iterable[int] | None = None) -> int:
    """Every goal position written to ``ids`` in packets after ``packet``, plus torque switched on:
    what a refused command must not send at all."""
    return len(emu.goal_write_log(ids, packet)) + torque_ons_after(emu, packet, ids)


def torque_ons_after(emu: DxlEmulator, packet: int, ids: Iterable[int] | None = None) -> int:
    """Writes of Torque Enable = 1 to ``ids`` in packets after ``packet``."""
    f = FIELDS["torque_enable"]
    wanted = set(emu.servos if ids is None else ids)
    with emu.lock:
        return sum(
            1
            for w in emu.writes
            if w.dxl_id in wanted and w.packet > packet and w.value(f.address, f.size, signed=False) == 1
        )


def wait_still(emu: DxlEmulator, ids: Iterable[int], timeout: float = 10.0) -> bool:
    """Wait until none of ``ids`` is moving."""
    wanted = list(ids)
    return emu.wait_until(lambda: all(emu[i].get("moving") == 0 for i in wanted), timeout=timeout)

"""DYNAMIXEL bus speed against the XM430 emulator: sync read, sync write, and the streaming rate of a move.

    python benchmarks/bench_dynamixel.py [--quick] [--json out.json]

Everything goes through the real ``dynamixel-sdk`` over a pseudo-terminal to the emulator in
``tests/support/dxl_emulator.py``, which runs in this process (its threads share the CPU and the
GIL with the code being timed, so these are lower bounds for the Python side). Run it from a checkout.

Measured:

1. SYNC_READ of 5 servos, 14 bytes each (Moving .. Present Position, what a streaming cycle
   reads): round trips per second, through robokin's ``Bus.sync_read`` and through the SDK's own
   ``GroupSyncRead.txRxPacket`` for reference.
2. SYNC_WRITE of Goal Position to 4 servos: packets per second (a sync write gets no reply).
3. One streaming cycle (sync write 4 + sync read 4): cycles per second.
4. The streaming rate a real move reaches: ``DynamixelBackend.execute`` with ``rate`` capped at
   1000 Hz (as fast as the bus allows) and at the default 100 Hz.

For scale, the wire time of one 5-servo sync read at 1 Mbps (request + 5 status packets, 10 bits
per byte) is printed: a real bus cannot beat it, and a USB adapter adds its latency timer (set it
to 1 ms) on top.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import robokin  # noqa: E402
from robokin.backends.dynamixel import Bus, DynamixelBackend  # noqa: E402
from robokin.backends.dynamixel import control_table as ct  # noqa: E402
from robokin.motion import plan_joint_move  # noqa: E402
from tests.support.dxl_emulator import DxlEmulator  # noqa: E402

IDS = (11, 12, 13, 14, 15)
JOINTS = (11, 12, 13, 14)


def rate_of(fn: Any, seconds: float, repeats: int) -> dict[str, float]:
    """Calls per second of ``fn`` over ``repeats`` windows of ``seconds``: median, min, max."""
    fn()  # warm-up
    rates = []
    gc.disable()
    try:
        for _ in range(repeats):
            n = 0
            t0 = time.perf_counter()
            while (elapsed := time.perf_counter() - t0) < seconds:
                fn()
                n += 1
            rates.append(n / elapsed)
    finally:
        gc.enable()
    return {"median": statistics.median(rates), "min": min(rates), "max": max(rates), "windows": repeats}


def wire_time_sync_read(n: int, length: int, baud: int) -> float:
    request = 14 + n  # header(4) id len(2) inst addr(2) len(2) ids crc(2)
    status = 11 + length  # header(4) id len(2) inst err data crc(2)
    return (request + n * status) * 10 / baud


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter windows")
    parser.add_argument("--json", metavar="PATH", help="also write the numbers as JSON")
    args = parser.parse_args()
    window, repeats = (0.5, 3) if args.quick else (1.0, 5)
    results: dict[str, Any] = {}
    arm = robokin.load("omx")

    with DxlEmulator(ids=IDS) as emu:
        bus = Bus(emu.port, 1_000_000)
        bus.open()
        for i in JOINTS:
            bus.write(i, ct.TORQUE_ENABLE, 1)
        results["sync_read_5_robokin"] = rate_of(
            lambda: bus.sync_read(ct.STATE_START, ct.STATE_LENGTH, IDS), window, repeats
        )
        group = bus.sdk.GroupSyncRead(bus._port, bus._packet, ct.STATE_START, ct.STATE_LENGTH)
        for i in IDS:
            group.addParam(i)

        sdk_failures = [0]

        def sdk_read() -> None:
            if group.txRxPacket() != 0:  # the bare SDK does not retry: count what a busy machine loses
                sdk_failures[0] += 1
                bus._port.clearPort()

        results["sync_read_5_sdk"] = rate_of(sdk_read, window, repeats)
        results["sync_read_5_sdk"]["failed_round_trips"] = sdk_failures[0]
        goals = {i: 2048 + 10 * k for k, i in enumerate(JOINTS)}
        results["sync_write_4"] = rate_of(lambda: bus.sync_write(ct.GOAL_POSITION, goals), window, repeats)

        def cycle() -> None:
            bus.sync_write(ct.GOAL_POSITION, goals)
            bus.sync_read(ct.STATE_START, ct.STATE_LENGTH, JOINTS)

        results["cycle_write4_read4"] = rate_of(cycle, window, repeats)
        for i in JOINTS:
            bus.write(i, ct.TORQUE_ENABLE, 0)
        bus.close()

    for cap in (1000.0, 100.0):
        with DxlEmulator(ids=IDS) as emu, DynamixelBackend(arm, port=emu.port, rate=cap) as b:
            runs = []
            for goal in ([1.0, 0.6, -0.6, 1.0], [-1.0, -0.6, 0.6, -1.0], [0.0, 0.0, 0.0, 0.0]):
                traj = plan_joint_move(arm, b.read_joints(), goal)
                b.execute(traj)
                report = b.last_report
                assert report is not None and report.completed
                runs.append(
                    {
                        "duration_s": traj.duration,
                        "cycles": report.cycles,
                        "rate_hz": report.rate,
                        "max_lag_rad": float(np.max(report.max_lag)),
                        "final_error_rad": float(np.max(np.abs(report.final_error))),
                    }
                )
            results[f"move_rate_cap_{int(cap)}"] = runs

    wire = wire_time_sync_read(5, ct.STATE_LENGTH, 1_000_000)
    results["wire_time_sync_read_5_at_1Mbps_s"] = wire

    rows = [
        ("sync read, 5 servos x 14 bytes (robokin Bus)", results["sync_read_5_robokin"]["median"], "round trips/s"),
        ("sync read, 5 servos x 14 bytes (SDK GroupSyncRead)", results["sync_read_5_sdk"]["median"], "round trips/s"),
        ("sync write, Goal Position to 4 servos", results["sync_write_4"]["median"], "packets/s"),
        ("streaming cycle: sync write 4 + sync read 4", results["cycle_write4_read4"]["median"], "cycles/s"),
    ]
    for cap in (1000, 100):
        runs = results[f"move_rate_cap_{cap}"]
        rows.append(
            (
                f"move streamed, rate cap {cap} Hz (median of {len(runs)} moves)",
                statistics.median(r["rate_hz"] for r in runs),
                "cycles/s",
            )
        )
    print("| measurement | value | unit |")
    print("|---|---:|---|")
    for name, value, unit in rows:
        print(f"| {name} | {value:,.0f} | {unit} |")
    print()
    bound = f"at most {1 / wire:,.0f} round trips/s on a real bus; a pty has no wire time"
    print(f"wire time of that sync read at 1 Mbps: {wire * 1e3:.2f} ms ({bound})")
    for cap in (1000, 100):
        for r in results[f"move_rate_cap_{cap}"]:
            print(
                f"  cap {cap:4d} Hz: {r['duration_s']:.2f} s move, {r['cycles']} cycles, {r['rate_hz']:.0f} Hz, "
                f"max lag {r['max_lag_rad']:.3f} rad, final error {r['final_error_rad']:.5f} rad"
            )
    print()
    print("raw:", json.dumps({k: v for k, v in results.items() if not k.startswith("move_")}, indent=None))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

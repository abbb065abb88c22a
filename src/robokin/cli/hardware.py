"""``robokin scan``: find the DYNAMIXEL servos on a serial port, at any of the usual baud rates."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from robokin.cli import output, parse
from robokin.errors import BackendError, InputError


def register(sub: Any) -> None:
    p = sub.add_parser(
        "scan",
        help="find DYNAMIXEL servos on a port: ID, model, baud rate, firmware",
        description=(
            "Ping every servo ID on a serial port at each baud rate and list what answers. "
            "Run it first when the arm does not respond."
        ),
    )
    p.add_argument("--port", default=None, help="serial device (default: the only /dev/ttyUSB* or /dev/ttyACM*)")
    p.add_argument(
        "--baud",
        nargs="+",
        metavar="B",
        default=None,
        help="baud rates to try (default: 1000000 57600 115200 2000000 3000000 4000000)",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=cmd_scan)


def _expected(args: argparse.Namespace) -> tuple[str, dict[int, str], int] | None:
    """(robot name, {id: part}, baud rate) from the robot file's [hardware.dynamixel], if it has one.

    A robot that does not load, or whose table is wrong, is an error (exit code 5) before anything
    is scanned, as in every other command: the notes would otherwise silently be missing.
    """
    robot = parse.robot_from(args)
    if "dynamixel" not in robot.hardware:
        return None
    from robokin.backends.dynamixel.config import from_robot

    cfg = from_robot(robot)
    return robot.name, dict(cfg.names), cfg.baudrate


def _rates(texts: list[str] | None) -> list[int]:
    """The --baud values: positive whole numbers, each once, in the order given."""
    from robokin.backends.dynamixel.scan import DEFAULT_BAUDRATES

    if texts is None:
        return list(DEFAULT_BAUDRATES)
    rates: list[int] = []
    for text in texts:
        value = parse.number(text, "--baud")
        if value <= 0 or value != int(value):
            raise InputError(f"--baud takes positive whole numbers of bits per second, got {parse.shown(text)}")
        if int(value) not in rates:
            rates.append(int(value))
    return rates


def cmd_scan(args: argparse.Namespace) -> int:
    from robokin.backends.dynamixel.bus import check_port, port_text
    from robokin.backends.dynamixel.scan import default_port, scan

    rates = _rates(args.baud)
    expected = _expected(args)
    port = default_port() if args.port is None else check_port(args.port)
    shown = port_text(port)

    def tell(baud: int) -> None:
        if not args.json:
            sys.stderr.write(f"scanning {shown} at {baud} baud...\n")

    found = scan(port, rates, progress=tell)
    if not found:
        raise BackendError(
            f"no servo answered on {shown} at {', '.join(str(b) for b in rates)} baud; check that the arm is "
            "powered (12 V: the USB adapter alone does not power the servos), the cable from the adapter, and "
            "try other rates with --baud"
        )
    notes: list[str] = []
    if expected is not None:
        name, parts, baud = expected
        seen = {s.dxl_id for s in found}
        missing = [f"{i} ({part})" for i, part in parts.items() if i not in seen]
        if missing:
            notes.append(f"the {name} robot file expects ID {', '.join(missing)}, which did not answer")
        other = sorted({s.baudrate for s in found if s.dxl_id in parts and s.baudrate != baud})
        if other:
            notes.append(
                f"the {name} robot file expects {baud} baud but servos answered at {', '.join(map(str, other))}; "
                "set their Baud Rate (address 8) with Dynamixel Wizard, or [hardware.dynamixel].baudrate"
            )
    if args.json:
        output.emit_json(
            {
                "port": port,
                "baudrates": rates,
                "servos": [
                    {
                        "id": s.dxl_id,
                        "model_number": s.model_number,
                        "model": s.model,
                        "baudrate": s.baudrate,
                        "firmware": s.firmware,
                        "part": None if expected is None else expected[1].get(s.dxl_id),
                    }
                    for s in found
                ],
                "notes": notes,
            }
        )
        return 0
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"DYNAMIXEL servos on {escape(shown)}")
    for col in ("ID", "model", "baud", "firmware", "robot file"):
        table.add_column(col, justify="right" if col in ("ID", "baud", "firmware") else "left")
    for s in found:
        part = "" if expected is None else expected[1].get(s.dxl_id, "")
        table.add_row(str(s.dxl_id), f"{s.model} ({s.model_number})", str(s.baudrate), f"v{s.firmware}", part)
    con = output.console()
    con.print(table)
    for note in notes:
        con.print(f"[yellow]note:[/yellow] {escape(note)}")
    return 0

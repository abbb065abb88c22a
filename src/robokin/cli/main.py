"""The ``robokin`` command: parse, call the library, format. Errors become one line and an exit code.

Exit codes (also in the README): 0 success; 1 internal error; 2 bad input or usage; 3 target
unreachable; 4 joint limit; 5 robot file or unknown robot; 6 backend failure; 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from robokin.errors import InputError, RobokinError

#: modules that add subcommands; each has ``register(subparsers)``
COMMAND_MODULES = ("robokin.cli.kinematics", "robokin.cli.motion", "robokin.cli.hardware", "robokin.cli.viz")

EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line instead of a usage block."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="robokin",
        description="Make a robot arm go where you point. Units: metres and radians unless --mm / --deg.",
        epilog="Pitch = q2 + q3 + q4 for the OMX: +90° points the tool straight down, 0 forward, -90° up.",
    )
    parser.add_argument("--robot", default="omx", help="built-in robot name or path to a .toml/.urdf (default: omx)")
    parser.add_argument("--tool", default=None, help="for a URDF: the link to use as the tool")
    parser.add_argument(
        "--base", nargs=3, metavar=("X", "Y", "Z"), default=None, help="put the robot's base at X Y Z (metres)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _protect_negative_numbers(argv: Sequence[str]) -> list[str]:
    """argparse reads "-inf" or "-1e-3" as options; a leading space keeps them values (float()
    ignores it), so that such input reaches our own checks and gets a proper message."""
    out = []
    for a in argv:
        if a.startswith("-") and not a.startswith("--") and len(a) > 1:
            try:
                float(a)
            except ValueError:
                out.append(a)
                continue
            out.append(" " + a)
        else:
            out.append(a)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(_protect_negative_numbers(args_in))
        code: int = args.run(args)
        return code
    except RobokinError as e:
        sys.stderr.write(f"robokin: error: {e}\n")
        return e.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("robokin: interrupted\n")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0
    except Exception as e:  # the one place that keeps tracebacks from users
        if os.environ.get("ROBOKIN_DEBUG"):
            raise
        sys.stderr.write(
            f"robokin: internal error: {type(e).__name__}: {e} (this is a bug; ROBOKIN_DEBUG=1 shows the traceback)\n"
        )
        return EXIT_INTERNAL


def run() -> NoReturn:
    raise SystemExit(main())


__all__ = ["InputError", "build_parser", "main", "run"]

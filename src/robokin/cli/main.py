"""The ``robokin`` command: parse, call the library, format. Errors become one line and an exit code.

Exit codes (also in the README): 0 success; 1 internal error; 2 bad input or usage; 3 target
unreachable; 4 joint limit; 5 robot file or unknown robot; 6 backend failure; 7 an optional extra
is missing; 8 not supported by this robot or backend; 9 collision; 10 a servo cannot give the
torque; 130 interrupted (Ctrl-C); 143 terminated
(SIGTERM: a move stops and holds, as with Ctrl-C).

``robokin`` alone prints the help and exits 0, as ``--help`` does (and as pip, docker, kubectl
and gh do): an empty command line asks what robokin can do; it is no mistake to report.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any, NoReturn

from robokin.cli import output
from robokin.errors import InputError, RobokinError

#: adds a command module's subcommands to the parser's subparsers: every one, or (given a command's
#: name, for a module that can) that command's alone
Register = Callable[[Any, str | None], None]


# one function per command module, importing it only when called: `robokin fk` loads the kinematics
# commands alone, not the motion, picture or ROS ones (and their imports), and registers fk alone
def _kinematics(sub: Any, word: str | None = None) -> None:
    from robokin.cli import kinematics

    kinematics.register(sub, word)


def _motion(sub: Any, word: str | None = None) -> None:
    from robokin.cli import motion

    motion.register(sub)


def _sim(sub: Any, word: str | None = None) -> None:
    from robokin.cli import sim

    sim.register(sub)


def _shell(sub: Any, word: str | None = None) -> None:
    from robokin.cli import shell

    shell.register(sub)


def _hardware(sub: Any, word: str | None = None) -> None:
    from robokin.cli import hardware

    hardware.register(sub)


def _viz(sub: Any, word: str | None = None) -> None:
    from robokin.cli import viz

    viz.register(sub)


def _tasks(sub: Any, word: str | None = None) -> None:
    from robokin.cli import tasks

    tasks.register(sub)


def _ros(sub: Any, word: str | None = None) -> None:
    from robokin.cli import ros

    ros.register(sub)


#: every command module, in the order of the help
COMMAND_MODULES: tuple[Register, ...] = (_kinematics, _motion, _sim, _shell, _hardware, _viz, _tasks, _ros)
#: which module registers each command, so that one command loads only its own module
COMMANDS: dict[str, Register] = {
    **dict.fromkeys(("fk", "ik", "explain", "models"), _kinematics),
    **dict.fromkeys(("move", "joints", "home", "state", "gripper"), _motion),
    "sim": _sim,
    "shell": _shell,
    "scan": _hardware,
    **dict.fromkeys(("plot", "workspace", "view"), _viz),
    **dict.fromkeys(("draw", "demo", "teach", "replay"), _tasks),
    "ros": _ros,
}
#: global options and how many values each takes
_GLOBAL_OPTIONS = {
    "--robot": 1,
    "--tool": 1,
    "--base": 3,
    "--scene": 1,
    "--clearance": 1,
    "--no-table": 0,
    "--payload": 1,
}

EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM


class UsageError(InputError):
    """A command line argparse refused; ``prog`` is the (sub)command it was for ("robokin move")."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(" ".join(message.split()))
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line instead of a usage block.

    It raises :class:`UsageError`: :func:`main` prints it as "robokin move: error: ... (see
    robokin move --help)" with exit code 2, the shell as one line naming the command typed.
    """

    def error(self, message: str) -> NoReturn:
        raise UsageError(self.prog, message)


class _Version(argparse.Action):
    """``--version``: the installed distribution's version, looked up only when asked (start-up
    stays fast: importlib.metadata is not imported otherwise)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> None:
        print(f"robokin {version()}")
        parser.exit(0)


def version() -> str:
    """robokin's version, from the installed package's metadata."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("robokin")
    except PackageNotFoundError:
        return "(unknown: robokin is not installed as a package)"


def _command_word(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (after the global options), or None."""
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in _GLOBAL_OPTIONS:
            i += 1 + _GLOBAL_OPTIONS[a]
        elif a.startswith("--") and a.split("=", 1)[0] in _GLOBAL_OPTIONS:
            i += 1
        elif a.startswith("-"):
            return None  # --help or something unknown: build the whole parser
        else:
            return a
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``robokin`` parser. Given ``argv``, only the module of the command it names is loaded
    (faster start); without, or when the command is unknown, every command is registered."""
    parser = _Parser(
        prog="robokin",
        description="Make a robot arm go where you point. Units: metres and radians unless --mm / --deg.",
        epilog="Pitch = q2 + q3 + q4 for the OMX: +90° points the tool straight down, 0 forward, -90° up.",
    )
    parser.add_argument("--version", action=_Version, help="print robokin's version and exit")
    parser.add_argument("--robot", default="omx", help="built-in robot name or path to a .toml/.urdf (default: omx)")
    parser.add_argument("--tool", default=None, help="for a URDF: the link to use as the tool")
    parser.add_argument(
        "--base", nargs=3, metavar=("X", "Y", "Z"), default=None, help="put the robot's base at X Y Z (metres)"
    )
    parser.add_argument(
        "--scene", metavar="FILE", default=None, help="obstacles around the arm, a TOML scene file (docs/scenes.md)"
    )
    parser.add_argument(
        "--no-table", action="store_true", help="no table under the arm (default: the table top at z = 0)"
    )
    parser.add_argument(
        "--clearance",
        metavar="MM",
        default=None,
        help="keep every part of the arm this far from the table, obstacles and itself (mm; default 5)",
    )
    parser.add_argument(
        "--payload",
        metavar="KG",
        default=None,
        help="the mass held in the gripper (kg; default 0): motions are planned and torque-checked carrying it "
        "at the tool point, and the simulator carries it there",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    word = None if argv is None else _command_word(argv)
    if word is not None and word in COMMANDS:
        COMMANDS[word](sub, word)
    else:
        for register in COMMAND_MODULES:
            register(sub, None)
    return parser


def protect_negative_numbers(argv: Sequence[str]) -> list[str]:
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
    terminated: list[int] = []
    installed, previous_term = False, None

    def on_sigterm(signum: int, frame: FrameType | None) -> None:
        """SIGTERM during a move stops it like Ctrl-C (the arm holds where it is and its state is
        saved); at any other time it ends robokin (clean-up included: backends close, the lock
        goes). Either way the exit code says terminated (128 + 15)."""
        terminated.append(signum)
        handler = signal.getsignal(signal.SIGINT)
        if callable(handler) and handler is not signal.default_int_handler:
            handler(signal.SIGINT, frame)  # a move's handler: cancel it, the arm holds
        else:
            raise SystemExit(EXIT_TERMINATED)

    with contextlib.suppress(ValueError):  # ValueError: not the main thread, where signal handlers live
        previous_term, installed = signal.signal(signal.SIGTERM, on_sigterm), True
    try:
        code = _main(args_in)
    except SystemExit as e:
        if not (terminated and e.code == EXIT_TERMINATED):
            raise
        sys.stderr.write("robokin: terminated\n")
        code = EXIT_TERMINATED
    finally:
        if installed:
            signal.signal(signal.SIGTERM, previous_term if previous_term is not None else signal.SIG_DFL)
    return EXIT_TERMINATED if terminated and code in (EXIT_INTERRUPTED, 0) else code


def parse_command_line(parser: argparse.ArgumentParser, argv: Sequence[str]) -> argparse.Namespace:
    """``parser.parse_args(argv)``, except that the values of a command whose positional words are
    one list (``move X Y Z PITCH``: ``collect`` names it) may be split by options, as with separate
    positionals: ``move 200 0 100 --mm 90``."""
    args, extras = parser.parse_known_args(argv)
    collect = getattr(args, "collect", None)
    if extras and collect is not None and not any(w.startswith("-") for w in extras):
        getattr(args, collect).extend(extras)
    elif extras:
        parser.error(f"unrecognized arguments: {' '.join(extras)}")
    return args


def _main(args_in: list[str]) -> int:
    if not args_in:  # a bare `robokin` asks what it can do: the help, as --help gives it
        build_parser().print_help()
        return 0
    argv = protect_negative_numbers(args_in)
    parser = build_parser(argv)
    args: argparse.Namespace | None = None
    output.emitted = False
    try:
        args = parse_command_line(parser, argv)
        code: int = args.run(args)
        return code
    except UsageError as e:
        sys.stderr.write(f"{e.prog}: error: {e} (see {e.prog} --help)\n")
        return EXIT_USAGE
    except RobokinError as e:
        sys.stderr.write(f"robokin: error: {e}\n")
        fields = getattr(e, "fields", None)
        if args is not None and getattr(args, "json", False) and callable(fields) and not output.emitted:
            # a refusal with details (a collision): the same fields for a program, on stdout
            output.emit_json({"error": str(e), "exit_code": e.exit_code} | fields())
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


__all__ = ["InputError", "UsageError", "build_parser", "main", "parse_command_line", "run", "version"]

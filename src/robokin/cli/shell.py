"""``robokin shell``: the original project's interactive commands, plus every robokin command.

Familiar commands: ``setPos x y z pitch`` (alias ``position``; with no values it asks for each one,
in metres and radians), ``getPos`` (``g``), ``home``, ``verbose`` (``v``), ``clc``, ``help`` (``?``)
and ``exit`` (``q``). Any other line is a robokin command (``move ...``, ``joints ...``, ``state``,
``gripper open``, ``fk ...``) run against the shell's open backend. History and completion come
from prompt_toolkit; Ctrl-C stops a move (or clears the line) and keeps the shell open; Ctrl-D
leaves it.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import TYPE_CHECKING, Any

from robokin.cli.session import Session, add_backend_options, session_for
from robokin.errors import InputError, RobokinError
from robokin.validate import shown

if TYPE_CHECKING:  # prompt_toolkit is imported when a shell starts (``robokin shell`` checks for it first)
    from prompt_toolkit.completion import NestedCompleter
    from prompt_toolkit.history import History

#: the original shell's words and what they run
ALIASES = {"setpos": "move", "position": "move", "getpos": "state", "g": "state"}
LEAVE = {"exit", "q", "quit"}
HELP = {"help", "?"}
VERBOSE = {"verbose", "v"}
PITCH_PROMPT = "pitch (rad; +pi/2 = tool pointing straight down, 0 = forward): "


class Shell:
    """One interactive session over ``session``'s robot and backend.

    Parameters
    ----------
    session : Session
    prefix : list of str
        Global options (``--robot ...``) put before every robokin command typed.
    input, output : prompt_toolkit Input and Output, optional
        For tests; default the terminal.
    history : prompt_toolkit History, optional
        Default: a file ``shell_history`` in robokin's state directory.

    When standard input is not a terminal (and no ``input`` is given) the lines are read from it
    as a script, without prompt_toolkit.
    """

    def __init__(
        self,
        session: Session,
        prefix: list[str] | None = None,
        *,
        input: Any = None,
        output: Any = None,
        history: History | None = None,
    ) -> None:
        self.session = session
        self.scripted = input is None and not sys.stdin.isatty()
        self.prefix = list(prefix or ["--robot", session.robot.name])
        from robokin.cli.main import build_parser

        self.commands = _commands(build_parser())
        self.prompt: Any = None
        if not self.scripted:
            from prompt_toolkit import PromptSession

            self.prompt = PromptSession(
                history=history if history is not None else _history(),
                completer=self._completer(),
                input=input,
                output=output,
            )

    def _completer(self) -> NestedCompleter:
        from prompt_toolkit.completion import NestedCompleter

        poses = {name: None for name in self.session.robot.poses}
        words: dict[str, Any] = {name: None for name in self.commands}
        words.update({w: None for w in ("setPos", "position", "getPos", "g", "verbose", "v", "clc", "help", "exit")})
        words.update({"home": poses, "gripper": {"open": None, "close": None}, "sim": {"reset": None, "mjcf": None}})
        return NestedCompleter.from_nested_dict(words)

    # ------------------------------------------------------------------ the loop
    def run(self) -> int:
        robot = self.session.robot
        print(f"robokin shell: {robot.name} on {self.session.backend_name}. help (or ?) lists the commands; exit (q).")
        while True:
            try:
                line = self.read_line("robokin> ")
            except KeyboardInterrupt:
                continue
            except EOFError:
                return 0
            if not self.handle(line):
                return 0

    def read_line(self, prompt: str) -> str:
        """One line from the terminal (prompt_toolkit), or from piped input read as a script."""
        if self.scripted:
            line = sys.stdin.readline()
            if not line:
                raise EOFError
            return line.rstrip("\n")
        text: str = self.prompt.prompt(prompt)
        return text

    def handle(self, line: str) -> bool:
        """Run one line; False when it asks to leave. Errors print one line and keep the shell."""
        try:
            words = shlex.split(line)
        except ValueError as e:
            _error(f"cannot read that line: {e}")
            return True
        if not words:
            return True
        head = words[0].lower()
        if head in LEAVE:
            return False
        try:
            if head in HELP:
                print(self.help_text())
            elif head in VERBOSE:
                self.session.verbose = not self.session.verbose
                state = "on: moves show their IK branches and transforms" if self.session.verbose else "off"
                print(f"verbose {state}")
            elif head == "clc":
                self.clear()
            elif head in ("setpos", "position") and len(words) == 1:
                values = self._ask_target()
                if values is not None:
                    self.command(["move", *values], typed=words[0])
            else:
                self.command([ALIASES.get(head, words[0]), *words[1:]], typed=words[0])
        except RobokinError as e:
            _error(str(e))
        except KeyboardInterrupt:
            _error("interrupted")
        return True

    def clear(self) -> None:
        if self.prompt is None:
            return
        out = self.prompt.output
        out.erase_screen()
        out.cursor_goto(0, 0)
        out.flush()

    def _ask_target(self) -> list[str] | None:
        """X, Y, Z (m) and the pitch (rad), asked one at a time; None if Ctrl-C or Ctrl-D."""
        values = []
        for label in ("X (m): ", "Y (m): ", "Z (m): ", PITCH_PROMPT):
            try:
                values.append(" " + self.read_line(label).strip())  # " -0.1" is a value, not an option
            except (KeyboardInterrupt, EOFError):
                print("setPos cancelled")
                return None
        return values

    def command(self, words: list[str], typed: str | None = None) -> None:
        """Run a robokin command line (without ``robokin``) on the shell's session. Its errors are
        raised naming the command as the user ``typed`` it ("setPos: X must be a number, ...")."""
        from robokin.cli.main import UsageError, build_parser, parse_command_line, protect_negative_numbers

        name = typed or words[0]
        if words[0].startswith("-"):
            raise InputError("global options (--robot, --base, --tool) are set when starting the shell")
        if words[0] == "shell":
            raise InputError("the shell is already running")
        if words[0] not in self.commands:
            raise InputError(f"unknown command {shown(words[0])}; help (or ?) lists the commands")
        parser = build_parser()
        try:
            args = parse_command_line(parser, protect_negative_numbers([*self.prefix, *words]))
        except SystemExit:
            return  # --help has printed the help
        except UsageError as e:
            e.args = (f"{name}: {e} (see {words[0]} --help)",)
            raise
        args.session = self.session
        try:
            args.run(args)
        except RobokinError as e:
            e.args = (f"{name}: {e}",)  # the same error (class, exit code), naming what was typed
            raise

    def help_text(self) -> str:
        robot = self.session.robot
        home = (
            "(" + ", ".join(f"{float(v):g}" for v in robot.pose("home")) + ") rad"
            if "home" in robot.poses
            else "(none)"
        )
        zero = "`home zero` or " if "zero" in robot.poses else ""
        zeros = " ".join("0" for _ in range(robot.dof))
        where = f"{robot.name} on {self.session.backend_name}"
        return "\n".join(
            [
                f"robokin shell: {where} (metres and radians, as the original shell)",
                "  setPos X Y Z PITCH  move the tool there (alias: position); with no values it asks for each",
                "                      PITCH = q2 + q3 + q4: +pi/2 (1.5708) points the tool straight down,",
                "                      0 forward, -pi/2 up (the original shell's help had the opposite sign)",
                "  getPos              where the arm is: joints, tool position, pitch (alias: g)",
                f"  home [POSE]         move to the robot's home pose, {home}; the original shell's",
                f"                      home sent all zeros: type {zero}`joints {zeros}` for that",
                "  verbose             show each move's IK branches and transforms; again to stop (alias: v)",
                "  clc                 clear the screen",
                "  help                this text (alias: ?)",
                "  exit                leave the shell (alias: q; or Ctrl-D)",
                "Every robokin command works too, on the same arm: move, joints, state, gripper, sim reset,",
                "fk, ik, explain, models (COMMAND --help for each; --deg and --mm as on the command line).",
                "Ctrl-C stops a move and keeps the shell open.",
            ]
        )


def _commands(parser: Any) -> list[str]:
    """The subcommand names of the robokin parser."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return [name for name in action.choices if name != "shell"]
    return []


def _history() -> History:
    from prompt_toolkit.history import FileHistory, InMemoryHistory

    from robokin.paths import state_dir

    directory = state_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / "shell_history"
        path.touch()
        return FileHistory(str(path))
    except OSError:
        return InMemoryHistory()


def _error(message: str) -> None:
    sys.stderr.write(f"error: {message}\n")
    sys.stderr.flush()


# ---------------------------------------------------------------------- the command
def register(sub: Any) -> None:
    p = sub.add_parser("shell", help="interactive shell: setPos, getPos, home, verbose, ... and every command")
    add_backend_options(p)
    p.set_defaults(run=cmd_shell)


def cmd_shell(args: argparse.Namespace) -> int:
    if getattr(args, "session", None) is not None:
        raise InputError("the shell is already running")
    from robokin import extras

    extras.require("prompt_toolkit", "robokin shell", "sim")  # exit code 7 with the pip hint
    with session_for(args) as session:  # a new session (there is no shell's), closed afterwards
        return Shell(session, prefix=_global_options(args)).run()


def _global_options(args: argparse.Namespace) -> list[str]:
    """The global options of this invocation, for the commands typed in the shell."""
    out = ["--robot", args.robot]
    if args.tool is not None:
        out += ["--tool", args.tool]
    if args.base is not None:
        out += ["--base", *args.base]
    return out

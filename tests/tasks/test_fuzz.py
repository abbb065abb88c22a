"""Fuzz the task commands and their files: ``robokin draw``, ``demo pick-place``, ``teach``,
``replay`` (with mutated teach files), ``sim serve``, and ``Arm.draw`` / ``Arm.replay``.

The conventions of tests/cli/test_fuzz.py: hypothesis runs derandomized with fixed example
counts; each case runs :func:`robokin.cli.main.main` in this process, with the simulator's state
in the test's own ``ROBOKIN_STATE_DIR`` (a sample runs through real processes). Every case ends in
a correct answer (exit 0, and a real motion ends where fk of the plan says) or one
``robokin...: error: ...`` line with a documented exit code; never a traceback, an internal error
or a warning a real process would print; a refused command leaves the state file byte for byte.
Every input is counted with :func:`tests._reliability.fuzzed`.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import robokin
from robokin.backends.state import SimState, load_state, save_state
from robokin.cli import parse
from robokin.cli.main import UsageError, build_parser, main, parse_command_line, protect_negative_numbers
from robokin.tasks.draw import DEFAULT_SPEED, plan_drawing
from robokin.tasks.pickplace import TOLERANCE
from robokin.tasks.shapes import read_polyline
from robokin.tasks.teachfile import MAX_FILE_BYTES, read_teach_file
from robokin.validate import text_number
from tests import _reliability

pytestmark = pytest.mark.slow

DOCUMENTED = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 130}
ERROR_LINE = re.compile(r"\Arobokin( [a-z][a-z-]*)*: error: [^\n]+\n\Z")
#: where the simulated arms stand before every case
START = {"omx": (0.1, -0.9, 0.8, 0.2), "ur5e": (0.0,) * 6}
#: warning categories a real process does not print by default
QUIET = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)
OMX = robokin.load("omx")
NO_PORT = "/nonexistent/robokin-fuzz-tty"


def _one_in(n: int) -> st.SearchStrategy[bool]:
    """True about once in ``n`` draws, or a little more (hypothesis favours the first item of
    ``sampled_from`` and the bounds of ``integers``, so the rare value comes last)."""
    return st.sampled_from([False] * (n - 1) + [True])


def _settings(n: int) -> Any:
    return settings(
        max_examples=n,
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


# ---------------------------------------------------------------------- running one case
class Run(NamedTuple):
    code: int
    out: str
    err: str
    warned: list[str]


def invoke(argv: list[str], stdin: str = "") -> Run:
    """``robokin ARGV`` in this process, ``stdin`` typed: (exit code, stdout, stderr, warnings)."""
    out, err = io.StringIO(), io.StringIO()
    typed, sys.stdin = sys.stdin, io.StringIO(stdin)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = main(argv)
                except SystemExit as e:  # argparse: --help (0) and usage errors (2)
                    code = e.code if isinstance(e.code, int) else 1
    finally:
        sys.stdin = typed
    shown = [f"{w.category.__name__}: {w.message}" for w in caught if not issubclass(w.category, QUIET)]
    return Run(code, out.getvalue(), err.getvalue(), shown)


def problems(run: Run) -> list[str]:
    """What is wrong with one run's outcome (empty: it is fine)."""
    bad = []
    if run.code not in DOCUMENTED:
        bad.append(f"undocumented exit code {run.code}")
    if "Traceback" in run.err or "Traceback" in run.out or "internal error" in run.err:
        bad.append(f"traceback or internal error: {run.err[-400:]!r}")
    elif run.code != 0 and not ERROR_LINE.match(run.err):
        bad.append(f"not one error line: {run.err[-400:]!r}")
    if run.code == 0 and run.err:
        bad.append(f"exit 0 with something on stderr: {run.err[-400:]!r}")
    if run.warned:
        bad.append(f"warnings a real process prints on stderr: {run.warned}")
    return bad


ROBOTS = {name: robokin.load(name) for name in START}


def _place(d: Path) -> None:
    for name, q in START.items():
        r = ROBOTS[name]
        save_state(d / f"sim-{name}.json", SimState(name, r.joint_names, q, 0.0 if r.gripper is not None else None))


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.glob("sim-*.json"))}


def _corrupt(d: Path) -> int:
    n = 0
    for p in d.glob("sim-*.json"):
        try:
            load_state(p)
        except robokin.BackendError:
            n += 1
    return n


@functools.cache
def _placed() -> dict[str, bytes]:
    """The state files as :func:`_place` writes them."""
    with tempfile.TemporaryDirectory() as t:
        _place(Path(t))
        return _snapshot(Path(t))


def _joints(d: Path, robot: str = "omx", *, held: bool = True) -> np.ndarray:
    """The saved joints: where the servos hold them (``held``; the plan's end, exactly), or where the
    arm rests (sagged off them under gravity on the servo model)."""
    s = load_state(d / f"sim-{robot}.json")
    assert s is not None
    return np.array(s.goal if held and s.goal is not None else s.q)


Verify = Callable[[Run], list[str]]


def check(
    entry: str,
    argv: list[str],
    d: Path,
    *,
    stdin: str = "",
    verify: Verify | None = None,
    verify_refusals: bool = False,
    may_move: Callable[[Run], bool] | None = None,
) -> Run:
    """Run one fuzz case from the arms at :data:`START`, count it, and fail on any problem.

    ``verify`` checks a successful answer (or every answer with ``verify_refusals``) and returns
    what is wrong: a wrong motion counts as an unexpected one. ``may_move`` says when a refusal
    comes after a motion that was asked for (a teach session that moved the arm by hand)."""
    _place(d)
    before = _snapshot(d)
    run = invoke(argv, stdin)
    after = _snapshot(d)
    bad = problems(run)
    moved = run.code != 0 and after != before and not (may_move is not None and may_move(run))
    wrong = verify(run) if verify is not None and not bad and (run.code == 0 or verify_refusals) else []
    corrupt = _corrupt(d)
    _reliability.fuzzed(
        entry, tracebacks=int(bool(bad)), unexpected_motions=int(moved or bool(wrong)), corrupt_states=corrupt
    )
    assert not bad, (argv, stdin, run.code, bad)
    assert not moved, (argv, run.code, "the state changed after a refused command", run.err)
    assert not wrong, (argv, run.code, wrong, run.out[-500:])
    assert not corrupt, (argv, "corrupt state file")
    return run


def _parsed(argv: list[str]) -> Any:
    """The namespace argparse makes of ``argv`` (which must parse)."""
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        words = protect_negative_numbers(argv)
        return parse_command_line(build_parser(words), words)


def _help(run: Run) -> list[str]:
    """An exit 0 of argv that does not parse: it must be argparse's help."""
    return [] if run.out.startswith("usage: ") else [f"exit 0 without a command: {run.out[:200]!r}"]


def _shown_name(path: Path | str) -> str:
    text = str(path)
    return text if text.isprintable() else repr(text)


def _parses(argv: list[str]) -> Any | None:
    try:
        return _parsed(argv)
    except (SystemExit, UsageError):  # --help, or a command line robokin refuses
        return None


def _angle_gap(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


@pytest.fixture
def state_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    d = tmp_path / "state"
    d.mkdir()
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(d))
    monkeypatch.delenv("ROBOKIN_DEBUG", raising=False)
    monkeypatch.setenv("COLUMNS", "120")
    monkeypatch.chdir(tmp_path)  # relative file names land here
    return d


# ---------------------------------------------------------------------- files the cases use
GOOD = """\
# taught by hand
format: 1
robot: omx
joints: [joint1, joint2, joint3, joint4]
angle_unit: deg
length_unit: mm
waypoints:
  - q: [0, -60, 60, 0]
    gripper: 19
    t: 0
  - q: [30, -20, 40, 10]   # over the cube
    gripper: -5
    t: 1.5
  - q: [-30, -20, 40, 10]
    name: drop
"""
GOOD_RAD = """\
format: 1
robot: omx
joints: [joint1, joint2, joint3, joint4]
rate: 10
waypoints:
  - q: [0.1, -0.9, 0.8, 0.2]
  - q: [0.3, -0.5, 0.5, 0.1]
    t: 0.1
  - q: [0.2, -0.6, 0.7, 0.3]
    t: 0.2
"""
#: one waypoint where the arm already stands: a replay that moves nowhere
HERE = "format: 1\nrobot: omx\njoints: [joint1, joint2, joint3, joint4]\nwaypoints:\n  - q: [0.1, -0.9, 0.8, 0.2]\n"
VALID_TEACH = {"@good": GOOD, "@good_rad": GOOD_RAD, "@here": HERE}

POLYLINES: dict[str, str | bytes] = {
    "@zigzag": "# a zigzag\n0 0\n1 1\n2 0\n3 1\n",
    "@one": "0 0\n",
    "@bad": "0 0\n1 x\n",
    "@nan": "0 0\nnan 1\n",
    "@same": "1 1\n1 1\n",
    "@latin1": b"0 0\n1 1\n\xe9 2\n",
    "@empty": "",
    "@huge": "0 0\n1e308 1e308\n-1e308 -1e308\n",
    "@three": "0 0 0\n1 1 1\n",
    "@crlf": "0 0\r\n1 0\r\n1 1\r\n",
    "@tiny": "0 0\n5e-324 0\n",
}
#: the path of a shape over its size (the zigzag's too), for keeping fuzzed motions short
LENGTH_PER_SIZE = {"line": 1.0, "circle": math.pi, "square": 4.0, "rhombus": 2.0 * math.sqrt(2), "heart": 3.6,
                   "polyline": 1.5}  # fmt: skip


@pytest.fixture
def files(tmp_path: Path) -> dict[str, str]:
    """Placeholder -> path of every file the fuzz may name."""
    f = tmp_path / "files"
    f.mkdir()
    out = {"@dir": str(f), "@missing": str(f / "missing.yaml"), "@nodir": str(f / "no" / "such"), "@d": str(f)}
    for key, text in {**VALID_TEACH, **POLYLINES}.items():
        p = f / f"{key[1:]}.txt"
        if isinstance(text, bytes):
            p.write_bytes(text)
        else:
            p.write_text(text, encoding="utf-8", newline="")
        out[key] = str(p)
    return out


def _fill(argv: list[str], files: dict[str, str]) -> list[str]:
    out = []
    for a in argv:
        for key in sorted(files, key=len, reverse=True):
            if a.startswith(key):
                a = files[key] + a[len(key) :]
                break
        out.append(a)
    return out


# ---------------------------------------------------------------------- pools
NUMBERS = [
    "0", "-0", "-0.0", "0.2", "-0.9", "1", "90", "-90", "180", "360", "720", "-720", "6.3", "-6.3", "7", "1e3",
    "1e308", "-1e308", "1e309", "1e-320", "5e-324", "nan", "-nan", "NaN", "inf", "-inf", "Infinity", "1_000",
    "0x10", "1e", ".", "-", "+1", " 1", "1 ", "١٢", "½", "π", "x", "", " ", "\t", "é", "9" * 400, "\x00", "--",
    "1,5", "None", "[1]",
]  # fmt: skip
#: printable text and a few controls, no line breaks (argparse echoing one is an open bug of
#: src/robokin/cli/main.py, see tests/cli/test_fuzz.py) and no lone surrogates
TEXT = st.characters(blacklist_categories=("Cs",), blacklist_characters="\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")
FLAGS = ["--mm", "--deg", "--json", "--help", "-h", "--bogus", "--stop", "--dry-run", "--keep-gripper", "--preview",
         "--center", "--size", "--speed", "--from", "--to", "-o", "--rate", "--ros1", "--ros2", "-x"]  # fmt: skip
token = st.one_of(
    st.sampled_from(NUMBERS),
    st.sampled_from(FLAGS),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.text(alphabet=TEXT, max_size=6),
)
number = st.one_of(
    st.sampled_from(NUMBERS), st.floats().map(repr), st.floats(min_value=-1, max_value=1).map(lambda v: f"{v:.3f}")
)
GLOBALS = [[], [], [], [], [], [], ["--robot", "ur5e"], ["--robot", "nosuch"], ["--base", "nan", "0", "0"],
           ["--base", "0", "0", "0"], ["--robot", ""]]  # fmt: skip
BACKEND_OPTIONS = st.one_of(
    st.tuples(st.just("--backend"), st.sampled_from(["sim", "sim", "ros1", "ros2", "dynamixel", "nope", ""])),
    st.just(("--realtime",)),
    st.tuples(st.just("--port"), st.sampled_from([NO_PORT, ""])),
    st.tuples(st.just("--baud"), st.sampled_from(["57600", "0", "-1", "x", "nan", "1.5", "1e400"])),
)


def _backend_safe(argv: list[str]) -> list[str]:
    """No real serial port, and no real-time pacing of a motion that may run: --realtime stays only
    with a backend that refuses it (the sim runs it at wall-clock speed)."""
    ns = _parses(argv)
    backend = getattr(ns, "backend", None) if ns is not None else None
    out = list(argv)
    if backend == "dynamixel" and getattr(ns, "port", None) != NO_PORT:
        out += ["--port", NO_PORT]
    if backend in (None, "sim") and not getattr(ns, "dry_run", False):
        out = [a for a in out if a != "--realtime"]
    return out


# ---------------------------------------------------------------------- draw
CENTRES = ["0.2", "0", "0.05", "0.15", "-0.1", "0.1", "0.02", "200", "50", "-0.0", "0.012"]
SIZES = ["0.01", "0.02", "0.005", "20", "10", "-0.01", "0", "-0.0", "1e-300", "5e-324", "1e-13", "0.5", "3", "1e5",
         "1e308", "0.2"]  # fmt: skip
SPEEDS = ["0.05", "0.2", "1e308", "1e-300", "1e-6", "-0.05", "0", "-0.0", "5e-324", "50", "1e-9"]
PITCHES = ["90", "1.5708", "450", "-270", "720", "1e17", "1e308", "-1e308", "0", "-0.0", "7.853981633974483", "6.3"]
PREVIEWS = ["@nodir/p.png", "@d/p.nope", "", "@d", "@d/p.PNG.txt"]

draw_option = st.one_of(
    st.tuples(st.just("--pitch"), st.one_of(st.sampled_from(PITCHES), number)),
    st.tuples(st.just("--plane"), st.sampled_from(["horizontal", "vertical", "diagonal", "", "Vertical"])),
    st.tuples(st.just("--speed"), st.one_of(st.sampled_from(SPEEDS), number)),
    st.just(("--mm",)),
    st.just(("--deg",)),
    st.just(("--json",)),
    st.tuples(st.just("--preview"), st.sampled_from(PREVIEWS)),
    BACKEND_OPTIONS,
    st.tuples(token),
)


@st.composite
def draw_argv(draw: st.DrawFn) -> list[str]:
    shape = draw(st.sampled_from(["line", "circle", "square", "rhombus", "heart", "polyline", "polyline", "Heart",
                                  "ellipse", "", "é"]))  # fmt: skip
    argv = [*draw(st.sampled_from(GLOBALS)), "draw", shape]
    if shape == "polyline" or draw(_one_in(10)):  # a polyline's file, or one too many
        argv.append(draw(st.sampled_from([*POLYLINES, "@dir", "@missing", "@good"])))
    layout = draw(st.sampled_from([*[3] * 17, 0, 1, 2]))  # 0: no --center, 1: no --size, 2: --size twice
    if layout != 0:
        arity = draw(st.sampled_from([3, 3, 3, 3, 3, 3, 3, 2, 4, 0, 1]))
        coordinate = st.one_of(st.sampled_from(CENTRES), number)
        argv += ["--center", *draw(st.lists(coordinate, min_size=arity, max_size=arity))]
    for _ in range({0: 1, 1: 0, 2: 2}.get(layout, 1)):
        argv += ["--size", draw(st.one_of(st.sampled_from(SIZES), number))]
    for option in draw(st.lists(draw_option, max_size=5)):
        argv += list(option)
    return argv


def _draw_bounded(argv: list[str]) -> list[str]:
    """Keep a drawing that may really run short: a speed that would make its stroke last more
    than ~2 s (yet not so long that it is refused) is raised."""
    argv = _backend_safe(argv)
    ns = _parses(argv)
    if ns is None or getattr(ns, "command", None) != "draw":
        return argv
    try:
        k = 1e-3 if ns.mm else 1.0
        size = float(ns.size) * k
        speed = DEFAULT_SPEED if ns.speed is None else float(ns.speed) * k
    except ValueError:
        return argv
    if not (math.isfinite(size) and math.isfinite(speed) and size > 0 and speed > 0):
        return argv
    length = LENGTH_PER_SIZE.get(ns.shape, 4.0) * size
    if 2.0 < length / speed <= 3.0 * 3600.0:
        argv += ["--speed", repr(max(length / 0.5, DEFAULT_SPEED) / k)]
    return argv


def _draw_verify(argv: list[str], d: Path) -> Verify:
    """For a successful ``robokin draw``: a preview moved nothing and wrote a picture; a drawing
    ended where the plan (from the same start) ends, at its pitch, on the shape's own geometry."""

    def verify(run: Run) -> list[str]:
        ns = _parses(argv)
        if ns is None:
            return _help(run)
        wrong: list[str] = []
        robot = parse.robot_from(ns)
        k = 1e-3 if ns.mm else 1.0
        centre = np.array([float(v) * k for v in ns.center])
        size = float(ns.size) * k
        speed = DEFAULT_SPEED if ns.speed is None else float(ns.speed) * k
        pitch = None if ns.pitch is None else (math.radians(float(ns.pitch)) if ns.deg else float(ns.pitch))
        points = None if ns.file is None else read_polyline(ns.file)
        plan = plan_drawing(robot, START[robot.name], ns.shape, centre, size, pitch=pitch, plane=ns.plane,
                            speed=speed, points=points)  # fmt: skip
        if ns.preview is not None:
            if Path(ns.preview).read_bytes()[:4] not in (b"\x89PNG", b"<?xm", b"%PDF", b"\xff\xd8\xff\xe0", b"RIFF"):
                wrong.append(f"no picture in {ns.preview}")
            if not np.array_equal(_joints(d, robot.name), START[robot.name]):
                wrong.append("--preview moved the arm")
            return wrong
        q = _joints(d, robot.name)
        end = robot.fk(q)[:3, 3]
        planned = plan.stroke.points[-1]
        if np.linalg.norm(end - planned) > 1e-3:
            wrong.append(f"the tool ended at {end}, the plan at {planned}")
        if _angle_gap(float(robot.pitch(q)), float(plan.stroke.pitches[-1])) > 2e-3:
            wrong.append(f"pitch {robot.pitch(q)} instead of {plan.stroke.pitches[-1]}")
        w = plan.stroke.pitches[-1]
        if pitch is not None and _angle_gap(w, math.atan2(math.sin(pitch), math.cos(pitch))) > 1e-9:
            wrong.append(f"drawn at pitch {w}, asked {pitch}")
        reach = {"line": size / 2, "circle": size / 2, "square": size / math.sqrt(2), "rhombus": size / 2}
        if ns.shape in reach and abs(np.linalg.norm(planned - centre) - reach[ns.shape]) > 1e-9:
            wrong.append(f"the {ns.shape} ends {np.linalg.norm(planned - centre)} m from its centre")
        if ns.plane == "horizontal" and abs(planned[2] - centre[2]) > 1e-12:
            wrong.append("a horizontal shape left its plane")
        if ns.json:
            data = json.loads(run.out)
            # the servo model sags the tool a few mm off the path under the arm's weight
            if not (data["completed"] and data["tracking"]["path_rms"] < 15e-3 and data["shape"] == ns.shape):
                wrong.append(f"JSON {data}")
        else:
            m = re.search(r"tool at +\((\S+), (\S+), (\S+)\) m", run.out)
            rests = robot.fk(_joints(d, robot.name, held=False))[:3, 3]  # where MuJoCo has the tool
            if m is None or np.linalg.norm(np.array([float(v) for v in m.groups()]) - rests) > 1e-3:
                wrong.append(f"the printed end {m and m.groups()} is not the tool's {rests}")
        return wrong

    return verify


@_settings(250)
@given(argv=draw_argv())
def test_fuzz_draw_never_tracebacks_or_moves_on_refusal(
    state_dir: Path, files: dict[str, str], argv: list[str]
) -> None:
    argv = _draw_bounded(_fill(argv, files))
    check("draw", argv, state_dir, verify=_draw_verify(argv, state_dir))


VALID_DRAWS = [
    ["draw", "line", "--center", "0.2", "0", "0.05", "--size", "0.01"],
    ["draw", "circle", "--center", "200", "0", "50", "--size", "15", "--mm", "--json"],
    ["draw", "square", "--center", "0.2", "0", "0.15", "--size", "0.01", "--plane", "vertical", "--speed", "0.1"],
    ["draw", "rhombus", "--center", "0.18", "0.05", "0.05", "--size", "0.012", "--pitch", "450", "--deg"],
    ["draw", "heart", "--center", "0.2", "-0.05", "0.06", "--size", "0.015", "--json", "--json"],
    ["draw", "polyline", "@zigzag", "--center", "0.2", "0", "0.05", "--size", "0.01", "--speed", "1e308"],
    ["draw", "polyline", "@huge", "--center", "0.2", "0", "0.05", "--size", "0.01"],  # was an overflow warning
    ["draw", "polyline", "@crlf", "--center", "0.2", "0", "0.05", "--size", "0.02", "--size", "0.008"],
    # -3π/2 rad is the pitch π/2 (within a turn; beyond one, a radian value is refused: "did you mean --deg?")
    ["draw", "line", "--center", "0.2", "0", "0.05", "--size", "0.01", "--pitch", "-4.71238898038469"],
    ["draw", "circle", "--center", "0.2", "0", "0.05", "--size", "0.02", "--preview", "@d/p.png", "--json"],
]


def test_small_valid_drawings_end_where_the_plan_ends(state_dir: Path, files: dict[str, str]) -> None:
    for argv in VALID_DRAWS:
        argv = _fill(argv, files)
        run = check("draw", argv, state_dir, verify=_draw_verify(argv, state_dir))
        assert run.code == 0, (argv, run.err)


@_settings(6)
@given(
    shape=st.sampled_from(["line", "circle", "square", "rhombus", "heart"]),
    # 40 mm and up: the fingertips 20.7 mm below the tool stay clear of the table by the margin
    # where the servos' sag (7.3 mm) carries them
    centre=st.tuples(st.floats(0.17, 0.23), st.floats(-0.06, 0.06), st.floats(0.04, 0.08)),
    size=st.floats(0.005, 0.015),
    speed=st.sampled_from([None, 0.05, 0.1]),
)
def test_fuzz_small_drawings_in_reach_are_drawn_where_asked(
    state_dir: Path, shape: str, centre: tuple[float, float, float], size: float, speed: float | None
) -> None:
    argv = ["draw", shape, "--center", *map(repr, centre), "--size", repr(size), "--json"]
    argv += [] if speed is None else ["--speed", repr(speed)]
    run = check("draw", argv, state_dir, verify=_draw_verify(argv, state_dir))
    assert run.code == 0, run.err


def test_draw_refusals_are_fast_and_say_what_would_be_valid(state_dir: Path, files: dict[str, str]) -> None:
    """The inputs the fuzzing found to crash, hang or mislead (fixed in src/robokin/tasks)."""
    c = ["--center", "0.2", "0", "0.05"]
    cases = [
        (["heart", *c, "--size", "1e308"], 3, "beyond reach"),  # was OverflowError
        (["circle", *c, "--size", "1e5"], 3, "beyond reach"),  # was 34 s and gigabytes
        (["line", "--center", "1e308", "0", "0.05", "--size", "0.01"], 3, "m is"),  # was a RuntimeWarning
        (["line", *c, "--size", "0.01", "--speed", "1e-300"], 2, "a path takes at most 3600 s"),  # ValueError
        (["line", *c, "--size", "0.01", "--speed", "1e-6"], 2, "would take 12000 s"),  # was 85 s of simulation
        (["line", *c, "--size", "0.01", "--speed", "5e-324"], 2, "would take forever"),
        (["heart", *c, "--size", "1e-300"], 2, "make the shape larger"),
        (["polyline", "@latin1", *c, "--size", "0.01"], 2, "line 3: byte 0xe9 is not UTF-8 text"),
        (["polyline", "@bad", *c, "--size", "0.01"], 2, "line 2: expected two numbers 'u v', got '1 x'"),
        (["polyline", "@missing", *c, "--size", "0.01"], 2, "No such file"),
        (["polyline", "@dir", *c, "--size", "0.01"], 2, "Is a directory"),
    ]
    for args, code, words in cases:
        run = check("draw", _fill(["draw", *args], files), state_dir)
        assert run.code == code and words in run.err, (args, run.code, run.err)


# ---------------------------------------------------------------------- demo pick-place
XY = ["0.2", "0.1", "0.15", "-0.12", "0", "-0.1", "0.25", "200", "100", "-0.0", "0.4"]
xy = st.one_of(st.sampled_from(XY), st.sampled_from(XY), number)


@st.composite
def demo_argv(draw: st.DrawFn) -> list[str]:
    argv = [*draw(st.sampled_from(GLOBALS)), "demo"]
    argv += [draw(st.sampled_from(["pick-place"] * 20 + ["", "pick", "place-pick"]))]
    for flag in draw(st.permutations(["--from", "--to"])):
        if draw(_one_in(15)):
            continue  # a required option missing
        n = draw(st.sampled_from([2, 2, 2, 2, 2, 2, 1, 3, 0]))
        argv += [flag, *draw(st.lists(xy, min_size=n, max_size=n))]
    extra = st.one_of(
        st.sampled_from([("--mm",), ("--json",), ("--backend", "sim"), ("--realtime",)]), st.tuples(token)
    )
    for option in draw(st.lists(extra, max_size=3)):
        argv += list(option)
    return argv


def _demo_verify(argv: list[str]) -> Verify:
    def verify(run: Run) -> list[str]:
        ns = _parses(argv)
        if ns is None:
            return _help(run)
        k = 1e-3 if ns.mm else 1.0
        goal = np.array([float(v) * k for v in ns.target])
        if ns.json:
            data = json.loads(run.out)
            end, error = np.array(data["end"]), data["error"]
            if not data["success"]:
                return [f"exit 0 but no success: {data}"]
        else:
            m = re.search(r"placed it at \((\S+), (\S+), (\S+)\) (m|mm) \(MuJoCo\): (\S+) mm from the goal", run.out)
            if m is None:
                return [f"no placement in {run.out!r}"]
            unit = 1e-3 if m.group(4) == "mm" else 1.0
            if (unit == 1e-3) != bool(ns.mm):
                return [f"the placement is in {m.group(4)} with --mm={ns.mm}: {run.out!r}"]
            end, error = np.array([float(v) * unit for v in m.groups()[:3]]), float(m.group(5)) / 1000.0
        if not (error <= TOLERANCE and np.linalg.norm(end[:2] - goal) <= TOLERANCE + 1e-4 and end[2] < 0.02):
            return [f"the cube ended at {end}, {error} m from the goal {goal}"]
        return []

    return verify


VALID_DEMOS = [
    ["demo", "pick-place", "--from", "0.2", "0.1", "--to", "0.15", "-0.12", "--json"],
    ["demo", "pick-place", "--from", "200", "-100", "--to", "150", "120", "--mm", "--mm"],
]


def test_pick_and_place_in_reach_puts_the_cube_at_the_goal(state_dir: Path) -> None:
    for argv in VALID_DEMOS:
        run = check("demo pick-place", argv, state_dir, verify=_demo_verify(argv))
        assert run.code == 0, (argv, run.err)
    run = check("demo pick-place", ["demo", "pick-place", "--from", "1e308", "0", "--to", "0.2", "0"], state_dir)
    assert run.code == 3 and "reached at --from (1e+308, 0.000) m" in run.err, run.err  # was 309 digits


@_settings(40)
@given(argv=demo_argv())
def test_fuzz_demo_pick_place_never_tracebacks_or_moves_on_refusal(state_dir: Path, argv: list[str]) -> None:
    check("demo pick-place", argv, state_dir, verify=_demo_verify(argv))


# ---------------------------------------------------------------------- teach
TYPED = ["", "", "", "", "undo", "help", "q", "save", "exit", "gripper open", "gripper close", "gripper 0.01",
         "gripper 1e308",
         "gripper nan", "gripperx", "nonsense", "1 2 3", "0 0 0 0 0", "nan 0 0 0", "inf 0 0 0", "0,-1,1,0",
         " 0 -1 1 0 ", "١ ٢ ٣ ٤", "0x1 0 0 0", "é"]  # fmt: skip


@st.composite
def typed_line(draw: st.DrawFn) -> str:
    kind = draw(st.sampled_from([0, 0, 1, 2, 2, 3]))
    if kind == 0:
        return draw(st.sampled_from(TYPED))
    if kind == 1:
        return draw(st.text(alphabet=TEXT, max_size=12))
    values = draw(st.lists(st.floats(-2, 2) if kind == 2 else st.floats(-120, 120), min_size=4, max_size=4))
    return " ".join(f"{v:.4f}" for v in values)


@st.composite
def teach_case(draw: st.DrawFn) -> tuple[list[str], list[str]]:
    argv = [*draw(st.sampled_from([[], [], [], [], ["--robot", "ur5e"], ["--robot", "nosuch"]])), "teach"]
    out = draw(st.sampled_from(["@d/moves.yaml"] * 6 + ["moves.yaml", "@nodir/m.yaml", "@dir", "", ".",
                                                        "/proc/robokin-fuzz.yaml", "@d/é ü.yaml"]))  # fmt: skip
    if not draw(_one_in(15)):
        argv += ["-o", out]
    options = st.one_of(
        st.tuples(st.just("--rate"), st.sampled_from(TEACH_RATES)),
        st.just(("--keep-gripper",)),
        st.just(("--deg",)),
    )
    for option in draw(st.lists(options, max_size=3)):
        argv += list(option)
    if draw(_one_in(5)):  # another backend, its options, or a stray word
        argv += list(draw(st.one_of(BACKEND_OPTIONS, st.tuples(token))))
    lines = draw(st.lists(typed_line(), max_size=7))
    return argv, lines


TEACH_RATES = ["50", "1000", "1001", "0", "-1", "nan", "inf", "1e308", "1e-300", "0.001", "0.0009", "x", ""]


class Taught(NamedTuple):
    waypoints: list[np.ndarray]
    q: np.ndarray
    touched: bool


def _strict_number(word: str) -> float | None:
    """A finite number as robokin reads text (ASCII digits, no underscores), or None."""
    try:
        return text_number(word, "value")
    except robokin.InputError:
        return None


def _teach_model(robot: robokin.Robot, lines: list[str], degrees: bool, keep_gripper: bool) -> Taught:
    """What a teach session on the simulator records from ``lines`` (docs/teach-files.md)."""
    q = np.array(START[robot.name])
    recorded: list[np.ndarray] = []
    touched = False
    typed_last = False  # the last waypoint came from typed joints and nothing moved since
    g = robot.gripper
    for line in lines:
        word = line.strip()
        low = word.lower()
        if low in ("q", "quit", "save", "exit"):
            break
        if low == "":
            if not typed_last:
                recorded.append(q.copy())
        elif low == "undo":
            if recorded:
                recorded.pop()
            typed_last = False
        elif low.startswith("gripper"):
            arg = word[len("gripper") :].strip().lower()
            if g is None:
                continue
            if arg in ("open", "close"):
                x = 0.0
            else:
                x = _strict_number(arg)
                if x is None:
                    continue
            moved = bool(keep_gripper and 0.0 <= x <= 2 * (g.upper - g.lower))  # a width between the fingers
            touched |= moved
            typed_last = typed_last and not moved
        elif low != "help":
            read = [_strict_number(p) for p in word.replace(",", " ").split()]
            vals = [v for v in read if v is not None]
            if len(vals) != len(read) or len(vals) != robot.dof:
                continue
            v = np.radians(vals) if degrees else np.array(vals, dtype=float)
            if np.all(v >= robot.lower) and np.all(v <= robot.upper):
                q, touched = v, True
                recorded.append(q.copy())
                typed_last = True
    return Taught(recorded, q, touched)


def _near_a_limit(robot: robokin.Robot, lines: list[str], degrees: bool) -> bool:
    for line in lines:
        try:
            vals = np.array([float(p) for p in line.replace(",", " ").split()])
        except ValueError:
            continue
        if len(vals) == robot.dof and np.all(np.isfinite(vals)):
            v = np.radians(vals) if degrees else vals
            if np.min(np.abs(np.concatenate([v - robot.lower, v - robot.upper]))) < 1e-6:
                return True
    return False


@_settings(100)
@given(case=teach_case())
def test_fuzz_teach_never_tracebacks_and_records_what_was_typed(
    state_dir: Path, files: dict[str, str], case: tuple[list[str], list[str]]
) -> None:
    argv, lines = case
    argv = _backend_safe(_fill(argv, files))
    stdin = "".join(line + "\n" for line in lines)
    ns = _parses(argv)
    robot = robokin.load(ns.robot) if ns is not None and ns.robot in START and ns.base is None else None
    if robot is not None:
        assume(not _near_a_limit(robot, lines, ns.deg))
    model = None if robot is None else _teach_model(robot, lines, ns.deg, ns.keep_gripper)

    def session(run: Run) -> bool:
        return "teach mode on" in run.out

    def verify(run: Run) -> list[str]:
        """After a session, the arm is where the last typed joints put it and the file holds what
        was recorded; before one, nothing was written."""
        if ns is None:
            return _help(run) if run.code == 0 else []
        if robot is None or model is None or not session(run):
            return [] if run.code != 0 or "usage: " in run.out else [f"exit 0 without a session: {run.out!r}"]
        q = _joints(state_dir, robot.name)
        wrong = [] if np.allclose(q, model.q, atol=1e-9) else [f"the arm is at {q}, typed {model.q}"]
        if not model.touched and _snapshot(state_dir) != _placed():
            wrong.append("a session that moved nothing by hand changed the state file")
        if run.code != 0:
            if not ("no waypoint was recorded" in run.err and (ns.rate is not None or not model.waypoints)):
                wrong.append(f"refused after the session: {run.err!r}")
            return wrong
        got = [w.q for w in read_teach_file(ns.output, robot).waypoints]
        if ns.rate is not None:  # continuous: as many as the clock gave, each within the limits
            if not got or not all(np.all(g >= robot.lower - 1e-6) and np.all(g <= robot.upper + 1e-6) for g in got):
                wrong.append(f"continuous recording {got}")
        elif len(got) != len(model.waypoints) or not all(
            np.allclose(a, b, atol=1e-5) for a, b in zip(got, model.waypoints, strict=True)
        ):
            wrong.append(f"recorded {got}, typed {model.waypoints}")
        return wrong

    check("teach", argv, state_dir, stdin=stdin, verify=verify, verify_refusals=True, may_move=session)


def test_teach_refuses_a_file_it_cannot_write_before_the_arm_is_taught(state_dir: Path, tmp_path: Path) -> None:
    """Found by the fuzzing (fixed in src/robokin/cli/tasks.py): a folder, an empty name or an
    unwritable place was refused only after the session, the waypoints lost, the arm moved."""
    (tmp_path / "dir").mkdir()
    for target in ["dir", "", ".", "/proc/robokin-fuzz.yaml"]:
        run = check("teach", ["teach", "-o", target, "--deg"], state_dir, stdin="0 -60 60 0\n\nq\n")
        assert run.code == 2 and "cannot write" in run.err and "teach mode" not in run.out, (target, run)
    assert not Path("/proc/robokin-fuzz.yaml").exists()
    for rate in ["1e-300", "1e308", "0.0009", "1001"]:  # was an OverflowError, or a busy loop
        run = check("teach", ["teach", "-o", "m.yaml", "--rate", rate], state_dir, stdin="q\n")
        assert run.code == 2 and "--rate must be from 0.001 to 1000" in run.err, run.err
    assert not (tmp_path / "m.yaml").exists()


# ---------------------------------------------------------------------- replay (the command)
@st.composite
def replay_argv(draw: st.DrawFn) -> list[str]:
    argv = [*draw(st.sampled_from(GLOBALS)), "replay"]
    n = draw(st.sampled_from([1, 1, 1, 1, 1, 0, 2]))
    pool = st.one_of(st.sampled_from([*VALID_TEACH, *VALID_TEACH, "@dir", "@missing", "@latin1", "@empty", "@zigzag"]),
                     token)  # fmt: skip
    argv += draw(st.lists(pool, min_size=n, max_size=n))
    options = st.one_of(st.sampled_from([("--stop",), ("--dry-run",), ("--json",)]), BACKEND_OPTIONS, st.tuples(token))
    for option in draw(st.lists(options, max_size=4)):
        argv += list(option)
    return argv


def _replay_verify(argv: list[str], d: Path) -> Verify:
    """For a successful replay: a dry run moved nothing; a replay ended at the last waypoint."""

    def verify(run: Run) -> list[str]:
        ns = _parses(argv)
        if ns is None:
            return _help(run)
        robot = parse.robot_from(ns)
        last = read_teach_file(ns.file, robot).waypoints[-1].q
        q = _joints(d, robot.name)
        data = json.loads(run.out) if ns.json else None
        if ns.dry_run:
            moved = not np.array_equal(q, START[robot.name])
            return [f"a dry run moved the arm to {q}"] if moved or (data and data["moved"]) else []
        wrong = []
        if np.max(np.abs(q - last)) > 2e-3:
            wrong.append(f"the arm ended at {q}, the last waypoint is {last}")
        measured = _joints(d, robot.name, held=False)
        if data is not None and not (data["completed"] and np.allclose(data["q"], measured, atol=1e-9)):
            wrong.append(f"JSON {data}")
        if data is None and "done: joints" not in run.out:
            wrong.append(f"no 'done' in {run.out!r}")
        return wrong

    return verify


@_settings(100)
@given(argv=replay_argv())
def test_fuzz_replay_never_tracebacks_or_moves_on_refusal(
    state_dir: Path, files: dict[str, str], argv: list[str]
) -> None:
    argv = _backend_safe(_fill(argv, files))
    check("replay", argv, state_dir, verify=_replay_verify(argv, state_dir))


# ---------------------------------------------------------------------- mutated teach files
VALUES = ["nan", "-nan", "inf", "-inf", "1e400", "1e308", "-1e308", "-0.0", "200", "-200", "1_0", "١٢", "0x1", "",
          "x", "1e", "+-1", "5e-324", "3.5", "999999999999"]  # fmt: skip
EXTRA_LINES = ["speed: 3", "format: 1", "robot: omx", "waypoints:", "  - q: [1, 2]", "    colour: red",
               "    gripper: 0", "    t: -1", "  -", "- q: [0, 0, 0, 0]", "\tq: [0, 0, 0, 0]", "joints: []",
               "angle_unit: grad", "length_unit: km", "rate: 0", "   # a comment", "name: x", "  q: [0, 0, 0, 0]",
               "\ufeffformat: 1", "robot: omx\x0bur5e", "robot: omx\u2028x", "rate: 1e-320"]  # fmt: skip


@st.composite
def mutated_teach_file(draw: st.DrawFn) -> bytes:
    base = draw(st.sampled_from([GOOD, GOOD_RAD, HERE]))
    if draw(_one_in(12)):  # no teach file at all
        return draw(st.sampled_from([b"", b"\xff\xfe\x00", b"\x00" * 10])) + draw(st.binary(max_size=200))
    lines = base.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1)) if lines else 0
        kind = draw(st.integers(0, 8))
        if not lines:
            lines.append(draw(st.sampled_from(EXTRA_LINES)))
        elif kind == 0:  # truncated line
            lines[i] = lines[i][: draw(st.integers(0, len(lines[i])))]
        elif kind == 1:
            del lines[i]
        elif kind == 2:  # a duplicated line (a header given twice, a waypoint key twice)
            lines.insert(i, lines[i])
        elif kind == 3:
            lines.insert(i, draw(st.sampled_from(EXTRA_LINES)))
        elif kind == 4:  # a number replaced
            nums = list(re.finditer(r"-?\d+(\.\d+)?", lines[i]))
            if nums:
                m = nums[draw(st.integers(0, len(nums) - 1))]
                lines[i] = lines[i][: m.start()] + draw(st.sampled_from(VALUES)) + lines[i][m.end() :]
        elif kind == 5 and "q: [" in lines[i]:  # one value too few or too many
            head, values = lines[i].split("[", 1)
            items = values.split("]", 1)[0].split(", ")
            items = [*items, "0"] if draw(st.booleans()) else items[:-1]
            lines[i] = f"{head}[{', '.join(items)}]"
        elif kind == 6:  # a character inserted
            j = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:j] + draw(st.sampled_from(["\t", "\ufeff", "\r", "#", ":", "[", "]", "-", " ", "é",
                                                            "\x00", "\x0b", "\u2028"])) + lines[i][j:]  # fmt: skip
        elif kind == 7:  # indentation changed
            lines[i] = draw(st.sampled_from(["", " ", "   ", "      "])) + lines[i].lstrip(" ")
        else:  # lines swapped
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
    raw = bytearray("\n".join(lines).encode("utf-8") + (b"\n" if draw(st.booleans()) else b""))
    if raw and draw(_one_in(6)):  # a byte flipped
        raw[draw(st.integers(0, len(raw) - 1))] ^= draw(st.integers(1, 255))
    return bytes(raw)


#: what a refusal of a readable file says after "FILE line N: " (what is wrong and what is valid)
REASON = re.compile(
    r"must|expected|unknown|needs|breaks|has no|is not|outside|twice|not allowed|starts|taught on|joints are|"
    r"empty|followed|indentation|never decrease|sets a gripper|indented|only waypoints|values but"
)


def _file_refusal_problems(run: Run, path: Path, raw: bytes) -> list[str]:
    """A refused teach file must be named with a line of the file and the reason."""
    m = re.search(r"error: (.*?) line (\d+): (.*)$", run.err)
    if m is None or m.group(1) != _shown_name(path):
        return [f"no 'FILE line N:' in {run.err!r}"]
    n, lines = int(m.group(2)), max(1, raw.count(b"\n") + (0 if raw.endswith(b"\n") or not raw else 1))
    bad = [] if 1 <= n <= lines else [f"line {n} of a file of {lines}"]
    if REASON.search(m.group(3)) is None:
        bad.append(f"no reason: {m.group(3)!r}")
    return bad


def _replay_file(entry: str, raw: bytes, d: Path, tmp: Path, name: str = "moves.yaml") -> Run:
    path = tmp / name
    path.write_bytes(raw)
    argv = ["replay", str(path)]
    run = check(entry, argv, d, verify=_replay_verify(argv, d))
    if run.code != 0:
        bad = _file_refusal_problems(run, path, raw) if len(raw) <= MAX_FILE_BYTES else []
        assert run.code in (2, 4), (raw[:300], run.err)
        assert not bad, (raw[:300], bad, run.err)
        with pytest.raises(robokin.RobokinError) as e:  # the Python API refuses it the same way
            read_teach_file(path, OMX)
        assert f"robokin: error: {e.value}\n" == run.err
    return run


@_settings(250)
@given(raw=mutated_teach_file())
def test_fuzz_mutated_teach_files_are_refused_with_their_line_or_replayed(
    state_dir: Path, tmp_path: Path, raw: bytes
) -> None:
    _replay_file("teach file (mutated)", raw, state_dir, tmp_path)


def test_each_bad_value_is_refused_at_its_own_line(state_dir: Path, tmp_path: Path) -> None:
    lines = GOOD.splitlines()
    for i, line in enumerate(lines, start=1):
        if "q: [" not in line:
            continue
        for value, code, words in [("200", 4, "breaks a joint limit"), ("nan", 2, "must be a finite number"),
                                   ("1e400", 2, "must be a finite number"), ("1_0", 2, "must be a number"),
                                   ("١٢", 2, "must be a number"), ("x", 2, "must be a number")]:  # fmt: skip
            for k in range(4):
                vals = line.split("[")[1].split("]")[0].split(", ")
                vals[k] = value
                bad = [*lines[: i - 1], line.split("[")[0] + "[" + ", ".join(vals) + "]", *lines[i:]]
                run = _replay_file("teach file (mutated)", "\n".join(bad).encode(), state_dir, tmp_path)
                assert run.code == code and f" line {i}: " in run.err and words in run.err, (value, k, run.err)
    for count in (3, 5):  # wrong joint counts
        bad = GOOD.replace("[30, -20, 40, 10]", "[" + ", ".join(["1"] * count) + "]")
        run = _replay_file("teach file (mutated)", bad.encode(), state_dir, tmp_path)
        assert run.code == 2 and f"line 11: q has {count} values but the file names 4 joints" in run.err


def test_odd_teach_files_are_refused_or_replayed(state_dir: Path, tmp_path: Path) -> None:
    """Non-UTF-8, a byte-order mark, CRLF, a form feed, big files, a folder, a missing file."""
    cases: list[tuple[bytes, int, str]] = [
        (b"", 2, "line 1: the teach file is empty"),
        (b"# nothing but a comment\n\n", 2, "line 2: the teach file is empty"),
        (GOOD.encode().replace(b"drop", b"dr\xe9p"), 2, "line 15: byte 0xe9 is not UTF-8 text"),  # an exception
        (b"\xff\xfe" + GOOD.encode("utf-16-le"), 2, "line 1: byte 0xff is not UTF-8 text"),
        (b"\xef\xbb\xbf" + GOOD.encode(), 0, ""),  # a byte-order mark
        (GOOD.replace("\n", "\r\n").encode(), 0, ""),
        (GOOD.replace("robot: omx", "robot: omx\x0cur5e").encode(), 2, "line 3: the file was taught on 'omx\\x0cur5e'"),
        (GOOD.replace("robot: omx", "robot: om\u2028x").encode(), 2, "line 3: the file was taught on 'om\\u2028x'"),
        (GOOD.replace("robot: omx", "robot: omx\u2028").encode(), 0, ""),  # trailing white space
        (GOOD.replace("format: 1\n", "").encode(), 2, "line 14: the file ends, but the teach file has no 'format'"),
        (GOOD.replace("joint4]", "j\x1b[2J]").encode(), 2, "line 4: the file's joints are joint1, joint2, joint3, 'j"),
        (GOOD.encode() + b"\n".join([b"# " + b"y" * 98] * 20_000) + b"\n", 0, ""),  # 2 MB, replayed
        (GOOD.encode() + b"\n".join([b"# " + b"y" * 98] * 20_000) + b"\nbad line\n", 2, "line 20016: expected 'key"),
        (GOOD.encode() + b"#" * (MAX_FILE_BYTES + 1), 2, f"is larger than {MAX_FILE_BYTES} bytes"),
        (GOOD.replace("[30, -20, 40, 10]", "[" + ", ".join(["1"] * 100_000) + "]").encode(), 2,
         "line 11: q has 100000 values"),
    ]  # fmt: skip
    for raw, code, words in cases:
        run = _replay_file("teach file (mutated)", raw, state_dir, tmp_path)
        assert run.code == code and words in run.err, (raw[:80], run.err)
    folder = tmp_path / "a folder.yaml"
    folder.mkdir()
    for path, words in [(folder, "Is a directory"), (tmp_path / "missing.yaml", "No such file"),
                        (tmp_path / "new\nline.yaml", "No such file")]:  # fmt: skip
        run = check("teach file (mutated)", ["replay", str(path)], state_dir)
        assert run.code == 2 and words in run.err and repr(str(path)) in run.err, run.err
    run = _replay_file("teach file (mutated)", GOOD.encode() + b"x\n", state_dir, tmp_path, "new\nline.yaml")
    odd = str(tmp_path / "new\nline.yaml")
    assert run.code == 2 and f"{odd!r} line 16: expected 'key: value', got 'x'" in run.err, run.err


def test_a_2_mb_recording_plans_in_linear_time(state_dir: Path, tmp_path: Path) -> None:
    """Found by the fuzzing (fixed in src/robokin/tasks/replay.py): the spline's knot velocities
    were a dense N x N solve; a 2 MB recording (50 000 waypoints) took gigabytes and was killed,
    and 1000 waypoints took 4 s. Now a 2 MB file plans (dry run) in a few seconds."""
    rng = np.random.default_rng(3)
    walk = np.cumsum(rng.normal(0.0, 0.3, (24_000, 4)), axis=0)
    q = 25.0 * np.sin(walk / 40.0) + [0, -45, 45, 0]  # a random walk kept within +-25 degrees of up in the air
    body = "".join(
        f"  - q: [{a:.3f}, {b:.3f}, {c:.3f}, {e:.3f}]\n    t: {i * 0.01:.2f}\n    name: recorded waypoint {i}\n"
        for i, (a, b, c, e) in enumerate(q)
    )
    text = "format: 1\nrobot: omx\njoints: [joint1, joint2, joint3, joint4]\nangle_unit: deg\nwaypoints:\n" + body
    assert len(text) > 2_000_000
    path = tmp_path / "long.yaml"
    path.write_text(text)
    argv = ["replay", str(path), "--dry-run", "--json"]
    run = check("teach file (mutated)", argv, state_dir, verify=_replay_verify(argv, state_dir))
    data = json.loads(run.out)
    assert run.code == 0 and data["smooth"] and data["waypoints"] == len(q) and not data["moved"]
    assert data["duration"] > len(q) * 0.02  # the shortest segment (MIN_SEGMENT) each


# ---------------------------------------------------------------------- the Python API
special = st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 0.0, 1e308, -1e308, 5e-324, 10**400, 720.0, True])
junk = st.one_of(st.none(), st.text(max_size=4), st.binary(max_size=3), st.complex_numbers(max_magnitude=2),
                 st.dictionaries(st.text(max_size=2), st.integers(), max_size=2), st.just(object()))  # fmt: skip
scalar = st.one_of(special, st.floats(), st.floats(0.001, 0.03), junk, st.lists(st.floats(0, 0.02), max_size=3))
centre_value = st.one_of(
    st.tuples(st.floats(0.15, 0.25), st.floats(-0.05, 0.05), st.floats(0.03, 0.1)).map(list),
    st.lists(st.one_of(special, st.floats(-1, 1), junk), min_size=0, max_size=4),
    st.builds(np.array, st.lists(st.floats(allow_nan=True), max_size=4)),
    junk,
)
DRAW_KEYWORDS = {
    "pitch": st.one_of(special, st.floats(), junk, st.floats(-20, 20)),
    "plane": st.one_of(st.sampled_from(["horizontal", "vertical", "Vertical", ""]), junk),
    "speed": st.one_of(special, st.floats(), junk, st.sampled_from([0.05, 0.5])),
    "acceleration": st.one_of(special, junk, st.sampled_from([0.5, 5.0])),
    "points": st.one_of(junk, st.lists(st.lists(st.one_of(st.floats(-2, 2), special), max_size=3), max_size=5)),
    "rate": st.one_of(special, junk, st.sampled_from([50.0, 100.0, 20_000.0])),
}


@pytest.fixture
def arm(state_dir: Path) -> Iterator[robokin.Arm]:
    _place(state_dir)
    with robokin.connect("sim", state_dir=state_dir) as a:
        yield a


def _api_call(
    entry: str, arm: robokin.Arm, d: Path, call: Callable[[], Any], describe: str
) -> tuple[Any, BaseException | None]:
    """One fuzzed API call: a result, or a RobokinError with a one-line message and no motion;
    returns (result, error)."""
    q0, before = arm.joints, _snapshot(d)
    out: Any = None
    err: BaseException | None = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            out = call()
        except Exception as e:
            err = e
    shown = [str(w.message) for w in caught if not issubclass(w.category, QUIET)]
    traceback = (err is not None and not isinstance(err, robokin.RobokinError)) or bool(shown)
    one_line = err is None or "\n" not in str(err)
    moved = err is not None and (not np.array_equal(arm.joints, q0) or _snapshot(d) != before)
    _reliability.fuzzed(entry, tracebacks=int(traceback or not one_line), unexpected_motions=int(moved),
                        corrupt_states=_corrupt(d))  # fmt: skip
    assert not traceback, (describe, repr(err), shown)
    assert one_line, (describe, str(err))
    assert not moved, (describe, "moved after", repr(err))
    return out, err


@_settings(120)
@given(
    shape=st.one_of(st.sampled_from(["line", "circle", "square", "rhombus", "heart", "polyline", "HEART"]), junk),
    centre=centre_value,
    size=scalar,
    options=st.fixed_dictionaries({}, optional=DRAW_KEYWORDS),
)
def test_fuzz_arm_draw_raises_only_robokin_errors(
    arm: robokin.Arm, state_dir: Path, shape: Any, centre: Any, size: Any, options: dict[str, Any]
) -> None:
    q0 = arm.commanded
    text = f"arm.draw({shape!r}, {centre!r}, {size!r}, **{options!r})"
    result, err = _api_call("Arm.draw", arm, state_dir, lambda: arm.draw(shape, centre, size, **options), text)
    if err is None:  # drawn: the tool ends where the plan from the same start ends
        plan = plan_drawing(OMX, q0, shape, centre, size, **options)
        assert np.linalg.norm(OMX.fk(arm.commanded)[:3, 3] - plan.stroke.points[-1]) < 1e-6, text
        assert result.stroke.completed and result.tracking is not None, text
        # the servo model: the tool hangs a few mm off the path, as the sag predicts
        t = result.tracking
        assert t.path_rms < 15e-3 and t.path_max < 25e-3 and t.sag_rms is not None, (text, t)


@_settings(60)
@given(
    raw=st.one_of(mutated_teach_file(), st.sampled_from([GOOD.encode(), GOOD_RAD.encode(), HERE.encode()])),
    as_path=st.booleans(),
    options=st.fixed_dictionaries(
        {}, optional={"stop": st.one_of(st.booleans(), junk), "rate": st.one_of(special, junk, st.just(100.0))}
    ),
)
def test_fuzz_arm_replay_raises_only_robokin_errors(
    arm: robokin.Arm, state_dir: Path, tmp_path: Path, raw: bytes, as_path: bool, options: dict[str, Any]
) -> None:
    path = tmp_path / "api.yaml"
    path.write_bytes(raw)
    target = path if as_path else str(path)
    text = f"arm.replay({raw[:60]!r}..., **{options!r})"
    result, err = _api_call("Arm.replay", arm, state_dir, lambda: arm.replay(target, **options), text)
    if err is None:  # replayed: through every waypoint (each is a sample), ending at the last
        waypoints = [w.q for w in read_teach_file(path, OMX).waypoints]
        samples = np.vstack([r.plan.trajectory.q for r in result]) if result else arm.commanded[None]
        assert np.max(np.abs(arm.commanded - waypoints[-1])) < 2e-3 and all(r.completed for r in result), text
        for q in waypoints:
            assert np.min(np.max(np.abs(samples - q), axis=1)) < 2e-5, (text, q)


def test_arm_replay_and_draw_refuse_odd_paths_and_values(arm: robokin.Arm, state_dir: Path, tmp_path: Path) -> None:
    cases: list[tuple[str, Callable[[], Any]]] = [
        ("replay('')", lambda: arm.replay("")),
        ("replay(folder)", lambda: arm.replay(tmp_path)),
        ("replay('\\x00')", lambda: arm.replay("\x00")),  # was ValueError: embedded null byte
        ("replay('a' * 5000)", lambda: arm.replay("a" * 5000)),
        ("replay('/dev/zero')", lambda: arm.replay("/dev/zero")),  # was: read until memory ran out
        ("draw(speed='fast')", lambda: arm.draw("line", [0.2, 0, 0.05], 0.01, speed="fast")),  # was TypeError
        ("draw(speed=None)", lambda: arm.draw("line", [0.2, 0, 0.05], 0.01, speed=None)),  # was TypeError
        ("draw(speed=10**400)", lambda: arm.draw("line", [0.2, 0, 0.05], 0.01, speed=10**400)),  # OverflowError
        ("draw(acceleration='x')", lambda: arm.draw("line", [0.2, 0, 0.05], 0.01, acceleration="x")),
        # was drawn, cutting the circle by 14 mm (1 Hz) or not at all (two samples, both at its start)
        ("draw(rate=1)", lambda: arm.draw("circle", [0.2, 0, 0.05], 0.03, rate=1.0)),
        ("draw(rate=5e-324)", lambda: arm.draw("circle", [0.2, 0, 0.05], 0.03, rate=5e-324)),
    ]  # fmt: skip
    for text, call in cases:
        _, err = _api_call("Arm.replay" if text.startswith("replay") else "Arm.draw", arm, state_dir, call, text)
        assert isinstance(err, robokin.InputError), (text, err)
    taught = tmp_path / "taught.yaml"
    taught.write_text(GOOD_RAD)
    for rate in (5e-324, 1.0):  # was a straight move to the last waypoint, past none of the others

        def replay(rate: float = rate) -> Any:
            return arm.replay(taught, rate=rate)

        result, err = _api_call("Arm.replay", arm, state_dir, replay, f"replay(rate={rate})")
        assert err is None, err
        samples = np.vstack([r.plan.trajectory.q for r in result])
        for w in read_teach_file(taught, OMX).waypoints:
            assert np.min(np.max(np.abs(samples - w.q), axis=1)) < 1e-9, (rate, w.q)
    for points in ([[0, 0], [1e308, 1e308], [-1e308, -1e308]], [[0, 0], [5e-324, 0]]):  # overflowed, underflowed

        def draw(points: list[list[float]] = points) -> Any:
            return arm.draw("polyline", [0.2, 0, 0.05], 0.01, points=points)

        result, err = _api_call("Arm.draw", arm, state_dir, draw, f"draw(points={points})")
        assert err is None and result.stroke.completed, err
        assert np.max(np.ptp(result.drawing.stroke.points, axis=0)) == pytest.approx(0.01)


#: once open bugs of src/robokin/api.py: a TypeError instead of one sentence
API_REFUSALS = [
    ("Arm.replay", lambda arm: arm.replay(None)),
    ("Arm.replay", lambda arm: arm.replay(123)),
    ("Arm.replay", lambda arm: arm.replay(b"path")),
    ("Arm.replay", lambda arm: arm.replay([1])),
    ("Arm.replay", lambda arm: arm.replay("taught.txt", bogus=1)),
    ("Arm.draw", lambda arm: arm.draw("line", [0.2, 0, 0.05], 0.01, bogus=1)),
    ("Arm.draw", lambda arm: arm.draw("line", [0.2, 0, 0.05], 0.01, start=[0, 0, 0, 0])),
    ("robokin.connect", lambda arm: robokin.connect("sim", bogus=1)),
]


def test_wrong_arguments_to_the_api_are_refused_in_one_sentence_and_nothing_moves(
    arm: robokin.Arm, state_dir: Path
) -> None:
    for entry, call in API_REFUSALS:
        before = _snapshot(state_dir)
        escaped = None
        try:
            call(arm)
        except robokin.InputError as e:
            assert "\n" not in str(e) and ("option" in str(e) or "path" in str(e)), e
        except Exception as e:  # what this test looks for
            escaped = f"{type(e).__name__}: {e}"
        moved = _snapshot(state_dir) != before
        _reliability.fuzzed(entry, tracebacks=int(escaped is not None), unexpected_motions=int(moved))
        assert escaped is None, (entry, escaped)
        assert not moved, entry


# ---------------------------------------------------------------------- sim serve
RATES = ["100", "1", "1000", "1001", "0.5", "0", "-1", "nan", "inf", "1e308", "x", "", "-0.0", "50"]


@st.composite
def serve_argv(draw: st.DrawFn) -> list[str]:
    argv = [*draw(st.sampled_from(GLOBALS)), "sim", draw(st.sampled_from(["serve"] * 9 + ["Serve"]))]
    parts = st.one_of(
        st.sampled_from([("--ros1",), ("--ros2",), ("--ros2",)]),
        st.tuples(st.just("--rate"), st.one_of(st.sampled_from(RATES), number)),
        st.tuples(token),
    )
    for part in draw(st.lists(parts, max_size=4)):
        argv += list(part)
    return argv


def _fds() -> int:
    return len(os.listdir("/proc/self/fd"))


#: the ROS client libraries these tests hide, so that `sim serve` meets a machine without ROS
#: wherever they run (tests/ros serves for real)
ROS_MODULES = ("rclpy", "rospy")


@contextlib.contextmanager
def _without_ros() -> Iterator[None]:
    """In this process, ``import rclpy`` / ``import rospy`` fail as if not installed."""
    saved = {m: sys.modules.get(m) for m in ROS_MODULES}
    sys.modules.update(dict.fromkeys(ROS_MODULES))  # None: Python's own "not importable" marker
    try:
        yield
    finally:
        for m, mod in saved.items():
            if mod is None:
                sys.modules.pop(m, None)
            else:
                sys.modules[m] = mod


def _ros_hidden_path(root: Path) -> str:
    """A directory to put first on a child process's PYTHONPATH in which importing the ROS client
    libraries fails as if they were not installed."""
    for m in ROS_MODULES:
        (root / f"{m}.py").write_text(f"raise ModuleNotFoundError('No module named {m}', name={m!r})\n")
    return str(root)


@_settings(80)
@given(argv=serve_argv())
def test_fuzz_sim_serve_without_ros_says_what_to_install_and_leaves_nothing_running(
    state_dir: Path, argv: list[str]
) -> None:
    threads, fds = set(threading.enumerate()), _fds()
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    with _without_ros():
        run = check("sim serve", argv, state_dir)
    assert run.code != 0 or "-h" in argv or "--help" in argv, (argv, run.out)
    ns = _parses(argv)
    if ns is not None and ns.ros is not None and run.code == 7:  # every check passed: ROS itself is missing
        install = "robokin[ros2]" if ns.ros == 2 else "apt-get install python3-rospy"
        assert install in run.err, run.err
    assert set(threading.enumerate()) <= threads and _fds() <= fds, (argv, "left something running or open")
    assert {sig: signal.getsignal(sig) for sig in handlers} == handlers


def test_a_refused_sim_serve_writes_no_state_file(state_dir: Path) -> None:
    """Once a bug (src/robokin/servers/simulator.py): a `sim serve` that could not start (ROS missing)
    saved its never-started arm, leaving a new state file behind."""
    with _without_ros():
        run = invoke(["sim", "serve", "--ros2"])
    written = sorted(p.name for p in state_dir.glob("sim-*.json"))
    _reliability.fuzzed("sim serve", tracebacks=int(not ERROR_LINE.match(run.err)))
    assert run.code == 7 and ERROR_LINE.match(run.err), run
    assert not written, written


# ---------------------------------------------------------------------- real processes
SUBPROCESS_CASES = [
    (["sim", "serve", "--ros1"], "", 7),
    (["sim", "serve", "--ros2", "--rate", "50"], "", 7),
    (["sim", "serve", "--ros2", "--rate", "nan"], "", 2),
    (["draw", "heart", "--center", "0.2", "0", "0.05", "--size", "1e308"], "", 3),
    (["draw", "line", "--center", "1e308", "0", "0.05", "--size", "0.01"], "", 3),
    (["replay", "@latin1"], "", 2),
    (["teach", "-o", "@dir", "--deg"], "0 -60 60 0\n\nq\n", 2),
    (["demo", "pick-place", "--from", "0.2", "0.1", "--to", "nan", "0"], "", 2),
]


def test_fuzz_sample_through_real_processes(tmp_path: Path, files: dict[str, str]) -> None:
    """Real processes print warnings and tracebacks where in-process runs may hide them, and must
    end: each runs in a session of its own, which must be empty once it exits."""
    procs = []
    hidden = tmp_path / "no-ros"
    hidden.mkdir()
    path = os.pathsep.join(p for p in (_ros_hidden_path(hidden), os.environ.get("PYTHONPATH", "")) if p)
    for i, (argv, stdin, _) in enumerate(SUBPROCESS_CASES):
        d = tmp_path / f"state{i}"
        d.mkdir()
        _place(d)
        env = dict(os.environ, COLUMNS="120", ROBOKIN_STATE_DIR=str(d), PYTHONPATH=path)
        env.pop("ROBOKIN_DEBUG", None)
        p = subprocess.Popen([sys.executable, "-m", "robokin", *_fill(argv, files)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                             start_new_session=True)  # fmt: skip
        procs.append((argv, stdin, d, _snapshot(d), p))
    for (argv, stdin, d, before, p), (_, _, code) in zip(procs, SUBPROCESS_CASES, strict=True):
        try:
            out, err = p.communicate(stdin, timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            pytest.fail(f"robokin {argv} still ran after 60 s")
        run = Run(p.returncode, out, err, [])
        bad = problems(run)
        moved = p.returncode != 0 and _snapshot(d) != before
        entry = {"sim": "sim serve", "demo": "demo pick-place"}.get(argv[0], argv[0])
        _reliability.fuzzed(entry, tracebacks=int(bool(bad)), unexpected_motions=int(moved), corrupt_states=_corrupt(d))
        assert not bad and not moved, (argv, p.returncode, err)
        assert p.returncode == code, (argv, p.returncode, err)
        with pytest.raises(ProcessLookupError):  # nothing it started is left running in its session
            os.killpg(p.pid, 0)

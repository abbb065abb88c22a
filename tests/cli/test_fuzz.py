"""Fuzz every ``robokin`` command with random and adversarial argument lists.

Each case runs :func:`robokin.cli.main.main` in-process (thousands of cases) with the simulator's
state in a temporary ``ROBOKIN_STATE_DIR``; a sample runs through real processes. Every case must
end in a correct answer or one ``robokin...: error: ...`` line with a documented exit code, never
a traceback or an internal error, and a refused command must leave the state file byte for byte.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robokin
from robokin.backends.state import SimState, load_state, save_state
from robokin.cli.main import main
from tests import _reliability

pytestmark = pytest.mark.slow

DOCUMENTED = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 130}
ERROR_LINE = re.compile(r"\Arobokin( [a-z]+)*: error: [^\n]+\n\Z")
#: commands that never move the arm, whatever they print
STILL = {"fk", "ik", "explain", "models", "state", "plot", "workspace", "sim mjcf", "view", "ros kinematics"}
START = (0.1, -0.9, 0.8, 0.2)

NUMBERS = [
    "0", "-0", "-0.0", "0.2", "-0.9", "1", "1.5", "90", "-90", "180", "360", "720", "1e3", "6.3", "-6.3",
    "1e308", "-1e308", "1e309", "1e-320", "5e-324", "nan", "-nan", "NaN", "inf", "-inf", "Infinity",
    "1_000", "0x10", "1e", ".", "-", "+1", " 1", "1 ", "١٢", "½", "π", "pi", "x", "", " ", "\t", "é",
    "0" * 400, "9" * 400, "\x00", "--", "-e", "'1'", "1,5", "True", "None", "[1]",
]  # fmt: skip
FLAGS = ["--deg", "--mm", "--json", "--all", "--line", "--near", "--duration", "--profile", "trapezoid",
         "--ros1", "--ros2", "--timeout", "--inverse-service", "--forward-service", "--latex",
         "quintic", "--backend", "sim", "nope", "--q", "--latex", "-o", "--pitch", "--samples", "--dpi",
         "--help", "-h", "--bogus", "-x", "--robot", "ur5e"]  # fmt: skip
GLOBALS = [[], [], [], ["--robot", "ur5e"], ["--robot", "nosuch"], ["--base", "0", "0", "0"],
           ["--base", "nan", "0", "0"], ["--base", "0", "0"], ["--tool", "x"], ["--robot", ""]]  # fmt: skip
#: --duration values the fuzz may draw (bounded above: a valid 10-minute move would be simulated)
DURATIONS = ["0.5", "2", "3", "0", "-1", "nan", "inf", "x", "", "0.05", "1e-3", "1e9", "1e-300", "5e-324"]

COMMANDS: dict[str, tuple[list[str], int]] = {  # argv prefix, hypothesis examples
    "fk": (["fk"], 300),
    "ik": (["ik"], 300),
    "explain --q": (["explain", "--q"], 40),
    "explain": (["explain"], 25),
    "ros kinematics": (["ros", "kinematics"], 60),
    "models": (["models"], 30),
    "move": (["move"], 250),
    "joints": (["joints"], 250),
    "home": (["home"], 100),
    "state": (["state"], 60),
    "gripper": (["gripper"], 150),
    "sim reset": (["sim", "reset"], 50),
    "sim mjcf": (["sim", "mjcf"], 15),
    "plot": (["plot"], 25),
    "workspace": (["workspace"], 20),
}


@contextlib.contextmanager
def _captured() -> Iterator[tuple[io.StringIO, io.StringIO]]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        yield out, err


def invoke(argv: list[str]) -> tuple[int, str, str]:
    """``robokin ARGV`` in this process: (exit code, stdout, stderr)."""
    with _captured() as (out, err):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse: --help (0) and usage errors (2)
            code = e.code if isinstance(e.code, int) else 1
    return code, out.getvalue(), err.getvalue()


def problems(code: int, out: str, err: str) -> list[str]:
    """What is wrong with one run's outcome (empty: it is fine)."""
    bad = []
    if code not in DOCUMENTED:
        bad.append(f"undocumented exit code {code}")
    if "Traceback" in err or "Traceback" in out or "internal error" in err:
        bad.append(f"traceback or internal error: {err[-300:]!r}")
    elif code != 0 and not ERROR_LINE.match(err):
        bad.append(f"not one error line: {err!r}")
    return bad


@pytest.fixture(scope="module")
def state_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    d = tmp_path_factory.mktemp("fuzz-state")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOKIN_STATE_DIR", str(d))
        mp.delenv("ROBOKIN_DEBUG", raising=False)
        mp.setenv("COLUMNS", "120")
        yield d


def _place(d: Path) -> None:
    d.mkdir(parents=True, exist_ok=True)
    for name in ("omx", "ur5e"):
        r = robokin.load(name)
        q = START if name == "omx" else (0.0,) * 6
        save_state(d / f"sim-{name}.json", SimState(name, r.joint_names, q, 0.0 if name == "omx" else None))


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.glob("sim-*.json"))}


def check(entry: str, argv: list[str], d: Path) -> tuple[int, str, str]:
    """Run one fuzz case and record it; fail on any problem."""
    _place(d)
    before = _snapshot(d)
    code, out, err = invoke(argv)
    after = _snapshot(d)
    bad = problems(code, out, err)
    moved = (code != 0 or entry in STILL) and after != before
    corrupt = 0
    for name in after:
        try:
            load_state(d / name)
        except robokin.BackendError:
            corrupt += 1
    _reliability.fuzzed(entry, tracebacks=int(bool(bad)), unexpected_motions=int(moved), corrupt_states=corrupt)
    assert not bad, (argv, code, bad)
    assert not moved, (argv, code, "the state changed after a refused command", err)
    assert not corrupt, (argv, "corrupt state file")
    if code != 0:
        assert "robokin" in err
    return code, out, err


token = st.one_of(
    st.sampled_from(NUMBERS),
    st.sampled_from(FLAGS),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-7, max_value=7).map(lambda v: f"{v:.3f}"),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.text(max_size=6),
)


def _safe(entry: str, args: list[str], d: Path) -> list[str]:
    """Keep the fuzz within what finishes quickly: bounded --duration, pictures in ``d``, few
    workspace samples; no --realtime (it paces physics at wall-clock speed)."""
    out: list[str] = []
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--duration":
            out += [a, DURATIONS[len(out) % len(DURATIONS)]]
            i += 2
            continue
        if a in ("-o", "--samples") and entry not in ("plot", "workspace"):
            i += 1
            continue
        out.append(a)
        i += 1
    if entry in ("plot", "workspace"):
        out = [a for a in out if a not in ("-o", "--samples", "--help", "-h")]
        out += ["-o", str(d / "pic.png")] if len(out) % 3 else ["-o", str(d / "pic.nosuchsuffix")]
        if entry == "workspace":
            out += ["--samples", ["1000", "999", "x", "1e12", "1000.5"][len(out) % 5]]
    return out


def _fuzz(entry: str) -> Callable[..., None]:
    prefix, examples = COMMANDS[entry]

    @settings(
        max_examples=examples,
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )
    @given(glob=st.sampled_from(GLOBALS), args=st.lists(token, max_size=8))
    def test(state_dir: Path, glob: list[str], args: list[str]) -> None:
        check(entry, [*glob, *prefix, *_safe(entry, args, state_dir)], state_dir)

    test.__name__ = f"test_fuzz_{entry.replace(' ', '_').replace('--', '')}_never_tracebacks_or_moves_on_refusal"
    return test


for _entry in COMMANDS:
    _t = _fuzz(_entry)
    globals()[_t.__name__] = _t
del _t, _entry


# ---------------------------------------------------------------------- correct answers
@settings(max_examples=150, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(q=st.lists(st.floats(min_value=-20, max_value=20), min_size=4, max_size=4), deg=st.booleans())
def test_fuzz_fk_answers_match_the_library(state_dir: Path, q: list[float], deg: bool) -> None:
    argv = ["fk", *(repr(v) for v in q), "--json", *(["--deg"] if deg else [])]
    code, out, _ = check("fk (answers)", argv, state_dir)
    assert code == 0
    qr = [math.radians(v) for v in q] if deg else q
    np.testing.assert_allclose(json.loads(out)["T"], robokin.load("omx").fk(qr), atol=1e-12)


@settings(max_examples=150, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(
    xyz=st.lists(st.floats(min_value=-400, max_value=400), min_size=3, max_size=3),
    pitch=st.floats(min_value=-400, max_value=400),
)
def test_fuzz_ik_answers_reach_the_target_or_say_why(state_dir: Path, xyz: list[float], pitch: float) -> None:
    code, out, err = check("ik (answers)", ["ik", *(repr(v) for v in xyz), repr(pitch), "--mm", "--deg", "--json"],
                           state_dir)  # fmt: skip
    assert code in (0, 3, 4, 9), err
    data = json.loads(out)
    if code == 0:
        T = robokin.load("omx").fk(data["best"])
        np.testing.assert_allclose(T[:3, 3], np.array(xyz) / 1000.0, atol=1e-9)
    else:
        assert data["best"] is None and data["reason"]


def test_fuzz_flags_twice_and_help_everywhere(state_dir: Path) -> None:
    cases = [[*prefix, flag, flag] for prefix, _ in COMMANDS.values() for flag in ("--json", "--deg", "--mm")]
    cases += [[*prefix, "--help"] for prefix, _ in COMMANDS.values()] + [["--help"], [], ["nosuchcommand"]]
    cases += [["view", "--port", "x"], ["view", "--port", "70000"], ["view", "--host", "0.0.0.0"],
              ["view", "--port", "nan"], ["view", "--host", "example.com"], ["scan", "--help"],
              ["shell", "--backend", "nope"]]  # fmt: skip
    for argv in cases:
        code, _, _ = check("flags twice, --help, view/scan/shell options", argv, state_dir)
        if "--help" in argv and argv[0] != "scan" and "--q" not in argv:
            assert code == 0, argv


def test_a_huge_pitch_is_reduced_exactly_or_refused_never_a_wrong_answer(state_dir: Path) -> None:
    """Once a bug: a finite pitch beyond ~1e15 rad lost all precision in ``pitch - q2 - q3`` and
    `move` went somewhere else, exit 0. Now the pitch is reduced exactly first."""
    for pitch in ("1e16", "-1e300", "1e308", str(2**60)):
        code, out, err = check("ik (answers)", ["ik", "0.1", "0", "0.1", pitch, "--json"], state_dir)
        assert code in (0, 3, 4, 9), (pitch, err)
        best = json.loads(out)["best"]
        if code == 0:
            np.testing.assert_allclose(robokin.load("omx").fk(best)[:3, 3], [0.1, 0, 0.1], atol=1e-9)


def test_huge_or_tiny_durations_are_refused_as_bad_input(state_dir: Path) -> None:
    """Once a bug: ``--duration 1e9`` ran out of memory and ``1e-300`` divided by zero (exit 1)."""
    for value in ("1e9", "1e-300", "1e308", "5e-324"):
        code, _, err = check("joints", ["joints", "0", "-1", "1", "0.1", "--duration", value], state_dir)
        assert code == 2 and "duration" in err, (value, code, err)


# ---------------------------------------------------------------------- real processes
SUBPROCESS_CASES = [
    ["fk", "0", "nan", "0", "0"], ["fk", "é", "0", "0", "0"], ["ik", "1e308", "0", "0", "0"],
    ["ik", "200", "0", "100", "90", "--mm"], ["move", "0.6", "0", "0.1", "90", "--deg"], ["move", "x", "0", "0", "0"],
    ["joints", "7", "0", "0", "0"], ["joints", "0", "-1", "1", "0", "--duration", "-0"], ["home", "nowhere"],
    ["gripper", "nan", "--mm"], ["--robot", "ur5e", "gripper", "open"], ["state", "--json", "--json"],
    ["sim", "reset", "x"], ["--base", "inf", "0", "0", "fk", "0", "0", "0", "0"],
    ["--robot", "/nonexistent.urdf", "fk"],
    ["workspace", "-o", "/nonexistent/dir/w.png", "--samples", "1000"],
]  # fmt: skip


def test_fuzz_sample_through_real_processes(tmp_path: Path) -> None:
    procs = []
    for i, argv in enumerate(SUBPROCESS_CASES):  # a few at a time: this machine has two cores
        d = tmp_path / str(i)  # each its own simulator: they run at once
        _place(d)
        env = dict(os.environ, COLUMNS="120", ROBOKIN_STATE_DIR=str(d))
        env.pop("ROBOKIN_DEBUG", None)
        p = subprocess.Popen([sys.executable, "-m", "robokin", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=env)  # fmt: skip
        procs.append((argv, d, _snapshot(d), p))
        if len(procs) >= 4:
            procs[-4][3].wait(timeout=120)
    for argv, d, before, p in procs:
        out, err = p.communicate(timeout=120)
        bad = problems(p.returncode, out, err)
        moved = p.returncode != 0 and _snapshot(d) != before
        _reliability.fuzzed("subprocess sample", tracebacks=int(bool(bad)), unexpected_motions=int(moved))
        assert not bad, (argv, p.returncode, bad)
        assert not moved, argv


def test_a_huge_joint_value_is_named_in_a_short_line(state_dir: Path) -> None:
    """Found by fuzzing the tasks: `joints 1e308 ... --deg` printed a 750-character line."""
    for argv in (["joints", "1e308", "0", "0", "0", "--deg"], ["joints", "-1e300", "0", "0", "0"]):
        code, _, err = check("joints", argv, state_dir)
        assert code == 4 and len(err) < 200, (argv, code, err)
    code, out, err = check("fk", ["fk", "1e308", "0", "0", "0"], state_dir)
    assert code == 0 and "1e+308" in out + err and max(map(len, (out + err).splitlines())) < 200, out + err

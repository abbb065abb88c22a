"""``robokin fk`` without NumPy (issue 18): for a built-in robot by name and values within its
limits, :func:`robokin.cli.kinematics.fk_without_numpy` answers from the plain Python of
:mod:`robokin.builtin_fk`; everything else goes to the library's path. Both must print the same:
the same text with the same numbers (within 1e-9), the same JSON, the same one-line refusals and
exit codes. Each case runs in this process through both paths (the fast one switched off for the
reference), and a few in real processes."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

from robokin import _robot_cache, builtin_fk
from robokin.cli import kinematics, output
from robokin.cli.main import build_parser, main, protect_negative_numbers
from robokin.loader import builtin_models, load

ROBOTS = sorted(builtin_models())
#: a printed number (not the digits in a name such as joint1 or ur5e)
NUMBER = re.compile(r"(?<![\w.])[-+]?[0-9]+(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?(?![\w.])")


class Answer:
    """What one ``robokin ...`` printed, its exit code, and which path answered."""

    def __init__(self, code: int, out: str, err: str, fast: bool) -> None:
        self.code, self.out, self.err, self.fast = code, out, err, fast

    def __repr__(self) -> str:
        return f"Answer({self.code}, fast={self.fast}, out={self.out!r}, err={self.err!r})"


@contextlib.contextmanager
def path(monkeypatch: pytest.MonkeyPatch, fast: bool) -> Iterator[list[str]]:
    """Inside: ``robokin fk`` by the fast path where it answers (``fast``) or by the library's path
    alone; the list yielded gets "fast" or "numpy" for each command, by the path that answered."""
    used: list[str] = []
    real_fast, real_numpy = kinematics.fk_without_numpy, kinematics.fk_with_numpy

    def fast_path(args: object) -> int | None:
        code = real_fast(args)  # type: ignore[arg-type]
        if code is not None:
            used.append("fast")
        return code

    def numpy_path(args: object) -> int:
        used.append("numpy")
        return real_numpy(args)  # type: ignore[arg-type]

    with monkeypatch.context() as m:
        m.setattr(kinematics, "fk_without_numpy", fast_path if fast else lambda args: None)
        m.setattr(kinematics, "fk_with_numpy", numpy_path)
        yield used


def answer(monkeypatch: pytest.MonkeyPatch, argv: list[str], fast: bool) -> Answer:
    out, err = io.StringIO(), io.StringIO()
    with path(monkeypatch, fast) as used, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    assert len(used) <= 1, used
    return Answer(code, out.getvalue(), err.getvalue(), used == ["fast"])


def same_print(a: str, b: str) -> None:
    """The same text, and the same numbers within 1e-9 (JSON: the same document, numbers within 1e-9)."""
    if a.startswith("{"):
        same_json(json.loads(a), json.loads(b))
        return
    assert NUMBER.sub("#", a) == NUMBER.sub("#", b), (a, b)
    for x, y in zip(NUMBER.findall(a), NUMBER.findall(b), strict=True):
        assert abs(float(x) - float(y)) <= 1e-9, (x, y, a, b)


def same_json(a: object, b: object) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        assert list(a) == list(b)
        for k in a:
            same_json(a[k], b[k])
    elif isinstance(a, list) and isinstance(b, list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            same_json(x, y)
    elif isinstance(a, float | int) and not isinstance(a, bool) and isinstance(b, float | int):
        assert abs(a - b) <= 1e-9, (a, b)
    else:
        assert a == b and type(a) is type(b), (a, b)


def both(monkeypatch: pytest.MonkeyPatch, argv: list[str]) -> tuple[Answer, Answer]:
    """The fast path's answer and the library's, checked equal: exit code, stderr, and stdout as
    :func:`same_print` says; neither an internal error."""
    argv = protect_negative_numbers(argv)
    fast, ref = answer(monkeypatch, argv, True), answer(monkeypatch, argv, False)
    assert not ref.fast
    assert fast.code == ref.code, (fast, ref)
    assert fast.err == ref.err, (fast, ref)
    same_print(fast.out, ref.out)
    assert "internal error" not in fast.err and "Traceback" not in fast.err
    return fast, ref


def words(q: list[float]) -> list[str]:
    return [repr(float(v)) for v in q]


@pytest.fixture(autouse=True)
def _pipe(monkeypatch: pytest.MonkeyPatch) -> None:
    """stdout as a pipe gives it (no colour asked for by the environment)."""
    monkeypatch.delenv("FORCE_COLOR", raising=False)
    monkeypatch.delenv("TTY_COMPATIBLE", raising=False)


@pytest.mark.parametrize("name", ROBOTS)
def test_random_configurations_within_the_limits_print_the_same_by_both_paths(monkeypatch, name):
    robot = load(name)
    rng = np.random.default_rng(18)
    for i, q in enumerate(robot.random_configurations(120, rng=rng)):
        argv = ["--robot", name, "fk", *words(q.tolist()), *(["--json"] if i % 4 == 0 else [])]
        fast, _ = both(monkeypatch, argv)
        assert fast.fast and fast.code == 0, fast


@pytest.mark.parametrize("name", ROBOTS)
def test_random_configurations_in_degrees_print_the_same_by_both_paths(monkeypatch, name):
    robot = load(name)
    rng = np.random.default_rng(19)
    fast_count = 0
    for i, q in enumerate(robot.random_configurations(80, rng=rng)):
        degrees = [f"{math.degrees(v):.{i % 7}f}" for v in q]
        fast, _ = both(monkeypatch, ["--robot", name, "fk", *degrees, "--deg", *(["--json"] if i % 3 == 0 else [])])
        fast_count += fast.fast
    assert fast_count >= 76, fast_count  # all but a value rounded beyond a limit


@pytest.mark.parametrize("name", ROBOTS)
def test_zeros_the_limits_and_the_named_poses_print_the_same_by_both_paths(monkeypatch, name):
    robot = load(name)
    n = robot.dof
    lower, upper = robot.lower.tolist(), robot.upper.tolist()
    cases = [[0.0] * n, ["0"] * n, ["-0"] * n, lower, upper, [lower[0], *upper[1:]], [upper[0], *lower[1:]]]
    cases += [[v - 0.5e-9 for v in lower], [v + 0.5e-9 for v in upper]]  # within the rounding tolerance
    cases += [p.tolist() for p in robot.poses.values()]
    for q in cases:
        given = [w if isinstance(w, str) else repr(w) for w in q]
        for extra in ([], ["--json"]):
            fast, _ = both(monkeypatch, ["--robot", name, "fk", *given, *extra])
            assert fast.fast, (q, fast)
    # in degrees: zeros and whole degrees near the limits
    inside = [[math.floor(math.degrees(v) * 1000) / 1000 for v in upper], [0] * n]
    for q in inside:
        fast, _ = both(monkeypatch, ["--robot", name, "fk", *(str(v) for v in q), "--deg"])
        assert fast.fast, (q, fast)


def test_the_default_robot_and_options_in_any_order_take_the_fast_path(monkeypatch):
    for argv in (
        ["fk", "0", "0", "0", "0"],
        ["fk", "--deg", "0", "-60", "60", "0"],
        ["fk", "0", "-60", "60", "0", "--json", "--deg"],
        ["--robot", "omx", "fk", "--", "0.1", "-0.2", "0.3", "-0.4"],
        ["--robot=omx", "fk", "+0.1", ".2", "3e-1", "-4E-1"],
        ["fk", " 0.5 ", "0", "0", "0"],
    ):
        fast, _ = both(monkeypatch, argv)
        assert fast.fast and fast.code == 0, (argv, fast)


BAD = [
    ["nan", "0", "0", "0"],
    ["0", "NaN", "0", "0"],
    ["0", "0", "inf", "0"],
    ["0", "0", "0", "-inf"],
    ["1e999", "0", "0", "0"],
    ["zero", "0", "0", "0"],
    ["0", "0x1", "0", "0"],
    ["1_0", "0", "0", "0"],
    ["١", "0", "0", "0"],
    ["", "0", "0", "0"],
    ["0", "0", "0"],
    ["0", "0", "0", "0", "0"],
    ["0"],
    ["0", "0", "0", "x" * 500],
    ["0", "0", "0", "abc", "0"],  # a word that is not a number is named before the count
]


@pytest.mark.parametrize("deg", [False, True])
@pytest.mark.parametrize("q", BAD)
def test_bad_values_are_refused_alike_in_one_line(monkeypatch, q, deg):
    fast, ref = both(monkeypatch, ["fk", *q, *(["--deg"] if deg else [])])
    assert fast.code == 2 and fast.out == ""
    assert fast.err.startswith("robokin: error: ") and fast.err.count("\n") == 1, fast.err
    assert not fast.fast and not ref.fast


@pytest.mark.parametrize("name", ROBOTS)
def test_bad_counts_name_each_robots_joints_alike(monkeypatch, name):
    n = load(name).dof
    for q in (["0"] * (n - 1), ["0"] * (n + 1), ["0"] * (n - 1) + ["nan"]):
        fast, _ = both(monkeypatch, ["--robot", name, "fk", *q])
        assert fast.code == 2 and "robokin: error: " in fast.err


@pytest.mark.parametrize(
    "q",
    [
        ["0", "0", "0", "7"],  # beyond a limit, and degree-like: two notes
        ["0", "2", "0", "0"],  # beyond a limit
        ["0", "0", "0", "400"],
        ["1e308", "0", "0", "0"],  # huge: the q line is wrapped by rich
        ["1e300", "1e300", "1e300", "1e300"],  # a sum of huge angles overflows
        ["3.1415927", "0", "0", "0"],  # just beyond pi, beyond the rounding tolerance
        ["0", "1.500000002", "0", "0"],
    ],
)
def test_values_beyond_the_limits_are_noted_by_the_librarys_path(monkeypatch, q):
    for extra in ([], ["--json"], ["--deg"]):
        fast, _ = both(monkeypatch, ["fk", *q, *extra])
        assert fast.code == 0
        assert not fast.fast or "--deg" in extra, fast  # in degrees, 7° and 2° are within the limits


def test_every_global_option_takes_the_librarys_path(monkeypatch, tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text("", encoding="utf-8")
    options = [
        ["--base", "0", "0", "0"],
        ["--tool", "end_effector_link"],
        ["--payload", "0.1"],
        ["--no-table"],
        ["--clearance", "5"],
        ["--scene", str(scene)],
    ]
    for opt in options:
        argv = [*opt, "fk", "0", "0.1", "0.2", "0.3"]
        args = build_parser(argv).parse_args(argv)
        assert kinematics.fk_without_numpy(args) is None, opt
        fast, ref = both(monkeypatch, argv)
        assert not fast.fast and fast.code == ref.code, (opt, fast)
    fast, _ = both(monkeypatch, ["--base", "0", "0", "q", "fk", "0", "0", "0", "0"])
    assert fast.code == 2 and "base z must be a number" in fast.err


def test_a_robot_file_or_an_unknown_name_takes_the_librarys_path(monkeypatch, tmp_path):
    copy = tmp_path / "omx.toml"
    copy.write_text(builtin_models()["omx"].read_text(encoding="utf-8"), encoding="utf-8")
    fast, _ = both(monkeypatch, ["--robot", str(copy), "fk", "0", "0", "0", "0"])
    assert not fast.fast and fast.code == 0
    for name in ("nope", "OMX", "omx.toml", "", "../robots/omx"):
        fast, ref = both(monkeypatch, ["--robot", name, "fk", "0", "0", "0", "0"])
        assert not fast.fast and fast.code == ref.code != 0, (name, fast)
        assert builtin_fk.built_in(name) is None


def test_an_edited_built_in_file_takes_the_librarys_path(monkeypatch):
    (size, crc, adler), data = _robot_cache.FILES["omx.toml"]
    assert builtin_fk.built_in("omx") is not None
    monkeypatch.setitem(_robot_cache.FILES, "omx.toml", ((size, crc ^ 1, adler), data))
    assert builtin_fk.built_in("omx") is None
    fast, _ = both(monkeypatch, ["fk", "0", "0", "0", "0"])
    assert not fast.fast and fast.code == 0
    monkeypatch.setattr(builtin_fk, "ROBOTS_DIR", os.path.join(builtin_fk.ROBOTS_DIR, "nowhere"))
    monkeypatch.setitem(_robot_cache.FILES, "omx.toml", ((size, crc, adler), data))
    assert builtin_fk.built_in("omx") is None  # the file cannot be read


def test_on_a_terminal_rich_draws_the_fast_paths_page_as_it_draws_the_librarys(monkeypatch):
    monkeypatch.setattr(output, "_rich_writes_plain_text", lambda: False)  # what a terminal gets
    for argv in (["fk", "0", "0", "0", "0"], ["--robot", "ur5e", "fk", "0", "-1.57", "0", "-1.57", "0", "0"]):
        fast, ref = answer(monkeypatch, argv, True), answer(monkeypatch, argv, False)
        assert fast.fast and not ref.fast
        assert fast.code == ref.code == 0
        same_print(fast.out, ref.out)
        assert "T_world_" in fast.out


def numpy_path_script(argv: list[str]) -> str:
    return (
        "from robokin.cli import kinematics\n"
        "kinematics.fk_without_numpy = lambda args: None\n"
        f"from robokin.cli.main import main\nraise SystemExit(main({argv!r}))\n"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["fk", "0", "-1", "1", "0"],
        ["fk", "0", "-60", "60", "0", "--deg", "--json"],
        ["--robot", "ur5e", "fk", "0", "-1.57", "0", "-1.57", "0", "0"],
        ["fk", "0", "nan", "0", "0"],
        ["fk", "0", "0", "0"],
        ["fk", "zero", "0", "0", "0", "--json"],
    ],
)
def test_in_a_real_process_both_paths_print_the_same_and_no_traceback(argv):
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "TTY_COMPATIBLE", "ROBOKIN_DEBUG")}
    fast = subprocess.run(
        [sys.executable, "-m", "robokin", *argv], capture_output=True, text=True, env=env, timeout=120
    )
    ref = subprocess.run(
        [sys.executable, "-c", numpy_path_script(argv)], capture_output=True, text=True, env=env, timeout=120
    )
    assert fast.returncode == ref.returncode and fast.returncode in (0, 2), (fast, ref)
    assert fast.stderr == ref.stderr and "Traceback" not in fast.stderr
    same_print(fast.stdout, ref.stdout)

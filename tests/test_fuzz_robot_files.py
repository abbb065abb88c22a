"""Mutated and malformed robot files (robokin TOML and URDF): each one loads into a valid robot or
is refused with a one-line RobotFileError that names the file and, for a problem in it, where (a
line, a field or an element) and what would be valid."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robokin
from robokin.loader import builtin_models
from tests import _reliability

pytestmark = pytest.mark.slow

OMX_TOML = builtin_models()["omx"].read_text()
OMX_URDF = (Path(__file__).parent / "data" / "omx_x.urdf").read_text()
SETTINGS = settings(derandomize=True, deadline=None, database=None, suppress_health_check=list(HealthCheck))
VALUES = ["nan", "inf", "-inf", "1e400", "'x'", '"pi/0"', "[]", "{}", "true", "-0.0", "0", "1e-400", '"é"', ""]
URDF_VALUES = ["nan", "inf", "x", "", "1 2", "0 0 0", "1e400 0 0", "-0", "0 0 0 0", "&amp;", "1e-400"]


def load_checked(entry: str, path: Path, text: str | bytes) -> robokin.Robot | None:
    """Load ``text`` as ``path``: a robot whose FK is finite, or a good error. Records the input."""
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
    robokin.loader.clear_cache()
    try:
        robot = robokin.load(path)
    except robokin.RobotFileError as e:
        msg = str(e)
        ok = msg.startswith(str(path)) and "\n" not in msg and len(msg) < 600
        _reliability.fuzzed(entry, tracebacks=int(not ok))
        assert ok, msg
        return None
    except Exception as e:
        _reliability.fuzzed(entry, tracebacks=1)
        raise AssertionError(f"{type(e).__name__}: {e}") from e
    _reliability.fuzzed(entry)
    assert np.all(np.isfinite(robot.fk(np.clip(np.zeros(robot.dof), robot.lower, robot.upper))))
    assert np.all(robot.lower < robot.upper)
    return robot


def mutate_lines(text: str, ops: list[tuple[int, int, int]], values: list[str], urdf: bool) -> str:
    lines = text.splitlines()
    for op, i, j in ops:
        if not lines:
            break
        i %= len(lines)
        if op == 0:
            del lines[i]
        elif op == 1:
            lines.insert(i, lines[j % len(lines)])  # duplicate a line somewhere
        elif op == 2:  # replace a number (or an attribute's value) with a bad one
            pattern = r'"[^"]*"' if urdf else r"-?\d+(\.\d+)?(e-?\d+)?|\"[^\"]*\""
            new = values[j % len(values)]
            lines[i] = re.sub(pattern, f'"{new}"' if urdf else new, lines[i], count=1)
        elif op == 3:
            lines[i] = lines[i][: j % (len(lines[i]) + 1)]  # cut a line short
        elif op == 4:
            lines[i], lines[j % len(lines)] = lines[j % len(lines)], lines[i]
        elif op == 5:
            lines.insert(i, ["[[joint]]", "[robot]", "name = 'a'", "lower = 2", "<joint name='x'>", "<link/>",
                             "\x00", "é", "]]]", "axis = [0, 0, 0]"][j % 10])  # fmt: skip
    return "\n".join(lines) + "\n"


ops = st.lists(st.tuples(st.integers(0, 5), st.integers(0, 10_000), st.integers(0, 10_000)), min_size=1, max_size=4)


@settings(SETTINGS, max_examples=400)
@given(ops=ops)
def test_fuzz_mutated_toml_robot_files(
    tmp_path_factory: pytest.TempPathFactory, ops: list[tuple[int, int, int]]
) -> None:
    path = tmp_path_factory.mktemp("toml") / "arm.toml"
    load_checked("robot file (TOML, mutated)", path, mutate_lines(OMX_TOML, ops, VALUES, urdf=False))


@settings(SETTINGS, max_examples=300)
@given(ops=ops)
def test_fuzz_mutated_urdf_files(tmp_path_factory: pytest.TempPathFactory, ops: list[tuple[int, int, int]]) -> None:
    path = tmp_path_factory.mktemp("urdf") / "arm.urdf"
    load_checked("robot file (URDF, mutated)", path, mutate_lines(OMX_URDF, ops, URDF_VALUES, urdf=True))


@settings(SETTINGS, max_examples=150)
@given(data=st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode)), urdf=st.booleans())
def test_fuzz_random_bytes_as_robot_files(tmp_path_factory: pytest.TempPathFactory, data: bytes, urdf: bool) -> None:
    path = tmp_path_factory.mktemp("bytes") / ("arm.urdf" if urdf else "arm.toml")
    load_checked("robot file (random bytes)", path, data)


def _urdf(joints: str, links: str = "ab") -> str:
    return "<robot name='r'>" + "".join(f"<link name='{n}'/>" for n in links) + joints + "</robot>"


def _j(name: str, parent: str, child: str, extra: str = "<axis xyz='0 0 1'/>", kind: str = "continuous") -> str:
    return f"<joint name='{name}' type='{kind}'><parent link='{parent}'/><child link='{child}'/>{extra}</joint>"


@pytest.mark.parametrize(
    ("text", "suffix", "words"),
    [
        # every message names the file (checked by load_checked), where, and what would be valid
        ("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\naxis = [0, 0, 1]\nlower = 1\nupper = 1\nvelocity = 1\n",
         "toml", "joint 'a': lower limit (1.0) must be below the upper limit (1.0)"),
        ("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\naxis = [0, 0, 0]\nlower = 0\nupper = 1\nvelocity = 1\n",
         "toml", "joint 'a'.axis: must be a unit vector"),
        ("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\naxis = [0, 0, 1]\nlower = 0\nupper = inf\nvelocity = 1\n",
         "toml", "joint 'a'.upper: expected a finite number"),
        ("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\naxis = [0, 0, 1]\nlower = 0\nupper = 1e400\nvelocity = 1\n",
         "toml", "expected a finite number"),
        ("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\naxis = [0, 0, 1]\nlower = 0\n", "toml", "missing 'upper'"),
        ("joint = 3\n[robot]\nname = 'x'\n", "toml", "at least one [[joint]]"),
        ("[robot]\nname = 'x'\n[[joint]]\nname = 'a'\n[[joint]]\nname = 'a'\n", "toml", "missing 'lower'"),
        ("[robot]\nname = 'x'\nname = 'y'\n", "toml", "line 3"),  # a duplicated key: TOML names the line
        ("[robot\n", "toml", "line 1"),
        (_urdf(_j("j", "a", "b") + _j("j", "b", "c"), "abc"), "urdf", "joint 'j': is defined twice; joint names must"),
        (_urdf(_j("j", "a", "b") + _j("k", "b", "a")), "urdf", "form a loop"),
        (_urdf(_j("j", "a", "b"), "abb"), "urdf", "link 'b' is defined twice; link names must be unique"),
        (_urdf(_j("j", "a", "a"), "a"), "urdf", "form a loop"),
        (_urdf(_j("j", "a", "b") + _j("k", "a", "c"), "abc"), "urdf", 'say which is the tool, e.g. tool="'),
        (_urdf(_j("j", "a", "b", "<axis xyz='0 0 0'/>")), "urdf", "joint 'j': its axis has zero length"),
        (_urdf(_j("j", "a", "b", "<axis xyz='0 nan 1'/>")), "urdf", "joint 'j' axis: expected 3 finite numbers"),
        (_urdf(_j("j", "a", "b", "<limit lower='1' upper='0'/>", "revolute")), "urdf", "must be below the upper"),
        (_urdf(_j("j", "a", "b", "<limit lower='0' upper='inf'/>", "revolute")), "urdf",
         "limit upper: expected 1 finite"),
        (_urdf(_j("j", "a", "x")), "urdf", "must name links of this file"),
        (_urdf(_j("j", "a", "b", kind="fixed")), "urdf", "no revolute or prismatic joint"),
        ("<robot><link name='a'/></robot" + "\n", "urdf", "line 1"),
    ],
)  # fmt: skip
def test_malformed_files_name_the_file_the_place_and_what_is_valid(
    tmp_path: Path, text: str, suffix: str, words: str
) -> None:
    path = tmp_path / f"arm.{suffix}"
    assert load_checked(f"robot file ({suffix.upper()}, hand-made)", path, text) is None
    with pytest.raises(robokin.RobotFileError) as e:
        robokin.load(path)
    assert words in str(e.value)


def test_two_megabyte_files_are_refused_or_read_with_the_place_of_the_problem(tmp_path: Path) -> None:
    toml = tmp_path / "big.toml"
    assert load_checked("robot file (2 MB)", toml, OMX_TOML + "# " + "x" * 2_000_000 + "\n") is None
    with pytest.raises(robokin.RobotFileError, match="a robot file is at most 1000000"):
        robokin.load(toml)
    urdf = tmp_path / "big.urdf"  # a URDF may be up to 10 MB (meshes inline): read, with the line of the error
    assert (
        load_checked("robot file (2 MB)", urdf, OMX_URDF.replace("</robot>", "<!--" + "x" * 2_000_000 + "</robot>"))
        is None
    )
    with pytest.raises(robokin.RobotFileError, match=r"not well-formed XML .*line \d+"):
        robokin.load(urdf)
    padded = tmp_path / "padded.urdf"
    robot = load_checked(
        "robot file (2 MB)", padded, OMX_URDF.replace("</robot>", "<!--" + "x" * 2_000_000 + "--></robot>")
    )
    assert robot is not None and robot.dof == 4

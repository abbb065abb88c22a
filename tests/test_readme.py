"""Every code block of README.md runs as written.

- ```python blocks run, each in a fresh interpreter from the repository's root, and must exit 0;
- ```sh blocks: each ``robokin ...`` command is parsed by ``robokin.cli.main.build_parser`` (a wrong
  option fails here) and then run, in README order, in one temporary directory with its own
  ``ROBOKIN_STATE_DIR`` (so the simulated arm carries over from command to command as it does for a
  user), and must exit 0. The commands that cannot run on this machine as written are in
  :data:`NOT_RUN`, each with its reason; they are still parsed. Any other program (``pip``,
  ``bash``) must be in :data:`NOT_RUN` too;
- ```text blocks are pictures, not commands. A block without a language fails the test.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from robokin.cli.main import build_parser, parse_command_line, protect_negative_numbers

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
ROBOKIN = Path(sys.executable).with_name("robokin")
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.S | re.M)

#: commands (as shlex.join gives their words) that cannot run here as written, and why
NOT_RUN = {
    "pip install '.[sim]'": "installs into the environment running the tests",
    "bash scripts/check.sh": "this is the whole test run (it runs this test)",
    "python -m pytest -m 'not slow'": "the test run itself",
    "robokin shell": "interactive: reads commands from a terminal until exit",
    "robokin teach -o moves.yaml": "interactive: a person records waypoints (tested in tests/tasks/test_teach.py)",
    "robokin view": "a web server that runs until Ctrl-C (tested in tests/viz/test_viewer.py)",
    "robokin scan": "needs a U2D2 adapter and DYNAMIXEL servos on a serial port",
    "robokin move 0.2 0 0.1 90 --deg --backend dynamixel --port /dev/ttyUSB0": "needs the real arm on /dev/ttyUSB0",
    "robokin home --backend dynamixel": "needs the real arm on a serial port",
    "robokin sim serve --ros2": "needs ROS 2 (tests/ros, run by scripts/test-ros.sh); serves until stopped",
    "robokin move 0.2 0 0.1 90 --deg --backend ros2": "needs ROS 2 and a served arm (tests/ros)",
    "robokin move 0.2 0 0.1 90 --deg --backend ros2 --ros-command topic": "needs ROS 2 and a served arm (tests/ros)",
    "pip install -e '.[bench,fast]'": "installs into the environment running the tests",
    "python benchmarks/run.py --quick --readme README.md": "minutes of timing; it rewrites the README",
}

#: input files the commands read, written to the working directory first
INPUTS = {
    # a triangle of (u, v) points for `robokin draw polyline pts.txt`
    "pts.txt": "0 0\n1 0\n0.5 0.8\n0 0\n",
    # the README's scene file, as shipped
    "examples/desk.toml": (ROOT / "examples" / "desk.toml").read_text(encoding="utf-8"),
}
#: commands the README shows being refused: the exit code and words of their one-line error
REFUSED = {
    "robokin move 0.2 0 -0.05 90 --deg": (9, "finger_left 70.7 mm into the table"),
    "robokin --no-table joints 0 1.5 1.4 1.9": (9, "would go "),  # which parts: where the arm was, the gripper
    "robokin move 0.25 0 0 90 --deg --line": (9, "finger_left would go 20.7 mm into the table"),
    "robokin --scene examples/desk.toml ik 0.1 0.2 0.05 90 --deg --all": (9, "mm into mug"),
    "robokin --payload 1.2 joints 0 0 0 0": (10, "just to hold the arm"),
    "robokin move 0.2 0 0.027 90 --deg": (9, "into the table where its servos' sag settles it"),
}


def fenced(path: Path) -> list[tuple[str, str]]:
    """``(language, code)`` of every fenced block of a Markdown file."""
    return [(m.group(1).strip(), m.group(2)) for m in FENCE.finditer(path.read_text(encoding="utf-8"))]


def blocks(language: str | None = None) -> list[tuple[str, str]]:
    """The README's fenced blocks (only ``language``'s when given)."""
    return [b for b in fenced(README) if language is None or b[0] == language]


def commands(code: str) -> list[list[str]]:
    """The commands of a shell block: each line's words without its comment, split at ``&&``,
    without a trailing ``&``."""
    out: list[list[str]] = []
    for line in code.splitlines():
        words = shlex.split(line, comments=True)
        if words and words[-1] == "&":
            words = words[:-1]
        while words:
            cut = words.index("&&") if "&&" in words else len(words)
            out.append(words[:cut])
            words = words[cut + 1 :]
    return [c for c in out if c]


def key(words: list[str]) -> str:
    return shlex.join(words)


def every_command() -> list[list[str]]:
    return [c for _, code in blocks("sh") for c in commands(code)]


def parse(words: list[str]) -> None:
    """Parse a robokin command line as robokin would (raises on a wrong command or option)."""
    argv = protect_negative_numbers(words[1:])
    try:
        parse_command_line(build_parser(argv), argv)
    except SystemExit as e:  # argparse's exit: 0 after --help or --version
        if e.code != 0:
            raise AssertionError(f"robokin does not parse {key(words)!r}: exit {e.code}") from None
    except Exception as e:  # robokin's usage error
        raise AssertionError(f"robokin does not parse {key(words)!r}: {e}") from None


def environment(tmp_path: Path) -> dict[str, str]:
    state = tmp_path / "state"
    state.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROBOKIN_")}
    env.update(ROBOKIN_STATE_DIR=str(state), MPLBACKEND="Agg")
    return env


# ---------------------------------------------------------------------- the blocks themselves
def test_every_block_has_a_language_this_test_knows():
    found = blocks()
    assert len(found) >= 10
    unknown = [(lang, code.splitlines()[:1]) for lang, code in found if lang not in ("python", "sh", "text")]
    assert not unknown, f"README blocks without a language this test runs (python, sh, text): {unknown}"


def test_every_command_not_run_is_in_the_readme_and_every_other_program_is_robokin():
    listed = {key(c) for c in every_command()}
    stale = sorted((set(NOT_RUN) | set(REFUSED)) - listed)
    assert not stale, f"NOT_RUN or REFUSED names commands the README no longer shows: {stale}"
    others = sorted(k for c in every_command() if c[0] != "robokin" and (k := key(c)) not in NOT_RUN)
    assert not others, f"README commands that are neither robokin nor in NOT_RUN: {others}"


def test_every_robokin_command_parses():
    robokin_commands = [c for c in every_command() if c[0] == "robokin"]
    assert len(robokin_commands) >= 30
    for words in robokin_commands:
        parse(words)


def test_a_wrong_option_fails_to_parse():
    with pytest.raises(AssertionError, match="does not parse"):
        parse(["robokin", "move", "0.2", "0", "0.1", "90", "--degrees"])


# ---------------------------------------------------------------------- running them
@pytest.mark.parametrize("number", range(len(blocks("python"))))
def test_python_block_runs(number, tmp_path):
    code = blocks("python")[number][1]
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=environment(tmp_path), capture_output=True, text=True, timeout=180
    )
    assert r.returncode == 0, f"README python block {number} failed:\n{code}\n{r.stderr[-3000:]}"


def test_shell_blocks_run_in_order(tmp_path):
    env = environment(tmp_path)
    for name, text in INPUTS.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8")
    # `robokin replay moves.yaml`: the teach file of docs/teach-files.md's example
    teach = [code for lang, code in fenced(ROOT / "docs" / "teach-files.md") if lang == "yaml"]
    (tmp_path / "moves.yaml").write_text(teach[0], encoding="utf-8")
    ran = 0
    for words in every_command():
        if words[0] == "robokin":
            parse(words)
        if key(words) in NOT_RUN:
            continue
        r = subprocess.run(
            [str(ROBOKIN), *words[1:]], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180
        )
        code, says = REFUSED.get(key(words), (0, ""))
        assert r.returncode == code, f"{key(words)!r} exited {r.returncode}:\n{r.stdout[-1500:]}\n{r.stderr[-1500:]}"
        assert says in r.stderr, (key(words), r.stderr)
        ran += 1
    assert ran >= 25
    for picture in ("move.gif", "joints.png", "circle.png", "pose.png", "ws.png"):
        assert (tmp_path / picture).stat().st_size > 1000, picture


# ---------------------------------------------------------------------- the speed section
def load_run() -> object:
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "benchmarks" / "run.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_speed_section_holds_a_benchmarks_table_with_every_kernel_and_its_peer():
    run = load_run()
    text = README.read_text(encoding="utf-8")
    a, b = text.index(run.README_START), text.index(run.README_END)  # type: ignore[attr-defined]
    section = text[a:b]
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    for start in ("| 1. single `fk(q)`", "| 2. batched FK", "| 3. `ik(", "| 4. `ik_batch(", "| 5. `robokin fk 0 0 0 0`",
                  "| 6. numeric IK", "| collision check of a planned"):  # fmt: skip
        assert any(r.startswith(start) for r in rows), f"the README's speed table has no row {start!r}"
    assert "robokin benchmarks on the OMX" in section
    assert "target(s) missed." in section or "Every target met." in section


def test_run_py_puts_its_report_between_the_markers_and_nowhere_else(tmp_path: Path):
    run = load_run()
    readme = tmp_path / "README.md"
    start, end = run.README_START, run.README_END  # type: ignore[attr-defined]
    readme.write_text(f"# x\n\nbefore\n{start}\nold table\n{end}\nafter\n", encoding="utf-8")
    run.update_readme(readme, "| new | table |")  # type: ignore[attr-defined]
    assert readme.read_text(encoding="utf-8") == f"# x\n\nbefore\n{start}\n| new | table |\n{end}\nafter\n"
    readme.write_text("no markers\n", encoding="utf-8")
    with pytest.raises(SystemExit, match="has no"):
        run.update_readme(readme, "x")  # type: ignore[attr-defined]

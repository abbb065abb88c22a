"""Start-up (issue 18, row 5): what ``import robokin`` and ``robokin fk`` load, asserted on the
``sys.modules`` of a fresh process (not on time, which a busy machine makes noisy), so that a module
made lazy cannot silently come back; and the pieces that make them lazy give what they replace:
the plain page is rich's own text, the one-command parser is the full parser's command, the lazy
names are the modules' objects.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import pty
import subprocess
import sys
import threading

import numpy as np
import pytest

import robokin
from robokin.cli import kinematics, output
from robokin.cli.main import build_parser

#: what neither ``import robokin`` nor ``robokin fk`` may import: heavy or hardware extras
EXTRAS = ["mujoco", "matplotlib", "numba", "dynamixel_sdk", "serial", "rclpy", "rospy", "sympy", "viser", "scipy"]
#: what ``robokin fk`` does not need, made lazy for its start (issue 18)
LAZY_FOR_FK = [
    "numpy",  # a built-in robot's fk runs on robokin.builtin_fk's plain Python
    "robokin.model",  # and so the library: the robot, its chain, the robot file reader, the checks
    "robokin.loader",
    "robokin.chain",
    "robokin.chain_codegen",
    "robokin.robotfile",
    "robokin.validate",
    "robokin.geometry",
    "rich",  # the page goes to a pipe as plain text
    "tomllib",  # the built-in robot files come parsed (robokin._robot_cache)
    "json",  # --json only
    "threading",
    "importlib.metadata",  # --version only
    "robokin.ik.solve",  # the IK dispatch: fk's pitch comes from the closed form's geometry
    "robokin.ik.numeric",
    "robokin.scene",  # the default scene on first use of Robot.world
    "robokin.collision",
    "robokin.motion",
    "robokin.backends",
    "robokin.servers",
    "robokin.explain",
    "robokin.api",
    "robokin.cli.motion",  # the other commands' modules
    "robokin.cli.session",
    "robokin.cli.sim",
    "robokin.cli.shell",
    "robokin.cli.viz",
    "robokin.cli.tasks",
    "robokin.cli.ros",
    "robokin.cli.hardware",
    "robokin.cli.reports",
]


def fresh(code: str, *, site: bool = True) -> list[str]:
    """The modules a fresh interpreter has after ``code`` (stdout a pipe), by name. ``site=False``:
    without the site module (``-S``), on this interpreter's ``sys.path``: what a user's environment
    loads, without what the ``.pth`` files of the packages installed here import at start-up (this
    one's peers: pinocchio's imports pathlib)."""
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "TTY_COMPATIBLE")}
    path = "" if site else f"sys.path[:] = {sys.path!r}\n"
    script = f"import sys\n{path}{code}\nprint('\\n'.join(sorted(sys.modules)))\n"
    flags = [] if site else ["-S"]
    r = subprocess.run([sys.executable, *flags, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines()


def loaded(modules: list[str], names: list[str]) -> list[str]:
    """The ``names`` (or their submodules) among ``modules``."""
    return [n for n in names if any(m == n or m.startswith(n + ".") for m in modules)]


def test_import_robokin_loads_the_errors_alone_not_numpy():
    modules = fresh("import robokin\nassert not hasattr(robokin, 'viz')")  # nor by asking for another submodule
    assert loaded(modules, ["numpy", "rich", "json", "argparse", *EXTRAS, *LAZY_FOR_FK]) == []
    assert sorted(m for m in modules if m.startswith("robokin")) == ["robokin", "robokin.errors"]


@pytest.mark.parametrize(
    "args",
    [
        ["fk", "0", "0", "0", "0"],
        ["fk", "0", "0", "0", "0", "--json"],
        ["fk", "0", "-60", "60", "0", "--deg"],
        ["--robot", "ur5e", "fk", "0", "-1.57", "0", "-1.57", "0", "0"],
        ["fk", "0", "nan", "0", "0"],  # a refusal too: exit code 2
    ],
)
def test_robokin_fk_loads_no_extra_and_nothing_fk_does_not_use(args):
    lazy = [m for m in LAZY_FOR_FK if m != "json" or "--json" not in args]
    code = 2 if "nan" in args else 0
    modules = fresh(f"from robokin.cli.main import main\nassert main({args!r}) == {code}")
    assert loaded(modules, EXTRAS + lazy) == []
    assert "robokin.cli.kinematics" in modules and "robokin.builtin_fk" in modules  # it did run


@pytest.mark.parametrize(
    "args",
    [
        ["fk", "0", "0", "0", "7"],  # beyond a limit: noted by the library
        ["--base", "0", "0", "0", "fk", "0", "0", "0", "0"],  # a global option
    ],
)
def test_robokin_fk_that_needs_the_library_loads_numpy_and_still_no_extra(args):
    lazy = [m for m in LAZY_FOR_FK if m not in ("numpy", "robokin.model", "robokin.loader", "robokin.validate")]
    lazy = [m for m in lazy if not m.startswith(("robokin.chain", "robokin.robotfile", "robokin.geometry"))]
    modules = fresh(f"from robokin.cli.main import main\nassert main({args!r}) == 0")
    assert loaded(modules, EXTRAS + lazy) == []
    assert "numpy" in modules and "robokin.model" in modules


def test_robokin_fk_by_a_built_in_name_needs_no_pathlib():
    modules = fresh("from robokin.cli.main import main\nassert main(['fk', '0', '0', '0', '0']) == 0", site=False)
    assert loaded(modules, ["pathlib", "urllib", "rich", "numpy"]) == []
    assert "robokin._robot_cache" in modules and "robokin.builtin_fk" in modules


def test_the_public_names_are_the_modules_objects_on_first_use():
    from robokin import IKResult, Robot, Scene, Shape, load, load_scene
    from robokin.ik.result import IKResult as IKResult_
    from robokin.loader import load as load_
    from robokin.model import Robot as Robot_
    from robokin.scene import Scene as Scene_
    from robokin.scene import load_scene as load_scene_
    from robokin.shapes import Shape as Shape_

    assert (IKResult, Robot, Scene, Shape, load, load_scene) == (IKResult_, Robot_, Scene_, Shape_, load_, load_scene_)
    for name in robokin.__all__:
        assert getattr(robokin, name) is not None and name in dir(robokin)
    assert isinstance(robokin.load("omx"), robokin.Robot)
    assert robokin.model.Robot is Robot_ and robokin.loader.load is load_  # submodules `import robokin` gave
    with pytest.raises(AttributeError, match="no attribute 'Nothing'"):
        robokin.Nothing  # noqa: B018


def rich_text(page: output.Page) -> str:
    """What rich writes for ``page`` when stdout is a pipe (as ``robokin fk`` did before pages)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        page.show_with_rich()
    return buf.getvalue()


def fk_page(
    T: np.ndarray, name: str = "omx", tool: str = "end_effector_link", notes: tuple[str, ...] = ()
) -> output.Page:
    page = output.Page()
    page.print(f"[bold]{name}[/bold]  q = {output.fmt_q([0.1, -0.25, 3.0, 7.5], False)}")
    page.print(f"tool pitch     {math.degrees(0.3):.3f}° (0.300000 rad)   (+90° = pointing straight down)")
    page.matrix(T, f"T_world_{tool}")
    for n in notes:
        page.print(f"[yellow]note:[/yellow] {n}")
    return page


def test_a_page_written_plain_is_what_rich_writes(monkeypatch):
    monkeypatch.delenv("FORCE_COLOR", raising=False)
    monkeypatch.delenv("TTY_COMPATIBLE", raising=False)
    rng = np.random.default_rng(18)
    names = ["omx", "ur5e", "arm[1]", "a:b:c", "x:smile:", "é", "a" * 130, "with space", "back\\slash", "\t", ""]
    tools = ["end_effector_link", "tool0", "[red]t", "x" * 60, "t:ok:", " lead", "trail ", "链"]
    notes = ["q1 = 7.5 rad is more than a full turn (2π = 6.283 rad); did you mean --deg (7.5°)?", "x" * 119]
    plain = 0
    for i in range(400):
        scale = 10.0 ** rng.integers(-8, 14)
        T = rng.normal(size=(4, 4)) * scale * rng.integers(0, 2, size=(4, 4))
        if i % 7 == 0:
            T[0, 0] = -0.0
        page = fk_page(T, names[i % len(names)], tools[i % len(tools)], tuple(notes[: i % 3]))
        text = page.plain()
        if text is not None:
            plain += 1
            assert text == rich_text(page), (names[i % len(names)], tools[i % len(tools)], T)
    assert plain >= 30, plain  # a tenth are plain: not those with markup-like names, wide ones, ...
    assert fk_page(np.eye(4), "arm[1]").plain() is None
    assert fk_page(np.eye(4)).plain() == rich_text(fk_page(np.eye(4)))


def test_robokin_fk_on_a_pipe_prints_what_rich_prints():
    r = subprocess.run(
        [sys.executable, "-m", "robokin", "fk", "0.1", "-0.2", "0.3", "7", "--deg"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    robot = robokin.load("omx")
    q = [math.radians(v) for v in (0.1, -0.2, 0.3, 7)]
    T = robot.fk(q)
    assert r.stdout.splitlines()[-5:] == rich_text(fk_page(T)).splitlines()[-5:]  # the matrix, as rich lays it out
    assert r.stdout.startswith("omx  q = (0.100°, -0.200°, 0.300°, 7.000°)\n")


def test_robokin_fk_on_a_terminal_is_drawn_by_rich_with_its_styles():
    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain() -> None:
        with contextlib.suppress(OSError):
            while data := os.read(master, 65536):
                chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "FORCE_COLOR", "TTY_COMPATIBLE")}
    env["TERM"] = "xterm-256color"
    try:
        r = subprocess.run(
            [sys.executable, "-m", "robokin", "fk", "0", "0", "0", "0"],
            stdout=slave,
            stderr=slave,
            env=env,
            timeout=120,
        )
    finally:
        os.close(slave)
        reader.join(timeout=30)
        os.close(master)
    text = b"".join(chunks).decode()
    assert r.returncode == 0, text
    assert "\x1b[1momx\x1b[0m" in text and "T_world_end_effector_link" in text


@pytest.mark.parametrize("command", kinematics.COMMANDS)
def test_a_command_line_registers_its_command_alone_with_the_same_options(command):
    one = build_parser([command])
    every = build_parser()
    sub_one = next(a for a in one._actions if a.dest == "command")
    sub_every = next(a for a in every._actions if a.dest == "command")
    assert list(sub_one.choices) == [command]  # type: ignore[attr-defined]
    assert len(sub_every.choices) > 10  # type: ignore[attr-defined]
    help_one = sub_one.choices[command].format_help()  # type: ignore[attr-defined]
    assert help_one == sub_every.choices[command].format_help()  # type: ignore[attr-defined]
    assert one.format_usage() == every.format_usage()

"""Issue 13: every missing optional extra gives the same kind of answer, exit code 7 and one line
with what to install (robokin.extras), and nothing moves.

Nothing is uninstalled: each case runs robokin in a process whose import system refuses the
extra's top-level module (``sys.modules[name] = None``, so that ``import name`` raises
ModuleNotFoundError and ``importlib.util.find_spec(name)`` finds nothing, as when it is not
installed), then calls ``robokin.cli.main.main(argv)`` or runs a few lines of the Python API.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import robokin
from robokin import extras
from robokin.backends.state import SimState, save_state
from robokin.errors import MissingExtraError, RobokinError

pytestmark = pytest.mark.slow

#: run robokin with the modules named in argv[1] (JSON) refused; argv[2] is "cli" (the rest is
#: the command line) or "py" (argv[3] is Python code; a MissingExtraError it raises is printed as JSON)
REFUSE = """
import json, sys
blocked = json.loads(sys.argv[1])
for name in list(sys.modules):
    if name.split(".")[0] in blocked:
        del sys.modules[name]
for name in blocked:
    sys.modules[name] = None  # `import name` now fails as if it were not installed
if sys.argv[2] == "cli":
    from robokin.cli.main import main
    sys.exit(main(sys.argv[3:]))
from robokin.errors import MissingExtraError
try:
    exec(sys.argv[3], {})
except MissingExtraError as e:
    print(json.dumps({"exit_code": e.exit_code, "message": str(e), "import_error": isinstance(e, ImportError)}))
else:
    print("no MissingExtraError")
    sys.exit(3)
"""

START = (0.1, -0.9, 0.8, 0.2)
VIZ = "pip install 'robokin[viz]'"
SIM = "pip install 'robokin[sim]'"
HW = "pip install 'robokin[hw]'"
ROS2 = "pip install 'robokin[ros2]'"
ROS1 = "apt-get install python3-rospy python3-rosmaster python3-sensor-msgs"
EXPLAIN = "pip install 'robokin[explain]'"
#: the command-line cases that pass only with the CLI's own guarded sites (src/robokin/cli/motion.py:
#: --gif/--plot and shell), which the CLI changes of issue 13 turn into robokin.extras
NEEDS_CLI_SITES = ("move --gif", "move --plot", "shell")


@pytest.fixture
def state_dir(tmp_path: Path) -> Path:
    """A state folder with the simulated OMX placed away from home (written without MuJoCo)."""
    save_state(tmp_path / "sim-omx.json", SimState("omx", robokin.load("omx").joint_names, START, 0.0))
    return tmp_path


def refused(
    blocked: list[str], mode: str, *args: str, cwd: Path, timeout: float = 60.0
) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(cwd), COLUMNS="200")
    env.pop("ROBOKIN_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-c", REFUSE, json.dumps(blocked), mode, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=cwd,
        stdin=subprocess.DEVNULL,
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file of the state folder but the locks (which a refused command may create)."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and "lock" not in p.name and p.suffix not in (".png", ".gif")
    }


# (name, refused modules, command line, the hint the one line must hold)
CLI_CASES = [
    ("workspace", ["matplotlib"], ["workspace", "-o", "ws.png", "--pitch", "90", "--deg"], VIZ),
    ("plot", ["matplotlib"], ["plot", "0", "-60", "60", "0", "--deg", "-o", "pose.png"], VIZ),
    ("draw --preview", ["matplotlib"], ["draw", "circle", "--center", "0.2", "0", "0.05", "--size", "0.06",
                                         "--preview", "c.png"], VIZ),
    ("move --gif", ["matplotlib"], ["move", "0.2", "0", "0.1", "90", "--deg", "--gif", "m.gif"], VIZ),
    ("move --plot", ["matplotlib"], ["move", "0.2", "0", "0.1", "90", "--deg", "--plot", "j.png"], VIZ),
    ("view", ["viser"], ["view", "--port", "0"], VIZ),
    ("explain", ["sympy"], ["explain"], EXPLAIN),
    ("explain --q", ["sympy"], ["explain", "--q", "0", "-1", "1", "0"], EXPLAIN),
    ("shell", ["prompt_toolkit"], ["shell"], SIM),
    ("move on sim", ["mujoco"], ["move", "0.2", "0", "0.1", "90", "--deg"], SIM),
    ("joints on sim", ["mujoco"], ["joints", "30", "-20", "40", "10", "--deg"], SIM),
    ("home on sim", ["mujoco"], ["home"], SIM),
    ("state on sim", ["mujoco"], ["state", "--json"], SIM),
    ("draw on sim", ["mujoco"], ["draw", "circle", "--center", "0.2", "0", "0.05", "--size", "0.06"], SIM),
    ("teach on sim", ["mujoco"], ["teach", "-o", "t.yaml"], SIM),
    ("pick-place", ["mujoco"], ["demo", "pick-place", "--from", "0.2", "0.1", "--to", "0.15", "-0.12"], SIM),
    ("scan", ["dynamixel_sdk"], ["scan"], HW),
    ("scan --port", ["dynamixel_sdk"], ["scan", "--port", "/dev/null"], HW),
    ("state --backend dynamixel", ["dynamixel_sdk"], ["state", "--backend", "dynamixel", "--port", "/dev/null"], HW),
    ("move --backend dynamixel", ["dynamixel_sdk"], ["move", "0.2", "0", "0.1", "90", "--deg", "--backend",
                                                      "dynamixel", "--port", "/dev/null"], HW),
    ("dynamixel without pyserial", ["serial"], ["home", "--backend", "dynamixel", "--port", "/dev/null"], HW),
    ("state --backend ros2", ["rclpy"], ["state", "--backend", "ros2"], ROS2),
    ("move --backend ros2", ["rclpy"], ["move", "0.2", "0", "0.1", "90", "--deg", "--backend", "ros2"], ROS2),
    ("sim serve --ros2", ["rclpy"], ["sim", "serve", "--ros2"], ROS2),
    ("state --backend ros1", ["rospy"], ["state", "--backend", "ros1"], ROS1),
    ("move --backend ros1", ["rospy"], ["move", "0.2", "0", "0.1", "90", "--deg", "--backend", "ros1"], ROS1),
    ("sim serve --ros1", ["rospy"], ["sim", "serve", "--ros1"], ROS1),
    ("ros kinematics --ros1", ["rospy"], ["ros", "kinematics", "--ros1"], ROS1),
]  # fmt: skip


@pytest.mark.parametrize(("name", "blocked", "argv", "hint"), CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_a_missing_extra_is_one_line_exit_7_and_nothing_moves(
    state_dir: Path, name: str, blocked: list[str], argv: list[str], hint: str
) -> None:
    before = snapshot(state_dir)
    r = refused(blocked, "cli", *argv, cwd=state_dir)
    assert r.returncode == 7, (name, r.returncode, r.stdout, r.stderr)
    assert r.stderr.startswith("robokin: error: ") and r.stderr.count("\n") == 1, r.stderr
    assert hint in r.stderr, r.stderr
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr + r.stdout
    top = blocked[0].split(".")[0]
    assert f"needs {top}, which is not installed: " in r.stderr, r.stderr
    assert snapshot(state_dir) == before, f"{name}: the arm or its state changed"
    assert not list(state_dir.glob("*.png")) and not list(state_dir.glob("*.gif")), "a picture was written"


def test_the_ros1_hint_says_what_to_apt_get_and_which_venv(state_dir: Path) -> None:
    r = refused(["rospy"], "cli", "state", "--backend", "ros1", cwd=state_dir)
    assert r.returncode == 7, r.stderr
    for part in ("python3-rospy", "python3-genpy", "python3-genmsg", "python3-trajectory-msgs",
                 "/usr/bin/python3 -m venv --system-site-packages", "README"):  # fmt: skip
        assert part in r.stderr, (part, r.stderr)
    assert "pip install" not in r.stderr  # rospy is not on PyPI


def test_the_refusing_harness_really_refuses_and_robokin_still_starts_without_any_extra(state_dir: Path) -> None:
    """The cases above could pass vacuously if the refusal did not work: check it, and that
    ``import robokin`` and ``robokin fk`` need none of the extras."""
    everything = ["mujoco", "matplotlib", "PIL", "viser", "sympy", "prompt_toolkit", "dynamixel_sdk", "serial",
                  "rclpy", "rospy", "genpy", "genmsg", "sensor_msgs", "trajectory_msgs"]  # fmt: skip
    r = refused(everything, "py", "import sympy", cwd=state_dir)
    assert "ModuleNotFoundError" in r.stderr and "sympy" in r.stderr, r.stderr
    r = refused(everything, "cli", "fk", "0", "-1", "1", "0", "--json", cwd=state_dir)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["position"] == pytest.approx(robokin.load("omx").fk([0, -1, 1, 0])[:3, 3].tolist())
    r = refused(everything, "cli", "ik", "0.2", "0", "0.1", "90", "--deg", cwd=state_dir)
    assert r.returncode == 0, r.stderr
    # ... and the same command without the refusal works, so the cases above fail only for the extra
    r = subprocess.run(
        [sys.executable, "-m", "robokin", "explain"], capture_output=True, text=True, timeout=120, cwd=state_dir
    )
    assert r.returncode == 0 and "DH" in r.stdout, r.stderr


# (name, refused modules, Python code, the hint)
API_CASES = [
    ("viz.plot_pose", ["matplotlib"], "import robokin, robokin.viz\n"
     "robokin.viz.plot_pose(robokin.load('omx'), [0, -1, 1, 0])", VIZ),
    ("viz.plot_workspace", ["matplotlib"], "import robokin, robokin.viz\n"
     "robokin.viz.plot_workspace(robokin.load('omx'))", VIZ),
    ("viz.animate", ["matplotlib"], "import robokin, robokin.viz\n"
     "robokin.viz.animate(robokin.load('omx'), [0, 1], [[0, -1, 1, 0], [0.1, -1, 1, 0]], 'm.gif')", VIZ),
    ("viz.plot_joints", ["matplotlib"], "import robokin, robokin.viz\n"
     "robokin.viz.plot_joints(robokin.load('omx'), [0, 1], [[0, -1, 1, 0], [0.1, -1, 1, 0]], 'j.png')", VIZ),
    ("viz.viewer.Viewer", ["viser"], "import robokin\nfrom robokin.viz.viewer import Viewer\n"
     "Viewer(robokin.load('omx'), port=0)", VIZ),
    ("explain.render", ["sympy"], "import robokin\nfrom robokin.explain import render\n"
     "render(robokin.load('omx'))", EXPLAIN),
    ("explain.symbolic_chain", ["sympy"], "import robokin\nfrom robokin.explain import symbolic_chain\n"
     "symbolic_chain(robokin.load('omx'))", EXPLAIN),
    ("open_backend sim", ["mujoco"], "import robokin\nfrom robokin.backends import open_backend\n"
     "with open_backend('sim', robokin.load('omx')) as b:\n    b.read_joints()", SIM),
    ("connect sim", ["mujoco"], "import robokin\nwith robokin.connect('sim') as arm:\n    arm.joints", SIM),
    ("open_backend dynamixel", ["dynamixel_sdk"], "import robokin\nfrom robokin.backends import open_backend\n"
     "with open_backend('dynamixel', robokin.load('omx'), port='/dev/null') as b:\n    pass", HW),
    ("dynamixel scan", ["dynamixel_sdk"], "from robokin.backends.dynamixel.scan import scan\nscan('/dev/null')", HW),
    ("open_backend ros2", ["rclpy"], "import robokin\nfrom robokin.backends import open_backend\n"
     "with open_backend('ros2', robokin.load('omx')) as b:\n    pass", ROS2),
    ("open_backend ros1", ["rospy"], "import robokin\nfrom robokin.backends import open_backend\n"
     "with open_backend('ros1', robokin.load('omx')) as b:\n    pass", ROS1),
]  # fmt: skip


@pytest.mark.parametrize(("name", "blocked", "code", "hint"), API_CASES, ids=[c[0] for c in API_CASES])
def test_the_python_api_raises_missing_extra_error(
    state_dir: Path, name: str, blocked: list[str], code: str, hint: str
) -> None:
    before = snapshot(state_dir)
    r = refused(blocked, "py", code, cwd=state_dir)
    assert r.returncode == 0, (name, r.stdout, r.stderr)
    got = json.loads(r.stdout)
    assert got["exit_code"] == 7 and got["import_error"], got
    assert hint in got["message"] and "\n" not in got["message"], got
    assert snapshot(state_dir) == before


def test_missing_and_require_build_one_message(tmp_path: Path) -> None:
    e = extras.missing("drawing a picture", "matplotlib.pyplot")
    assert isinstance(e, MissingExtraError) and isinstance(e, RobokinError) and isinstance(e, ImportError)
    assert e.exit_code == 7
    assert str(e) == "drawing a picture needs matplotlib, which is not installed: pip install 'robokin[viz]'"
    assert (
        str(extras.missing("x", "nosuchmodule"))
        == "x needs nosuchmodule, which is not installed: pip install nosuchmodule"
    )
    assert str(extras.missing("x", "rospy")).endswith(extras.ROS1_HINT)
    assert str(extras.missing("x", "sensor_msgs.msg", "ros1")).endswith(extras.ROS1_HINT)
    assert str(extras.missing("x", "sensor_msgs.msg", "ros2")).endswith(ROS2)
    assert str(extras.missing("x", "y", hint="do this")) == "x needs y, which is not installed: do this"
    with pytest.raises(MissingExtraError, match=r"^the test needs robokin_no_such_module, which is not installed: "
                       r"pip install 'robokin\[viz\]'$"):  # fmt: skip
        extras.require("robokin_no_such_module.sub", "the test", "viz")
    assert extras.require("json", "the test") is json
    assert extras.installed("json") and not extras.installed("robokin_no_such_module")
    with pytest.raises(MissingExtraError, match="needs robokin_no_such_module"):
        extras.require_installed("robokin_no_such_module", "the test", "sim")
    extras.require_installed("json", "the test")


def test_a_missing_dependency_of_an_extra_is_named_with_the_extra_to_install(tmp_path: Path) -> None:
    """dynamixel_sdk is there but pyserial, which it imports, is not: the error names serial and
    still says robokin[hw]."""
    code = "from robokin import extras\nextras.require('dynamixel_sdk', 'the test')"
    r = refused(["serial"], "py", code, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["message"] == f"the test needs serial, which is not installed: {HW}", got


def test_the_ros1_hint_names_the_debian_packages_the_readme_and_the_ros_tests_install() -> None:
    import re

    root = Path(__file__).resolve().parent.parent
    hint = set(re.findall(r"python3-[a-z0-9-]+", extras.ROS1_HINT.split(", then")[0]))
    row = next(line for line in (root / "README.md").read_text().splitlines() if line.startswith("| install |"))
    readme = set(re.findall(r"python3-[a-z0-9-]+", row.split("`;")[0]))
    script = (root / "scripts" / "test-ros.sh").read_text()
    block = script[script.index("APT_PACKAGES=(") : script.index(")", script.index("APT_PACKAGES=("))]
    tested = set(re.findall(r"python3-[a-z0-9-]+", block))
    assert "python3-actionlib" in hint and hint == readme
    assert hint <= tested  # the ROS 1 tests install what the hint names (and their own tools)

"""The import contract: every import of robokin points down the layers of docs/architecture.md.

An AST walk over ``src/robokin`` (no dependency; imports inside functions and under
``TYPE_CHECKING`` count too: they are edges of the graph all the same). It fails when

- a module imports one of a layer it may not use (:data:`MAY_IMPORT`): the core imports backends,
  tasks, viz, servers, api or the cli; a backend imports tasks, viz, servers, api or the cli; tasks,
  viz or servers import the api or the cli;
- anything loads a module by name (``importlib.import_module``, ``__import__``,
  ``importlib.util.find_spec``), except :mod:`robokin.extras`, the one documented helper for
  optional third-party dependencies, and that one never with a robokin name;
- a string that is not a docstring names a robokin module (``"robokin.tasks.scene:f"``, an
  f-string starting ``"robokin."``): a reference the import graph cannot see;
- a module of ``src/robokin`` has no layer in :data:`LAYERS` (a new or renamed module: add it);
- a name is imported from where it no longer lives (:data:`MOVED`), or re-exported there.

The top-level package ``robokin`` re-exports the API and so counts as the API: a core module imports
the module it needs (``from robokin.model import Robot``), never ``import robokin``.

:data:`KNOWN` lists the violations still in the code, each with its file and how to fix it. The test
fails on any other violation, and on a listed one that no longer occurs: empty the list as they go.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

CORE, BACKENDS, SERVERS, TASKS, VIZ, API, CLI = "core", "backends", "servers", "tasks", "viz", "api", "cli"

#: the layer of every module: the entry of the longest dotted prefix of its name
LAYERS: dict[str, str] = {
    # core: geometry, the chain, robot files, IK, the motion gate, errors, paths and locks
    "robokin.geometry": CORE,
    "robokin.angles": CORE,  # one angle wrapped, plain Python (the closed form and robokin fk)
    "robokin.chain": CORE,
    "robokin.errors": CORE,
    "robokin.extras": CORE,
    "robokin.paths": CORE,
    "robokin.validate": CORE,
    "robokin.numtext": CORE,  # numbers written as text, message helpers: no NumPy (validate re-exports them)
    "robokin.robotfile": CORE,
    "robokin._robot_cache": CORE,
    "robokin.builtin_fk": CORE,  # the built-in robots' FK from _robot_cache, no NumPy (robokin fk)
    "robokin.urdf": CORE,
    "robokin.loader": CORE,
    "robokin.model": CORE,
    "robokin.dynamics": CORE,  # inverse dynamics (recursive Newton-Euler)
    "robokin._numba_dynamics": CORE,  # the same, compiled
    "robokin.accel": CORE,  # the one switch of every compiled kernel, and their loaders
    "robokin.shapes": CORE,  # collision primitives
    "robokin.scene": CORE,  # the table and the obstacles
    "robokin.collision": CORE,  # distances, the robot's collision model, the trajectory check
    "robokin.gripper": CORE,
    "robokin.chain_codegen": CORE,  # the FK/Jacobian code generator
    "robokin.ik": CORE,
    "robokin.motion": CORE,
    "robokin.locking": CORE,
    "robokin.explain": CORE,  # the module, or the package it is split into
    # backends: the Backend interface, sim, dynamixel, ros1/ros2 clients and their ROS plumbing
    "robokin.backends": BACKENDS,
    # what serves ROS (the simulator as a ROS robot, kinematics services), above the backends
    "robokin.servers": SERVERS,
    "robokin.tasks": TASKS,
    "robokin.viz": VIZ,
    # the API; the package itself re-exports it
    "robokin": API,
    "robokin.api": API,
    "robokin.cli": CLI,
    "robokin.__main__": CLI,
}

_MIDDLE = {CORE, BACKENDS, SERVERS, TASKS, VIZ}
#: the layers each layer may import (its own included)
MAY_IMPORT: dict[str, set[str]] = {
    CORE: {CORE},
    BACKENDS: {CORE, BACKENDS},
    SERVERS: _MIDDLE,
    TASKS: _MIDDLE,
    VIZ: _MIDDLE,
    API: _MIDDLE | {API},
    CLI: _MIDDLE | {API, CLI},
}

#: (module, name) -> the module the name moved to: import it from there, and re-export it nowhere
MOVED: dict[tuple[str, str], str] = {
    ("robokin.backends.state", "state_dir"): "robokin.paths",
    ("robokin.backends.state", "state_path"): "robokin.paths",
}

#: the one module that may load modules by name (third-party ones only)
EXTRAS = "robokin.extras"
#: calls that load a module by name
_LOADERS = {"import_module", "__import__", "find_spec"}


class Violation(NamedTuple):
    """``path`` (relative to ``src``) breaks the contract at ``line`` by ``target`` (a module it
    imports, or the source of a load by name / a string naming a module); ``why`` says which rule."""

    path: str
    line: int
    target: str
    why: str

    @property
    def key(self) -> tuple[str, str]:
        return self.path, self.target


#: the known violations, (path, target) -> how to fix it, e.g.
#: ``("robokin/servers/simulator.py", "robokin"): "import robokin -> from robokin.loader import load"``;
#: a violation may wait here while its file is another change's, and an entry must go when it is fixed
KNOWN: dict[tuple[str, str], str] = {}


def modules(src: Path, package: str = "robokin") -> dict[str, Path]:
    """Every module of ``package`` under ``src``: dotted name -> file."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def layer_of(module: str, layers: dict[str, str] = LAYERS) -> str | None:
    parts = module.split(".")
    if len(parts) == 1:  # the package itself; it is no prefix of its modules
        return layers.get(module)
    for n in range(len(parts), 1, -1):
        layer = layers.get(".".join(parts[:n]))
        if layer is not None:
            return layer
    return None


def _docstrings(tree: ast.Module) -> set[int]:
    """``id`` of every docstring constant of ``tree``."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def _imported(module: str, is_package: bool, node: ast.Import | ast.ImportFrom, known: set[str]) -> list[str]:
    """The modules an import statement of ``module`` imports (``from pkg import sub`` imports
    ``pkg.sub`` when that is a module, else ``pkg`` itself)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = node.module or ""
    if node.level:
        here = module.split(".") if is_package else module.split(".")[:-1]
        here = here[: len(here) - (node.level - 1)]
        base = ".".join([*here, *([base] if base else [])])
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]


def _names_module(text: str, known: set[str], package: str) -> bool:
    """``text`` is ``package.a.b`` or ``package.a.b:attr`` naming a module (or package) of ``known``."""
    m = re.fullmatch(rf"({re.escape(package)}(?:\.\w+)*)(?::\w+(?:\.\w+)*)?", text.strip())
    return m is not None and m.group(1) != package and m.group(1) in known


def _loader_name(func: ast.expr) -> str | None:
    if isinstance(func, ast.Name) and func.id in _LOADERS:
        return func.id
    if isinstance(func, ast.Attribute) and func.attr in _LOADERS:
        return func.attr
    return None


def check(
    src: Path, package: str = "robokin", layers: dict[str, str] = LAYERS, extras: str = EXTRAS
) -> list[Violation]:
    """Every violation of the contract in ``src/package``."""
    found = modules(src, package)
    known = set(found)
    out: list[Violation] = []
    for module, path in found.items():
        rel = path.relative_to(src).as_posix()
        mine = layer_of(module, layers)
        if mine is None:
            out.append(Violation(rel, 1, module, "a module with no layer: add it to LAYERS"))
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        skip = _docstrings(tree)  # and the names given to a loader, reported with the call
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                out += _moved(rel, module, path.name == "__init__.py", node)
            if isinstance(node, ast.Import | ast.ImportFrom):
                for target in _imported(module, path.name == "__init__.py", node, known):
                    theirs = layer_of(target, layers) if target.split(".")[0] == package else None
                    if theirs is not None and theirs not in MAY_IMPORT[mine]:
                        why = f"{mine} imports {theirs}"
                        if target == package:
                            why += f" (the package {package} re-exports the API: import the module itself)"
                        out.append(Violation(rel, node.lineno, target, why))
            elif isinstance(node, ast.Call) and (loader := _loader_name(node.func)) is not None:
                arg = node.args[0] if node.args else None
                skip.add(id(arg))
                shown = ast.unparse(arg) if arg is not None else ""
                robokin = isinstance(arg, ast.Constant) and str(arg.value).split(".")[0] == package
                if robokin or module != extras:
                    why = (
                        f"{loader} of a {package} module: import it, or pass the object in"
                        if robokin
                        else f"{loader} outside {extras}: import it, or load a third-party module through {extras}"
                    )
                    out.append(Violation(rel, node.lineno, f"{loader}({shown})", why))
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip:
                if _names_module(node.value, known, package):
                    why = "a string names a module the import graph cannot see: import it, or pass the object in"
                    out.append(Violation(rel, node.lineno, node.value, why))
            elif isinstance(node, ast.JoinedStr) and node.values:
                first = node.values[0]
                if isinstance(first, ast.Constant) and str(first.value).startswith(package + "."):
                    why = "an f-string builds a module name the import graph cannot see: import each one"
                    out.append(Violation(rel, node.lineno, ast.unparse(node), why))
    return sorted(set(out), key=lambda v: (v.path, v.line, v.target))


def _moved(rel: str, module: str, is_package: bool, node: ast.ImportFrom) -> list[Violation]:
    """Imports of a name from where it no longer lives (:data:`MOVED`), and re-exports of it there."""
    out = []
    base = _imported(module, is_package, node, set())[0]
    for a in node.names:
        home = MOVED.get((base, a.name))
        if home is not None:
            why = f"{a.name} lives in {home}: import it from there"
            out.append(Violation(rel, node.lineno, f"{base}.{a.name}", why))
        home = MOVED.get((module, a.name))
        if home is not None and a.asname == a.name:
            why = f"a re-export of {a.name}, which lives in {home}: delete it once nothing imports it from here"
            out.append(Violation(rel, node.lineno, f"{module}.{a.name}", why))
    return out


def _report(violations: list[Violation]) -> str:
    return "\n".join(f"  {v.path}:{v.line}: {v.target}: {v.why}" for v in violations)


def unexpected(found: list[Violation], known: dict[tuple[str, str], str]) -> list[Violation]:
    """The violations of ``found`` that ``known`` does not list."""
    return [v for v in found if v.key not in known]


def stale(found: list[Violation], known: dict[tuple[str, str], str]) -> list[tuple[str, str]]:
    """The entries of ``known`` that no longer occur in ``found``."""
    keys = {v.key for v in found}
    return sorted(k for k in known if k not in keys)


# ---------------------------------------------------------------------- the contract
def test_robokin_imports_run_down_the_layers() -> None:
    new = unexpected(check(SRC), KNOWN)
    assert not new, "imports that run the wrong way (docs/architecture.md):\n" + _report(new)


def test_every_known_violation_still_occurs() -> None:
    fixed = stale(check(SRC), KNOWN)
    assert not fixed, "fixed: remove these entries from KNOWN in tests/test_layering.py: " + repr(fixed)


def test_every_layer_may_import_its_own_and_nothing_above() -> None:
    order = [CORE, BACKENDS, TASKS, API, CLI]
    for i, layer in enumerate(order):
        assert layer in MAY_IMPORT[layer]
        assert not MAY_IMPORT[layer] & set(order[i + 1 :]), layer
    assert set(LAYERS.values()) == set(MAY_IMPORT)


def test_a_command_loads_its_own_command_module_only() -> None:
    """cli/main.py's explicit, lazy imports: ``robokin fk`` never loads motion, tasks, pictures,
    backends or the API (start-up time), and ``robokin demo`` loads the task commands."""
    above = ["robokin.cli.motion", "robokin.cli.viz", "robokin.cli.tasks", "robokin.cli.ros", "robokin.cli.hardware"]
    above += ["robokin.motion", "robokin.viz", "robokin.tasks", "robokin.backends", "robokin.servers", "robokin.api"]
    code = (
        "import sys\n"
        "from robokin.cli.main import build_parser, main\n"
        "assert main(['fk', '0', '0', '0', '0']) == 0\n"
        f"print(sorted(m for m in sys.modules if any(m == a or m.startswith(a + '.') for a in {above!r})))\n"
        "build_parser(['demo', 'pick-place', '--help'])\n"
        "print('robokin.cli.tasks' in sys.modules, 'robokin.cli.viz' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    loaded, after = r.stdout.splitlines()[-2:]
    assert loaded == "[]"
    assert after == "True False"


# ---------------------------------------------------------------------- the checker itself
def _tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


CLEAN = {
    "robokin/__init__.py": '"""The package."""\nfrom robokin.model import Robot\n',
    "robokin/model.py": "from robokin import geometry\nfrom robokin.geometry import Array\n",
    "robokin/geometry.py": "import numpy\nArray = numpy.ndarray\n",
    "robokin/extras.py": "import importlib\n\ndef require(m):\n    return importlib.import_module(m)\n",
    "robokin/backends/__init__.py": '"""See robokin.backends.sim:SimBackend."""\n',
    "robokin/backends/sim.py": "from robokin.model import Robot\nfrom . import base\n",
    "robokin/backends/base.py": "from ..geometry import Array\n",
    "robokin/tasks/__init__.py": "",
    "robokin/tasks/scene.py": "from robokin.backends.sim import Robot\n",
    "robokin/api.py": "from robokin.tasks import scene\n",
    "robokin/cli/__init__.py": "",
    "robokin/cli/main.py": "import robokin\nfrom robokin import api\n",
}


def test_a_clean_tree_passes(tmp_path: Path) -> None:
    assert check(_tree(tmp_path, CLEAN)) == []


@pytest.mark.parametrize(
    ("path", "text", "target", "why"),
    [
        ("robokin/model.py", "import robokin\n", "robokin", "core imports api (the package robokin re-exports"),
        ("robokin/model.py", "from robokin import api\n", "robokin.api", "core imports api"),
        ("robokin/geometry.py", "def f():\n    from robokin.backends import sim\n", "robokin.backends.sim", "core"),
        ("robokin/model.py", "from robokin.cli.main import x\n", "robokin.cli.main", "core imports cli"),
        ("robokin/backends/base.py", "from ..tasks import scene\n", "robokin.tasks.scene", "backends imports tasks"),
        ("robokin/backends/sim.py", "from robokin.api import Arm\n", "robokin.api", "backends imports api"),
        ("robokin/backends/sim.py", "from robokin.servers import x\n", "robokin.servers", "backends imports servers"),
        ("robokin/tasks/scene.py", "import robokin.cli.main\n", "robokin.cli.main", "tasks imports cli"),
        ("robokin/tasks/scene.py", "from robokin.api import Arm\n", "robokin.api", "tasks imports api"),
        (
            "robokin/backends/sim.py",
            "import importlib\nimportlib.import_module('robokin.tasks.scene')\n",
            "import_module('robokin.tasks.scene')",
            "import_module of a robokin module",
        ),
        (
            "robokin/cli/main.py",
            "from importlib import import_module\nimport_module(name)\n",
            "import_module(name)",
            "outside robokin.extras",
        ),
        ("robokin/api.py", "__import__('os')\n", "__import__('os')", "outside robokin.extras"),
        (
            "robokin/extras.py",
            "import importlib\nimportlib.import_module('robokin.api')\n",
            "import_module('robokin.api')",
            "import_module of a robokin module",
        ),
        (
            "robokin/backends/sim.py",
            "SCENES = {'pick-place': 'robokin.tasks.scene:pick_place_mjcf'}\n",
            "robokin.tasks.scene:pick_place_mjcf",
            "a string names a module",
        ),
        ("robokin/cli/main.py", "MODULES = ('robokin.cli.main',)\n", "robokin.cli.main", "a string names a module"),
        ("robokin/backends/base.py", "x = f'robokin.backends.{n}'\n", "f'robokin.backends.{n}'", "an f-string"),
        ("robokin/newthing.py", "", "robokin.newthing", "no layer"),
        (
            "robokin/cli/main.py",
            "from robokin.backends.state import state_dir\n",
            "robokin.backends.state.state_dir",
            "state_dir lives in robokin.paths",
        ),
        (
            "robokin/backends/state.py",
            "from robokin.paths import state_path as state_path\n",
            "robokin.backends.state.state_path",
            "a re-export of state_path",
        ),
    ],
)
def test_a_violation_fails_the_contract(tmp_path: Path, path: str, text: str, target: str, why: str) -> None:
    files = dict(CLEAN)
    files[path] = files.get(path, "") + text
    found = check(_tree(tmp_path, files))
    assert [(v.path, v.target) for v in found] == [(path, target)], _report(found)
    assert why in found[0].why


def test_docstrings_and_other_names_are_no_violation(tmp_path: Path) -> None:
    files = dict(CLEAN)
    files["robokin/backends/sim.py"] += (
        'def f():\n    """Uses robokin.tasks.scene:pick_place_mjcf."""\n    return "robokin.connect", "robokin"\n'
    )
    assert check(_tree(tmp_path, files)) == []


def test_a_known_violation_is_allowed_until_it_is_fixed(tmp_path: Path) -> None:
    files = dict(CLEAN)
    files["robokin/model.py"] += "import robokin\n"
    root = _tree(tmp_path, files)
    known = {("robokin/model.py", "robokin"): "import the module itself"}
    assert unexpected(check(root), known) == []
    assert stale(check(root), known) == []
    (root / "robokin/model.py").write_text(CLEAN["robokin/model.py"], encoding="utf-8")
    assert stale(check(root), known) == [("robokin/model.py", "robokin")]

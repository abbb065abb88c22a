"""Read robokin robot files (TOML). The format is documented in ``docs/robot-files.md``.

Numbers may be written as TOML numbers or as short strings using ``pi`` ("-pi/2", "2*pi/3"),
which are evaluated by a tiny arithmetic-only evaluator, never by ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin.builtin_fk import ROBOTS_DIR, fingerprint
from robokin.chain import (
    ACCELERATION_RANGE,
    MAX_ANGLE,
    MAX_FRAME_ANGLE,
    MAX_LENGTH,
    MAX_TRAVEL,
    MAX_TURNS,
    VELOCITY_RANGE,
    Chain,
    DHRow,
    DHTable,
    Joint,
    range_problem,
)
from robokin.errors import RobotFileError
from robokin.geometry import Array, matrix_from_rpy, transform_from
from robokin.model import Gripper, Inertial, Robot, Servo
from robokin.shapes import BASE, FINGER_LEFT, FINGER_RIGHT, KINDS, MAX_SIZE, MIN_SIZE, TOOL, Shape, ShapeKind

if TYPE_CHECKING:
    from pathlib import Path

MAX_FILE_BYTES = 1_000_000
DEFAULT_ACCELERATION = 10.0  # rad/s^2 (or m/s^2) when a joint gives none
#: the link name in a robot file that stands for both fingers of its [gripper]
FINGER = "finger"
#: the size fields of each kind of [[shape]] (box: full edge lengths; the rest: radius, straight length)
SIZE_KEYS: dict[str, tuple[str, ...]] = {
    "box": ("size",),
    "capsule": ("radius", "length"),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}

#: the heaviest link an [[inertial]] may give (kg) and the largest moment of inertia (kg m^2)
MAX_MASS = 100_000.0
MAX_INERTIA = 1_000_000.0
#: relative slack on an inertia tensor's principal moments (non-negative, each at most the sum of the other two)
INERTIA_TOLERANCE = 1e-6
#: the [servo] fields: (kind, low, high, unit) of each number; "int" fields are TOML integers
SERVO_FIELDS: dict[str, tuple[str, float, float, str]] = {
    "stall_torque": ("float", 1e-6, 1e5, "N m"),
    "no_load_speed": ("float", 1e-6, 1e4, "rad/s"),
    "supply_voltage": ("float", 1e-3, 1e4, "V"),
    "pulses_per_turn": ("int", 1, 1_000_000_000, "pulses"),
    "p_gain": ("int", 0, 1_000_000, ""),
    "i_gain": ("int", 0, 1_000_000, ""),
    "d_gain": ("int", 0, 1_000_000, ""),
    "pwm_limit": ("int", 1, 1_000_000, ""),
    "gear_ratio": ("float", 1e-3, 1e6, ""),
    "armature": ("float", 0.0, 1e6, "kg m^2"),
    "friction": ("float", 0.0, 1e5, "N m"),
    "damping": ("float", 0.0, 1e6, "N m s/rad"),
    "control_rate": ("float", 1e-3, 1e6, "Hz"),
    "latency": ("int", 0, 1000, "cycles"),
}
#: [servo] fields that may be left out, with their defaults
SERVO_DEFAULTS: dict[str, float] = {"damping": 0.0, "control_rate": 100.0, "latency": 1}

_OPS: dict[type, Callable[..., float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.USub: operator.neg,
    ast.UAdd: operator.pos,
}


class _Reader:
    """Walks the parsed TOML, turning every problem into one RobotFileError naming the field."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: str, what: str) -> RobotFileError:
        return RobotFileError(f"{self.path}: {where}: {what}")

    def number(self, value: object, where: str) -> float:
        if isinstance(value, bool):
            raise self.fail(where, f"expected a number, got {value!r}")
        if isinstance(value, int | float):
            x = float(value)
        elif isinstance(value, str):
            x = self._expression(value, where)
        else:
            raise self.fail(where, f'expected a number (or an expression like "pi/2"), got {value!r}')
        if not math.isfinite(x):
            raise self.fail(where, f"expected a finite number, got {value!r}")
        return x

    def _expression(self, text: str, where: str) -> float:
        def ev(node: ast.AST) -> float:
            if isinstance(node, ast.Expression):
                return ev(node.body)
            if (
                isinstance(node, ast.Constant)
                and isinstance(node.value, int | float)
                and not isinstance(node.value, bool)
            ):
                return float(node.value)
            if isinstance(node, ast.Name) and node.id == "pi":
                return math.pi
            if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
                return _OPS[type(node.op)](ev(node.left), ev(node.right))
            if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
                return _OPS[type(node.op)](ev(node.operand))
            raise ValueError

        if len(text) > 100:
            raise self.fail(where, "an expression is at most 100 characters")
        try:
            return ev(ast.parse(text, mode="eval"))
        except (SyntaxError, ValueError, ZeroDivisionError):
            raise self.fail(
                where, f'{text!r} is not a number; use digits, pi, + - * / and parentheses, e.g. "-pi/2"'
            ) from None

    def bounded(self, x: float, where: str, low: float, high: float, unit: str, what: str = "") -> float:
        """``x``, or RobotFileError when it is outside ``[low, high]`` (the valid ranges of
        :mod:`robokin.chain`)."""
        problem = range_problem(x, low, high, unit, what)
        if problem is not None:
            raise self.fail(where, problem)
        return x

    def length(self, value: object, where: str) -> float:
        """A link offset (m), within ``MAX_LENGTH``."""
        return self.bounded(self.number(value, where), where, -MAX_LENGTH, MAX_LENGTH, "m", "a link offset")

    def frame_angle(self, value: object, where: str) -> float:
        """A fixed angle of a frame (rad), within ``MAX_FRAME_ANGLE``."""
        x = self.number(value, where)
        return self.bounded(x, where, -MAX_FRAME_ANGLE, MAX_FRAME_ANGLE, "rad", "two turns")

    def vector(self, value: object, where: str, size: int = 3) -> Array:
        if not isinstance(value, list) or len(value) != size:
            raise self.fail(where, f"expected a list of {size} numbers, got {value!r}")
        return np.array([self.number(v, f"{where}[{i}]") for i, v in enumerate(value)])

    def table(self, value: object, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f"expected a table, got {value!r}")
        return value

    def text(self, value: object, where: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(where, f"expected a non-empty string, got {value!r}")
        return value

    def known(self, t: dict[str, Any], where: str, keys: set[str]) -> None:
        extra = sorted(set(t) - keys)
        if extra:
            raise self.fail(where, f"unknown key {extra[0]!r}; known keys: {', '.join(sorted(keys))}")

    def frame(self, t: dict[str, Any], where: str) -> Array:
        """``xyz`` and ``rpy`` (both optional) as a 4x4 transform."""
        xyz = self.vector(t["xyz"], f"{where}.xyz") if "xyz" in t else np.zeros(3)
        rpy = self.vector(t["rpy"], f"{where}.rpy") if "rpy" in t else np.zeros(3)
        for i in range(3):
            self.bounded(float(xyz[i]), f"{where}.xyz[{i}]", -MAX_LENGTH, MAX_LENGTH, "m", "a link offset")
            self.bounded(float(rpy[i]), f"{where}.rpy[{i}]", -MAX_FRAME_ANGLE, MAX_FRAME_ANGLE, "rad", "two turns")
        return transform_from(matrix_from_rpy(rpy), xyz)


def load_robot_file(path: str | Path) -> Robot:
    """Load a robokin TOML robot file."""
    from pathlib import Path

    return read_robot_file(str(Path(path)))


def read_robot_file(path: str) -> Robot:
    """:func:`load_robot_file` of a path already written as ``str(Path(path))`` writes it (the
    loader's paths): the same file and messages, without importing pathlib."""
    label = path
    try:
        size = os.stat(path).st_size
        if size > MAX_FILE_BYTES:
            raise RobotFileError(f"{label}: the file is {size} bytes; a robot file is at most {MAX_FILE_BYTES}")
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        raise RobotFileError(f"{label}: no such robot file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise RobotFileError(f"{label}: cannot read the file ({e})") from None
    data = _built_in_data(path, text)
    if data is None:
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise RobotFileError(f"{label}: not valid TOML ({e})") from None
    return parse_robot(data, label)


# ---------------------------------------------------------------------------------- built-in files
#: the directory of the built-in robot files (:data:`robokin.builtin_fk.ROBOTS_DIR`)
BUILT_IN_DIR = ROBOTS_DIR
#: the module that holds the built-in files as tomllib parses them (:func:`write_built_in_cache`)
CACHE_MODULE = os.path.join(os.path.dirname(__file__), "_robot_cache.py")


def _built_in_data(path: str, text: str) -> dict[str, Any] | None:
    """``tomllib.loads(text)`` from :mod:`robokin._robot_cache` when ``path`` is a built-in robot
    file that still reads as the text the cache was made from (a start without the TOML parser);
    None otherwise (another file, an edited one, an out-of-date cache: then the text is parsed)."""
    if os.path.dirname(path) != BUILT_IN_DIR:
        return None
    from robokin._robot_cache import FILES

    entry = FILES.get(os.path.basename(path))
    if entry is None or entry[0] != fingerprint(text):
        return None
    return entry[1]()


def built_in_cache_source() -> str:
    """The text of :mod:`robokin._robot_cache` for the robot files of :data:`BUILT_IN_DIR` now:
    each file's fingerprint and a function returning a fresh copy of its parsed TOML, and its
    forward kinematics as plain Python (:mod:`robokin.builtin_fk`: ``robokin fk`` without NumPy)."""
    import tomllib

    def literal(v: object, where: str) -> None:  # only what repr() writes back exactly
        if isinstance(v, dict):
            for k, x in v.items():
                literal(x, f"{where}.{k}")
        elif isinstance(v, list):
            for i, x in enumerate(v):
                literal(x, f"{where}[{i}]")
        elif (isinstance(v, float) and not math.isfinite(v)) or not isinstance(v, str | int | float):
            raise RobotFileError(f"{where}: {v!r} has no exact Python literal; the cache cannot hold it")

    out = [
        '"""The built-in robot files (robots/*.toml) as tomllib parses them, so that loading one by name\n'
        "needs no TOML parser, and each one's forward kinematics as plain Python, so that ``robokin fk``\n"
        "needs no NumPy (robokin.builtin_fk). Made by ``python -m robokin.robotfile``\n"
        "(robokin.robotfile.write_built_in_cache): do not edit. A file is read from here only while its\n"
        'fingerprint (size, CRC-32, Adler-32 of its text) is the one below; an edited file is parsed."""\n\n'
        "# ruff: noqa: E501\n# fmt: off\nfrom collections.abc import Callable, Sequence\nfrom math import cos, sin\n"
        "from typing import Any\n\n"
    ]
    files, kinematics = [], []
    for name in sorted(f for f in os.listdir(BUILT_IN_DIR) if f.endswith(".toml")):
        with open(os.path.join(BUILT_IN_DIR, name), encoding="utf-8") as f:
            text = f.read()
        data = tomllib.loads(text)
        literal(data, name)
        fn = "_" + "".join(c if c.isalnum() else "_" for c in name[: -len(".toml")])
        out.append(f"\ndef {fn}() -> dict[str, Any]:\n    return {data!r}\n\n")
        files.append(f"    {name!r}: ({fingerprint(text)!r}, {fn}),\n")
        source, entry = _kinematics_source(fn, parse_robot(data, name))
        out.append(source)
        kinematics.append(f"    {name!r}: {entry},\n")
    out.append("\n#: file name -> ((size, CRC-32, Adler-32) of its text, its parsed TOML)\nFILES = {\n")
    out.extend(files)
    out.append("}\n")
    out.append(
        "\n#: file name -> (joint names, revolute?, (lower, upper) bounds, tool name, fk, pitch before wrapping\n"
        "#: or None): robokin.builtin_fk.Entry\n"
        "KINEMATICS: dict[str, tuple[tuple[str, ...], tuple[bool, ...], tuple[tuple[float, float], ...], str, "
        "Callable[[Sequence[float]], tuple[float, ...]], Callable[[Sequence[float]], float] | None]] = {\n"
    )
    out.extend(kinematics)
    out.append("}\n")
    return "".join(out)


def _kinematics_source(fn: str, robot: Robot) -> tuple[str, str]:
    """The functions ``{fn}_fk`` (``T_world_tool``'s 16 entries, row-major, by the walk of
    :func:`robokin.chain_codegen.tool_frame`: the code ``robot.fk`` runs on one configuration) and,
    for a closed-form arm, ``{fn}_pitch`` (``pitch0 + sum(sigma_k q_k)`` as ``robot.planar.pitch``
    adds it, before wrapping); and the cache's entry for ``robot`` (:data:`robokin.builtin_fk.Entry`)."""
    from robokin.chain_codegen import Builder, flat, pruned, source_entries, tool_frame

    chain = robot.chain
    b = Builder()
    outputs = flat(tool_frame(b, chain))
    names = [f"q{i}" for i in range(chain.dof)]
    unpack = f"    {', '.join(names)}{',' if len(names) == 1 else ''} = q" if names else "    del q"
    entries = source_entries(outputs)
    lines = [
        f"\ndef {fn}_fk(q: Sequence[float]) -> tuple[float, ...]:",
        f'    """T_world_tool of {robot.name} at q, its 16 entries row-major (robokin.chain_codegen.tool_frame)."""',
        unpack,
        *pruned(b.lines, outputs),
        f"    return ({entries},)",
        "",
    ]
    pitch = "None"
    arm = robot.planar
    if arm is not None:
        s = arm.sigma
        lines += [
            f"\ndef {fn}_pitch(q: Sequence[float]) -> float:",
            f'    """The tool pitch of {robot.name} at q, not yet wrapped: pitch0 + sum(sigma_k q_k)."""',
            f"    return {arm.pitch0!r} + {s[1]!r} * q[1] + {s[2]!r} * q[2] + {s[3]!r} * q[3]",
            "",
        ]
        pitch = f"{fn}_pitch"
    revolute = tuple(j.kind == "revolute" for j in chain.joints)
    entry = f"({chain.names!r}, {revolute!r}, {chain.bounds!r}, {chain.tool_name!r}, {fn}_fk, {pitch})"
    return "\n".join(lines) + "\n", entry


def write_built_in_cache() -> None:
    """Write :mod:`robokin._robot_cache` for the robot files as they are now (after editing one)."""
    source = built_in_cache_source()  # before the file is opened: a failure leaves it as it was
    with open(CACHE_MODULE, "w", encoding="utf-8") as f:
        f.write(source)


def parse_robot(data: dict[str, Any], label: str) -> Robot:
    """Build a Robot from the parsed TOML ``data``; ``label`` names the file in messages."""
    r = _Reader(label)
    r.known(
        data,
        "top level",
        {
            "robot",
            "base",
            "joint",
            "tool",
            "poses",
            "gripper",
            "dh",
            "hardware",
            "shape",
            "collision",
            "inertial",
            "servo",
        },
    )
    head = r.table(data.get("robot"), "[robot]")
    r.known(head, "[robot]", {"name", "description", "kinematics"})
    name = r.text(head.get("name"), "[robot].name")
    kinematics = head.get("kinematics", "joints")
    if kinematics not in ("joints", "dh"):
        raise r.fail("[robot].kinematics", f'expected "joints" or "dh", got {kinematics!r}')

    base = r.frame(r.table(data.get("base", {}), "[base]"), "[base]")
    raw_joints = data.get("joint")
    if not isinstance(raw_joints, list) or not raw_joints:
        raise r.fail("[[joint]]", "a robot needs at least one [[joint]] entry")
    joints = [_joint(r, r.table(j, f"joint[{i}]"), f"joint[{i}]", kinematics) for i, j in enumerate(raw_joints)]
    names = [j.name for j in joints]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise r.fail(f"joint[{i}].name", f"joint name {n!r} is used twice; joint names must be unique")

    tool_t = r.table(data.get("tool", {}), "[tool]")
    r.known(tool_t, "[tool]", {"name", "xyz", "rpy"})
    tool_name = r.text(tool_t.get("name", "tool"), "[tool].name")
    tool = r.frame(tool_t, "[tool]")
    if kinematics == "dh" and not np.array_equal(tool, np.eye(4)):
        raise r.fail(
            "[tool]",
            'a "dh" robot\'s tool frame is [dh].tool (in the last DH frame), so [tool] may only give its name; '
            "move xyz and rpy to [dh].tool",
        )

    dh = None
    if "dh" in data:
        dh = _dh(r, r.table(data["dh"], "[dh]"), names)
    if kinematics == "dh":
        if dh is None:
            raise r.fail("[robot].kinematics", 'is "dh" but the file has no [dh] table')
        chain = dh.to_chain(tuple(joints), base, tool_name)
    else:
        chain = Chain(tuple(joints), base, tool, tool_name)

    poses: dict[str, Array] = {}
    for key, value in r.table(data.get("poses", {}), "[poses]").items():
        q = r.vector(value, f"[poses].{key}", len(joints))
        for j, v in zip(joints, q, strict=True):
            if not j.lower - 1e-9 <= v <= j.upper + 1e-9:
                raise r.fail(f"[poses].{key}", f"{j.name} = {v} is outside its limits [{j.lower}, {j.upper}]")
        poses[str(key)] = q

    gripper = None
    if "gripper" in data:
        g = r.table(data["gripper"], "[gripper]")
        r.known(g, "[gripper]", {"joint", "lower", "upper", "velocity"})
        lo, hi = r.number(g.get("lower"), "[gripper].lower"), r.number(g.get("upper"), "[gripper].upper")
        for key, v in (("lower", lo), ("upper", hi)):
            r.bounded(v, f"[gripper].{key}", -MAX_TRAVEL, MAX_TRAVEL, "m", "a gripper travel")
        if lo >= hi:
            raise r.fail("[gripper]", f"lower ({lo}) must be below upper ({hi})")
        speed = r.number(g.get("velocity", 1.0), "[gripper].velocity")
        r.bounded(speed, "[gripper].velocity", *VELOCITY_RANGE, "m/s")
        gripper = Gripper(r.text(g.get("joint"), "[gripper].joint"), lo, hi, speed)

    hardware = r.table(data.get("hardware", {}), "[hardware]")
    shapes, by_file_name = _shapes(r, data.get("shape", []), names, gripper is not None)
    allowed = _allowed_pairs(r, r.table(data.get("collision", {}), "[collision]"), by_file_name)
    inertials = _inertials(r, data.get("inertial", []), names)
    servos: tuple[Servo | None, ...] = ()
    gripper_servo = None
    if "servo" in data:
        servos, gripper_servo = _servos(r, r.table(data["servo"], "[servo]"), names, gripper is not None)
    return Robot(
        name,
        chain,
        str(head.get("description", "")),
        poses,
        dh,
        gripper,
        hardware,
        label,
        shapes=shapes,
        allowed_pairs=allowed,
        inertials=inertials,
        servos=servos,
        gripper_servo=gripper_servo,
    )


def inertia_problem(moments: Array) -> str | None:
    """Why the symmetric tensor with ``moments`` ``[ixx, iyy, izz, ixy, ixz, iyz]`` (kg m^2) is no
    rigid body's inertia about its centre of mass, or None: its principal moments must be
    non-negative and each at most the sum of the other two (the triangle inequality)."""
    big = float(np.max(np.abs(moments)))
    if big > MAX_INERTIA:
        return f"its moments must be within ±{MAX_INERTIA:g} kg m^2, got {big:.6g}"
    eig = np.linalg.eigvalsh(inertia_matrix(moments))
    slack = INERTIA_TOLERANCE * max(float(np.sum(np.abs(eig))), 1e-300)
    if eig[0] < -slack:
        return f"a principal moment is negative ({eig[0]:.6g} kg m^2): no body has that inertia"
    if eig[2] > eig[0] + eig[1] + slack:
        return (
            f"its principal moments ({eig[0]:.6g}, {eig[1]:.6g}, {eig[2]:.6g} kg m^2) break the triangle "
            "inequality (each at most the sum of the other two): no body has that inertia"
        )
    return None


def inertia_matrix(moments: Array) -> Array:
    """The (3, 3) tensor of ``[ixx, iyy, izz, ixy, ixz, iyz]`` (URDF's order of the six)."""
    xx, yy, zz, xy, xz, yz = (float(v) for v in moments)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _inertials(r: _Reader, raw: object, joint_names: list[str]) -> tuple[Inertial, ...]:
    """The ``[[inertial]]`` entries: a link's mass, centre of mass and inertia about it."""
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise r.fail("[[inertial]]", f"expected an array of tables ([[inertial]] sections), got {raw!r}")
    links = [BASE, *joint_names]
    out: list[Inertial] = []
    for i, t in enumerate(raw, 1):
        where = f"[[inertial]] {i}"
        r.known(t, where, {"link", "mass", "com", "inertia", "source"})
        link = t.get("link")
        if not isinstance(link, str) or link not in links:
            raise r.fail(f"{where}.link", f"expected one of {', '.join(links)}, got {link!r}")
        where = f"{where} ({link})"
        for key in ("mass", "com", "inertia"):
            if key not in t:
                raise r.fail(where, f"missing {key!r} (an [[inertial]] gives mass, com and inertia)")
        mass = r.bounded(r.number(t["mass"], f"{where}.mass"), f"{where}.mass", 1e-9, MAX_MASS, "kg")
        com = r.vector(t["com"], f"{where}.com")
        for j, v in enumerate(com.tolist()):
            r.bounded(v, f"{where}.com[{j}]", -MAX_LENGTH, MAX_LENGTH, "m", "a link offset")
        moments = r.vector(t["inertia"], f"{where}.inertia", 6)
        problem = inertia_problem(moments)
        if problem is not None:
            raise r.fail(f"{where}.inertia", f"[ixx, iyy, izz, ixy, ixz, iyz]: {problem}")
        source = t.get("source", "")
        if not isinstance(source, str) or len(source) > 500:
            raise r.fail(f"{where}.source", f"expected a text of at most 500 characters, got {source!r}")
        out.append(Inertial(link, mass, com, inertia_matrix(moments), source))
    return tuple(out)


def _servo_fields(r: _Reader, t: dict[str, Any], where: str) -> dict[str, Any]:
    """The numbers and texts of one [servo] table (or override), checked; tables in it are skipped."""
    out: dict[str, Any] = {}
    for key, value in t.items():
        if isinstance(value, dict) and key != "sources":
            continue
        if key == "model":
            out[key] = r.text(value, f"{where}.model")
        elif key == "sources":
            s = r.table(value, f"{where}.sources")
            for k, v in s.items():
                if k not in SERVO_FIELDS and k != "model":
                    raise r.fail(
                        f"{where}.sources", f"{k!r} is not a [servo] field; fields: model, {', '.join(SERVO_FIELDS)}"
                    )
                if not isinstance(v, str) or len(v) > 500:
                    raise r.fail(f"{where}.sources.{k}", f"expected a text of at most 500 characters, got {v!r}")
            out[key] = dict(s)
        elif key in SERVO_FIELDS:
            kind, low, high, unit = SERVO_FIELDS[key]
            if kind == "int":
                if isinstance(value, bool) or not isinstance(value, int):
                    raise r.fail(f"{where}.{key}", f"expected a whole number (a TOML integer), got {value!r}")
                if not low <= value <= high:
                    raise r.fail(
                        f"{where}.{key}", f"must be from {int(low)} to {int(high)} {unit}".rstrip() + f", got {value}"
                    )
                out[key] = value
            else:
                out[key] = r.bounded(r.number(value, f"{where}.{key}"), f"{where}.{key}", low, high, unit)
        else:
            raise r.fail(where, f"unknown key {key!r}; known keys: model, sources, {', '.join(SERVO_FIELDS)}")
    return out


def _servos(
    r: _Reader, t: dict[str, Any], joint_names: list[str], has_gripper: bool
) -> tuple[tuple[Servo | None, ...], Servo | None]:
    """``[servo]`` (every joint's and the gripper's) with its ``[servo.<joint>]`` overrides."""
    targets = [*joint_names] + (["gripper"] if has_gripper else [])
    common = _servo_fields(r, t, "[servo]")
    overrides: dict[str, dict[str, Any]] = {}
    for key, value in t.items():
        if isinstance(value, dict) and key != "sources":
            if key not in targets:
                raise r.fail(f"[servo.{key}]", f"is not a joint of the robot; overrides are for {', '.join(targets)}")
            overrides[key] = _servo_fields(r, value, f"[servo.{key}]")
    made: dict[str, Servo] = {}
    for name in targets:
        fields = {**SERVO_DEFAULTS, **common, **overrides.get(name, {})}
        fields["sources"] = {**common.get("sources", {}), **overrides.get(name, {}).get("sources", {})}
        missing = [k for k in ("model", *SERVO_FIELDS) if k not in fields]
        if missing:
            where = f"[servo.{name}]" if name in overrides else "[servo]"
            raise r.fail(where, f"missing {missing[0]!r} (a servo gives model, {', '.join(SERVO_FIELDS)})")
        made[name] = Servo(**fields)
    return tuple(made[n] for n in joint_names), made.get("gripper")


def _shapes(
    r: _Reader, raw: object, joint_names: list[str], has_gripper: bool
) -> tuple[tuple[Shape, ...], dict[str, tuple[str, ...]]]:
    """The ``[[shape]]`` entries, each ``link = "finger"`` one expanded into its left and right
    shapes; and every name an allow pair may use -> the shape names it stands for."""
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise r.fail("[[shape]]", f"expected an array of tables ([[shape]] sections), got {raw!r}")
    links = [BASE, *joint_names, TOOL] + ([FINGER] if has_gripper else [])
    shapes: list[Shape] = []
    names: dict[str, tuple[str, ...]] = {}
    for i, t in enumerate(raw, 1):
        where = f"[[shape]] {i}"
        name = t.get("name")
        named = isinstance(name, str) and bool(name.strip()) and len(name) <= 64 and name == name.strip()
        keys = {"name", "link", "type", "size", "radius", "length", "xyz", "rpy", "source"}
        r.known(t, f"{where} ({name})" if named else where, keys)
        if not named:
            raise r.fail(f"{where}.name", f"expected a name (text, 1 to 64 characters, no outer spaces), got {name!r}")
        where = f"{where} ({name})"
        link = t.get("link")
        if link == FINGER and not has_gripper:
            raise r.fail(f"{where}.link", 'is "finger", but the robot has no [gripper] (so no fingers)')
        if not isinstance(link, str) or link not in links:
            raise r.fail(f"{where}.link", f"expected one of {', '.join(links)}, got {link!r}")
        kind = t.get("type")
        if kind not in KINDS:
            raise r.fail(f"{where}.type", f"expected one of {', '.join(KINDS)}, got {kind!r}")
        k: ShapeKind = kind
        need = SIZE_KEYS[k]
        for key in ("size", "radius", "length"):
            if key in need and key not in t:
                raise r.fail(where, f"a {k} needs {' and '.join(need)}; {key!r} is missing")
            if key not in need and key in t:
                raise r.fail(f"{where}.{key}", f"a {k} has no {key} (it takes {' and '.join(need)})")
        if k == "box":
            size = r.vector(t["size"], f"{where}.size")
            for j, v in enumerate(size.tolist()):
                r.bounded(v, f"{where}.size[{j}]", MIN_SIZE, MAX_SIZE, "m", "a box's full edge length")
            half: Array = size / 2.0
        else:
            radius = r.bounded(r.number(t["radius"], f"{where}.radius"), f"{where}.radius", MIN_SIZE, MAX_SIZE, "m")
            length = 0.0
            if "length" in t:
                length = r.bounded(r.number(t["length"], f"{where}.length"), f"{where}.length", MIN_SIZE, MAX_SIZE, "m")
            half = np.array([radius, length / 2.0, 0.0])
        pose = r.frame(t, where)
        source = t.get("source", "")
        if not isinstance(source, str) or len(source) > 500:
            raise r.fail(f"{where}.source", f"expected a text of at most 500 characters, got {source!r}")
        if link == FINGER:
            made = [
                Shape(k, half, pose, FINGER_LEFT, f"{name}_left", source),
                Shape(k, half, pose, FINGER_RIGHT, f"{name}_right", source),
            ]
        else:
            made = [Shape(k, half, pose, link, name, source)]
        for s in made:
            if s.name in names or any(s.name in v for v in names.values()):
                raise r.fail(f"{where}.name", f"{s.name!r} is already taken: every shape needs its own name")
        if name in names:
            raise r.fail(f"{where}.name", f"{name!r} is already taken: every shape needs its own name")
        names[name] = tuple(s.name for s in made)
        for s in made:
            names.setdefault(s.name, (s.name,))
        shapes.extend(made)
    return tuple(shapes), names


def _allowed_pairs(
    r: _Reader, t: dict[str, Any], names: dict[str, tuple[str, ...]]
) -> tuple[tuple[str, str, str], ...]:
    """``[collision] allow``: pairs of shapes that touch by design, each with the reason. A finger
    shape's name in the file stands for both of its sides."""
    r.known(t, "[collision]", {"allow"})
    raw = t.get("allow", [])
    if not isinstance(raw, list):
        raise r.fail("[collision].allow", f'expected a list like [["servo1", "bracket2", "why"]], got {raw!r}')
    out: list[tuple[str, str, str]] = []
    for i, entry in enumerate(raw):
        where = f"[collision].allow[{i}]"
        if not (isinstance(entry, list) and len(entry) == 3 and all(isinstance(x, str) for x in entry)):
            raise r.fail(where, f"expected [name, name, why] (three texts), got {entry!r}")
        a, b, why = entry
        for x in (a, b):
            if x not in names:
                known = ", ".join(names) or "none"
                if len(known) > 300:
                    known = known[:300].rsplit(", ", 1)[0] + ", ..."
                raise r.fail(where, f"no shape is called {x!r}; shapes: {known}")
        if not why.strip():
            raise r.fail(where, "give the reason the two touch by design as the third entry")
        pairs = {tuple(sorted((x, y))) for x in names[a] for y in names[b] if x != y}
        if not pairs:
            raise r.fail(where, f"names {a!r} twice; a shape is never checked against itself")
        out.extend((x, y, why) for x, y in sorted(pairs))
    return tuple(out)


def _joint(r: _Reader, t: dict[str, Any], where: str, kinematics: str) -> Joint:
    r.known(t, where, {"name", "type", "xyz", "rpy", "axis", "lower", "upper", "velocity", "acceleration"})
    name = r.text(t.get("name"), f"{where}.name")
    where = f"joint {name!r}"
    kind = t.get("type", "revolute")
    if kind not in ("revolute", "prismatic"):
        raise r.fail(f"{where}.type", f'expected "revolute" or "prismatic", got {kind!r}')
    for key in ("lower", "upper", "velocity"):
        if key not in t:
            raise r.fail(where, f"missing {key!r} (every joint needs lower, upper and velocity limits)")
    lower, upper = r.number(t["lower"], f"{where}.lower"), r.number(t["upper"], f"{where}.upper")
    unit = "rad" if kind == "revolute" else "m"
    for key, v in (("lower", lower), ("upper", upper)):
        if kind == "revolute":
            r.bounded(v, f"{where}.{key}", -MAX_ANGLE, MAX_ANGLE, unit, f"{MAX_TURNS} turns")
        else:
            r.bounded(v, f"{where}.{key}", -MAX_TRAVEL, MAX_TRAVEL, unit, "a prismatic travel")
    if lower >= upper:
        raise r.fail(where, f"lower limit ({lower}) must be below the upper limit ({upper})")
    velocity = r.number(t["velocity"], f"{where}.velocity")
    acceleration = r.number(t.get("acceleration", DEFAULT_ACCELERATION), f"{where}.acceleration")
    for key, v, bounds, per in (
        ("velocity", velocity, VELOCITY_RANGE, "/s"),
        ("acceleration", acceleration, ACCELERATION_RANGE, "/s^2"),
    ):
        if v <= 0:
            raise r.fail(f"{where}.{key}", f"must be positive, got {v}")
        r.bounded(v, f"{where}.{key}", *bounds, unit + per)
    if kinematics == "dh":
        origin, axis = np.eye(4), np.array([0.0, 0.0, 1.0])
        if kind != "revolute":
            raise r.fail(f"{where}.type", "DH tables here describe revolute joints only")
    else:
        if "axis" not in t:
            raise r.fail(where, "missing 'axis' (a unit vector such as [0, 0, 1])")
        axis = r.vector(t["axis"], f"{where}.axis")
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > 1e-6:
            raise r.fail(f"{where}.axis", f"must be a unit vector, but its length is {norm:g}")
        axis = axis / norm
        origin = r.frame(t, where)
    return Joint(name, kind, origin, axis, lower, upper, velocity, acceleration)


def _dh(r: _Reader, t: dict[str, Any], names: list[str]) -> DHTable:
    r.known(t, "[dh]", {"row", "base", "tool"})
    rows_raw = t.get("row")
    if not isinstance(rows_raw, list) or len(rows_raw) != len(names):
        got = len(rows_raw) if isinstance(rows_raw, list) else 0
        raise r.fail("[[dh.row]]", f"expected one row per joint ({len(names)}), got {got}")
    rows = []
    for i, (row, name) in enumerate(zip(rows_raw, names, strict=True)):
        w = f"dh.row[{i}]"
        row = r.table(row, w)
        r.known(row, w, {"joint", "theta", "d", "a", "alpha"})
        if row.get("joint", name) != name:
            raise r.fail(f"{w}.joint", f"row {i} must be joint {name!r} (the joints' order), got {row['joint']!r}")
        rows.append(
            DHRow(
                name,
                r.frame_angle(row.get("theta", 0.0), f"{w}.theta"),
                r.length(row.get("d", 0.0), f"{w}.d"),
                r.length(row.get("a", 0.0), f"{w}.a"),
                r.frame_angle(row.get("alpha", 0.0), f"{w}.alpha"),
            )
        )
    base = r.frame(r.table(t.get("base", {}), "[dh.base]"), "[dh.base]")
    tool = r.frame(r.table(t.get("tool", {}), "[dh.tool]"), "[dh.tool]")
    return DHTable(tuple(rows), base, tool)


if __name__ == "__main__":
    write_built_in_cache()
    print(f"wrote {CACHE_MODULE}")

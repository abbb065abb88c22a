"""Teach files: taught waypoints in a small, strict subset of YAML (docs/teach-files.md).

::

    # robokin teach file
    format: 1
    robot: omx
    joints: [joint1, joint2, joint3, joint4]
    angle_unit: deg          # rad or deg: the values of revolute joints
    length_unit: m           # m or mm: prismatic joints and the gripper
    waypoints:
      - q: [0.0, -57.2958, 57.2958, 0.0]
        gripper: 0.019
        t: 0.0
      - q: [20.0, -30.0, 40.0, 10.0]

The file is valid YAML, but robokin reads it with its own parser (no YAML library needed): one
``key: value`` per line, lists only as ``[a, b, c]`` on one line, ``#`` comments, and every
mistake refused with the number of the line that is wrong, before anything moves.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robokin import validate
from robokin.errors import InputError, JointLimitError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.limits import limit_text
from robokin.tasks._files import file_name, read_text_file, text_lines

FORMAT = 1
ANGLE_UNITS = ("rad", "deg")
LENGTH_UNITS = ("m", "mm")
TOP_KEYS = ("format", "robot", "joints", "angle_unit", "length_unit", "rate", "waypoints")
WAYPOINT_KEYS = ("q", "gripper", "t", "name")
#: what each required top-level key looks like, for messages
EXAMPLES = {"format": "format: 1", "robot": "robot: omx", "joints": "joints: [joint1, joint2, ...]",
            "waypoints": "waypoints: followed by lines '  - q: [...]'"}  # fmt: skip
#: the largest teach file read (bytes): about an hour of continuous recording at 100 Hz
MAX_FILE_BYTES = 16_000_000
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):(?:[ ]+(.*))?$")


@dataclass
class Waypoint:
    """One taught configuration, in SI units (rad or m).

    Attributes
    ----------
    q : (n,) array
    gripper : float or None
        The gripper (m) when it was recorded; None: not recorded (left as it is).
    t : float or None
        Seconds since the recording started (information only: replay times itself).
    name : str or None
    line : int
        The file line the waypoint starts on (0 when it was not read from a file).
    """

    q: Array
    gripper: float | None = None
    t: float | None = None
    name: str | None = None
    line: int = 0


@dataclass
class TeachFile:
    """A taught sequence of waypoints and the units its file is written in."""

    robot: str
    joints: tuple[str, ...]
    waypoints: list[Waypoint] = field(default_factory=list)
    angle_unit: str = "rad"
    length_unit: str = "m"
    rate: float | None = None


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.name = file_name(path)

    def error(self, line: int, message: str) -> InputError:
        return InputError(f"{self.name} line {line}: {message}")

    def number(self, line: int, key: str, text: str) -> float:
        """One finite number by robokin's one rule for numbers in text (:func:`validate.text_number`,
        shared with the command line): ASCII digits, no underscores."""
        try:
            return validate.text_number(text, key)
        except InputError as e:
            raise self.error(line, str(e)) from None

    def flow_list(self, line: int, key: str, text: str) -> list[str]:
        if not (text.startswith("[") and text.endswith("]")):
            raise self.error(line, f"{key} must be a list on one line like [a, b, c], got {validate.shown(text)}")
        inner = text[1:-1].strip()
        items = [w.strip() for w in inner.split(",")] if inner else []
        if any(not w for w in items):
            raise self.error(line, f"{key} has an empty item in {validate.shown(text)}")
        return items


def _strip(raw: str) -> str:
    return raw.split("#", 1)[0].rstrip()


def parse_teach_file(text: str, path: Path | str = "<teach file>") -> tuple[TeachFile, dict[str, int]]:
    """Parse the text of a teach file (no robot checks); returns the file, values still in the
    file's units, and the line of each top-level key."""
    r = _Reader(Path(path))
    top: dict[str, str] = {}
    lines: dict[str, int] = {}
    items: list[tuple[int, dict[str, tuple[int, str]]]] = []
    in_waypoints = False
    item_indent = -1
    all_lines = text_lines(text)
    for number, raw in enumerate(all_lines, start=1):
        if "\t" in raw:
            raise r.error(number, "tabs are not allowed; indent with spaces")
        body = _strip(raw)
        if not body.strip():
            continue
        indent = len(body) - len(body.lstrip(" "))
        content = body.strip()
        if indent == 0:
            m = _KEY.match(content)
            if m is None:
                raise r.error(number, f"expected 'key: value', got {validate.shown(content)}")
            key, value = m.group(1), (m.group(2) or "").strip()
            if key not in TOP_KEYS:
                raise r.error(number, f"unknown key {validate.shown(key)}; the keys are {', '.join(TOP_KEYS)}")
            if key in top:
                raise r.error(number, f"{key} is given twice (first on line {lines[key]})")
            top[key], lines[key] = value, number
            in_waypoints = key == "waypoints"
            if in_waypoints and value:
                raise r.error(
                    number, "waypoints is followed by its items on the next lines, each starting '  - q: [...]'"
                )
            continue
        if not in_waypoints:
            raise r.error(number, f"unexpected indented line {validate.shown(content)}; only waypoints has items")
        if content.startswith("- ") or content == "-":
            if item_indent >= 0 and indent != item_indent:
                raise r.error(number, "every waypoint must start at the same indentation")
            item_indent = indent
            items.append((number, {}))
            content = content[1:].strip()
            if not content:
                raise r.error(number, "a waypoint starts with '- q: [...]'")
            indent += 2
        elif not items or indent <= item_indent:
            raise r.error(number, f"expected a waypoint '- q: [...]', got {validate.shown(content)}")
        m = _KEY.match(content)
        if m is None:
            raise r.error(number, f"expected 'key: value' in a waypoint, got {validate.shown(content)}")
        key, value = m.group(1), (m.group(2) or "").strip()
        if key not in WAYPOINT_KEYS:
            raise r.error(
                number, f"unknown waypoint key {validate.shown(key)}; a waypoint has {', '.join(WAYPOINT_KEYS)}"
            )
        fields = items[-1][1]
        if key in fields:
            raise r.error(number, f"the waypoint gives {key} twice")
        fields[key] = (number, value)

    if not top:
        raise r.error(
            max(1, len(all_lines)),
            "the teach file is empty (or only comments); it needs format, robot, joints and waypoints lines "
            "(docs/teach-files.md)",
        )
    for key in ("format", "robot", "joints", "waypoints"):
        if key not in top:
            raise r.error(
                len(all_lines),
                f"the file ends, but the teach file has no {validate.shown(key)} line (like {EXAMPLES[key]!r}); "
                "see docs/teach-files.md",
            )
    if top["format"] != str(FORMAT):
        raise r.error(
            lines["format"], f"unknown format {validate.shown(top['format'])}; this robokin reads format {FORMAT}"
        )
    angle = top.get("angle_unit", "rad")
    if angle not in ANGLE_UNITS:
        raise r.error(lines["angle_unit"], f"angle_unit must be rad or deg, got {validate.shown(angle)}")
    length = top.get("length_unit", "m")
    if length not in LENGTH_UNITS:
        raise r.error(lines["length_unit"], f"length_unit must be m or mm, got {validate.shown(length)}")
    rate = None
    if "rate" in top:
        rate = r.number(lines["rate"], "rate", top["rate"])
        if rate <= 0.0:
            raise r.error(lines["rate"], f"rate must be a positive number of waypoints per second, got {rate}")
    joints = tuple(r.flow_list(lines["joints"], "joints", top["joints"]))
    if not items:
        raise r.error(lines["waypoints"], "the file has no waypoints; add lines like '  - q: [...]'")
    waypoints = []
    last_t = -math.inf
    for start, fields in items:
        if "q" not in fields:
            raise r.error(start, "the waypoint has no q: [...] line")
        qline, qtext = fields["q"]
        q = [r.number(qline, "q", w) for w in r.flow_list(qline, "q", qtext)]
        if len(q) != len(joints):
            raise r.error(qline, f"q has {len(q)} values but the file names {len(joints)} joints")
        wp = Waypoint(np.array(q), line=start)
        if "gripper" in fields:
            wp.gripper = r.number(fields["gripper"][0], "gripper", fields["gripper"][1])
        if "t" in fields:
            tl, tt = fields["t"]
            t = r.number(tl, "t", tt)
            if t < 0.0 or t < last_t:
                raise r.error(tl, f"t must be seconds from 0 that never decrease, got {t} after {last_t}")
            wp.t, last_t = t, t
        if "name" in fields:
            wp.name = fields["name"][1]
        waypoints.append(wp)
    tf = TeachFile(top["robot"], joints, waypoints, angle, length, rate)
    return tf, lines


def to_si(
    tf: TeachFile, robot: Robot, path: Path | str = "<teach file>", lines: dict[str, int] | None = None
) -> TeachFile:
    """``tf`` (values in its units) checked against ``robot`` and converted to rad and m.

    Raises
    ------
    InputError
        The file names other joints or another robot.
    JointLimitError
        A waypoint breaks a joint limit or the gripper's range; the message names its line.
    """
    where = lines or {}
    name = file_name(path)
    if tf.robot != robot.name:
        raise InputError(
            f"{name} line {where.get('robot', 0)}: the file was taught on {validate.shown(tf.robot)}, "
            f"not {robot.name!r}"
        )
    if tf.joints != robot.joint_names:
        raise InputError(
            f"{name} line {where.get('joints', 0)}: the file's joints are {', '.join(map(file_name, tf.joints))}, "
            f"but {robot.name} has {', '.join(robot.joint_names)}"
        )
    ang = math.pi / 180.0 if tf.angle_unit == "deg" else 1.0
    lin = 1e-3 if tf.length_unit == "mm" else 1.0
    scale = np.array([ang if j.kind == "revolute" else lin for j in robot.chain.joints])
    out = []
    g = robot.gripper
    for i, wp in enumerate(tf.waypoints, start=1):
        q = wp.q * scale
        for joint, v in zip(robot.chain.joints, q, strict=True):
            why = limit_text(joint, float(v))
            if why is not None:
                raise JointLimitError(f"{name} line {wp.line}: waypoint {i} breaks a joint limit: {why}")
        grip = None if wp.gripper is None else wp.gripper * lin
        if grip is not None:
            if g is None:
                raise InputError(f"{name} line {wp.line}: waypoint {i} sets a gripper, but {robot.name} has none")
            if not g.lower - 1e-9 <= grip <= g.upper + 1e-9:
                raise JointLimitError(
                    f"{name} line {wp.line}: waypoint {i}'s gripper {grip:.4f} m is outside its range "
                    f"{g.lower:.4f} to {g.upper:.4f} m"
                )
        out.append(Waypoint(q, grip, wp.t, wp.name, wp.line))
    return TeachFile(tf.robot, tf.joints, out, "rad", "m", tf.rate)


def read_teach_file(path: str | os.PathLike[str], robot: Robot) -> TeachFile:
    """The waypoints of the teach file ``path`` for ``robot``, in rad and m (see :func:`to_si`).

    The file is UTF-8 text of at most :data:`MAX_FILE_BYTES`; InputError otherwise, naming the
    line of a byte that is not UTF-8."""
    p, text = read_text_file(path, "teach file", MAX_FILE_BYTES)
    tf, lines = parse_teach_file(text, p)
    return to_si(tf, robot, p, lines)


def _fmt(x: float) -> str:
    return f"{round(x, 6) + 0.0:.6f}".rstrip("0").rstrip(".") if x == x else "nan"


def format_teach_file(tf: TeachFile, robot: Robot) -> str:
    """The text of ``tf`` (values in rad and m) written in its ``angle_unit`` and ``length_unit``."""
    ang = 180.0 / math.pi if tf.angle_unit == "deg" else 1.0
    lin = 1e3 if tf.length_unit == "mm" else 1.0
    scale = np.array([ang if j.kind == "revolute" else lin for j in robot.chain.joints])
    out = [
        "# robokin teach file: waypoints for `robokin replay` (format: docs/teach-files.md)",
        f"format: {FORMAT}",
        f"robot: {tf.robot}",
        f"joints: [{', '.join(tf.joints)}]",
        f"angle_unit: {tf.angle_unit}",
        f"length_unit: {tf.length_unit}",
    ]
    if tf.rate is not None:
        out.append(f"rate: {_fmt(tf.rate)}")
    out.append("waypoints:")
    for wp in tf.waypoints:
        out.append(f"  - q: [{', '.join(_fmt(float(v)) for v in wp.q * scale)}]")
        if wp.gripper is not None:
            out.append(f"    gripper: {_fmt(wp.gripper * lin)}")
        if wp.t is not None:
            out.append(f"    t: {_fmt(wp.t)}")
        if wp.name is not None:
            out.append(f"    name: {wp.name}")
    return "\n".join(out) + "\n"


def write_teach_file(path: Path | str, tf: TeachFile, robot: Robot) -> None:
    """Write ``tf`` to ``path`` (see :func:`format_teach_file`)."""
    p = Path(path)
    try:
        p.write_text(format_teach_file(tf, robot), encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot write the teach file {str(p)!r}: {e.strerror or e}") from None

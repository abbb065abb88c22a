"""Turn command-line words into SI numbers. Degrees and millimetres exist only here.

Every number typed goes through :func:`number` (one rule, shared with teach files:
:func:`robokin.numtext.text_number`), every echoed word through :func:`shown` (cut short), and the
unit flags are checked for the mistakes people make: an angle that only makes sense in degrees
(``move 0.2 0 0.1 90``: "did you mean --deg?") and a target that is only reachable when read in
millimetres (``move 200 0 100 90``: "did you mean --mm?"). It imports no NumPy: ``robokin fk``'s
fast path (:func:`robokin.cli.kinematics.fk_without_numpy`) reads its numbers here.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

from robokin import numtext
from robokin.errors import InputError, JointLimitError, UnreachableError

if TYPE_CHECKING:
    from robokin.model import Robot
    from robokin.scene import Scene

#: a full turn (rad): a radian value beyond it, that is a plausible angle in degrees, is refused
FULL_TURN = 2.0 * math.pi


def shown(text: str) -> str:
    """A word the user typed, quoted and cut short for a message."""
    return numtext.shown(text.strip())


def number(text: str, what: str) -> float:
    """One finite number from ``text``; InputError naming ``what`` and the (cut) text otherwise."""
    return numtext.text_number(text, what)


def numbers(texts: Sequence[str], names: Sequence[str], unit: str) -> list[float]:
    """Exactly ``len(names)`` finite numbers. A word that is not a number is named first (``X must be
    a number, got 'abc'``), before the count is checked."""
    for i, t in enumerate(texts):
        number(t, names[i] if i < len(names) else f"value {i + 1}")
    if len(texts) != len(names):
        raise InputError(f"expected {len(names)} values ({', '.join(names)}) in {unit}, got {len(texts)}")
    return [number(t, n) for t, n in zip(texts, names, strict=True)]


def _beyond_a_turn(value: float, what: str) -> str:
    return f"{what} = {value:g} rad is more than a full turn (2π = 6.283 rad); did you mean --deg ({value:g}°)?"


def degree_like(value: float) -> bool:
    """A radian value that only makes sense in degrees: beyond a full turn, within 360."""
    return FULL_TURN + 1e-9 < abs(value) <= 360.0


def angle(text: str, what: str, degrees: bool) -> float:
    """One angle in radians (from degrees with ``degrees``). Without ``degrees``, a value beyond a
    full turn that reads as an angle in degrees (up to 360) is refused with "did you mean --deg?";
    larger values are radians, reduced exactly where they are used."""
    v = number(text, what)
    if degrees:
        return math.radians(v)
    if degree_like(v):
        raise InputError(_beyond_a_turn(v, what))
    return v


def angles(texts: Sequence[str], names: Sequence[str], degrees: bool) -> list[float]:
    """Angles in radians (converted from degrees when ``degrees``), checked as in :func:`angle`."""
    vals = numbers(texts, names, "degrees" if degrees else "radians")
    if degrees:
        return [math.radians(v) for v in vals]
    for v, name in zip(vals, names, strict=True):
        if degree_like(v):
            raise InputError(_beyond_a_turn(v, name))
    return vals


def joint_values(texts: Sequence[str], robot: Robot, degrees: bool, *, strict: bool = True) -> list[float]:
    """One configuration of ``robot``: revolute joints in radians (from degrees with ``degrees``),
    prismatic ones in metres. Without ``degrees``, a revolute value beyond a full turn that reads as
    degrees is refused ("did you mean --deg?"), or with ``strict=False`` (fk, plot: they compute
    anything) only noted: see :func:`joint_notes`."""
    names = robot.joint_names
    vals = numbers(texts, names, "degrees" if degrees else "radians")
    out = []
    for v, joint in zip(vals, robot.chain.joints, strict=True):
        if joint.kind == "revolute":
            if degrees:
                v = math.radians(v)
            elif strict and degree_like(v):
                raise InputError(_beyond_a_turn(v, joint.name))
        out.append(v)
    return out


def joint_notes(q: Sequence[float], robot: Robot, degrees: bool) -> list[str]:
    """Notes for values :func:`joint_values` took with ``strict=False`` that look like degrees."""
    if degrees:
        return []
    joints = zip(q, robot.chain.joints, strict=True)
    return [_beyond_a_turn(v, j.name) for v, j in joints if j.kind == "revolute" and degree_like(v)]


def lengths(texts: Sequence[str], names: Sequence[str], mm: bool) -> list[float]:
    """Lengths in metres (from millimetres with ``mm``)."""
    vals = numbers(texts, names, "millimetres" if mm else "metres")
    return [v / 1000.0 for v in vals] if mm else vals


def length(text: str, what: str, mm: bool) -> float:
    """One length in metres (from millimetres with ``mm``)."""
    v = number(text, what)
    return v / 1000.0 if mm else v


def length_hint(robot: Robot, point: Sequence[float], mm: bool) -> str | None:
    """For an unreachable ``point`` (m, as read without ``mm``): "did you mean --mm?" when it is
    more than ten times the arm's reach away but within reach read as millimetres; else None."""
    c = robot.chain
    if (
        not mm
        and c.distance_from_centre(point) > 10.0 * c.reach
        and c.distance_from_centre([v / 1000.0 for v in point]) <= c.reach
    ):
        xyz = ", ".join(f"{v:g}" for v in point)
        return f"did you mean --mm? ({xyz}) mm is within reach"
    return None


#: a point in metres as the library's messages write it: "(0.5, 0, 0.1) m" (a pattern compiled by
#: the ``re`` module's cache on first use: commands that never rewrite a message do not pay for it)
_POINT_IN_METRES = r"\((-?[0-9.]+(?:e[-+]?[0-9]+)?(?:, -?[0-9.]+(?:e[-+]?[0-9]+)?){2})\) m\b"


def in_millimetres(message: str) -> str:
    """``message`` with every point written "(x, y, z) m" rewritten in millimetres (a point more
    than a thousand kilometres out stays in metres: its millimetres say nothing more)."""

    def mm(m: re.Match[str]) -> str:
        values = [float(v) for v in m.group(1).split(", ")]
        if not all(abs(v) < 1e6 for v in values):
            return m.group(0)
        return "(" + ", ".join(f"{v * 1000.0:.2f}" for v in values) + ") mm"

    return re.sub(_POINT_IN_METRES, mm, message)


@contextlib.contextmanager
def unit_hints(robot: Robot, point: Sequence[float], mm: bool) -> Iterator[None]:
    """Errors raised inside, as the user's units say: with ``mm``, the points of an unreachable or
    joint-limit message in millimetres; without, "did you mean --mm?" (:func:`length_hint`) added to
    an :class:`UnreachableError` where it fits."""
    try:
        yield
    except (UnreachableError, JointLimitError) as e:
        if mm:
            text = in_millimetres(str(e))
            if text == str(e):
                raise
            raise type(e)(text) from None
        hint = length_hint(robot, point, mm) if isinstance(e, UnreachableError) else None
        if hint is None:
            raise
        raise UnreachableError(f"{e}; {hint}") from None


def robot_from(args: argparse.Namespace) -> Robot:
    """The robot chosen by the global ``--robot``, ``--tool`` and ``--base`` options, in the world of
    :func:`scene_from`, carrying the ``--payload`` of :func:`payload_from`."""
    from robokin.loader import load

    base = None
    if args.base is not None:
        base = numbers(args.base, ("base x", "base y", "base z"), "metres")
    payload = payload_from(args)  # checked before the robot file is read: a typo costs nothing
    robot = load(args.robot, tool=args.tool, base=base)
    return robot.with_scene(scene_from(args)).with_payload(payload)


def payload_from(args: argparse.Namespace) -> float:
    """The global ``--payload KG`` (the mass held in the gripper, carried at the tool point), 0
    when not given; InputError for a word that is not a number, a negative or a too large mass."""
    from robokin.model import MAX_PAYLOAD

    text = getattr(args, "payload", None)
    if text is None:
        return 0.0
    kg = number(text, "--payload")
    if not 0.0 <= kg <= MAX_PAYLOAD:
        raise InputError(f"--payload is from 0 to {MAX_PAYLOAD:g} kg (the mass held in the gripper), got {shown(text)}")
    return kg + 0.0  # -0 is 0


def scene_from(args: argparse.Namespace) -> Scene | None:
    """The scene chosen by the global ``--scene``, ``--no-table`` and ``--clearance`` options (None: the default)."""
    path, no_table, clearance = (getattr(args, k, None) for k in ("scene", "no_table", "clearance"))
    if path is None and not no_table and clearance is None:
        return None
    from robokin.scene import MAX_MARGIN, Scene, load_scene

    scene = Scene() if path is None else load_scene(path)
    if no_table:
        scene = scene.without_table()
    if clearance is not None:
        mm = number(clearance, "--clearance")
        if not 0.0 <= mm <= MAX_MARGIN * 1000:
            raise InputError(f"--clearance is from 0 to {MAX_MARGIN * 1000:g} mm, got {shown(clearance)}")
        scene = scene.with_margin(mm / 1000.0)
    return scene

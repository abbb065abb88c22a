"""Read the serial chain from a URDF file (standard library XML; no meshes are loaded).

Collision geometry: every ``<collision>`` box, cylinder, sphere (and the non-standard capsule) of a
link that moves with the chain becomes a :class:`~robokin.shapes.Shape` on the robokin frame that
link is fixed to. robokin reads no meshes: a mesh collision is replaced by the link's primitive
``<visual>`` geometry when it has some, and otherwise left out; either way one
:class:`URDFGeometryWarning` says so when the file is loaded.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import numpy as np

from robokin.chain import (
    MAX_ANGLE,
    MAX_FRAME_ANGLE,
    MAX_LENGTH,
    MAX_TRAVEL,
    MAX_TURNS,
    VELOCITY_RANGE,
    Chain,
    Joint,
    JointKind,
    range_problem,
)
from robokin.errors import RobotFileError
from robokin.geometry import Array, matrix_from_rpy, transform_from
from robokin.model import Inertial, Robot
from robokin.robotfile import DEFAULT_ACCELERATION, MAX_FILE_BYTES, MAX_MASS, inertia_matrix, inertia_problem
from robokin.shapes import BASE, MAX_SIZE, MIN_SIZE, Shape, ShapeKind

_MOVING = {"revolute", "continuous", "prismatic"}
_KNOWN = _MOVING | {"fixed", "floating", "planar"}
#: URDF geometry elements robokin reads as shapes, with the attributes each needs
_PRIMITIVES: dict[str, tuple[str, ...]] = {
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
    "capsule": ("radius", "length"),  # not URDF standard, but some exporters write it
}


class URDFGeometryWarning(UserWarning):
    """A URDF's collision geometry could not be read as it is (a mesh): what stands in for it."""


def _floats(text: str | None, count: int, where: str, default: str) -> Array:
    parts = (text if text is not None else default).split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise RobotFileError(f"{where}: expected {count} numbers, got {text!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise RobotFileError(f"{where}: expected {count} finite numbers, got {text!r}")
    return np.array(values)


def _bounded(values: Array, where: str, high: float, unit: str, what: str) -> None:
    """RobotFileError unless every value is within ``±high`` (the valid ranges of :mod:`robokin.chain`)."""
    for i, v in enumerate(values.tolist()):
        problem = range_problem(v, -high, high, unit, what)
        if problem is not None:
            at = f"[{i}]" if values.size > 1 else ""
            raise RobotFileError(f"{where}{at}: {problem}")


def load_urdf(path: str | Path, tool: str | None = None) -> Robot:
    """The chain from the URDF's root link to ``tool`` (a link name; default: the only leaf link).

    Fixed joints are folded into their neighbours; revolute, continuous (limits -pi..pi) and
    prismatic joints become robokin joints. A revolute joint whose limits are both 0 (an
    exporter's placeholder; URDF's default when ``lower`` and ``upper`` are left out) is taken
    as continuous. Numbers outside the valid ranges of :mod:`robokin.chain` are refused.
    """
    p = Path(path)
    label = str(p)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES * 10:
            raise RobotFileError(f"{label}: the file is {size} bytes, more than a URDF robokin reads")
        # the size cap above and expat's own entity-expansion limits bound what a hostile file can do
        root = ET.fromstring(p.read_bytes())  # noqa: S314
    except FileNotFoundError:
        raise RobotFileError(f"{label}: no such URDF file") from None
    except OSError as e:
        raise RobotFileError(f"{label}: cannot read the file ({e})") from None
    except ET.ParseError as e:
        raise RobotFileError(f"{label}: not well-formed XML ({e})") from None
    if root.tag != "robot":
        raise RobotFileError(f"{label}: the root element is <{root.tag}>, a URDF's is <robot>")

    links = [link.get("name") for link in root.findall("link")]
    if not links or any(not n for n in links):
        raise RobotFileError(f"{label}: every <link> needs a name, and a URDF needs at least one")
    twice = sorted(str(n) for n, k in Counter(links).items() if k > 1)
    if twice:
        raise RobotFileError(f"{label}: link {twice[0]!r} is defined twice; link names must be unique")
    parent_of: dict[str, ET.Element] = {}  # child link -> the joint that moves it
    seen: set[str] = set()
    for j in root.findall("joint"):
        name, kind = j.get("name"), j.get("type")
        where = f"{label}: joint {name!r}"
        if not name or kind not in _KNOWN:
            raise RobotFileError(f"{where}: needs a name and a type among {', '.join(sorted(_KNOWN))}")
        if name in seen:
            raise RobotFileError(f"{where}: is defined twice; joint names must be unique")
        seen.add(name)
        par, chi = j.find("parent"), j.find("child")
        if par is None or chi is None or par.get("link") not in links or chi.get("link") not in links:
            raise RobotFileError(f"{where}: its <parent> and <child> must name links of this file")
        child = str(chi.get("link"))
        if child in parent_of:
            raise RobotFileError(f"{where}: link {child!r} already has a parent joint (a URDF is a tree)")
        parent_of[child] = j

    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        what = "the joints form a loop" if not roots else f"links {', '.join(map(str, roots))} have no parent"
        raise RobotFileError(f"{label}: {what}; a URDF must be one tree with a single root link")
    children = {str(j.find("parent").get("link")) for j in parent_of.values()}  # type: ignore[union-attr]
    leaves = [n for n in links if n not in children and n in parent_of]
    if tool is None:
        if len(leaves) != 1:
            raise RobotFileError(
                f"{label}: the tree has {len(leaves)} end links ({', '.join(map(str, leaves))}); "
                'say which is the tool, e.g. tool="end_effector_link"'
            )
        tool = str(leaves[0])
    if tool not in links:
        raise RobotFileError(f"{label}: no link named {tool!r}; links: {', '.join(map(str, links))}")

    path_joints: list[ET.Element] = []
    link = tool
    while link in parent_of:
        j = parent_of[link]
        path_joints.append(j)
        link = str(j.find("parent").get("link"))  # type: ignore[union-attr]
        if len(path_joints) > len(links):
            raise RobotFileError(f"{label}: the joints form a loop; a URDF must be a tree")
    path_joints.reverse()

    pending = np.eye(4)  # fixed transforms since the last moving joint
    base: Array | None = None
    joints: list[Joint] = []
    start = str(path_joints[0].find("parent").get("link")) if path_joints else tool  # type: ignore[union-attr]
    before_base: dict[str, Array] = {start: np.eye(4)}  # links before the first moving joint: T_root_link
    frame_of: dict[str, tuple[str, Array]] = {}  # link -> (robokin frame, T_frame_link)
    for j in path_joints:
        name, kind = str(j.get("name")), str(j.get("type"))
        child = str(j.find("child").get("link"))  # type: ignore[union-attr]
        where = f"{label}: joint {name!r}"
        o = j.find("origin")
        xyz = _floats(None if o is None else o.get("xyz"), 3, f"{where} origin xyz", "0 0 0")
        rpy = _floats(None if o is None else o.get("rpy"), 3, f"{where} origin rpy", "0 0 0")
        _bounded(xyz, f"{where} origin xyz", MAX_LENGTH, "m", "a link offset")
        _bounded(rpy, f"{where} origin rpy", MAX_FRAME_ANGLE, "rad", "two turns")
        if kind not in _MOVING and kind != "fixed":
            raise RobotFileError(f"{where}: {kind} joints are not part of a serial arm robokin can drive")
        if kind != "fixed" and base is None:
            base, pending = pending, np.eye(4)  # fixed links before the first joint: the base pose
        T = pending @ transform_from(matrix_from_rpy(rpy), xyz)
        if kind == "fixed":
            pending = T
            if base is None:
                before_base[child] = T
            else:
                frame_of[child] = (joints[-1].name, T)
            continue
        a = j.find("axis")
        axis = _floats(None if a is None else a.get("xyz"), 3, f"{where} axis", "1 0 0")
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise RobotFileError(f"{where}: its axis has zero length")
        lim = j.find("limit")
        if kind == "continuous":
            lower, upper = -math.pi, math.pi
        elif lim is None or (kind == "prismatic" and (lim.get("lower") is None or lim.get("upper") is None)):
            raise RobotFileError(f"{where}: a {kind} joint needs <limit lower=... upper=...>")
        else:  # URDF's lower and upper default to 0
            lower, upper = (float(_floats(lim.get(k), 1, f"{where} limit {k}", "0")[0]) for k in ("lower", "upper"))
            if kind == "revolute" and lower == 0.0 and upper == 0.0:  # a placeholder: a continuous joint
                lower, upper = -math.pi, math.pi
            for k, v in (("lower", lower), ("upper", upper)):
                if kind == "revolute":
                    _bounded(np.array([v]), f"{where} limit {k}", MAX_ANGLE, "rad", f"{MAX_TURNS} turns")
                else:
                    _bounded(np.array([v]), f"{where} limit {k}", MAX_TRAVEL, "m", "a prismatic travel")
            if lower >= upper:
                raise RobotFileError(f"{where}: lower limit ({lower}) must be below the upper limit ({upper})")
        velocity = (
            1.0
            if lim is None or lim.get("velocity") is None
            else float(_floats(lim.get("velocity"), 1, f"{where} limit velocity", "1")[0])
        )
        jkind: JointKind = "prismatic" if kind == "prismatic" else "revolute"
        speed = velocity if velocity > 0 else 1.0  # 0 (or less): an exporter's placeholder, 1 rad/s or m/s
        problem = range_problem(speed, *VELOCITY_RANGE, "rad/s" if jkind == "revolute" else "m/s")
        if problem is not None:
            raise RobotFileError(f"{where} limit velocity: {problem}")
        joints.append(Joint(name, jkind, T, axis / norm, lower, upper, speed, DEFAULT_ACCELERATION))
        frame_of[child] = (name, np.eye(4))
        pending = np.eye(4)
    if not joints:
        raise RobotFileError(f"{label}: no revolute or prismatic joint between the root and {tool!r}")
    if base is None:  # unreachable: joints is not empty, so a moving joint set the base
        base = np.eye(4)
    inverse_base = np.linalg.inv(base)
    for link_name, T_root_link in before_base.items():
        frame_of[link_name] = (BASE, inverse_base @ T_root_link)
    shapes = _collision_shapes(root, label, p.name, frame_of)  # also adds the links fixed to the chain's frames
    inertials = _inertials(root, label, p.name, frame_of)
    name = root.get("name") or p.stem
    return Robot(
        name,
        Chain(tuple(joints), base, pending, tool),
        f"from {p.name}",
        {},
        source=label,
        shapes=shapes,
        inertials=inertials,
    )


def _inertials(
    root: ET.Element, label: str, file_name: str, frame_of: dict[str, tuple[str, Array]]
) -> tuple[Inertial, ...]:
    """Every link's ``<inertial>`` in the robokin frame it moves with. Links on joints robokin does
    not drive (fingers on their prismatic joints, anything beyond the tool) are lumped into the
    frame they hang from, placed as at those joints' zero; a zero mass (a frame-only link) is skipped."""
    children: dict[str, list[ET.Element]] = {}
    for j in root.findall("joint"):
        children.setdefault(str(j.find("parent").get("link")), []).append(j)  # type: ignore[union-attr]
    placed = dict(frame_of)
    todo = list(placed)
    while todo:
        parent = todo.pop()
        frame, T = placed[parent]
        for j in children.get(parent, []):
            child = str(j.find("child").get("link"))  # type: ignore[union-attr]
            if child not in placed:
                placed[child] = (frame, T @ _origin(j, f"{label}: joint {j.get('name')!r}"))
                todo.append(child)
    out: list[Inertial] = []
    for link in root.findall("link"):
        link_name = str(link.get("name"))
        e = link.find("inertial")
        if e is None or link_name not in placed:
            continue
        where = f"{label}: link {link_name!r} <inertial>"
        m = e.find("mass")
        mass = float(_floats(None if m is None else m.get("value"), 1, f"{where} mass", "")[0])
        problem = range_problem(mass, 0.0, MAX_MASS, "kg")
        if problem is not None:
            raise RobotFileError(f"{where} mass: {problem}")
        if mass == 0.0:
            continue
        i = e.find("inertia")
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        moments = np.array(
            [float(_floats(None if i is None else i.get(k), 1, f"{where} inertia {k}", "0")[0]) for k in keys]
        )
        problem = inertia_problem(moments)
        if problem is not None:
            raise RobotFileError(f"{where} inertia: {problem}")
        frame, T = placed[link_name]
        pose = T @ _origin(e, where)
        R = pose[:3, :3]
        com = pose[:3, 3].copy()
        source = f"{file_name}: <inertial> of link {link_name}" + ("" if link_name in frame_of else " (lumped)")
        out.append(Inertial(frame, mass, com, R @ inertia_matrix(moments) @ R.T, source))
    return tuple(out)


def _origin(e: ET.Element, where: str) -> Array:
    o = e.find("origin")
    xyz = _floats(None if o is None else o.get("xyz"), 3, f"{where} origin xyz", "0 0 0")
    rpy = _floats(None if o is None else o.get("rpy"), 3, f"{where} origin rpy", "0 0 0")
    _bounded(xyz, f"{where} origin xyz", MAX_LENGTH, "m", "a link offset")
    _bounded(rpy, f"{where} origin rpy", MAX_FRAME_ANGLE, "rad", "two turns")
    return transform_from(matrix_from_rpy(rpy), xyz)


def _geometry(e: ET.Element, where: str) -> tuple[ShapeKind, Array] | None:
    """The ``<geometry>`` of a ``<collision>`` or ``<visual>``: (kind, half), or None for a mesh."""
    g = e.find("geometry")
    items = [] if g is None else list(g)
    if len(items) != 1:
        raise RobotFileError(f"{where}: needs a <geometry> holding one box, cylinder, sphere or mesh")
    item = items[0]
    if item.tag == "mesh":
        return None
    if item.tag not in _PRIMITIVES:
        raise RobotFileError(
            f"{where}: <{item.tag}> is not a URDF geometry robokin reads (box, cylinder, sphere, capsule, mesh)"
        )
    values: list[float] = []
    for key in _PRIMITIVES[item.tag]:
        text = item.get(key)
        if text is None:
            raise RobotFileError(f"{where}: a <{item.tag}> needs {' and '.join(_PRIMITIVES[item.tag])}")
        got = _floats(text, 3 if key == "size" else 1, f"{where} {item.tag} {key}", "")
        for i, v in enumerate(got.tolist()):
            problem = range_problem(v, MIN_SIZE, MAX_SIZE, "m")
            if problem is not None:
                at = f"[{i}]" if key == "size" else ""
                raise RobotFileError(f"{where} {item.tag} {key}{at}: {problem}")
        values.extend(got.tolist())
    if item.tag == "box":
        return "box", np.array(values) / 2.0
    if item.tag == "sphere":
        return "sphere", np.array([values[0], 0.0, 0.0])
    return ("capsule" if item.tag == "capsule" else "cylinder"), np.array([values[0], values[1] / 2.0, 0.0])


def _collision_shapes(
    root: ET.Element, label: str, file_name: str, frame_of: dict[str, tuple[str, Array]]
) -> tuple[Shape, ...]:
    """The collision geometry of every link fixed to the chain's frames (``frame_of``, grown here
    by the links hung on them through fixed joints), as Shapes; one warning for what stands in for
    a mesh and for links the chain does not move (e.g. fingers on their own joints)."""
    children: dict[str, list[ET.Element]] = {}
    for j in root.findall("joint"):
        children.setdefault(str(j.find("parent").get("link")), []).append(j)  # type: ignore[union-attr]
    elements = {str(link.get("name")): link for link in root.findall("link")}
    todo = list(frame_of)
    off_chain: list[str] = []
    while todo:
        parent = todo.pop()
        frame, T = frame_of[parent]
        for j in children.get(parent, []):
            child = str(j.find("child").get("link"))  # type: ignore[union-attr]
            if child in frame_of:
                continue
            if j.get("type") == "fixed":
                frame_of[child] = (frame, T @ _origin(j, f"{label}: joint {j.get('name')!r}"))
                todo.append(child)
            else:
                stack = [child]
                while stack:  # this link and everything after it move with a joint robokin does not drive
                    below = stack.pop()
                    if elements[below].find("collision") is not None:
                        off_chain.append(below)
                    for below_joint in children.get(below, []):
                        stack.append(str(below_joint.find("child").get("link")))  # type: ignore[union-attr]
    shapes: list[Shape] = []
    notes: list[str] = []
    taken: set[str] = set()
    for link_name, link in elements.items():
        if link_name not in frame_of:
            continue
        frame, T = frame_of[link_name]
        found: list[tuple[ShapeKind, Array, Array, str]] = []
        mesh = False
        for k, element in enumerate(link.findall("collision")):
            where = f"{label}: link {link_name!r} <collision> {k + 1}"
            geometry = _geometry(element, where)
            if geometry is None:
                mesh = True
                continue
            source = f"{file_name}: <collision> of link {link_name}"
            found.append((geometry[0], geometry[1], _origin(element, where), source))
        if mesh:
            stand_ins: list[tuple[ShapeKind, Array, Array, str]] = []
            for k, element in enumerate(link.findall("visual")):
                where = f"{label}: link {link_name!r} <visual> {k + 1}"
                geometry = _geometry(element, where)
                if geometry is not None:
                    source = f"{file_name}: <visual> {geometry[0]} of link {link_name}, for its mesh collision"
                    stand_ins.append((geometry[0], geometry[1], _origin(element, where), source))
            found.extend(stand_ins)
            kinds = ", ".join(sorted({s[0] for s in stand_ins}))
            notes.append(
                f"link {link_name!r}: mesh collision replaced by its <visual> {kinds}"
                if stand_ins
                else f"link {link_name!r}: mesh collision left out (no primitive <visual> to stand in for it)"
            )
        for k, (kind, half, pose, source) in enumerate(found):
            shape_name = link_name if len(found) == 1 else f"{link_name}_{k + 1}"
            while shape_name in taken:
                shape_name += "_"
            taken.add(shape_name)
            shapes.append(Shape(kind, half, T @ pose, frame, shape_name, source))
    if off_chain:
        notes.append(
            f"links {', '.join(sorted(off_chain))}: not moved by the chain to the tool, so their collision "
            "geometry is left out"
        )
    if notes:
        warnings.warn(
            f"{label}: robokin reads no meshes and only the chain's links: {'; '.join(notes)}. "
            "Give collision shapes in a robot file ([[shape]], docs/robot-files.md) where these matter.",
            URDFGeometryWarning,
            stacklevel=4,
        )
    return tuple(shapes)

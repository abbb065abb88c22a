"""The world around the arm: the table it stands on and the obstacles near it.

A :class:`Scene` holds the table (a half space whose top is the plane ``z = table_z`` of the
world, on by default), obstacles (:class:`~robokin.shapes.Shape` on the world frame), objects
carried by the tool (shapes on the ``tool`` link, e.g. a gripped cube), pairs that may touch
(``allow``) and the clearance every check keeps (``margin``). Scene files are TOML
(``docs/scenes.md``)::

    margin = 0.005                 # m, the clearance kept from everything (default 5 mm)
    allow = [["mug", "table"]]     # pairs that may touch (top-level keys come before any table)

    [table]
    enabled = true                 # false: no table (an arm on a wall, a workspace study)
    z = 0.0                        # the table top, world z (m)

    [[obstacle]]
    name = "mug"
    type = "cylinder"              # box | sphere | cylinder | capsule
    radius = 0.04
    length = 0.1
    xyz = [0.2, 0.1, 0.05]
    rpy = [0, 0, 0]                # optional, rad ("pi/2" strings allowed)
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin.errors import InputError, RobokinError
from robokin.geometry import Array, matrix_from_rpy, transform_from
from robokin.shapes import KINDS, MAX_SIZE, MIN_SIZE, TOOL, WORLD, Shape, ShapeKind

if TYPE_CHECKING:
    from pathlib import Path

#: the clearance (m) a check keeps between any two bodies unless told otherwise
DEFAULT_MARGIN = 0.005
#: the largest clearance margin (m) one may ask for
MAX_MARGIN = 0.1
#: the name the table goes by in messages and in ``allow``
TABLE = "table"
#: the farthest (m) an obstacle may be from the world origin (each coordinate)
MAX_OFFSET = 100.0
MAX_FILE_BYTES = 1_000_000


class SceneFileError(RobokinError):
    """A scene file is missing, unreadable or describes no valid scene (exit code 5, as a robot file)."""

    exit_code = 5


@dataclass(frozen=True, eq=False)
class Scene:
    """The table, the obstacles and the clearance robokin keeps from them.

    Attributes
    ----------
    obstacles : tuple of Shape
        Fixed in the world (``link == "world"``), or carried by the tool (``link == "tool"``).
    table : bool
        Whether the table is there.
    table_z : float
        The height of its top (world z, m).
    margin : float
        Clearance (m): a motion that brings two bodies closer than this is refused.
    allow : tuple of (str, str)
        Pairs of names (a shape, an obstacle, ``"table"``) that may touch.
    """

    obstacles: tuple[Shape, ...] = ()
    table: bool = True
    table_z: float = 0.0
    margin: float = DEFAULT_MARGIN
    allow: tuple[tuple[str, str], ...] = field(default=())

    def __post_init__(self) -> None:
        if not (isinstance(self.margin, int | float) and 0.0 <= self.margin <= MAX_MARGIN):
            raise InputError(
                f"a clearance margin is from 0 to {MAX_MARGIN * 1000:g} mm, got {_number_text(self.margin, 1000, 'mm')}"
            )
        if not (isinstance(self.table_z, int | float) and abs(self.table_z) <= MAX_OFFSET):
            raise InputError(f"the table height is within ±{MAX_OFFSET:g} m, got {self.table_z!r}")
        names = [s.name for s in self.obstacles]
        for s in self.obstacles:
            if s.link not in (WORLD, TOOL):
                raise InputError(
                    f"obstacle {s.name!r} is on {s.link!r}: an obstacle stands in the world or is carried by the tool"
                )
            if not s.name or s.name == TABLE:
                raise InputError(f"every obstacle needs a name other than {TABLE!r}, got {s.name!r}")
            if names.count(s.name) > 1:
                raise InputError(f"two obstacles are called {s.name!r}: names must be unique")

    def with_margin(self, margin: float) -> Scene:
        return replace(self, margin=margin)

    def without_table(self) -> Scene:
        return replace(self, table=False)

    def with_obstacles(self, *shapes: Shape) -> Scene:
        return replace(self, obstacles=self.obstacles + tuple(shapes))

    def without(self, name: str) -> Scene:
        """This scene without the obstacle called ``name``."""
        return replace(self, obstacles=tuple(s for s in self.obstacles if s.name != name))

    def allowing(self, pairs: Iterable[tuple[str, str]]) -> Scene:
        return replace(self, allow=self.allow + tuple((a, b) for a, b in pairs))

    @property
    def fixed(self) -> tuple[Shape, ...]:
        """The obstacles that stand in the world."""
        return tuple(s for s in self.obstacles if s.link == WORLD)

    @property
    def carried(self) -> tuple[Shape, ...]:
        """The objects the tool carries (moving with it)."""
        return tuple(s for s in self.obstacles if s.link == TOOL)

    def allows(self, a: str, b: str) -> bool:
        return (a, b) in self.allow or (b, a) in self.allow

    def describe(self) -> str:
        parts = [f"table at z = {self.table_z * 1000:.1f} mm" if self.table else "no table"]
        parts += [f"{s.name} ({s.size_text()})" for s in self.obstacles]
        return ", ".join(parts) + f"; margin {self.margin * 1000:g} mm"


#: the scene of a robot given none: the table at z = 0, no obstacles, a 5 mm margin
DEFAULT_SCENE = Scene()


def _number_text(value: object, scale: float, unit: str) -> str:
    if isinstance(value, int | float) and math.isfinite(value):
        return f"{value * scale:g} {unit}"
    return repr(value)


# ---------------------------------------------------------------------------------- scene files
class _Reader:
    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: str, what: str) -> SceneFileError:
        return SceneFileError(f"{self.path}: {where}: {what}")

    def number(self, value: object, where: str, low: float, high: float, unit: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise self.fail(where, f"expected a number in {unit}, got {value!r}")
        if isinstance(value, str):
            x = _angle_expression(value)
            if x is None:
                raise self.fail(where, f'expected a number (or an expression like "pi/2"), got {value!r}')
        else:
            x = float(value)
        if not (math.isfinite(x) and low <= x <= high):
            span = f"within ±{high:g}" if low == -high else f"from {low:g} to {high:g}"
            raise self.fail(where, f"must be {span} {unit}, got {value!r}")
        return x

    def vector(self, value: object, where: str, low: float, high: float, unit: str) -> list[float]:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(where, f"expected 3 numbers [x, y, z] in {unit}, got {value!r}")
        return [self.number(v, f"{where}[{i}]", low, high, unit) for i, v in enumerate(value)]

    def known(self, t: dict[str, Any], where: str, keys: set[str]) -> None:
        extra = sorted(set(t) - keys)
        if extra:
            raise self.fail(where, f"unknown key {extra[0]!r}; known keys: {', '.join(sorted(keys))}")


def _angle_expression(text: str) -> float | None:
    """``"pi/2"``, ``"-pi"``, ``"2*pi/3"``, ``"0.5"``: a number times pi over a number, nothing else."""
    s = text.replace(" ", "")
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-")
    num, _, den = s.partition("/")
    try:
        if num.endswith("pi"):
            head = num[:-2].rstrip("*")
            value = (float(head) if head else 1.0) * math.pi
        else:
            value = float(num)
        if den:
            value /= float(den)
    except ValueError:
        return None
    return sign * value if math.isfinite(value) else None


def shape_from_table(r: _Reader, t: dict[str, Any], where: str, link: str) -> Shape:
    """One ``[[obstacle]]`` table as a Shape on ``link``."""
    r.known(t, where, {"name", "type", "size", "radius", "length", "xyz", "rpy", "carried"})
    name = t.get("name")
    if not isinstance(name, str) or not name.strip() or len(name) > 64:
        raise r.fail(f"{where}.name", f"expected a name (text, 1 to 64 characters), got {name!r}")
    where = f"{where} ({name})"
    kind = t.get("type")
    if kind not in KINDS:
        raise r.fail(f"{where}.type", f"expected one of {', '.join(KINDS)}, got {kind!r}")
    need = {"box": {"size"}, "sphere": {"radius"}}.get(str(kind), {"radius", "length"})
    for key in ("size", "radius", "length"):
        if key in need and key not in t:
            raise r.fail(where, f"a {kind} needs {' and '.join(sorted(need))}; {key} is missing")
        if key not in need and key in t:
            raise r.fail(f"{where}.{key}", f"a {kind} has no {key} (it takes {' and '.join(sorted(need))})")
    xyz = r.vector(t.get("xyz", [0.0, 0.0, 0.0]), f"{where}.xyz", -MAX_OFFSET, MAX_OFFSET, "m")
    rpy = r.vector(t.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy", -4 * math.pi, 4 * math.pi, "rad")
    pose = transform_from(matrix_from_rpy(np.array(rpy)), np.array(xyz))
    k: ShapeKind = kind
    if k == "box":
        size = r.vector(t["size"], f"{where}.size", MIN_SIZE, MAX_SIZE, "m")
        half: Array = np.array(size) / 2.0
    else:
        radius = r.number(t["radius"], f"{where}.radius", MIN_SIZE, MAX_SIZE, "m")
        length = r.number(t["length"], f"{where}.length", MIN_SIZE, MAX_SIZE, "m") if "length" in t else 0.0
        half = np.array([radius, length / 2.0, 0.0])
    return Shape(k, half, pose, link, name.strip(), f"scene file {r.path}")


def parse_scene(data: dict[str, Any], label: str) -> Scene:
    """A Scene from parsed TOML (``label`` names the file in errors)."""
    r = _Reader(label)
    r.known(data, "top level", {"margin", "table", "obstacle", "allow"})
    margin = DEFAULT_MARGIN
    if "margin" in data:
        margin = r.number(data["margin"], "margin", 0.0, MAX_MARGIN, "m")
    table, table_z = True, 0.0
    if "table" in data:
        t = data["table"]
        if not isinstance(t, dict):
            raise r.fail("[table]", f"expected a table, got {t!r}")
        r.known(t, "[table]", {"enabled", "z"})
        enabled = t.get("enabled", True)
        if not isinstance(enabled, bool):
            raise r.fail("[table].enabled", f"expected true or false, got {enabled!r}")
        table = enabled
        if "z" in t:
            table_z = r.number(t["z"], "[table].z", -MAX_OFFSET, MAX_OFFSET, "m")
    raw = data.get("obstacle", [])
    if not isinstance(raw, list) or not all(isinstance(o, dict) for o in raw):
        raise r.fail("[[obstacle]]", "expected an array of tables ([[obstacle]] sections)")
    obstacles: list[Shape] = []
    for i, o in enumerate(raw, 1):
        carried = o.get("carried", False)
        if not isinstance(carried, bool):
            raise r.fail(f"[[obstacle]] {i}.carried", f"expected true or false, got {carried!r}")
        s = shape_from_table(r, o, f"[[obstacle]] {i}", TOOL if carried else WORLD)
        if s.name == TABLE or any(p.name == s.name for p in obstacles):
            raise r.fail(f"[[obstacle]] {i}.name", f"{s.name!r} is already taken: every obstacle needs its own name")
        obstacles.append(s)
    allow_raw = data.get("allow", [])
    allow: list[tuple[str, str]] = []
    if not isinstance(allow_raw, list):
        raise r.fail("allow", f'expected a list of pairs like [["mug", "table"]], got {allow_raw!r}')
    for i, pair in enumerate(allow_raw):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) and x for x in pair)):
            raise r.fail(f"allow[{i}]", f'expected a pair of names like ["mug", "table"], got {pair!r}')
        allow.append((pair[0], pair[1]))
    return Scene(tuple(obstacles), table, table_z, margin, tuple(allow))


def load_scene(path: str | Path) -> Scene:
    """Read a scene file; every problem is one :class:`SceneFileError` naming the file and the field."""
    import tomllib  # here, not at import: a robot used without a scene file needs no TOML reader
    from pathlib import Path

    p = Path(path)
    label = p.name
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise SceneFileError(f"{label}: a scene file is at most {MAX_FILE_BYTES // 1000} kB")
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise SceneFileError(f"{path}: no such scene file") from None
    except IsADirectoryError:
        raise SceneFileError(f"{path}: is a directory, not a scene file") from None
    except UnicodeDecodeError:
        raise SceneFileError(f"{label}: is not UTF-8 text (a scene file is TOML)") from None
    except OSError as e:
        raise SceneFileError(f"{path}: cannot be read ({e.strerror or e})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneFileError(f"{label}: is not valid TOML ({e})") from None
    return parse_scene(data, label)

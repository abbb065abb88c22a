"""Scene files and Scene objects: what they hold, and one sentence for every mistake in them."""

from __future__ import annotations

import math
import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robokin.errors import InputError, RobokinError
from robokin.scene import DEFAULT_MARGIN, Scene, SceneFileError, load_scene, parse_scene
from robokin.shapes import TOOL, WORLD, box, sphere

DESK = """
margin = 0.008
allow = [["mug", "table"]]

[table]
z = 0.01

[[obstacle]]
name = "mug"
type = "cylinder"
radius = 0.04
length = 0.1
xyz = [0.2, 0.1, 0.06]

[[obstacle]]
name = "book"
type = "box"
size = [0.15, 0.2, 0.03]
xyz = [0.25, -0.1, 0.025]
rpy = [0, 0, "pi/4"]

[[obstacle]]
name = "ball"
type = "sphere"
radius = 0.02
xyz = [0.0, 0.0, 0.03]
carried = true
"""


#: the start of an obstacle called "a"
A = '[[obstacle]]\nname = "a"\n'


def write(tmp_path: Path, text: str, name: str = "desk.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_scene_file_gives_the_table_the_obstacles_their_poses_and_the_margin(tmp_path: Path) -> None:
    s = load_scene(write(tmp_path, DESK))
    assert s.margin == 0.008
    assert s.table and s.table_z == 0.01
    assert [o.name for o in s.obstacles] == ["mug", "book", "ball"]
    mug, book, ball = s.obstacles
    assert mug.kind == "cylinder" and np.allclose(mug.half, [0.04, 0.05, 0.0]) and mug.link == WORLD
    assert np.allclose(mug.pose[:3, 3], [0.2, 0.1, 0.06])
    assert book.kind == "box" and np.allclose(book.half, [0.075, 0.1, 0.015])
    c = math.cos(math.pi / 4)
    assert np.allclose(book.pose[:3, :3], [[c, -c, 0], [c, c, 0], [0, 0, 1]], atol=1e-15)
    assert ball.link == TOOL and ball in s.carried and ball not in s.fixed
    assert s.allows("table", "mug") and not s.allows("book", "table")


def test_an_empty_scene_file_is_the_default_scene(tmp_path: Path) -> None:
    s = load_scene(write(tmp_path, ""))
    assert s.table and s.table_z == 0.0 and s.margin == DEFAULT_MARGIN and s.obstacles == ()


@pytest.mark.parametrize(
    ("text", "field", "valid"),
    [
        ('margin = "big"', "margin", "number"),
        ("margin = 0.5", "margin", "from 0 to 0.1 m"),
        ("[table]\nenabled = 1", "[table].enabled", "true or false"),
        ("[table]\nheight = 1", "[table]", "unknown key 'height'"),
        ("[table]\nz = 1000", "[table].z", "within ±100 m"),
        ("colour = 1", "top level", "unknown key 'colour'"),
        ('[[obstacle]]\ntype = "box"\nsize = [1, 1, 1]', "[[obstacle]] 1.name", "a name"),
        (A + 'type = "cone"', "[[obstacle]] 1 (a).type", "box"),
        (A + 'type = "box"', "[[obstacle]] 1 (a)", "size is missing"),
        (A + 'type = "box"\nsize = [1, 1]', "[[obstacle]] 1 (a).size", "3 numbers"),
        (A + 'type = "box"\nsize = [1, -1, 1]', "[[obstacle]] 1 (a).size[1]", "0.0001 to 100 m"),
        (
            A + 'type = "box"\nsize = [1, 1, 1]\nradius = 1',
            "[[obstacle]] 1 (a).radius",
            "no radius",
        ),
        (A + 'type = "sphere"\nradius = nan', "[[obstacle]] 1 (a).radius", "0.0001 to 100 m"),
        (
            A + 'type = "sphere"\nradius = 0.1\nxyz = [0, 0, inf]',
            "[[obstacle]] 1 (a).xyz[2]",
            "±100 m",
        ),
        (
            A + 'type = "sphere"\nradius = 0.1\nrpy = [0, "pie", 0]',
            "[[obstacle]] 1 (a).rpy[1]",
            "pi/2",
        ),
        (A + 'type = "cylinder"\nradius = 0.1', "[[obstacle]] 1 (a)", "length is missing"),
        (
            A + 'type = "sphere"\nradius = 0.1\ncarried = "yes"',
            "[[obstacle]] 1.carried",
            "true or false",
        ),
        (
            A + 'type = "sphere"\nradius = 0.1\n[[obstacle]]\nname = "a"\ntype = "sphere"\nradius = 0.1',
            "[[obstacle]] 2.name",
            "already taken",
        ),
        ('[[obstacle]]\nname = "table"\ntype = "sphere"\nradius = 0.1', "[[obstacle]] 1.name", "already taken"),
        ("obstacle = 3", "[[obstacle]]", "array of tables"),
        ('allow = [["a"]]', "allow[0]", "pair of names"),
        ('allow = "a"', "allow", "list of pairs"),
    ],
)
def test_every_mistake_in_a_scene_file_is_one_sentence_naming_the_file_and_the_field(
    tmp_path: Path, text: str, field: str, valid: str
) -> None:
    with pytest.raises(SceneFileError) as e:
        load_scene(write(tmp_path, text))
    message = str(e.value)
    assert message.startswith(f"desk.toml: {field}: "), message
    assert valid in message
    assert "\n" not in message
    assert e.value.exit_code == 5


def test_a_missing_unreadable_or_broken_scene_file_is_refused_in_one_line(tmp_path: Path) -> None:
    cases = {
        tmp_path / "nope.toml": "no such scene file",
        tmp_path: "is a directory",
        write(tmp_path, "a = [", "broken.toml"): "is not valid TOML",
    }
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"name = '\xe9'")
    cases[latin] = "is not UTF-8"
    for path, what in cases.items():
        with pytest.raises(SceneFileError, match=what):
            load_scene(path)


def test_scene_objects_refuse_bad_margins_heights_and_names() -> None:
    for margin in (-0.001, 0.2, math.nan):
        with pytest.raises(InputError, match="clearance margin"):
            Scene(margin=margin)
    with pytest.raises(InputError, match="table height"):
        Scene(table_z=1e9)
    with pytest.raises(InputError, match="unique"):
        Scene((sphere(0.01, name="a"), box((0.1, 0.1, 0.1), name="a")))
    with pytest.raises(InputError, match="needs a name"):
        Scene((sphere(0.01),))
    with pytest.raises(InputError, match="in the world or is carried"):
        Scene((sphere(0.01, name="a", link="joint2"),))


def test_scene_helpers_return_new_scenes_and_leave_the_old_one_alone() -> None:
    s = Scene()
    t = s.with_obstacles(sphere(0.02, name="ball")).with_margin(0.01).without_table().allowing([("ball", "table")])
    assert s.obstacles == () and s.table and s.margin == DEFAULT_MARGIN
    assert [o.name for o in t.obstacles] == ["ball"] and not t.table and t.margin == 0.01 and t.allows("table", "ball")
    assert t.without("ball").obstacles == ()
    assert "ball" in t.describe() and "no table" in t.describe()


_keys = st.sampled_from(["name", "type", "size", "radius", "length", "xyz", "rpy", "carried", "colour"])
_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**20), 10**20),
    st.text(alphabet=string.printable, max_size=12),
    st.booleans(),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
    st.sampled_from(["box", "sphere", "cylinder", "capsule", "pi/2", "-pi", "table"]),
)


@settings(max_examples=300)
@given(
    obstacles=st.lists(st.dictionaries(_keys, _values, max_size=8), max_size=4),
    margin=st.one_of(st.none(), _values),
    table=st.one_of(st.none(), st.dictionaries(st.sampled_from(["enabled", "z", "x"]), _values, max_size=3)),
)
def test_any_scene_data_gives_a_scene_or_one_scene_file_error(
    obstacles: list[dict[str, object]], margin: object, table: object
) -> None:
    data: dict[str, object] = {"obstacle": obstacles}
    if margin is not None:
        data["margin"] = margin
    if table is not None:
        data["table"] = table
    try:
        scene = parse_scene(data, "fuzz.toml")
    except RobokinError as e:
        assert isinstance(e, SceneFileError | InputError), type(e)
        assert str(e) and "\n" not in str(e)
        return
    for o in scene.obstacles:
        assert np.all(np.isfinite(o.half)) and np.all(o.half >= 0) and np.all(np.isfinite(o.pose))

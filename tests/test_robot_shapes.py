"""Collision shapes in robot files and URDFs, and the shapes of the built-in OMX and UR5e.

The geometry checks use coal (hpp-fcl's successor) as the independent distance reference, not
robokin's own collision kernels, and place every shape from ``robot.fk_frames`` and the finger
frame convention of :mod:`robokin.shapes` written out here again.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import coal
import numpy as np
import pytest

import robokin
from robokin.geometry import matrix_from_rpy, transform_from
from robokin.shapes import BASE, FINGER_LEFT, FINGER_RIGHT, TOOL
from robokin.urdf import URDFGeometryWarning

DATA = Path(__file__).parent / "data"
XM430_MM = (28.5, 34.0, 46.5)  # DYNAMIXEL XM430-W350 body (ROBOTIS e-Manual), W x D x H sorted
MARGIN = 0.005  # the default clearance of a check (robokin.scene.DEFAULT_MARGIN)

HEAD = """
[robot]
name = "r"

[[joint]]
name = "a"
axis = [0, 0, 1]
lower = -1
upper = 1
velocity = 1

[[joint]]
name = "b"
xyz = [0, 0, 0.1]
axis = [0, 1, 0]
lower = -1
upper = 1
velocity = 1

[tool]
xyz = [0.1, 0, 0]
"""
GRIPPER = """
[gripper]
joint = "g"
lower = -0.01
upper = 0.02
"""
BOX = """
[[shape]]
name = "s1"
link = "a"
type = "box"
size = [0.01, 0.02, 0.03]
"""


def write(tmp_path: Path, text: str, name: str = "r.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def load(tmp_path: Path, text: str) -> robokin.Robot:
    robokin.loader.clear_cache()
    return robokin.load(write(tmp_path, text))


# ----------------------------------------------------------------------------------- robot files
def test_each_kind_of_shape_is_read_with_its_pose_and_source(tmp_path):
    text = (
        HEAD
        + BOX.replace('link = "a"', 'link = "base"')
        + """
[[shape]]
name = "s2"
link = "b"
type = "capsule"
radius = 0.01
length = 0.05
xyz = [0.01, 0.02, 0.03]
rpy = ["pi/2", 0, 0]
source = "a drawing"

[[shape]]
name = "s3"
link = "tool"
type = "cylinder"
radius = 0.02
length = 0.04

[[shape]]
name = "s4"
link = "a"
type = "sphere"
radius = 0.005
"""
    )
    r = load(tmp_path, text)
    s1, s2, s3, s4 = r.shapes
    assert (s1.kind, s1.link, s1.name) == ("box", BASE, "s1")
    np.testing.assert_allclose(s1.half, [0.005, 0.01, 0.015])
    assert (s2.kind, s2.link, s2.source) == ("capsule", "b", "a drawing")
    np.testing.assert_allclose(s2.half, [0.01, 0.025, 0.0])
    np.testing.assert_allclose(
        s2.pose, transform_from(matrix_from_rpy(np.array([math.pi / 2, 0, 0])), [0.01, 0.02, 0.03])
    )
    assert (s3.kind, s3.link) == ("cylinder", TOOL)
    np.testing.assert_allclose(s3.half, [0.02, 0.02, 0.0])
    assert (s4.kind, s4.link) == ("sphere", "a")
    np.testing.assert_allclose(s4.half, [0.005, 0.0, 0.0])
    np.testing.assert_allclose(s4.pose, np.eye(4))
    assert r.allowed_pairs == ()


def test_a_robot_without_shapes_has_none(tmp_path):
    r = load(tmp_path, HEAD)
    assert r.shapes == () and r.allowed_pairs == ()


def test_a_finger_shape_is_both_fingers_and_allow_pairs_name_them(tmp_path):
    text = (
        HEAD
        + GRIPPER
        + BOX
        + """
[[shape]]
name = "pad"
link = "finger"
type = "box"
size = [0.04, 0.008, 0.02]
xyz = [0, 0.004, 0]

[collision]
allow = [["pad", "s1", "the pads rest on s1"], ["pad", "pad", "the pads meet when closed"]]
"""
    )
    r = load(tmp_path, text)
    left, right = r.shapes[1:]
    assert (left.name, left.link, right.name, right.link) == ("pad_left", FINGER_LEFT, "pad_right", FINGER_RIGHT)
    np.testing.assert_allclose(left.pose, right.pose)  # one description; the frames mirror it
    assert r.allowed_pairs == (
        ("pad_left", "s1", "the pads rest on s1"),
        ("pad_right", "s1", "the pads rest on s1"),
        ("pad_left", "pad_right", "the pads meet when closed"),
    )
    assert r.with_base((0, 0, 1)).allowed_pairs == r.allowed_pairs


def test_a_dh_robot_file_may_have_shapes_on_its_joints(tmp_path):
    text = """
[robot]
name = "d"
kinematics = "dh"

[[joint]]
name = "j1"
lower = -1
upper = 1
velocity = 1

[[dh.row]]
d = 0.1
a = 0.2

[[shape]]
name = "arm"
link = "j1"
type = "capsule"
radius = 0.02
length = 0.2
xyz = [0.1, 0, 0]
rpy = [0, "pi/2", 0]
"""
    r = load(tmp_path, text)
    assert [s.link for s in r.shapes] == ["j1"]


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (BOX.replace("size", "sise"), "[[shape]] 2 (s1): unknown key 'sise'; known keys: "),
        (
            BOX.replace('"box"', '"cone"'),
            "[[shape]] 2 (s1).type: expected one of sphere, capsule, cylinder, box, got 'cone'",
        ),
        (BOX.replace('"a"', '"c"'), "[[shape]] 2 (s1).link: expected one of base, a, b, tool, got 'c'"),
        (BOX.replace('"a"', '"finger"'), '[[shape]] 2 (s1).link: is "finger", but the robot has no [gripper]'),
        (BOX.replace("size = [0.01, 0.02, 0.03]", ""), "[[shape]] 2 (s1): a box needs size; 'size' is missing"),
        (BOX.replace("size = [0.01, 0.02, 0.03]", "radius = 0.1"), "[[shape]] 2 (s1): a box needs size"),
        (BOX + "radius = 0.1\n", "[[shape]] 2 (s1).radius: a box has no radius (it takes size)"),
        (BOX.replace("0.02,", "-0.01,"), "[[shape]] 2 (s1).size[1]: must be from 0.0001 to 100 m"),
        (BOX.replace("0.02,", "1e-9,"), "[[shape]] 2 (s1).size[1]: must be from 0.0001 to 100 m"),
        (BOX.replace("[0.01, 0.02, 0.03]", "[0.01, 0.02]"), "[[shape]] 2 (s1).size: expected a list of 3 numbers"),
        (BOX.replace("0.01,", "'x',"), "[[shape]] 2 (s1).size[0]: 'x' is not a number"),
        (BOX + "xyz = [0, 0, 1000]\n", "[[shape]] 2 (s1).xyz[2]: must be within ±100 m"),
        (BOX + "rpy = [0, 0, 100]\n", "[[shape]] 2 (s1).rpy[2]: must be within"),
        (BOX + "source = 3\n", "[[shape]] 2 (s1).source: expected a text"),
        (BOX.replace('name = "s1"', ""), "[[shape]] 2.name: expected a name"),
        (BOX.replace('"box"\nsize = [0.01, 0.02, 0.03]', '"sphere"\nradius = 200'), "(s1).radius: must be from 0.0001"),
        (
            BOX.replace('"box"\nsize = [0.01, 0.02, 0.03]', '"capsule"\nradius = 0.1'),
            "a capsule needs radius and length",
        ),
        (
            BOX.replace('"box"\nsize = [0.01, 0.02, 0.03]', '"cylinder"\nradius = 0.1\nlength = 0'),
            "(s1).length: must be from 0.0001 to 100 m",
        ),
        (BOX, "[[shape]] 2 (s1).name: 's1' is already taken"),
        (
            "\n[collision]\nallow = [['s1', 'nope', 'why']]\n",
            "[collision].allow[0]: no shape is called 'nope'; shapes: s1",
        ),
        ("\n[collision]\nallow = [['s1', 's1', 'why']]\n", "names 's1' twice"),
        ("\n[collision]\nallow = [['s1', 's1']]\n", "[collision].allow[0]: expected [name, name, why]"),
        ("\n[collision]\nallow = [['s1', 's1', ' ']]\n", "give the reason"),
        ("\n[collision]\nallow = 'x'\n", "[collision].allow: expected a list"),
        ("\n[collision]\nignore = []\n", "[collision]: unknown key 'ignore'"),
    ],
)
def test_every_shape_problem_is_one_line_naming_the_file_the_field_and_what_is_valid(tmp_path, extra, words):
    p = write(tmp_path, HEAD + BOX + extra)
    robokin.loader.clear_cache()
    with pytest.raises(robokin.RobotFileError, match=re.escape(words)) as e:
        robokin.load(p)
    msg = str(e.value)
    assert msg.startswith(str(p)) and "\n" not in msg


def test_shape_that_is_not_an_array_of_tables_is_refused(tmp_path):
    with pytest.raises(robokin.RobotFileError, match=re.escape("[[shape]]: expected an array of tables")):
        load(tmp_path, "shape = 3\n" + HEAD)


def test_a_finger_shape_name_clashing_with_its_expansion_is_refused(tmp_path):
    text = HEAD + GRIPPER + BOX.replace('"s1"', '"pad_left"') + BOX.replace('"s1"', '"pad"').replace('"a"', '"finger"')
    with pytest.raises(robokin.RobotFileError, match=re.escape("'pad_left' is already taken")):
        load(tmp_path, text)


# ----------------------------------------------------------------------------------------- URDF
URDF = """<?xml version="1.0"?>
<robot name="u">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="plate"/>
    <origin xyz="0.1 0 0.02" rpy="0 0 0.3"/>
  </joint>
  <link name="plate">
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.2 0.1 0.02"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="plate"/><child link="l1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1"/>
  </joint>
  <link name="l1">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
    <collision><origin xyz="0 0 0.2"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <joint name="bend" type="fixed">
    <parent link="l1"/><child link="elbow"/>
    <origin xyz="0 0 0.2" rpy="0.4 0 0"/>
  </joint>
  <link name="elbow"/>
  <joint name="j2" type="revolute">
    <parent link="elbow"/><child link="l2"/>
    <origin xyz="0 0.01 0.02" rpy="0 0.2 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1"/>
  </joint>
  <link name="l2">
    <collision>
      <origin xyz="0.1 0 0" rpy="0 1.5707963 0"/><geometry><capsule radius="0.02" length="0.15"/></geometry>
    </collision>
  </link>
  <joint name="flange" type="fixed">
    <parent link="l2"/><child link="tip"/>
    <origin xyz="0.25 0 0" rpy="0 0 0.5"/>
  </joint>
  <link name="tip">
    <collision>
      <origin xyz="0.01 0.02 0.03" rpy="0.1 0.2 0.3"/><geometry><box size="0.02 0.03 0.04"/></geometry>
    </collision>
  </link>
  <joint name="camera_mount" type="fixed">
    <parent link="l2"/><child link="camera"/>
    <origin xyz="0.1 0 0.05"/>
  </joint>
  <link name="camera">
    <collision><geometry><box size="0.03 0.03 0.03"/></geometry></collision>
  </link>
</robot>
"""


def T(xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return transform_from(matrix_from_rpy(np.array(rpy, dtype=float)), np.array(xyz, dtype=float))


def urdf_world(q):
    """The links of URDF above, composed by hand: T_world_link."""

    def rot(axis, a):
        return T(rpy=[a if k == axis else 0.0 for k in range(3)])

    plate = T((0.1, 0, 0.02), (0, 0, 0.3))
    l1 = plate @ T((0, 0, 0.05)) @ rot(2, q[0])
    elbow = l1 @ T((0, 0, 0.2), (0.4, 0, 0))
    l2 = elbow @ T((0, 0.01, 0.02), (0, 0.2, 0)) @ rot(1, q[1])
    tip = l2 @ T((0.25, 0, 0), (0, 0, 0.5))
    camera = l2 @ T((0.1, 0, 0.05))
    return {"plate": plate, "l1": l1, "l2": l2, "tip": tip, "camera": camera}


def test_urdf_collision_geometry_lands_where_the_urdf_puts_it_through_fixed_joints(tmp_path):
    p = write(tmp_path, URDF, "u.urdf")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing here needs a warning
        r = robokin.load(p, tool="tip")
    by_name = {s.name: s for s in r.shapes}
    assert sorted(by_name) == ["camera", "l1_1", "l1_2", "l2", "plate", "tip"]
    assert [by_name[n].link for n in ("plate", "l1_1", "l2", "tip", "camera")] == [BASE, "j1", "j2", "j2", "j2"]
    assert (by_name["l1_1"].kind, by_name["l1_2"].kind, by_name["l2"].kind) == ("cylinder", "sphere", "capsule")
    np.testing.assert_allclose(by_name["tip"].half, [0.01, 0.015, 0.02])
    np.testing.assert_allclose(by_name["l2"].half, [0.02, 0.075, 0.0])
    local = {
        "plate": T((0, 0, -0.01)),
        "l1_1": T((0, 0, 0.1)),
        "l1_2": T((0, 0, 0.2)),
        "l2": T((0.1, 0, 0), (0, 1.5707963, 0)),
        "tip": T((0.01, 0.02, 0.03), (0.1, 0.2, 0.3)),
        "camera": np.eye(4),
    }
    owner = {"plate": "plate", "l1_1": "l1", "l1_2": "l1", "l2": "l2", "tip": "tip", "camera": "camera"}
    index = {BASE: 0, "j1": 1, "j2": 2, TOOL: 3}
    for q in np.random.default_rng(1).uniform(r.lower, r.upper, size=(20, 2)):
        F = r.fk_frames(q)
        world = urdf_world(q)
        for n, s in by_name.items():
            np.testing.assert_allclose(F[index[s.link]] @ s.pose, world[owner[n]] @ local[n], atol=1e-12)


def test_a_urdf_mesh_collision_takes_the_links_visual_primitive_or_is_left_out_and_says_so(tmp_path):
    mesh = '<geometry><mesh filename="package://x/l1.stl" scale="0.001 0.001 0.001"/></geometry>'
    text = URDF.replace(
        '<collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>',
        f'<visual><origin xyz="0 0 0.12"/><geometry><box size="0.05 0.05 0.2"/></geometry></visual>'
        f"<collision>{mesh}</collision>",
    ).replace(
        '<collision><geometry><box size="0.03 0.03 0.03"/></geometry></collision>', f"<collision>{mesh}</collision>"
    )
    p = write(tmp_path, text, "u.urdf")
    with pytest.warns(URDFGeometryWarning) as seen:
        r = robokin.load(p, tool="tip")
    (w,) = seen
    msg = str(w.message)
    assert "link 'l1': mesh collision replaced by its <visual> box" in msg
    assert "link 'camera': mesh collision left out" in msg
    by_name = {s.name: s for s in r.shapes}
    assert "camera" not in by_name
    stand_in = by_name["l1_2"]  # the sphere stays l1_1; the visual's box comes after it
    assert stand_in.kind == "box" and "visual" in stand_in.source
    np.testing.assert_allclose(stand_in.pose, T((0, 0, 0.12)))


def test_urdf_links_on_joints_robokin_does_not_drive_are_left_out_with_a_warning(tmp_path):
    finger = """
  <joint name="finger_joint" type="prismatic">
    <parent link="l2"/><child link="finger"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.02" velocity="1"/>
  </joint>
  <link name="finger"><collision><geometry><box size="0.01 0.01 0.04"/></geometry></collision></link>
</robot>"""
    p = write(tmp_path, URDF.replace("</robot>", finger), "u.urdf")
    with pytest.warns(URDFGeometryWarning, match="links finger: not moved by the chain to the tool"):
        r = robokin.load(p, tool="tip")
    assert "finger" not in {s.name for s in r.shapes}


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        (
            '<sphere radius="0.04"/>',
            '<sphere radius="-0.04"/>',
            "link 'l1' <collision> 2 sphere radius: must be from 0.0001",
        ),
        ('<sphere radius="0.04"/>', "<sphere/>", "link 'l1' <collision> 2: a <sphere> needs radius"),
        ('<sphere radius="0.04"/>', '<cone radius="0.04"/>', "<cone> is not a URDF geometry robokin reads"),
        (
            '<box size="0.02 0.03 0.04"/>',
            '<box size="0.02 0.03"/>',
            "link 'tip' <collision> 1 box size: expected 3 finite numbers",
        ),
        ('<box size="0.02 0.03 0.04"/>', '<box size="0.02 200 0.04"/>', "box size[1]: must be from 0.0001 to 100 m"),
        ('<origin xyz="0 0 -0.01"/>', '<origin xyz="0 0 nan"/>', "link 'plate' <collision> 1 origin xyz"),
    ],
)
def test_bad_urdf_collision_geometry_is_one_line_naming_the_link(tmp_path, old, new, words):
    p = write(tmp_path, URDF.replace(old, new, 1), "u.urdf")
    with pytest.raises(robokin.RobotFileError, match=re.escape(words)) as e:
        robokin.load(p, tool="tip")
    assert str(e.value).startswith(str(p)) and "\n" not in str(e.value)


def test_the_omx_urdf_with_visuals_only_has_no_shapes_and_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = robokin.load(DATA / "omx_x.urdf")
    assert r.shapes == ()


# ------------------------------------------------------------- the shapes of the built-in robots
_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])


def _geometry(s):
    h = s.half
    if s.kind == "box":
        return coal.Box(*(2 * h))
    if s.kind == "sphere":
        return coal.Sphere(h[0])
    if s.kind == "cylinder":
        return coal.Cylinder(h[0], 2 * h[1])
    return coal.Capsule(h[0], 2 * h[1])


class Checker:
    """Every shape of a robot placed at q (fk_frames; the finger frames of robokin.shapes), and
    coal's distances of the pairs a check measures: shapes on bodies that are neither the same,
    parent and child, nor the gripper and its fingers, minus the robot file's allowed pairs; and
    every shape not on the base against the table z = 0."""

    def __init__(self, robot):
        self.robot = robot
        n = robot.dof
        self.geoms = [_geometry(s) for s in robot.shapes]
        body = {BASE: 0, TOOL: n, FINGER_LEFT: n + 1, FINGER_RIGHT: n + 2}
        body.update({name: i + 1 for i, name in enumerate(robot.joint_names)})
        self.bodies = [body[s.link] for s in robot.shapes]
        allowed = {frozenset(p[:2]) for p in robot.allowed_pairs}

        def adjacent(a, b):
            lo, hi = min(a, b), max(a, b)
            return a == b or (hi - lo == 1 if hi <= n else lo >= n)

        S = robot.shapes
        self.pairs = [
            (i, j)
            for i in range(len(S))
            for j in range(i + 1, len(S))
            if not adjacent(self.bodies[i], self.bodies[j]) and frozenset((S[i].name, S[j].name)) not in allowed
        ]

    def poses(self, q, opening=None):
        r = self.robot
        w = (2 * (r.gripper.upper - r.gripper.lower) if r.gripper else 0.0) if opening is None else opening
        F = r.fk_frames(np.asarray(q, dtype=float))
        out = []
        for s, b in zip(r.shapes, self.bodies, strict=True):
            if s.link in (FINGER_LEFT, FINGER_RIGHT):
                side = 1.0 if s.link == FINGER_LEFT else -1.0
                frame = F[-1] @ T((0, side * w / 2, 0)) @ (np.eye(4) if side > 0 else _FLIP)
            else:
                frame = F[-1] if s.link == TOOL else F[b]
            out.append(frame @ s.pose)
        return out

    def distances(self, q, opening=None):
        """{(name, name): m} of every checked pair, and {name: m} of every shape's height above the table."""
        P = self.poses(q, opening)
        S = self.robot.shapes
        pairs = {}
        for i, j in self.pairs:
            a = coal.Transform3s(P[i][:3, :3].copy(), P[i][:3, 3].copy())
            b = coal.Transform3s(P[j][:3, :3].copy(), P[j][:3, 3].copy())
            d = coal.distance(self.geoms[i], a, self.geoms[j], b, coal.DistanceRequest(), coal.DistanceResult())
            pairs[(S[i].name, S[j].name)] = d
        table = {}
        plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
        for i, s in enumerate(S):
            if self.bodies[i] == 0:
                continue  # the base stands on the table
            a = coal.Transform3s(P[i][:3, :3].copy(), P[i][:3, 3].copy())
            res = coal.DistanceResult()
            table[s.name] = coal.distance(self.geoms[i], a, plane, coal.Transform3s(), coal.DistanceRequest(), res)
        return pairs, table


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture(scope="module")
def omx_check(omx):
    return Checker(omx)


def test_every_omx_servo_box_is_the_xm430_body(omx):
    servos = [s for s in omx.shapes if "servo" in s.name]
    assert [s.name for s in servos] == ["servo1", "servo2", "servo3", "servo4", "gripper_servo"]
    for s in servos:
        assert s.kind == "box"
        np.testing.assert_allclose(sorted(2000 * s.half), XM430_MM, atol=1e-9)
        assert s.source and "XM430" in s.source
    assert all(s.source for s in omx.shapes)


def test_each_omx_joint_axis_runs_through_its_servo_from_horn_to_back(omx):
    """The servo that turns joint i sits on the link before it; its axis crosses the 34 mm depth."""
    by_name = {s.name: s for s in omx.shapes}
    for q in ([0, 0, 0, 0], [0.4, -1.0, 1.0, 0.3], [-2.0, 1.2, -1.1, 1.5]):
        F = omx.fk_frames(q)
        for i in range(4):
            s = by_name[f"servo{i + 1}"]
            T_world_box = F[i] @ s.pose  # the servo is on joint i's parent frame
            axis_frame = F[i + 1]
            origin, axis = axis_frame[:3, 3], axis_frame[:3, :3] @ omx.chain.joints[i].axis
            local_axis = T_world_box[:3, :3].T @ axis
            assert np.isclose(2000 * s.half[np.argmax(np.abs(local_axis))], 34.0)  # along the depth
            for t in np.linspace(-0.0165, 0.0165, 7):
                p = T_world_box[:3, :3].T @ (origin + t * axis - T_world_box[:3, 3])
                assert np.all(np.abs(p) <= s.half + 1e-9), (s.name, t)


def test_the_omx_shapes_stay_within_its_published_reach(omx_check, omx):
    """ROBOTIS: reach 380 mm (from joint 2's axis to the tool point); the fingertips go 20.7 mm past it."""
    for q in omx.random_configurations(200, rng=3):
        P = omx_check.poses(q, 0.058)
        joint2 = omx.fk_frames(q)[2][:3, 3]
        for s, pose in zip(omx.shapes, P, strict=True):
            corners = pose[:3, 3] + s.radius * np.eye(3)  # a bound: the centre plus the shape's radius
            assert np.linalg.norm(pose[:3, 3] - joint2) + s.radius < 0.380 + 0.0207 + 0.04, s.name
            assert np.all(np.isfinite(corners))
    base = [s for s in omx.shapes if s.link == BASE]
    assert max(np.linalg.norm(s.pose[:2, 3]) + s.radius for s in base) < 0.05  # servo 1 on the base


@pytest.mark.parametrize("name", ["home", "zero"])
def test_the_omx_named_poses_are_clear_of_itself_and_the_table(omx_check, omx, name):
    for opening in (0.0, 0.03, 0.058):
        pairs, table = omx_check.distances(omx.pose(name), opening)
        assert min(pairs.values()) > MARGIN, min(pairs.items(), key=lambda kv: kv[1])
        assert min(table.values()) > MARGIN, min(table.items(), key=lambda kv: kv[1])


def test_the_omx_picks_from_the_table_in_front_of_it(omx_check, omx):
    """Pointing down (pitch pi/2) with the tool 50 mm above the table, 100 to 200 mm in front."""
    for x in (0.10, 0.15, 0.20):
        q = np.asarray(omx.ik([x, 0.0, 0.05], math.pi / 2).best)
        pairs, table = omx_check.distances(q, 0.03)
        assert min(pairs.values()) > MARGIN
        assert min(table.values()) > 0.02  # the fingertips reach 20.7 mm below the tool point


def test_the_omx_folded_into_itself_collides(omx_check):
    pairs, _ = omx_check.distances([0.0, 1.5, 1.4, 1.9], 0.03)
    hits = {k for k, d in pairs.items() if d < 0}
    assert ("bracket3", "gripper_servo") in hits
    assert all(
        any(n.startswith(("gripper", "finger", "servo4", "guide4", "bracket5", "plate5")) for n in k) for k in hits
    )


def test_only_the_wrist_and_gripper_fold_into_the_omx(omx_check, omx):
    """A sweep of in-limit configurations: every collision is the last link (servo 4, the gripper,
    the fingers) folding back into the links and base behind it; link 3 never reaches the base."""
    hits = set()
    for q in omx.random_configurations(400, rng=7):
        pairs, _ = omx_check.distances(q, 0.03)
        hits |= {k for k, d in pairs.items() if d < 0}
    assert hits
    late = ("gripper", "finger", "servo4", "guide4", "bracket5", "plate5", "frame4", "bracket4")
    assert all(any(n.startswith(late) for n in k) for k in hits), hits


def test_the_ur5e_shapes_are_clear_at_home_and_zero_and_round_the_base(tmp_path):
    r = robokin.load("ur5e")
    check = Checker(r)
    assert r.allowed_pairs and r.allowed_pairs[0][:2] == ("base", "shoulder_housing")
    for name in ("home", "zero"):
        pairs, table = check.distances(r.pose(name))
        assert min(pairs.values()) > MARGIN, min(pairs.items(), key=lambda kv: kv[1])
        assert min(table.values()) > MARGIN, min(table.items(), key=lambda kv: kv[1])
    # the allowed pair keeps its 2.8 mm at every configuration (why it is allowed)
    unchecked = Checker(robokin.Robot(r.name, r.chain, shapes=r.shapes))
    for q in r.random_configurations(20, rng=2):
        pairs, _ = unchecked.distances(q)
        assert pairs[("base", "shoulder_housing")] == pytest.approx(0.0028, abs=2e-4)
    base = next(s for s in r.shapes if s.name == "base")
    assert 2000 * base.half[0] == pytest.approx(151.0)  # datasheet footprint Ø 149 mm
    # a folded arm collides: the wrist against the upper arm
    pairs, _ = check.distances([0.0, -1.57, 2.9, 0.0, 0.0, 0.0])
    assert min(pairs.values()) < 0

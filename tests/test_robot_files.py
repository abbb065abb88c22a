from __future__ import annotations

import re

import pytest

import robokin

GOOD_JOINT = """
[[joint]]
name = "a"
axis = [0, 0, 1]
lower = -1
upper = 1
velocity = 1
"""


def write(tmp_path, text, name="r.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[robot\nname = 'x'", "not valid TOML"),
        ("[robot]\nname = 'x'\n", "at least one [[joint]]"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT + GOOD_JOINT, "used twice"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("lower = -1", "lower = 2"), "must be below the upper"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("[0, 0, 1]", "[0, 0, 0]"), "unit vector"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("[0, 0, 1]", "[0, 2, 0]"), "unit vector"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("velocity = 1", "velocity = nan"), "finite"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("upper = 1", "upper = 'pi/0'"), "not a number"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("upper = 1", "upper = '__import__(1)'"), "not a number"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("velocity = 1", ""), "missing 'velocity'"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("axis", "axes"), "unknown key 'axes'"),
        ("[robot]\nname = 'x'\nkinematics = 'dh'\n" + GOOD_JOINT.replace("axis = [0, 0, 1]\n", ""), "no [dh]"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT + "[poses]\nhome = [5]\n", "outside its limits"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT + "[poses]\nhome = [0, 0]\n", "list of 1 numbers"),
    ],
)
def test_malformed_robot_files_are_rejected_with_the_file_the_field_and_what_is_valid(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(robokin.RobotFileError, match=re.escape(words)) as e:
        robokin.load(p)
    assert str(p) in str(e.value)
    assert "\n" not in str(e.value)


def test_a_missing_robot_and_an_unknown_name_say_what_is_known(tmp_path):
    with pytest.raises(robokin.UnknownRobotError, match="omx"):
        robokin.load("no-such-robot")


def test_an_oversized_robot_file_is_refused_before_parsing(tmp_path):
    p = write(tmp_path, "# " + "x" * 2_000_000)
    with pytest.raises(robokin.RobotFileError, match="at most"):
        robokin.load(p)


@pytest.mark.parametrize(
    ("urdf", "words"),
    [
        ("<robot", "not well-formed"),
        ("<notrobot/>", "root element"),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='revolute'><parent link='a'/><child link='b'/></joint></robot>",
            "needs <limit",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='floating'><parent link='a'/><child link='b'/></joint></robot>",
            "floating joints",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/></joint>"
            "<joint name='k' type='continuous'><parent link='a'/><child link='c'/></joint></robot>",
            "2 end links",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/><axis xyz='0 0 0'/></joint></robot>",
            "zero length",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/>"
            "<origin xyz='0 nan 0'/></joint></robot>",
            "finite",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/></joint>"
            "<joint name='k' type='continuous'><parent link='b'/><child link='a'/></joint></robot>",
            "form a loop",
        ),
    ],
)
def test_malformed_urdf_files_are_rejected_with_the_element_and_what_is_valid(tmp_path, urdf, words):
    p = write(tmp_path, urdf, "r.urdf")
    with pytest.raises(robokin.RobotFileError, match=words):
        robokin.load(p)


def test_a_urdf_with_a_branch_needs_the_tool_named_and_then_loads(tmp_path):
    urdf = (
        "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='j' type='continuous'><parent link='a'/><child link='b'/><axis xyz='0 0 1'/></joint>"
        "<joint name='k' type='fixed'><parent link='a'/><child link='c'/></joint></robot>"
    )
    p = write(tmp_path, urdf, "r.urdf")
    arm = robokin.load(p, tool="b")
    assert arm.joint_names == ("j",)


# ---------------------------------------------------------------------- inertials, servos, payload

SERVO = """
[servo]
model = "test"
stall_torque = 4.1
no_load_speed = 4.8
supply_voltage = 12.0
pulses_per_turn = 4096
p_gain = 800
i_gain = 0
d_gain = 0
pwm_limit = 885
gear_ratio = 353.5
armature = 0.006
friction = 0.1
"""
INERTIAL = """
[[inertial]]
link = "a"
mass = 0.1
com = [0.01, 0, 0.02]
inertia = [1e-4, 1e-4, 1e-4, 0, 0, 0]
"""
HEAD = "[robot]\nname = 'x'\n" + GOOD_JOINT


def test_the_omx_carries_robotis_masses_and_xm430_servos():
    import numpy as np

    omx = robokin.load("omx")
    links = [i.link for i in omx.inertials]
    assert links == ["base", "joint1", "joint2", "joint3", "joint4", "joint4", "joint4"]  # + the two fingers
    total = sum(i.mass for i in omx.inertials)
    # ROBOTIS's URDF masses (592 g) and the fingers (2 g): the spec sheet's 0.70 kg includes parts the
    # URDF leaves out (cables, screws, the base plate), so "about 0.7 kg" to within 0.15 kg
    assert total == pytest.approx(0.594057319, abs=1e-9)
    assert abs(total - 0.70) < 0.15
    for i in omx.inertials:
        assert i.com.shape == (3,) and i.inertia.shape == (3, 3) and i.source
        assert np.allclose(i.inertia, i.inertia.T)
    assert len(omx.servos) == 4 and omx.gripper_servo is not None
    s = omx.servos[1]
    assert s is not None and s.model == "XM430-W350"
    assert s.stiffness == pytest.approx(4.1 * 800 / 128 * 4096 / (2 * np.pi) / 885)
    assert 18.5 < s.stiffness < 19.5  # the facts' rough check: about 19 N m/rad
    assert s.back_emf == pytest.approx(4.1 / (46 * 2 * np.pi / 60))
    assert s.available_torque(0.0) == pytest.approx(4.1)
    assert np.allclose(s.available_torque([-s.no_load_speed / 2, 0.0, 10.0]), [2.05, 4.1, 0.0])
    assert s.available_torque(np.zeros((2, 3))).shape == (2, 3)
    assert s.armature == pytest.approx(0.5e-7 * 353.5**2)
    assert set(s.sources) >= {"stall_torque", "armature", "friction"}
    ur = robokin.load("ur5e")
    assert ur.inertials == () and ur.servos == (None,) * 6 and ur.gripper_servo is None


def test_the_omx_urdf_and_robot_file_place_the_same_masses():
    import numpy as np

    from tests.conftest import DATA

    omx, urdf = robokin.load("omx"), robokin.load(DATA / "omx_x.urdf")
    assert len(urdf.inertials) == 5  # the test URDF has no fingers
    q = omx.random_configurations(20, rng=3)
    F_omx, F_urdf = omx.fk_frames(q), urdf.fk_frames(q)
    names = ["base", *omx.joint_names]
    for u, o in zip(urdf.inertials, omx.inertials[:5], strict=True):
        assert u.link == o.link and u.mass == o.mass
        k = names.index(u.link)
        for Fo, Fu in zip(F_omx[:, k], F_urdf[:, k], strict=True):  # the same point and tensor in the world
            assert np.allclose(Fo[:3, :3] @ o.com + Fo[:3, 3], Fu[:3, :3] @ u.com + Fu[:3, 3], atol=1e-12)
            R_o, R_u = Fo[:3, :3], Fu[:3, :3]
            assert np.allclose(R_o @ o.inertia @ R_o.T, R_u @ u.inertia @ R_u.T, atol=1e-15)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        (HEAD + INERTIAL.replace('link = "a"', 'link = "b"'), "[[inertial]] 1.link: expected one of base, a"),
        (HEAD + INERTIAL.replace("mass = 0.1", "mass = -0.1"), "[[inertial]] 1 (a).mass: must be from"),
        (HEAD + INERTIAL.replace("mass = 0.1\n", ""), "missing 'mass'"),
        (HEAD + INERTIAL.replace("[0.01, 0, 0.02]", "[0.01, 0]"), ".com: expected a list of 3 numbers"),
        (HEAD + INERTIAL.replace("[0.01, 0, 0.02]", "[0.01, 0, 1e3]"), ".com[2]: must be within"),
        (HEAD + INERTIAL.replace("1e-4, 1e-4, 1e-4", "1e-4, 1e-4, 3e-4"), "triangle inequality"),
        (HEAD + INERTIAL.replace("1e-4, 1e-4, 1e-4", "-1e-4, 1e-4, 1e-4"), "negative"),
        (HEAD + INERTIAL.replace("0, 0, 0]", "0, 0]"), ".inertia: expected a list of 6 numbers"),
        (HEAD + INERTIAL + "colour = 1\n", "unknown key 'colour'"),
        (HEAD + SERVO.replace("friction = 0.1\n", ""), "[servo]: missing 'friction'"),
        (HEAD + SERVO.replace("p_gain = 800", "p_gain = 800.0"), "[servo].p_gain: expected a whole number"),
        (HEAD + SERVO.replace("p_gain = 800", "p_gain = -1"), "[servo].p_gain: must be from 0"),
        (HEAD + SERVO.replace("stall_torque = 4.1", "stall_torque = 0"), "[servo].stall_torque: must be from"),
        (HEAD + SERVO.replace("armature = 0.006", "armature = nan"), "[servo].armature: expected a finite"),
        (HEAD + SERVO + "torque = 1\n", "[servo]: unknown key 'torque'"),
        (HEAD + SERVO + "[servo.b]\nfriction = 0.2\n", "[servo.b]: is not a joint of the robot"),
        (HEAD + SERVO + "[servo.a]\nfriction = -1\n", "[servo.a].friction: must be from 0"),
        (HEAD + SERVO + "[servo.sources]\nfrictions = 'x'\n", "'frictions' is not a [servo] field"),
    ],
)
def test_malformed_inertials_and_servos_are_rejected_naming_the_field(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(robokin.RobotFileError, match=re.escape(words)) as e:
        robokin.load(p)
    assert str(e.value).startswith(str(p)) and "\n" not in str(e.value)


def test_a_servo_override_changes_one_joint_and_its_sources(tmp_path):
    text = HEAD + GOOD_JOINT.replace('"a"', '"b"') + SERVO + "[servo.sources]\nfriction = 'guess'\n"
    text += "[servo.b]\nfriction = 0.3\nlatency = 2\n[servo.b.sources]\nfriction = 'measured'\n"
    r = robokin.load(write(tmp_path, text))
    a, b = r.servos
    assert a is not None and b is not None
    assert (a.friction, a.latency, a.sources["friction"]) == (0.1, 1, "guess")
    assert (b.friction, b.latency, b.sources["friction"]) == (0.3, 2, "measured")
    assert a.stall_torque == b.stall_torque == 4.1 and r.gripper_servo is None


def test_urdf_inertials_are_read_in_robokin_frames_and_checked(tmp_path):
    urdf = """<robot name="r"><link name="l0"/><link name="l1"><inertial>
      <origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/>
      <mass value="2"/><inertia ixx="1" iyy="2" izz="3" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="l2"><inertial><mass value="0.5"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>
      <joint name="j" type="revolute"><parent link="l0"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" velocity="1"/></joint>
      <joint name="f" type="fixed"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/></joint></robot>"""
    import numpy as np

    r = robokin.load(write(tmp_path, urdf, "r.urdf"))
    a, b = r.inertials
    assert (a.link, a.mass, b.link, b.mass) == ("j", 2.0, "j", 0.5)
    assert np.allclose(a.com, [0.1, 0, 0]) and np.allclose(np.diag(a.inertia), [2, 1, 3])
    assert np.allclose(b.com, [0, 0, 0.2])
    bad = urdf.replace('<mass value="2"/>', '<mass value="-2"/>')
    with pytest.raises(robokin.RobotFileError, match=re.escape("link 'l1' <inertial> mass: must be from")):
        robokin.load(write(tmp_path, bad, "bad.urdf"))
    bad = urdf.replace('izz="3"', 'izz="30"')
    with pytest.raises(robokin.RobotFileError, match=r"link 'l1' <inertial> inertia: .*triangle"):
        robokin.load(write(tmp_path, bad, "bad2.urdf"))


def test_with_payload_is_checked_and_kept_by_with_base():
    import math

    omx = robokin.load("omx")
    assert omx.payload == 0.0
    heavy = omx.with_payload(0.25)
    assert heavy.payload == 0.25 and omx.payload == 0.0 and heavy.with_payload(0).payload == 0.0
    moved = heavy.with_base((0, 0, 0))
    assert moved.payload == 0.25 and moved.inertials == omx.inertials and moved.servos == omx.servos
    for bad in (-0.1, math.nan, math.inf, 1e6, True, "1", None, 10**400):
        with pytest.raises(robokin.InputError, match="a payload") as e:
            omx.with_payload(bad)
        assert "\n" not in str(e.value)

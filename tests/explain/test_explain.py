"""robokin.explain: what it derives and shows must agree with the robot's own kinematics."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys

import numpy as np
import pytest
import sympy

import robokin
from robokin import explain
from robokin.chain import Chain
from tests.conftest import DATA

BOX = set("⎡⎢⎣⎤⎥⎦│─╱╲")


@pytest.fixture(scope="module")
def urdf() -> robokin.Robot:
    return robokin.load(DATA / "omx_x.urdf")


@pytest.fixture(scope="module")
def flipped(omx: robokin.Robot) -> robokin.Robot:
    """The OMX with joints 1, 3 and 4 turning the other way (axis signs -1, +1, -1, -1), no DH table."""
    joints = list(omx.chain.joints)
    for k in (0, 2, 3):
        joints[k] = dataclasses.replace(joints[k], axis=-joints[k].axis)
    chain = Chain(tuple(joints), omx.chain.base, omx.chain.tool, omx.chain.tool_name)
    return robokin.Robot("omx-flipped", chain)


@pytest.fixture(scope="module")
def omx_text(omx: robokin.Robot) -> str:
    return explain.render(omx)


def section(text: str, number: int) -> str:
    """The text of section ``number`` (from its heading to the next one)."""
    start = text.index(f"\n{number}. ")
    end = text.find(f"\n{number + 1}. ", start)
    return text[start : end if end >= 0 else len(text)]


def flat(text: str) -> str:
    """``text`` with line breaks and runs of spaces as single spaces (the output wraps long lines)."""
    return " ".join(text.split())


def wrapped(a: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(a, dtype=float)))


# ------------------------------------------------------------------------------------------ import
@pytest.mark.parametrize("module", ["robokin", "robokin.explain"])
def test_importing_robokin_does_not_import_sympy(module):
    code = f"import sys, {module}; assert 'sympy' not in sys.modules, 'sympy was imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------------------ forward
@pytest.mark.parametrize("name", ["omx", "ur5e", "urdf", "flipped"])
def test_the_derived_forward_kinematics_equals_robot_fk_at_20_random_configurations(name, request):
    robot = request.getfixturevalue(name)
    sc = explain.symbolic_chain(robot)
    f = sympy.lambdify(sc.q, sc.numeric(sc.T), "numpy")
    for q in robot.random_configurations(20, 7):
        np.testing.assert_allclose(np.array(f(*q), dtype=float), robot.fk(q), atol=1e-12, rtol=0)


@pytest.mark.parametrize("name", ["omx", "ur5e", "urdf"])
def test_the_product_of_the_shown_link_transforms_is_robot_fk(name, request):
    robot = request.getfixturevalue(name)
    sc = explain.symbolic_chain(robot)
    product = sc.base
    for M in [*sc.links, sc.tool]:
        product = product * M
    f = sympy.lambdify(sc.q, sc.numeric(product), "numpy")
    for q in robot.random_configurations(5, 11):
        np.testing.assert_allclose(np.array(f(*q), dtype=float), robot.fk(q), atol=1e-12, rtol=0)


def test_each_link_transform_depends_only_on_its_own_joint(ur5e):
    sc = explain.symbolic_chain(ur5e)
    for qi, M in zip(sc.q, sc.links, strict=True):
        assert M.free_symbols & set(sc.q) == {qi}


def test_the_omx_forward_kinematics_combines_the_pitch_joints_into_one_angle(omx):
    sc = explain.symbolic_chain(omx)
    _, q2, q3, q4 = sc.q
    assert sympy.cos(q2 + q3 + q4) in sc.T.atoms(sympy.cos)
    assert sympy.sin(q2 + q3 + q4) in sc.T.atoms(sympy.sin)
    # the DH offsets -phi (joint 2) and +phi (joint 3) cancel beyond link 2
    (phi,) = (s for s in sc.values if s.name == "phi")
    for t in sc.T.atoms(sympy.cos, sympy.sin):
        assert not (t.args[0].has(phi) and t.args[0].has(q3)), t


def test_the_dh_offset_is_named_after_the_link_geometry_it_comes_from(omx, omx_text):
    dx, _, dz = omx.chain.joints[2].origin[:3, 3]  # joint 3 sits at (dx, 0, dz) from joint 2
    named = explain.named_offsets(omx)
    assert len(named) == 1
    ((value, (_, note)),) = named.items()
    assert value == pytest.approx(math.atan2(dz, dx), abs=1e-12)
    assert note == f"atan2({dz:g}, {dx:g})"
    assert f"φ = {note} = {value:.6g} rad" in omx_text


# ------------------------------------------------------------------------------------------ closed form
def shown_solutions(arm, x: float, y: float, z: float, pitch: float) -> dict[str, np.ndarray]:
    """Evaluate, step by step, the closed-form equations explain shows, for every branch that reaches."""
    cf = explain.closed_form(arm)
    X, Y, Z, P = cf.inputs
    lo, hi = arm.reach
    out = {}
    for side, steps in (("front", cf.front), ("back", cf.back)):
        for e in (1.0, -1.0):
            env = {**cf.values, X: x, Y: y, Z: z, P: pitch, cf.elbow: e}
            for sym, expr in steps:
                args = sorted(expr.free_symbols, key=str)
                value = float(sympy.lambdify(args, expr, "math")(*(env[a] for a in args)))
                env[sym] = min(max(value, -1.0), 1.0) if sym.name == "c" else value  # c is clipped
            D = env[sympy.Symbol("D")]
            if not lo - 1e-10 <= D <= hi + 1e-10:
                continue
            up = 1.0 if env[sympy.Symbol("r_w")] >= 0 else -1.0
            branch = f"{side}, elbow {'up' if e == up else 'down'}"
            out[branch] = np.array([env[sympy.Symbol(f"q_{k}")] for k in range(1, 5)])
    return out


def assert_shown_equations_solve_like_robot_ik(robot, target, pitch):
    res = robot.ik(target, pitch)
    shown = shown_solutions(robot.planar, *target, pitch)
    assert sorted(shown) == sorted(s.branch for s in res.solutions)
    for s in res.solutions:
        np.testing.assert_allclose(wrapped(shown[s.branch] - s.q), 0.0, atol=1e-9)
    return res


@pytest.mark.parametrize("name", ["omx", "flipped"])
def test_the_closed_form_equations_shown_give_the_solutions_of_robot_ik(name, request):
    robot = request.getfixturevalue(name)
    for q in robot.random_configurations(6, 5):
        T = robot.fk(q)
        res = assert_shown_equations_solve_like_robot_ik(robot, T[:3, 3], float(robot.pitch(q)))
        assert any(np.allclose(wrapped(s.q - q), 0.0, atol=1e-9) for s in res.solutions)


def test_the_closed_form_equations_shown_reach_back_over_the_base_like_robot_ik(omx):
    q_back = np.array([0.3, -0.9, -0.1, -1.2])  # leaning back over the base, tool pitched up
    T = omx.fk(q_back)
    res = assert_shown_equations_solve_like_robot_ik(omx, T[:3, 3], float(omx.pitch(q_back)))
    assert res.best is not None
    assert res.solutions[res.best_index].branch.startswith("back")
    np.testing.assert_allclose(res.best, q_back, atol=1e-9)


@pytest.mark.parametrize(
    ("name", "shown"), [("omx", "q₂ + q₃ + q₄"), ("flipped", "q₂ - q₃ - q₄")], ids=["omx", "flipped"]
)
def test_the_pitch_relation_uses_the_arms_own_axis_signs(name, shown, request):
    robot = request.getfixturevalue(name)
    cf = explain.closed_form(robot.planar)
    pitch = cf.pitch[1].xreplace({s: v for s, v in cf.values.items()})
    f = sympy.lambdify(sympy.symbols("q_1:5"), pitch, "math")
    for q in robot.random_configurations(10, 3):
        assert wrapped(f(*q) - robot.pitch(q)) == pytest.approx(0.0, abs=1e-12)
    assert re.search(rf"^pitch = .* = {re.escape(shown)}\b", explain.render(robot), re.MULTILINE)


def test_the_closed_form_is_written_with_the_arms_own_numbers(omx, omx_text):
    ik = section(omx_text, 4)
    arm = omx.planar
    assert "atan2(y, x - " + f"{arm.x1:.4g})" in ik
    assert "atan2(y, x - " + f"{arm.x1:.4g}) + π" in ik  # the back branch
    for length in (arm.L2, arm.L3, arm.L4):
        assert f"{length:.4g}" in ik
    assert f"{arm.reach[1]:.4g} m" in ik


# ------------------------------------------------------------------------------------------ render
def test_render_shows_every_section_for_the_omx(omx_text):
    for heading in (
        "1. DH table",
        "2. Link transforms",
        "3. Forward kinematics",
        "4. Closed-form inverse kinematics",
        "pitch = +π/2 means the tool points straight down",
    ):
        assert heading in omx_text
    assert "\x1b" not in omx_text  # no ANSI codes


def test_the_dh_table_has_one_row_per_joint_with_its_offset(omx, omx_text):
    rows = [
        line.split() for line in section(omx_text, 1).splitlines() if line.split()[:1] in ([n] for n in omx.joint_names)
    ]
    assert [r[0] for r in rows] == list(omx.joint_names)
    assert rows[0][1:] == ["q₁", "0.0595", "0", "-π/2"]
    assert rows[1][1:4] == ["q₂", "-", "φ"]
    assert rows[2][1:4] == ["q₃", "+", "φ"]


def numeric_matrices(text: str) -> dict[str, np.ndarray]:
    """The evaluated matrices of section 5, by label."""
    lines = section(text, 5).splitlines()
    out = {}
    for i, line in enumerate(lines):
        m = re.match(r"^(T\[[^\]]+\](?:\(q\))?) = ⎢", line)
        if m:
            rows = [re.findall(r"-?\d+\.\d+", re.split("[⎡⎢⎣]", row, maxsplit=1)[1]) for row in lines[i - 1 : i + 3]]
            out[m.group(1)] = np.array(rows, dtype=float)
    return out


def test_render_with_q_prints_matrices_whose_numbers_are_robot_fk(omx):
    q = [0.4, -0.7, 0.5, 0.9]
    text = explain.render(omx, q)
    shown = numeric_matrices(text)
    np.testing.assert_allclose(shown["T[world→tool](q)"], omx.fk(q), atol=1e-6)
    product = shown["T[world→0]"]
    for i in range(1, omx.dof + 1):
        product = product @ shown[f"T[{i - 1}→{i}](q)"]
    np.testing.assert_allclose(product @ shown["T[4→tool]"], omx.fk(q), atol=1e-5)
    assert "✓ equals robot.fk(q)" in section(text, 5)


def test_latex_output_has_the_same_sections_as_latex_matrices_and_only_ascii(omx):
    tex = explain.render(omx, [0.1, -0.5, 0.3, 0.2], latex=True)
    assert re.search(r"\\begin\{[a-z]*matrix\}", tex)
    assert not BOX & set(tex)
    assert tex.isascii()
    assert tex.count(r"\subsection*{") == 6  # the title and five sections
    assert tex.count(r"\[") == tex.count(r"\]")
    assert tex.count(r"\begin{tabular}") == tex.count(r"\end{tabular}") == 1
    assert r"q_{2} - \phi" in tex


def test_the_ur5e_says_why_it_has_no_closed_form_and_that_ik_is_numeric(ur5e):
    text = explain.render(ur5e)
    ik = section(text, 4)
    assert ur5e.no_closed_form in flat(ik)
    assert "inverse kinematics is numeric" in flat(ik)
    assert "not a full sympy simplify" in flat(section(text, 3))


def test_a_urdf_robot_is_explained_from_its_joints(urdf):
    text = explain.render(urdf, [0.0] * urdf.dof)
    model = section(text, 1)
    assert "no DH table" in model
    assert sum(line.split()[:1] == [n] for line in model.splitlines() for n in urdf.joint_names) == urdf.dof
    assert "4. Closed-form inverse kinematics" in text
    np.testing.assert_allclose(numeric_matrices(text)["T[world→tool](q)"], urdf.fk([0.0] * urdf.dof), atol=1e-6)


def test_render_rejects_joint_values_of_the_wrong_length(omx):
    with pytest.raises(robokin.InputError, match="4 finite joint values"):
        explain.render(omx, [0.0, 0.0])

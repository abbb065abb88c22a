"""IK of targets far beyond reach (1e308 m) and of targets the numeric search misses (issue 13):
one line through the CLI with the unreachable exit code, short numbers, no NumPy warning, and
every number in the message checked against an independent computation."""

from __future__ import annotations

import json
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.cli.main import main


@pytest.fixture(autouse=True)
def _own_state(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path / "state"))
    monkeypatch.delenv("ROBOKIN_DEBUG", raising=False)


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """``robokin ARGS`` in this process with every warning an error: (exit code, stdout, stderr)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def unreachable_line(code: int, err: str) -> str:
    assert code == 3, (code, err)
    assert err.count("\n") == 1 and err.startswith("robokin: error: "), err
    assert "internal error" not in err and "Warning" not in err and "inf" not in err and "nan" not in err
    assert not re.search(r"\d{7,}", err), err  # short numbers: no 1e308 written out in full
    return err.strip()


def lengths(text: str) -> list[float]:
    """Every "<number> mm" or "<number> m" in ``text``, in metres."""
    return [float(v) * (1e-3 if u == "mm" else 1.0) for v, u in re.findall(r"([-0-9.e+]+) (mm|m)\b", text)]


def reach_by_hand(arm: robokin.Robot) -> tuple[np.ndarray, float]:
    """Joint 1's position and the sum of the link offsets after it and the tool's (every joint revolute)."""
    c = arm.fk_frames(np.zeros(arm.dof))[1, :3, 3]  # joint 1's frame: q1 turns about an axis through it
    offsets = [j.origin[:3, 3] for j in arm.chain.joints[1:]] + [arm.chain.tool[:3, 3]]
    return c, float(sum(math.hypot(*o) for o in offsets))


OMX_REACH = 0.0595 + math.hypot(0.024, 0.128) + 0.124 + 0.126  # omx.toml: joint2..4 offsets and the tool


@pytest.mark.parametrize(
    ("robot", "target"),
    [
        ("omx", (1e308, 0.0, 0.0)),
        ("omx", (0.2, 0.0, 1e300)),
        ("ur5e", (1e308, 0.0, 0.0)),
        ("omx", (-1.7e308, 1.7e308, 0.0)),
    ],
)
def test_a_position_target_far_beyond_reach_is_one_line_with_short_numbers(
    capsys: pytest.CaptureFixture[str], robot: str, target: tuple[float, float, float]
) -> None:
    code, out, err = cli(capsys, "--robot", robot, "ik", "--position", *map(repr, target), "--json")
    msg = unreachable_line(code, err)
    assert " m is beyond reach: it lies " in msg and "so every configuration misses it by" in msg, msg
    data = json.loads(out)  # strict JSON: no Infinity
    assert data["success"] is False and data["reason"] == msg.removeprefix("robokin: error: ")
    arm = robokin.load(robot)
    q = np.array(data["q"])
    assert np.all(np.isfinite(q)) and arm.check_limits(q) == ()
    c, reach = reach_by_hand(arm)
    shown_reach = lengths(msg)[1]
    assert shown_reach == pytest.approx(reach, rel=2e-3)
    if robot == "omx":
        assert reach == pytest.approx(OMX_REACH, rel=1e-12)
    # the bound holds: no configuration takes the tool farther from joint 1
    P = arm.fk(arm.random_configurations(20000, rng=2))[:, :3, 3]
    assert np.max(np.linalg.norm(P - c, axis=1)) <= reach * (1 + 1e-12)
    t = np.array(target)
    if np.all(np.isfinite(t - c)) and math.isfinite(math.hypot(*(t - c))):
        d = math.hypot(*(t - c))
        assert lengths(msg)[0] == pytest.approx(d, rel=1e-3)
        assert data["residual_position_m"] == pytest.approx(math.hypot(*(t - arm.fk(q)[:3, 3])), rel=1e-9)
    else:
        assert "more than 1.8e+308 m" in msg


def test_a_position_and_pitch_target_at_1e308_m_through_the_closed_form_is_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, _, err = cli(capsys, "ik", "1e308", "0", "0", "90", "--deg")
    msg = unreachable_line(code, err)
    assert "is 1e+308 m beyond reach at pitch 90.0°" in msg, msg
    code, _, err = cli(capsys, "ik", "1e308", "0", "0", "90", "--deg", "--solver", "numeric")
    assert "m is beyond reach" in unreachable_line(code, err)


def test_a_target_just_beyond_reach_is_searched_and_says_how_close_the_search_came(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = cli(capsys, "ik", "--position", "0.5", "0.5", "0.5", "--json")
    msg = unreachable_line(code, err)
    data = json.loads(out)
    assert data["restarts"] == 30 and data["iterations"] > 0  # a real search, not skipped
    arm = robokin.load("omx")
    c, reach = reach_by_hand(arm)
    d, shown_reach, closest = lengths(msg.split(" m is beyond reach")[1])
    assert d == pytest.approx(math.dist((0.5, 0.5, 0.5), c), rel=1e-3)
    assert shown_reach == pytest.approx(reach, rel=2e-3)
    miss = math.dist((0.5, 0.5, 0.5), arm.fk(data["q"])[:3, 3])
    assert "the closest configuration found misses it by" in msg
    assert closest == pytest.approx(miss, rel=2e-3) and miss >= d - reach


_NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _numbers_in(text: str) -> list[float]:
    return [float(m) for m in _NUMBER.findall(text)]


def test_a_batch_mixing_hopeless_far_and_reachable_targets_agrees_with_the_single_solves() -> None:
    arm = robokin.load("ur5e")
    Q = arm.random_configurations(6, rng=3)
    P = arm.fk(Q)[:, :3, 3]
    P[1] = [1e308, 0.0, 0.0]
    P[3] = [1.2, 0.8, 0.1]  # 1.4 m out: beyond reach, still searched
    P[4] = [0.0, -1.7e308, 1.7e308]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = arm.ik_numeric_batch(P, mask="position")
        singles = [arm.ik(p.tolist(), mask="position") for p in P]
    np.testing.assert_array_equal(b.success, [True, False, True, False, False, True])
    for i, r in enumerate(singles):
        assert r.success == b.success[i]
        np.testing.assert_allclose(b.q[i], r.q, atol=1e-9)
        if r.success:
            np.testing.assert_allclose(arm.fk(b.q[i])[:3, 3], P[i], atol=1e-9)
            assert b.reason(i) is None
        else:
            single = (r.reason or "").replace("the target (", f"target {i} (", 1)
            if i in (1, 4):  # hopeless: the text follows from the target alone
                assert b.reason(i) == single
            else:  # searched: the same words; its numbers may differ in a last digit across code paths
                assert _NUMBER.sub("#", b.reason(i) or "") == _NUMBER.sub("#", single)
                got, want = (_numbers_in(t) for t in (b.reason(i) or "", single))
                np.testing.assert_allclose(got, want, rtol=1e-2)
    assert np.all(np.isfinite(b.residual_position_m))
    with pytest.raises(robokin.UnreachableError, match=re.escape("target 1 (1e+308, 0, 0) m is beyond reach")):
        b.require()


# position + pitch targets of the OMX the numeric search misses with its default 30 restarts on
# this machine, though each has an exact solution within the limits (the closed form's)
MISSED = [
    (0.2166046979061996, -0.14175849572756788, 0.27268525536253946, -1.6104558710206704),
    (-0.1390310768004049, 0.3388164464493426, 0.14083856806264572, 3.115784342394446),
    (-0.1505421909182523, -0.12668582720286842, 0.25561825932820265, -1.8991666049033769),
]


def test_a_target_the_search_misses_says_what_is_known_and_more_restarts_find_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    arm = robokin.load("omx")
    missed = 0
    for x, y, z, w in MISSED:
        # an independent method: the closed form has a solution within the limits
        exact = arm.ik([x, y, z], w, solver="closed-form").require()
        np.testing.assert_allclose(arm.fk(exact)[:3, 3], [x, y, z], atol=1e-12)
        code, out, err = cli(capsys, "ik", *map(repr, (x, y, z, w)), "--solver", "numeric", "--json")
        data = json.loads(out)
        if code == 0:  # another CPU's rounding may find it: then it is right
            np.testing.assert_allclose(arm.fk(data["q"])[:3, 3], [x, y, z], atol=1e-9)
            continue
        missed += 1
        msg = unreachable_line(code, err)
        assert msg.startswith(
            "robokin: error: no configuration found within the joint limits that reaches the target to 1e-09 m "
            "and 1e-09 rad in 31 starts ("
        ), msg
        assert msg.endswith("; more restarts may find one"), msg
        assert "beyond reach" not in msg
        # the numbers shown are those of the closest configuration, by FK
        q = np.array(data["q"])
        ep = math.dist(arm.fk(q)[:3, 3], (x, y, z))
        eo = abs(math.remainder(float(arm.pitch(q)) - w, 2 * math.pi))
        mm, deg = re.search(r"misses it by ([0-9.e+-]+) mm and ([0-9.e+-]+)°", msg).groups()  # type: ignore[union-attr]
        assert float(mm) == pytest.approx(ep * 1000, rel=6e-3) and float(deg) == pytest.approx(
            math.degrees(eo), rel=6e-3
        )
        # and more restarts find one
        more = arm.ik([x, y, z], w, solver="numeric", restarts=200)
        assert more.success, more.reason
        np.testing.assert_allclose(arm.fk(more.q)[:3, 3], [x, y, z], atol=1e-9)
        assert abs(math.remainder(float(arm.pitch(more.q)) - w, 2 * math.pi)) <= 1e-9
    assert missed >= 1  # the wording was seen at least once


def test_the_batch_says_the_same_for_a_missed_target() -> None:
    arm = robokin.load("omx")
    P = np.array([m[:3] for m in MISSED])
    W = np.array([m[3] for m in MISSED])
    b = arm.ik_numeric_batch(P, W)
    for i in np.flatnonzero(~b.success).tolist():
        why = b.reason(i) or ""
        assert why.startswith(f"no configuration found within the joint limits that reaches target {i} to 1e-09 m")
        assert f"in {int(b.restarts[i]) + 1} starts" in why and why.endswith("more restarts may find one")
        assert f"{b.residual_position_m[i] * 1000:.3g} mm" in why
    if not b.success.all():
        with pytest.raises(robokin.UnreachableError, match="more restarts may find one"):
            b.require()
    assert not b.success.all()

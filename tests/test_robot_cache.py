"""The built-in robot files' cache (robokin._robot_cache): loading ``omx`` by name needs no TOML
parser, and gives what parsing the file gives; ``robokin fk`` of a built-in robot needs no NumPy,
and its kinematics there are the library's. The cache is checked against tomllib itself, its
kinematics against the robot the library loads, and the whole module against what the generator
writes now."""

from __future__ import annotations

import math
import os
import tomllib

import numpy as np
import pytest

from robokin import _robot_cache, builtin_fk, robotfile
from robokin.angles import wrap
from robokin.loader import builtin_models, load

STALE = "the cache is out of date: run python -m robokin.robotfile"


@pytest.mark.parametrize("name", sorted(builtin_models()))
def test_the_cache_holds_each_built_in_file_as_tomllib_parses_it_now(name):
    path = builtin_models()[name]
    text = path.read_text(encoding="utf-8")
    fingerprint, data = _robot_cache.FILES[path.name]
    assert fingerprint == builtin_fk.fingerprint(text), STALE
    assert repr(data()) == repr(tomllib.loads(text)), STALE  # repr: int vs float and -0.0 count
    assert data() is not data()  # a fresh copy each time: nothing a load changes is kept


def test_every_built_in_file_is_in_the_cache():
    files = sorted(p.name for p in builtin_models().values())
    assert sorted(_robot_cache.FILES) == files, "a robot file was added or removed: run python -m robokin.robotfile"
    assert sorted(_robot_cache.KINEMATICS) == files, "a robot file was added or removed: remake the cache"


def test_the_cache_module_is_what_the_generator_writes_now():
    """Every byte, the kinematics included: a change to a robot file, to the parser or to the code
    generator's walk (robokin.chain_codegen) that changes them makes the cache stale."""
    with open(robotfile.CACHE_MODULE, encoding="utf-8") as f:
        assert f.read() == robotfile.built_in_cache_source(), STALE


@pytest.mark.parametrize("name", sorted(builtin_models()))
def test_the_caches_kinematics_are_the_loaded_robots(name):
    robot = load(name)
    kin = builtin_fk.built_in(name)
    assert kin is not None
    assert kin.name == robot.name == name
    assert kin.joint_names == robot.joint_names
    assert kin.revolute == tuple(j.kind == "revolute" for j in robot.chain.joints)
    assert kin.bounds == robot.chain.bounds
    assert kin.tool_name == robot.chain.tool_name
    rng = np.random.default_rng(7)
    qs = robot.random_configurations(300, rng=rng).tolist()
    qs += [robot.lower.tolist(), robot.upper.tolist(), [0.0] * robot.dof]
    qs += rng.uniform(-50.0, 50.0, size=(50, robot.dof)).tolist()  # beyond the limits: still the same kinematics
    arm = robot.planar
    assert (kin.raw_pitch is None) == (arm is None)
    for q in qs:
        T = kin.fk(q)
        assert isinstance(T, tuple) and len(T) == 16 and all(type(v) is float for v in T)
        np.testing.assert_allclose(np.array(T).reshape(4, 4), robot.fk(q), rtol=0, atol=1e-12)
        assert kin.within_limits(q) == (robot.check_limits(q) == ())
        if arm is not None:
            assert kin.pitch(q) == pytest.approx(float(arm.pitch(q)), abs=1e-12)


def test_the_pitch_wraps_as_the_closed_form_does():
    arm, kin = load("omx").planar, builtin_fk.built_in("omx")
    assert arm is not None and kin is not None
    values = [0.0, -0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 7.0, -7.0, 1e6, -1e6, 1e300, 2 * math.pi]
    values += np.random.default_rng(3).uniform(-100, 100, 500).tolist()
    for a in values:
        q = [0.0, a, 0.0, 0.0]
        assert kin.pitch(q) == arm.pitch(q), a  # the same arithmetic: equal, not only close
        assert -math.pi < wrap(a) <= math.pi


def parses(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The texts tomllib.loads is given from now on."""
    seen: list[str] = []
    real = tomllib.loads

    def spy(text: str, **kw: object) -> dict[str, object]:
        seen.append(text)
        return real(text)

    monkeypatch.setattr(tomllib, "loads", spy)
    return seen


def test_a_built_in_robot_comes_from_the_cache_and_equals_the_parsed_file(monkeypatch):
    path = str(builtin_models()["omx"])
    seen = parses(monkeypatch)
    cached = robotfile.read_robot_file(path)
    assert seen == []
    with open(path, encoding="utf-8") as f:
        parsed = robotfile.parse_robot(tomllib.loads(f.read()), path)
    q = np.random.default_rng(5).uniform(-1.5, 1.5, size=(50, 4))
    np.testing.assert_allclose(cached.fk(q), parsed.fk(q), rtol=0, atol=1e-15)
    assert repr(cached) == repr(parsed)  # every field: joints, shapes, inertials, servos, poses, ...


def test_an_edited_built_in_file_or_a_copy_elsewhere_is_parsed(monkeypatch, tmp_path):
    path = str(builtin_models()["omx"])
    fingerprint, data = _robot_cache.FILES["omx.toml"]
    seen = parses(monkeypatch)
    monkeypatch.setitem(_robot_cache.FILES, "omx.toml", ((fingerprint[0], fingerprint[1] ^ 1, fingerprint[2]), data))
    robotfile.read_robot_file(path)
    assert len(seen) == 1  # the fingerprint no longer matches: the file is parsed
    monkeypatch.setitem(_robot_cache.FILES, "omx.toml", (fingerprint, data))
    copy = tmp_path / "omx.toml"
    with open(path, encoding="utf-8") as f:
        copy.write_text(f.read(), encoding="utf-8")
    robotfile.load_robot_file(copy)
    assert len(seen) == 2 and os.path.dirname(str(copy)) != robotfile.BUILT_IN_DIR

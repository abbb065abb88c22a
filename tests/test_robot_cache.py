"""The built-in robot files' cache (robokin._robot_cache): loading ``omx`` by name needs no TOML
parser, and gives what parsing the file gives. The cache is checked against tomllib itself."""

from __future__ import annotations

import os
import tomllib

import numpy as np
import pytest

from robokin import _robot_cache, robotfile
from robokin.loader import builtin_models


@pytest.mark.parametrize("name", sorted(builtin_models()))
def test_the_cache_holds_each_built_in_file_as_tomllib_parses_it_now(name):
    path = builtin_models()[name]
    text = path.read_text(encoding="utf-8")
    fingerprint, data = _robot_cache.FILES[path.name]
    stale = "the cache is out of date: run python -m robokin.robotfile"
    assert fingerprint == robotfile._fingerprint(text), stale
    assert repr(data()) == repr(tomllib.loads(text)), stale  # repr: int vs float and -0.0 count
    assert data() is not data()  # a fresh copy each time: nothing a load changes is kept


def test_every_built_in_file_is_in_the_cache():
    files = sorted(p.name for p in builtin_models().values())
    assert sorted(_robot_cache.FILES) == files, "a robot file was added or removed: run python -m robokin.robotfile"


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

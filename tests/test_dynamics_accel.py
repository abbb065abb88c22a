"""The compiled inverse dynamics (numba, robokin._numba_dynamics) against the NumPy
reference of robokin.dynamics: the same torques (1e-12 of each sample's largest) on thousands of
random motions of the OMX, the UR5e and a robot with a prismatic joint, with payloads, armature and
a turned gravity; and the switch (robokin.accel) that picks the path. CI installs the
fast extra: nothing here is skipped without it."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import robokin
from robokin import _numba_dynamics as nd
from robokin import accel, dynamics
from robokin.dynamics import inverse_dynamics
from robokin.errors import InputError
from robokin.model import Inertial
from robokin.motion.torque import needed_torques, predicted_path
from robokin.motion.trajectory import plan_joint_move

TOL = 1e-12
N = 3000

TRACK = """
[robot]
name = "track"

[[joint]]
name = "rail"
type = "prismatic"
xyz = [0.1, 0.0, 0.05]
axis = [1, 0, 0]
lower = -0.5
upper = 0.5
velocity = 1.0
acceleration = 2.0

[[joint]]
name = "yaw"
xyz = [0.0, 0.02, 0.1]
axis = [0, 0, 1]
lower = -3
upper = 3
velocity = 3.0
acceleration = 6.0

[[joint]]
name = "lift"
type = "prismatic"
xyz = [0.05, 0.0, 0.0]
axis = [0, 0.6, 0.8]
lower = -0.2
upper = 0.2
velocity = 1.0
acceleration = 2.0

[[joint]]
name = "pitch"
xyz = [0.1, 0.0, 0.0]
axis = [0, 1, 0]
lower = -2
upper = 2
velocity = 3.0
acceleration = 6.0

[tool]
name = "tip"
xyz = [0.08, 0.01, 0.0]

[[inertial]]
link = "rail"
mass = 2.0
com = [0.01, 0.0, 0.03]
inertia = [0.01, 0.02, 0.015, 0.001, -0.002, 0.0005]

[[inertial]]
link = "yaw"
mass = 0.7
com = [0.02, 0.01, 0.05]
inertia = [0.003, 0.004, 0.002, 0.0002, 0.0001, -0.0003]

[[inertial]]
link = "lift"
mass = 0.4
com = [0.03, -0.01, 0.0]
inertia = [0.001, 0.002, 0.0015, 0.0, 0.0001, 0.0]

[[inertial]]
link = "pitch"
mass = 0.2
com = [0.04, 0.0, 0.01]
inertia = [0.0002, 0.0004, 0.0003, 0.00001, 0.0, 0.00002]
"""


@pytest.fixture
def compiled() -> Iterator[None]:
    accel.use(True)
    try:
        yield
    finally:
        accel.use(None)


def both(robot: robokin.Robot, *args: Any, **kw: Any) -> tuple[np.ndarray, np.ndarray]:
    """``inverse_dynamics`` by NumPy, then compiled."""
    try:
        accel.use(False)
        ref = inverse_dynamics(robot, *args, **kw)
        accel.use(True)
        got = inverse_dynamics(robot, *args, **kw)
    finally:
        accel.use(None)
    return ref, got


def close(got: np.ndarray, ref: np.ndarray) -> float:
    """The largest difference relative to the largest torque of its sample (never bit for bit)."""
    assert got.shape == ref.shape
    scale = np.maximum(np.abs(ref).max(axis=-1, keepdims=True), 1e-12)
    worst = float(np.max(np.abs(got - ref) / scale))
    assert worst < TOL, worst
    return worst


def random_motion(robot: robokin.Robot, count: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = robot.random_configurations(count, rng)
    return q, rng.uniform(-5.0, 5.0, (count, robot.dof)), rng.uniform(-30.0, 30.0, (count, robot.dof))


def _ur5e_with_inertials(seed: int) -> robokin.Robot:
    """The UR5e (its file gives no inertials) with a random rigid body on every link."""
    ur = robokin.load("ur5e")
    rng = np.random.default_rng(seed)
    parts = []
    for name in ur.joint_names:
        A = rng.normal(size=(3, 3))
        inertia = 0.05 * (A @ A.T + np.eye(3))  # symmetric positive definite
        parts.append(Inertial(name, float(rng.uniform(0.5, 4.0)), rng.uniform(-0.1, 0.1, 3), inertia, "test"))
    return dataclasses.replace(ur, inertials=tuple(parts))


def _track(tmp_path: Path) -> robokin.Robot:
    path = tmp_path / "track.toml"
    path.write_text(TRACK, encoding="utf-8")
    robot = robokin.load(path)
    assert [j.kind for j in robot.chain.joints] == ["prismatic", "revolute", "prismatic", "revolute"]
    return robot


@pytest.mark.parametrize("payload", [None, 0.0, 0.3])
def test_the_omx_gets_numpys_torques(payload: float | None) -> None:
    omx = robokin.load("omx")
    q, qd, qdd = random_motion(omx, N, 1)
    ref, got = both(omx, q, qd, qdd, payload=payload)
    assert np.abs(ref).max() > 0.5  # the motions are not trivially small
    close(got, ref)
    ref, got = both(omx, q, qd, qdd, payload=payload, armature=False)
    close(got, ref)


@pytest.mark.parametrize("payload", [0.0, 5.0])
def test_the_ur5e_gets_numpys_torques(payload: float) -> None:
    ur = robokin.load("ur5e")
    q, qd, qdd = random_motion(ur, N, 2)
    ref, got = both(ur, q, qd, qdd, payload=payload)  # no inertials: the payload alone
    close(got, ref)
    if payload:
        assert np.abs(ref).max() > 1.0
    heavy = _ur5e_with_inertials(3)
    ref, got = both(heavy, q, qd, qdd, payload=payload)
    assert np.abs(ref).max() > 10.0
    close(got, ref)


def test_prismatic_joints_get_numpys_forces(tmp_path: Path) -> None:
    robot = _track(tmp_path)
    q, qd, qdd = random_motion(robot, N, 4)
    for payload in (0.0, 1.5):
        ref, got = both(robot, q, qd, qdd, payload=payload)
        assert np.abs(ref).max() > 1.0
        close(got, ref)


def test_a_turned_gravity_and_broadcast_shapes_give_numpys_torques() -> None:
    omx = robokin.load("omx")
    q, qd, qdd = random_motion(omx, 24, 5)
    g = (1.2, -3.0, -9.0)
    ref, got = both(omx, q.reshape(2, 3, 4, 4), qd.reshape(2, 3, 4, 4), qdd.reshape(2, 3, 4, 4), gravity=g, payload=0.2)
    assert got.shape == (2, 3, 4, 4)
    close(got, ref)
    ref, got = both(omx, q[0], qd[:5], 0.0 * qdd[0])  # one configuration against five velocities
    assert got.shape == (5, 4)
    close(got, ref)
    ref, got = both(omx, q[0], qd[0], qdd[0])
    assert got.shape == (4,)
    close(got, ref)
    ref, got = both(omx, q[:0], qd[:0], qdd[:0])
    assert got.shape == (0, 4)


def test_the_kernel_itself_matches_numpy_on_the_wrappers_inputs() -> None:
    """rnea called directly with the frames and bodies (what inverse_dynamics hands it)."""
    omx = robokin.load("omx")
    q, qd, qdd = random_motion(omx, 500, 6)
    bodies = dynamics.link_bodies(omx, 0.1)
    axes = np.array([j.axis for j in omx.chain.joints], dtype=float)
    arm = np.array([s.armature for s in omx.servos], dtype=float)
    frames, g, prismatic = omx.fk_frames(q), np.array(dynamics.GRAVITY), np.zeros(4, bool)
    got = nd.rnea(frames, qd, qdd, bodies.mass, bodies.com, bodies.inertia, axes, prismatic, g, arm)
    accel.use(False)
    try:
        close(got, inverse_dynamics(omx, q, qd, qdd, payload=0.1))
    finally:
        accel.use(None)


def test_bad_input_is_the_same_input_error_with_the_accelerator_on(compiled: None) -> None:
    omx = robokin.load("omx")
    with pytest.raises(InputError, match="broadcast"):
        inverse_dynamics(omx, np.zeros((3, 4)), np.zeros((2, 4)), 0.0 * np.ones(4))
    with pytest.raises(InputError, match="gravity"):
        inverse_dynamics(omx, np.zeros(4), np.zeros(4), np.zeros(4), gravity=(0, 0))
    with pytest.raises(InputError, match="payload"):
        inverse_dynamics(omx, np.zeros(4), np.zeros(4), np.zeros(4), payload=-1.0)
    with pytest.raises(InputError):
        inverse_dynamics(omx, np.zeros(4), np.full(4, np.nan), np.zeros(4))


def _spy(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count the compiled kernel's calls (and still run it)."""
    calls: list[int] = []
    real = nd.rnea

    class Module:
        @staticmethod
        def rnea(*args: Any) -> Any:
            calls.append(len(args[1]))
            return real(*args)

    monkeypatch.setattr(accel, "dynamics", lambda: Module)
    return calls


def test_the_compiled_path_is_taken_when_the_accelerator_is_on(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _spy(monkeypatch)
    omx = robokin.load("omx")
    q, qd, qdd = random_motion(omx, 7, 7)
    accel.use(True)
    try:
        inverse_dynamics(omx, q, qd, qdd)
        assert calls == [7]
        traj = plan_joint_move(omx, omx.pose("home"), [0.5, 0.2, 0.3, 0.1])
        needed_torques(omx, traj)  # what the torque check and the predicted path use
        assert calls[-1] == len(traj.t)
        before = len(calls)
        predicted_path(omx, traj)
        assert len(calls) > before and len(traj.t) in calls[before:]
        before = len(calls)
        accel.use(False)
        inverse_dynamics(omx, q, qd, qdd)
        predicted_path(omx, traj)
        assert len(calls) == before  # off: NumPy
    finally:
        accel.use(None)


def test_the_environment_switches_it(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _spy(monkeypatch)
    omx = robokin.load("omx")
    monkeypatch.setattr(accel, "_spent", 0.0)
    monkeypatch.setenv(accel.ENV, "0")
    inverse_dynamics(omx, np.zeros(4), np.zeros(4), np.zeros(4))
    assert calls == []
    monkeypatch.setenv(accel.ENV, "1")
    inverse_dynamics(omx, np.zeros(4), np.zeros(4), np.zeros(4))
    assert calls == [1]
    monkeypatch.delenv(accel.ENV)
    inverse_dynamics(omx, np.zeros(4), np.zeros(4), np.zeros(4))
    assert calls == [1]  # auto: NumPy until the checks have spent SWITCH_AFTER
    monkeypatch.setattr(accel, "_spent", accel.SWITCH_AFTER)
    inverse_dynamics(omx, np.zeros(4), np.zeros(4), np.zeros(4))
    assert calls == [1, 1]


def test_the_link_bodies_are_kept_per_robot_and_payload() -> None:
    omx = robokin.load("omx")
    a = dynamics._bodies(omx, None)
    assert dynamics._bodies(omx, omx.payload) is a
    assert dynamics._bodies(omx, 0.5) is not a
    assert not a.mass.flags.writeable
    fresh = dynamics.link_bodies(omx)
    np.testing.assert_array_equal(fresh.inertia, a.inertia)
    assert fresh.mass.flags.writeable  # link_bodies still gives the caller its own arrays


def _run(code: str, env: dict[str, str]) -> None:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr


def test_numpy_dynamics_never_imports_numba() -> None:
    code = (
        "import sys, numpy as np, robokin\n"
        "from robokin.dynamics import inverse_dynamics\n"
        "from robokin.motion.torque import predicted_path\n"
        "omx = robokin.load('omx')\n"
        "inverse_dynamics(omx, np.zeros((5, 4)), np.ones((5, 4)), np.ones((5, 4)))\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
    )
    _run(code, {k: v for k, v in os.environ.items() if k != accel.ENV})
    _run(code, {**os.environ, accel.ENV: "0"})


def test_with_the_accelerator_on_the_dynamics_runs_compiled_in_a_new_process() -> None:
    code = (
        "import sys, numpy as np, robokin\n"
        "from robokin.dynamics import inverse_dynamics\n"
        "assert 'numba' not in sys.modules\n"
        "inverse_dynamics(robokin.load('omx'), np.zeros((5, 4)), np.ones((5, 4)), np.ones((5, 4)))\n"
        "assert 'robokin._numba_dynamics' in sys.modules\n"
    )
    _run(code, {**os.environ, accel.ENV: "1"})

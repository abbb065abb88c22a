"""The compiled numeric IK start (numba, robokin.ik.lm_compiled) against the pure-Python one: the
same success and the same answers within 1e-12 on the same targets (pose on the OMX and the
UR5e, position + pitch and position on the OMX, with near, with restarts, batched hand-overs that
resume a start mid-way); the generated near-pi formula against robokin.ik.residual's; and when a
process compiles (rent or buy). No timing here: speed is benchmarks/bench_numeric_ik.py's.

The kernels are cached by numba in ``~/.cache/robokin/lm`` (``$XDG_CACHE_HOME``): the first run on
a machine compiles each for a few seconds.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numba  # noqa: F401 - the test extra installs it (as the fast extra does): never skipped
import numpy as np
import pytest

import robokin
from robokin import accel as switch
from robokin.geometry import matrix_from_axis_angle
from robokin.ik import lm_compiled, numeric, residual
from robokin.ik.lm_loop_codegen import compiled_source
from robokin.ik.numeric_result import NumericIKResult
from robokin.ik.problem import NumericModel

TOL = 1e-12
SEED = 20250611


@pytest.fixture
def both() -> Iterator[None]:
    """Leave the accelerator as it was found (the tests switch it)."""
    yield
    switch.use(None)


def solve_both(arm: robokin.Robot, mask: str, targets: list[Any], **kw: Any) -> tuple[list[NumericIKResult], ...]:
    """Each target solved with the accelerator off (pure Python) and on (the compiled start)."""
    switch.use(False)
    ref = [arm.ik_numeric(*t, **kw) if isinstance(t, tuple) else arm.ik_numeric(t, **kw) for t in targets]
    switch.use(True)
    lm_compiled.prepare(arm._ik.numeric, mask)  # type: ignore[arg-type]
    assert arm._ik.numeric.compiled[mask][1] is not None
    got = [arm.ik_numeric(*t, **kw) if isinstance(t, tuple) else arm.ik_numeric(t, **kw) for t in targets]
    switch.use(None)
    return ref, got


def assert_same(ref: list[NumericIKResult], got: list[NumericIKResult]) -> None:
    assert [r.success for r in ref] == [g.success for g in got]
    np.testing.assert_allclose(np.array([g.q for g in got]), np.array([r.q for r in ref]), rtol=0.0, atol=TOL)
    for r, g in zip(ref, got, strict=True):
        assert abs(r.residual_position_m - g.residual_position_m) <= TOL
        assert abs(r.residual_orientation_rad - g.residual_orientation_rad) <= TOL
        assert (r.reason is None) == (g.reason is None)


@pytest.mark.parametrize("name", ["omx", "ur5e"])
def test_compiled_pose_solves_are_the_python_ones(name: str, both: None) -> None:
    arm = robokin.load(name)
    T = list(arm.fk(arm.random_configurations(120, rng=SEED)))
    ref, got = solve_both(arm, "pose", T)
    assert_same(ref, got)
    assert all(r.success for r in got)
    assert any(r.restarts > 0 for r in got)  # restarts are made by the compiled start too
    # with near (a different first start and the wrap of circular joints), and looser tolerances
    ref, got = solve_both(arm, "pose", T[:40], near=arm.pose("home"))
    assert_same(ref, got)
    ref, got = solve_both(arm, "pose", T[:40], tol=1e-6, tol_angle=1e-6, max_iterations=7)
    assert_same(ref, got)


def test_compiled_position_tasks_are_the_python_ones(both: None) -> None:
    arm = robokin.load("omx")
    Q = arm.random_configurations(60, rng=SEED + 1)
    F = arm.fk(Q)
    with_pitch = [(F[i, :3, 3], float(arm.pitch(Q[i]))) for i in range(len(Q))]
    ref, got = solve_both(arm, "position+pitch", with_pitch)
    assert_same(ref, got)
    ref, got = solve_both(arm, "position", [F[i, :3, 3] for i in range(len(Q))])
    assert_same(ref, got)


def test_compiled_failures_are_the_python_ones(both: None) -> None:
    """Unreachable targets: every start runs out (each way a start can end), the closest is kept."""
    arm = robokin.load("omx")
    T = arm.fk(arm.pose("home"))
    far = T.copy()
    far[:3, 3] = [0.5, 0.1, 0.2]  # beyond reach, but not hopelessly
    tilted = T.copy()
    tilted[:3, :3] = matrix_from_axis_angle([1.0, 0.0, 0.0], 1.0) @ T[:3, :3]  # a roll the arm cannot make
    ref, got = solve_both(arm, "pose", [far, tilted], restarts=4)
    assert_same(ref, got)
    assert not any(g.success for g in got)
    assert [r.reason for r in ref] == [g.reason for g in got]


def test_compiled_batch_hand_over_is_the_python_one(both: None) -> None:
    """The batch hands its last rows to the single start mid-way (numeric.iterate): compiled too."""
    arm = robokin.load("ur5e")
    T = arm.fk(arm.random_configurations(150, rng=SEED + 2))
    switch.use(False)
    ref = arm.ik_numeric_batch(T)
    switch.use(True)
    lm_compiled.prepare(arm._ik.numeric, "pose")
    got = arm.ik_numeric_batch(T)
    np.testing.assert_array_equal(got.success, ref.success)
    np.testing.assert_allclose(got.q, ref.q, rtol=0.0, atol=TOL)


def test_compiled_state_resume_is_the_python_one(both: None) -> None:
    """``iterate`` from a state taken after a few steps, both ways."""
    arm = robokin.load("ur5e")
    model = arm._ik.numeric
    opts = numeric.NumericOptions(max_iterations=3)
    T = arm.fk(arm.random_configurations(20, rng=SEED + 3))
    switch.use(True)
    lm_compiled.prepare(model, "pose")
    for k, Tk in enumerate(T):
        flat = [*Tk[:3, 3], *Tk[:3, :3].ravel()]
        q0 = list(arm.random_configurations(1, rng=k)[0])
        ev = model.evaluator("pose")(q0, flat)
        st = numeric.State(q0, ev[0], ev[1], ev[2], ev[3:], 1e-2, 2.0, 0, 0, 0)
        switch.use(False)
        a = numeric.iterate(model, "pose", flat, st, opts)
        b = numeric.attempt(model, "pose", flat, q0, opts)
        switch.use(True)
        c = numeric.iterate(model, "pose", flat, st, opts)
        d = numeric.attempt(model, "pose", flat, q0, opts)
        for x, y in ((a, c), (b, d)):
            assert (x.converged, x.why) == (y.converged, y.why)
            np.testing.assert_allclose(y.q, x.q, rtol=0.0, atol=TOL)
            assert abs(x.cost - y.cost) <= TOL and abs(x.err_p - y.err_p) <= TOL


def _generated_near_pi() -> Any:
    """The generated module's ``near_pi_axis``, run as plain Python."""
    arm = robokin.load("omx")
    m = arm._ik.numeric
    src = compiled_source(m.chain, "pose", 1.0 / m.scale, m.pitch0, None, m.lower, m.upper, m.circular)
    ns: dict[str, Any] = {}
    exec(compile(src, "<test>", "exec"), ns)
    return ns["near_pi_axis"]


def test_generated_near_pi_axis_is_the_residual_formula() -> None:
    """The formula as generated (plain Python) and as numba compiled it."""
    arm = robokin.load("omx")
    lm_compiled.prepare(arm._ik.numeric, "pose")
    path = lm_compiled._path(arm._ik.numeric.compiled["pose"][0])
    compiled = sys.modules[f"robokin_generated_{path.stem}"].near_pi_axis
    for near in (_generated_near_pi(), compiled):
        _check_near_pi(near)


def _check_near_pi(near: Any) -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(300):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = matrix_from_axis_angle(axis, math.pi - rng.uniform(0.0, 1e-6))
        m = tuple(R.ravel().tolist())
        c = (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) * 0.5
        v = (R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
        want = residual.near_pi_axis(m, c, v)
        got = near(m, c, v)
        assert max(abs(a - b) for a, b in zip(want, got, strict=True)) <= TOL


def test_a_process_compiles_only_what_pays(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a cached kernel the pure-Python start runs until COMPILE_AFTER seconds were spent in
    it (or prepare asks); a kernel numba has cached is loaded at once."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    made: list[str] = []

    def fake(model: Any, mask: str, source: str, path: Path) -> Any:
        made.append(mask)
        return lambda *a: None

    monkeypatch.setattr(lm_compiled, "_compile", fake)
    monkeypatch.setattr(lm_compiled, "_spent", 0.0)
    arm = robokin.load("omx")

    def fresh() -> NumericModel:  # robokin.load returns the same robot: a model of its own
        return NumericModel.from_chain(arm.chain, arm.chain.kernels.fk, arm._ik.planar)

    model = fresh()
    assert lm_compiled.kernel(model, "pose") is None and made == []
    lm_compiled.spent(lm_compiled.COMPILE_AFTER)
    assert lm_compiled.kernel(model, "pose") is not None and made == ["pose"]
    monkeypatch.setattr(lm_compiled, "_spent", 0.0)
    model2 = fresh()
    path = lm_compiled._path(lm_compiled._source(model2, "position"))
    path.parent.mkdir(parents=True, exist_ok=True)
    lm_compiled._marker(path).touch()  # as a process that compiled it leaves it
    assert lm_compiled.kernel(model2, "position") is not None and made == ["pose", "position"]
    assert lm_compiled.kernel(model2, "position+pitch") is None
    lm_compiled.prepare(model2, "position+pitch")
    assert made == ["pose", "position", "position+pitch"]

"""Fuzz the public Python API: load, Robot.fk/fk_frames/jacobian/ik/ik_batch/check_limits, the
motion planners, and Backend.execute/gripper on the simulator.

Every call returns a correct, finite answer or raises a :class:`robokin.RobokinError` (whose
message is one line); nothing else escapes, and a refused execute or gripper command leaves the
simulated arm and its state file exactly where they were.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import robokin
from robokin.backends.sim import SimBackend
from robokin.motion import Trajectory, plan_joint_move, plan_joints, plan_line, plan_pose_move
from tests import _reliability

pytestmark = pytest.mark.slow

OMX = robokin.load("omx")
SETTINGS = settings(
    derandomize=True, deadline=None, database=None, suppress_health_check=list(HealthCheck), max_examples=300
)

special = st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 0.0, 1e308, -1e308, 5e-324, 2 * math.pi + 1, 720.0])
number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10, max_value=10),
    special,
    st.integers(min_value=-(10**400), max_value=10**400),
)
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.binary(max_size=5),
    st.complex_numbers(max_magnitude=10),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.just(object()),
)
arrays: st.SearchStrategy[Any] = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.complex128, np.object_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5),
    elements=None,
)
anything = st.one_of(
    st.lists(number, min_size=0, max_size=7),
    st.lists(st.one_of(number, junk), min_size=3, max_size=6),
    st.lists(st.lists(number, min_size=4, max_size=4), max_size=3),
    st.lists(st.lists(number, max_size=5), max_size=3),
    hnp.arrays(np.float64, hnp.array_shapes(max_dims=3, max_side=5), elements=st.floats(allow_nan=True)),
    arrays,
    number,
    junk,
)
#: joint values within the OMX's limits (or a bit beyond)
near_limits = st.lists(st.floats(min_value=-3.5, max_value=3.5), min_size=4, max_size=4)


def call(entry: str, f: Callable[[], Any]) -> tuple[Any, BaseException | None]:
    """``f()``; a RobokinError is the one way to refuse. Records the input."""
    try:
        out = f()
    except robokin.RobokinError as e:
        _reliability.fuzzed(entry)
        assert "\n" not in str(e) and str(e), (entry, str(e))
        return None, e
    except Exception as e:  # anything else is a traceback for a user
        _reliability.fuzzed(entry, tracebacks=1)
        raise AssertionError(f"{entry}: {type(e).__name__}: {e}") from e
    _reliability.fuzzed(entry)
    return out, None


@SETTINGS
@given(q=anything)
def test_fuzz_fk_fk_frames_jacobian_check_limits(q: Any) -> None:
    T, e = call("Robot.fk", lambda: OMX.fk(q))
    F, _ = call("Robot.fk_frames", lambda: OMX.fk_frames(q))
    J, _ = call("Robot.jacobian", lambda: OMX.jacobian(q))
    call("Robot.check_limits", lambda: OMX.check_limits(q))
    if e is None:
        assert np.all(np.isfinite(T)) and T.shape[-2:] == (4, 4)
        assert F is not None and J is not None
        np.testing.assert_allclose(F[..., -1, :, :], T, atol=1e-9)
        assert J.shape[-2:] == (6, 4)


@SETTINGS
@given(position=st.one_of(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3), anything),
       pitch=st.one_of(st.floats(-7, 7), anything), near=st.one_of(st.none(), near_limits, anything))  # fmt: skip
def test_fuzz_ik_answers_are_within_limits_and_reach_the_target(position: Any, pitch: Any, near: Any) -> None:
    res, e = call("Robot.ik", lambda: OMX.ik(position, pitch, near=near))
    if e is None and res.best is not None:
        T = OMX.fk(res.best)
        np.testing.assert_allclose(T[:3, 3], np.asarray(position, dtype=float), atol=1e-9)
        assert not OMX.check_limits(res.best)


@SETTINGS
@given(
    positions=st.one_of(hnp.arrays(np.float64, st.tuples(st.integers(0, 6), st.just(3)),
                                   elements=st.floats(-0.5, 0.5) | special), anything),
    pitches=st.one_of(hnp.arrays(np.float64, st.integers(0, 6), elements=st.floats(-4, 4) | special), anything),
)  # fmt: skip
def test_fuzz_ik_batch(positions: Any, pitches: Any) -> None:
    out, e = call("Robot.ik_batch", lambda: OMX.ik_batch(positions, pitches))
    if e is None and out.has_best.any():
        T = OMX.fk(out.best[out.has_best])
        np.testing.assert_allclose(T[..., :3, 3], np.asarray(positions, dtype=float)[out.has_best], atol=1e-9)


def test_a_huge_pitch_is_reduced_exactly_and_the_tool_reaches_the_target() -> None:
    """A finite pitch of 1e16 rad is a direction like any other: atan2(sin, cos) reduces it."""
    w = math.atan2(math.sin(1e16), math.cos(1e16))
    target = OMX.fk([0.0, 0.3, 0.5, w - 0.8])[:3, 3]  # a configuration with that pitch
    res = OMX.ik(target, 1e16)
    assert res.best is not None
    np.testing.assert_allclose(OMX.fk(res.best)[:3, 3], target, atol=1e-9)
    np.testing.assert_allclose(res.best, OMX.ik(target, w).best, atol=1e-12)
    batch = OMX.ik_batch([target], [1e16])
    np.testing.assert_allclose(batch.best[0], res.best, atol=1e-12)


#: numbers only: a non-number duration, rate or trajectory hits an open bug (TYPE_MISUSE below)
durations = st.one_of(st.none(), st.floats(0.05, 8), st.sampled_from([0.0, -1.0, -0.0, math.nan, math.inf, 1e-3]))
rates = st.one_of(st.just(100.0), st.floats(1.0, 500.0), st.sampled_from([0.0, -5.0, math.nan, math.inf]))


@settings(SETTINGS, max_examples=200)
@given(start=st.one_of(near_limits, anything), goal=st.one_of(near_limits, anything), duration=durations,
       profile=st.sampled_from(["quintic", "trapezoid", "cubic", "", None, 3]), rate=rates)  # fmt: skip
def test_fuzz_joint_planners(start: Any, goal: Any, duration: Any, profile: Any, rate: Any) -> None:
    planners: tuple[tuple[str, Callable[..., Any]], ...] = (
        ("motion.plan_joint_move", plan_joint_move),
        ("motion.plan_joints", plan_joints),
    )
    for entry, f in planners:

        def plan(f: Callable[..., Any] = f) -> Any:
            return f(OMX, start, goal, duration=duration, profile=profile, rate=rate)

        out, e = call(entry, plan)
        if e is None:
            traj = out if isinstance(out, Trajectory) else out.trajectory
            assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.qd))
            assert np.all(traj.q >= OMX.lower - 1e-9) and np.all(traj.q <= OMX.upper + 1e-9)


@settings(SETTINGS, max_examples=150)
@given(start=st.one_of(st.just(list(OMX.pose("home"))), near_limits, anything),
       position=st.one_of(st.lists(st.floats(-0.4, 0.4), min_size=3, max_size=3), anything),
       pitch=st.one_of(st.floats(-4, 4), anything), duration=durations, line=st.booleans())  # fmt: skip
def test_fuzz_pose_planners(start: Any, position: Any, pitch: Any, duration: Any, line: bool) -> None:
    out, e = call("motion.plan_pose_move", lambda: plan_pose_move(OMX, start, position, pitch, line=line,
                                                                   duration=duration))  # fmt: skip
    if e is None:
        np.testing.assert_allclose(OMX.fk(out.goal)[:3, 3], np.asarray(position, dtype=float), atol=1e-6)
    if line:
        call("motion.plan_line", lambda: plan_line(OMX, start, position, pitch, duration=duration))


# ---------------------------------------------------------------------- the simulator backend
@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SimBackend]:
    b = SimBackend(OMX, state_dir=tmp_path_factory.mktemp("api-sim"))
    with b:
        b.execute(plan_joint_move(OMX, b.read_joints(), [0.1, -0.9, 0.8, 0.2]))
        yield b


def _bytes(sim: SimBackend) -> bytes:
    return Path(sim.path).read_bytes()


traj_arrays: st.SearchStrategy[Any] = hnp.arrays(np.float64, st.tuples(st.integers(0, 4), st.integers(3, 5)),
                         elements=st.floats(-4, 4) | special)  # fmt: skip


@st.composite
def trajectories(draw: st.DrawFn) -> Any:
    kind = draw(st.integers(1, 4))
    q = draw(traj_arrays)
    k = q.shape[0]
    if kind == 1:
        t = draw(hnp.arrays(np.float64, st.just(k), elements=st.floats(-1, 5) | special))
        return Trajectory(t, q, draw(hnp.arrays(np.float64, st.just(q.shape), elements=st.floats(-9, 9) | special)))
    if kind == 2:  # well formed but far from where the arm is, or too fast
        return Trajectory(np.array([0.0, draw(st.floats(1e-3, 2))]), np.array([[0.5, 0, 0, 0], [0.6, 0, 0, 0]]),
                          np.zeros((2, 4)))  # fmt: skip
    if kind == 3:  # a valid plan, made invalid in one place
        base = plan_joint_move(OMX, [0.1, -0.9, 0.8, 0.2], [0.3, -0.5, 0.4, 0.0])
        qq, tt = base.q.copy(), base.t.copy()
        i = draw(st.integers(0, len(tt) - 1))
        qq[i, draw(st.integers(0, 3))] = draw(special)
        return Trajectory(tt, qq, base.qd.copy())
    return Trajectory(*(draw(traj_arrays) for _ in range(3)))


@settings(SETTINGS, max_examples=250)
@given(traj=trajectories())
def test_fuzz_backend_execute_refuses_bad_trajectories_without_moving(sim: SimBackend, traj: Any) -> None:
    q0, before = sim.read_joints(), _bytes(sim)
    _, e = call("Backend.execute (sim)", lambda: sim.execute(traj, cancel=threading.Event()))
    if e is not None:
        moved = not np.array_equal(sim.read_joints(), q0) or _bytes(sim) != before
        if moved:
            _reliability.fuzzed("Backend.execute (sim)", unexpected_motions=1)
        assert not moved, traj
    else:  # it was a valid trajectory from here: back to the start for the next case
        sim.execute(plan_joint_move(OMX, sim.commanded_joints(), [0.1, -0.9, 0.8, 0.2]))


@settings(SETTINGS, max_examples=120)
@given(x=st.one_of(st.floats(-0.02, 0.03), number, junk, anything))
def test_fuzz_backend_gripper(sim: SimBackend, x: Any) -> None:
    q0, g0, before = sim.read_joints(), sim.read_gripper(), _bytes(sim)
    out, e = call("Backend.gripper (sim)", lambda: sim.gripper(x))
    if e is not None:
        moved = sim.read_gripper() != g0 or _bytes(sim) != before or not np.array_equal(sim.read_joints(), q0)
        if moved:
            _reliability.fuzzed("Backend.gripper (sim)", unexpected_motions=1)
        assert not moved, x
    else:
        assert out == pytest.approx(float(x), abs=1e-3)


@settings(SETTINGS, max_examples=150)
@given(name=st.one_of(st.sampled_from(["omx", "ur5e", "OMX", "", ".", "/", "..", "/dev/null", "omx.toml", "\x00",
                                       "/proc/self/status"]), st.text(max_size=8)),
       tool=st.one_of(st.none(), st.text(max_size=4)),
       base=st.one_of(st.none(), st.lists(number, max_size=4), anything))  # fmt: skip
def test_fuzz_load(name: str, tool: Any, base: Any) -> None:
    robot, e = call("robokin.load", lambda: robokin.load(name, tool=tool, base=base))
    if e is None:
        assert np.all(np.isfinite(robot.fk(np.zeros(robot.dof))))


#: open bugs: a value of the wrong type (not a number, not a Trajectory) for these raises
#: TypeError, ValueError or AttributeError instead of InputError; where each one fails
TYPE_MISUSE: list[tuple[str, Callable[[], Any], str]] = [
    ("plan_joint_move(duration='')", lambda: plan_joint_move(OMX, [0, -1, 1, 0], [0, 0, 0, 0], duration=""),  # type: ignore[arg-type]
     "src/robokin/motion/profile.py:102 float(duration)"),
    ("plan_joint_move(duration=1j)", lambda: plan_joint_move(OMX, [0, -1, 1, 0], [0, 0, 0, 0], duration=1j),  # type: ignore[arg-type]
     "src/robokin/motion/profile.py:102 float(duration)"),
    ("plan_joint_move(rate=None)", lambda: plan_joint_move(OMX, [0, -1, 1, 0], [0, 0, 0, 0], rate=None),  # type: ignore[arg-type]
     "src/robokin/motion/trajectory.py:74 float(rate)"),
    ("plan_line(duration={})", lambda: plan_line(OMX, [0, -1, 1, 0], [0.2, 0, 0.1], 1.5, duration={}),  # type: ignore[arg-type]
     "src/robokin/motion/profile.py:102 float(duration)"),
    ("plan_joint_move(duration=1e-300)", lambda: plan_joint_move(OMX, [0, -1, 1, 0], [0, 0, 0, 0], duration=1e-300),
     "ZeroDivisionError: src/robokin/motion/profile.py check_duration accepts any positive duration"),
    ("plan_joint_move(rate=1e12)", lambda: plan_joint_move(OMX, [0, -1, 1, 0], [0, 0, 0, 0], rate=1e12),
     "MemoryError: src/robokin/motion/trajectory.py:72 check_rate has no upper bound"),
]  # fmt: skip


def test_wrong_types_and_extreme_durations_are_refused_in_one_sentence(sim: SimBackend) -> None:
    """Once open bugs (where they were is in the third column); each now raises an InputError
    (or another RobokinError), and none of them moves the arm."""
    cases = list(TYPE_MISUSE) + [
        ("Backend.execute(None)", lambda: sim.execute(None), "AttributeError: src/robokin/motion/limits.py "  # type: ignore[arg-type]
         "validate_trajectory reads trajectory.t"),
        ("Backend.execute(Trajectory(None, None, ''))", lambda: sim.execute(Trajectory(None, None, "")),  # type: ignore[arg-type]
         "src/robokin/motion/limits.py validate_trajectory"),
    ]  # fmt: skip
    q0, before = sim.read_joints(), _bytes(sim)
    for text, f, where in cases:
        escaped = None
        try:
            f()
            escaped = "no error"
        except robokin.RobokinError:
            pass
        except Exception as e:  # what this test looks for
            escaped = f"{type(e).__name__}: {e} (once: {where})"
        moved = not (np.array_equal(sim.read_joints(), q0) and _bytes(sim) == before)
        _reliability.fuzzed("API wrong types", tracebacks=int(escaped is not None), unexpected_motions=int(moved))
        assert escaped is None, (text, escaped)
        assert not moved, text

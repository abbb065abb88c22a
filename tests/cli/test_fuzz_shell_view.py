"""Fuzz ``robokin shell`` line by line and ``robokin view``'s controls, on the real simulator.

The shell: random and adversarial lines (the original project's words, every robokin command,
broken quoting, NaN, text, unicode, flags twice) typed into one open shell, as a user would. Each
line must end in an answer or one error line, the shell must stay open, and a refused line must
leave the arm's measured joints exactly where they were.

The viewer: a real viser server on 127.0.0.1 with the simulator behind its "send" button; its
sliders, gizmo, branch choice and send are driven with random values (what a browser, or a client
speaking viser's protocol, could send). Callbacks must never raise, the public methods raise only
a ``RobokinError``, and nothing outside the joint limits ever reaches the simulator.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import shlex
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from prompt_toolkit.history import InMemoryHistory
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

import robokin
from robokin.backends.state import SimState, load_state, save_state
from robokin.cli.session import Session
from robokin.cli.shell import Shell
from robokin.motion.limits import SNAP
from robokin.motion.plan import plan_pose_move
from tests import _reliability
from tests.cli.test_fuzz import DURATIONS, FLAGS, NUMBERS
from tests.support.servo_rest import FRICTION_BAND, rest

pytestmark = pytest.mark.slow

OMX = robokin.load("omx")
START = (0.1, -0.9, 0.8, 0.2)
#: one line of error output from the shell (its own words) or from a robokin command's parser
SHELL_ERROR = re.compile(r"\A(error: |robokin( [a-z]+)*: error: )[^\n]+\n\Z")
#: first words a user may type; not the ones that block on purpose (view, sim serve, teach wait
#: for Ctrl-C or keys; setPos alone asks for values, covered in test_shell.py)
HEADS = ["setPos", "SETPOS", "position", "getPos", "g", "home", "verbose", "v", "clc", "help", "?", "move",
         "joints", "state", "gripper", "sim", "fk", "ik", "explain", "models", "shell", "--robot", "-x",
         "nosuch", "'", '"', "\\", "é", "\x00", "move\tjoints"]  # fmt: skip
WORDS = ["reset", "mjcf", "open", "close", "home", "zero", "nosuch", "--realtime-not", "'a b'", '"', "'", "\\"]


def _limits_ok(q: np.ndarray, slack: float = 0.0) -> bool:
    """Within the joint limits as the backends judge them (the model's own tolerance, 1e-9),
    plus ``slack``."""
    if not np.all(np.isfinite(q)):
        return False
    return bool(np.all(q >= OMX.lower - slack) and np.all(q <= OMX.upper + slack)) and (
        slack > 0 or not OMX.check_limits(q)
    )


# ---------------------------------------------------------------------- the shell
@pytest.fixture(scope="module")
def shell(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Shell, Session, Path]]:
    d = tmp_path_factory.mktemp("shell-fuzz")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOKIN_STATE_DIR", str(d))
        mp.delenv("ROBOKIN_DEBUG", raising=False)
        mp.setenv("COLUMNS", "120")
        save_state(d / "sim-omx.json", SimState("omx", OMX.joint_names, START, 0.0))
        session = Session(OMX)
        with create_pipe_input() as keys:
            sh = Shell(session, input=keys, output=DummyOutput(), history=InMemoryHistory())
            session.backend()  # open the arm now, as the first move would
            try:
                yield sh, session, d
            finally:
                session.close()


def _line(head: str, args: list[str], quote: int) -> str:
    out: list[str] = []
    i = 0
    while i < len(args):  # bounded durations: the fuzz is about input, not hour-long moves
        if args[i] == "--duration":
            out += ["--duration", DURATIONS[(i + quote) % len(DURATIONS)]]
            i += 2
            continue
        if args[i] not in ("--realtime", "-o", "--samples"):
            out.append(args[i])
        i += 1
    words = [head, *out]
    if quote == 1:
        line = " ".join(f"'{w}'" for w in words)
    elif quote == 2:
        line = " ".join(words) + ' "'
    else:
        line = " ".join(words)
    try:
        alone = len(shlex.split(line)) == 1
    except ValueError:  # unbalanced quotes: the shell refuses the line
        alone = False
    if head.lower() in ("setpos", "position") and alone:
        # setPos alone asks for its values at a prompt (test_shell.py) that this test never answers;
        # empty or blank words ("", " ") vanish when the line is split, so look at the split line
        line += " nan"
    return line


def _type(sh: Shell, line: str) -> tuple[bool, str, str, str | None]:
    """One line into the shell: (keeps running, stdout, stderr, the exception it let out)."""
    out, err = io.StringIO(), io.StringIO()
    escaped = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            keep = sh.handle(line)
        except SystemExit as e:  # a command must not end the shell
            escaped, keep = f"SystemExit({e.code})", True
        except Exception as e:  # any escape is what this test looks for
            escaped, keep = f"{type(e).__name__}: {e}", True
    return keep, out.getvalue(), err.getvalue(), escaped


shell_token = st.one_of(
    st.sampled_from(NUMBERS),
    st.sampled_from(FLAGS),
    st.sampled_from(WORDS),
    st.floats(min_value=-4, max_value=4).map(lambda v: f"{v:.3f}"),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=5),
)


@settings(max_examples=400, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip
@given(head=st.sampled_from(HEADS), args=st.lists(shell_token, max_size=7), quote=st.integers(0, 4))
def test_fuzz_shell_lines_answer_or_refuse_in_one_line_and_never_move_on_refusal(
    shell: tuple[Shell, Session, Path], head: str, args: list[str], quote: int
) -> None:
    sh, session, d = shell
    line = _line(head, args, quote)
    backend = session.backend()
    before = np.array(backend.read_joints(), dtype=float)
    keep, out, err, escaped = _type(sh, line)
    after = np.array(session.backend().read_joints(), dtype=float)
    bad = []
    if escaped is not None:
        bad.append(f"escaped the shell: {escaped}")
    if "Traceback" in out + err or "internal error" in err:
        bad.append(f"traceback: {err[-300:]!r}")
    elif err and not SHELL_ERROR.match(err):
        bad.append(f"not one error line: {err!r}")
    if not keep:
        bad.append("the shell left on a line that does not ask it to")
    refused = bool(err)
    moved = refused and not np.array_equal(before, after)
    unsafe = not _limits_ok(after, SNAP)
    corrupt = 0
    if (d / "sim-omx.json").exists():
        try:
            load_state(d / "sim-omx.json")
        except robokin.BackendError:
            corrupt = 1
    _reliability.fuzzed("shell (lines)", tracebacks=int(bool(bad)), unexpected_motions=int(moved or unsafe),
                        corrupt_states=corrupt)  # fmt: skip
    assert not bad, (line, bad)
    assert not moved, (line, "the arm moved on a refused line", before, after, err)
    assert not unsafe, (line, "joints outside the limits", after)
    assert not corrupt, line


@settings(max_examples=12, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip
@given(
    r=st.floats(min_value=0.12, max_value=0.26),
    az=st.floats(min_value=-2.5, max_value=2.5),
    z=st.floats(min_value=0.03, max_value=0.2),
)
def test_fuzz_shell_setpos_reaches_the_target_or_refuses(
    shell: tuple[Shell, Session, Path], r: float, az: float, z: float
) -> None:
    """The answers: setPos to random targets (pitch down); the tool ends there, or the line says
    why not and the arm stays."""
    sh, session, _ = shell
    x, y, pitch = r * math.cos(az), r * math.sin(az), math.pi / 2
    before = np.array(session.backend().read_joints(), dtype=float)
    keep, _, err, escaped = _type(sh, f"setPos {x!r} {y!r} {z!r} {pitch!r}")
    after = np.array(session.backend().read_joints(), dtype=float)
    held = np.array(session.backend().commanded_joints(), dtype=float)  # where the servos hold the arm
    messy = escaped is not None or bool(err and not SHELL_ERROR.match(err))
    moved = bool(err) and not np.array_equal(before, after)
    _reliability.fuzzed("shell setPos (answers)", tracebacks=int(messy), unexpected_motions=int(moved))
    assert keep and escaped is None, escaped
    if err:
        assert SHELL_ERROR.match(err), err
        assert np.array_equal(before, after)
        if OMX.ik([x, y, z], pitch, near=before).best is not None:
            # reachable, but refused by the collision check: the API's planner refuses it the same way
            assert "collision" in err or "collides" in err, err
            with pytest.raises(robokin.CollisionError):
                plan_pose_move(OMX, session.backend().commanded_joints(), [x, y, z], pitch)
    else:
        np.testing.assert_allclose(OMX.fk(held)[:3, 3], [x, y, z], atol=1e-6)
        assert _limits_ok(held, SNAP)
        np.testing.assert_allclose(after, rest(OMX, held), atol=FRICTION_BAND)  # sagged off it


# ---------------------------------------------------------------------- the viewer
class _Recording:
    """The viewer's send callback on the real simulator, with a tap on what reaches it: every q
    the viewer asked for, and every trajectory the backend really ran (its ``_execute``, after
    the backend's own checks)."""

    def __init__(self) -> None:
        from robokin.backends import open_backend
        from robokin.viz.viewer import backend_sender

        self.backend = open_backend("sim", OMX)
        self.send = backend_sender(OMX, self.backend)
        self.asked: list[np.ndarray] = []
        self.ran: list[np.ndarray] = []
        real = self.backend._execute

        def tapped(trajectory: Any, *args: Any, **kwargs: Any) -> Any:
            self.ran.append(np.array(trajectory.q, dtype=float))
            return real(trajectory, *args, **kwargs)

        self.backend._execute = tapped

    def joints(self) -> np.ndarray:
        return np.asarray(self.backend.read_joints(), dtype=float)

    def held(self) -> np.ndarray:
        """Where the servos hold the arm (the last plan's end); it rests sagged off it."""
        return np.asarray(self.backend.commanded_joints(), dtype=float)

    def __call__(self, q: np.ndarray) -> np.ndarray | None:
        self.asked.append(np.array(q, dtype=float))
        return self.send(q)


@pytest.fixture(scope="module")
def viewer(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, _Recording]]:
    from robokin.viz.viewer import Viewer

    d = tmp_path_factory.mktemp("view-fuzz")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOKIN_STATE_DIR", str(d))
        save_state(d / "sim-omx.json", SimState("omx", OMX.joint_names, START, 0.0))
        send = _Recording()
        v = Viewer(OMX, port=0, send=send, backend_name="sim", q=send.joints())
        try:
            yield v, send
        finally:
            v.stop()
            send.backend.close()


VALUES = st.one_of(
    st.floats(min_value=-400, max_value=400),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 5e-324]),
)
ACTION = st.one_of(
    st.tuples(st.just("slider"), st.integers(0, 3), VALUES),
    st.tuples(st.just("gizmo"), st.lists(VALUES.map(lambda v: v / 1000), min_size=3, max_size=3),
              st.lists(VALUES, min_size=4, max_size=4), st.sampled_from(["update", "end"])),
    st.tuples(st.just("pitch"), VALUES),
    st.tuples(st.just("choice"), st.sampled_from(["nearest allowed", "front/elbow up", "front/elbow down",
                                                  "back/elbow up", "back/elbow down", "nosuch"])),
    st.tuples(st.just("set_target"),
              st.one_of(st.lists(VALUES.map(lambda v: v / 1000), max_size=4), st.text(max_size=3)),
              st.one_of(st.none(), VALUES, st.text(max_size=2))),
    st.tuples(st.just("set_joints"),
              st.one_of(st.lists(VALUES.map(lambda v: v / 100), max_size=5), st.text(max_size=3))),
    st.tuples(st.just("send")),
)  # fmt: skip


def _act(v: Any, action: tuple[Any, ...]) -> str | None:
    """Do one thing to the viewer as its browser or its Python user would; the exception that
    should not have escaped, if any."""
    kind = action[0]
    try:
        if kind == "slider":
            v.move_slider(action[1], action[2])
        elif kind == "gizmo":
            v.move_gizmo(tuple(action[1]), tuple(action[2]), action[3])
        elif kind == "pitch":
            v.move_pitch(action[1])
        elif kind == "choice":
            if action[1] in v.choice.options:
                v.choose(action[1])
        elif kind in ("set_target", "set_joints"):
            with contextlib.suppress(robokin.RobokinError):  # how the public methods refuse: fine
                getattr(v, kind)(*action[1:])
        else:
            v.send()
    except Exception as e:  # what this test looks for
        where = traceback.extract_tb(e.__traceback__)[-1]
        return f"{kind}: {type(e).__name__}: {e} (at {Path(where.filename).name}:{where.lineno})"
    return None


@settings(max_examples=150, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip
@given(actions=st.lists(ACTION, min_size=1, max_size=6))
def test_fuzz_viewer_controls_never_raise_and_never_send_outside_the_limits(
    viewer: tuple[Any, _Recording], actions: list[tuple[Any, ...]]
) -> None:
    v, send = viewer
    for action in actions:
        asked, ran = len(send.asked), len(send.ran)
        arm_before = np.array(send.joints(), dtype=float)
        escaped = _act(v, action)
        arm_after, held = np.array(send.joints(), dtype=float), send.held()
        runs = send.ran[ran:]
        # commands are judged at the model's tolerance (what the servos are sent, and hold); the
        # measured arm sags off a goal under gravity, a limit's included
        unsafe = any(not _limits_ok(p) for run in runs for p in run) or not _limits_ok(held, SNAP)
        moved = not runs and not np.array_equal(arm_before, arm_after)
        _reliability.fuzzed(f"view ({action[0]})", tracebacks=int(escaped is not None),
                            unexpected_motions=int(unsafe or moved))  # fmt: skip
        assert escaped is None, (action, escaped)
        assert not moved, (action, "the arm moved without a send")
        assert not unsafe, (action, "a trajectory outside the limits reached the simulator", arm_after)
        for q in send.asked[asked:]:
            # an allowed send goes there; a refused one (a limit, a collision) leaves the arm and says why
            if _limits_ok(q) and "collision" not in v.status.content:
                assert runs, (action, q, v.status.content)
                np.testing.assert_allclose(held, q, atol=1e-6)
                np.testing.assert_allclose(arm_after, rest(OMX, q), atol=FRICTION_BAND)
            else:
                assert not runs and "send failed" in v.status.content, (action, q, v.status.content)
        # the drawing is the viewer's q, finite, and its readout names broken limits
        assert np.all(np.isfinite(v.q)), (action, v.q)
        if OMX.check_limits(v.q):
            assert "breaks" in v.readout.content

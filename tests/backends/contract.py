"""The contract every backend passes: the same tests for the simulator, servos and ROS.

Subclass :class:`BackendContract` in a ``test_*.py`` file and give it a ``make_backend`` fixture
returning a factory ``robot -> Backend`` (not yet connected), and a ``robot`` fixture::

    class TestMyBackend(BackendContract):
        @pytest.fixture
        def robot(self):
            return robokin.load("omx")

        @pytest.fixture
        def make_backend(self, tmp_path):
            return lambda robot: MyBackend(robot, ...)

Tolerances are those a real arm can meet (``POSITION_TOLERANCE``); a backend may override them.
"""

from __future__ import annotations

import itertools
import threading

import numpy as np
import pytest

from robokin import BackendError, InputError, JointLimitError, RobokinError
from robokin.backends.base import Backend, Execution
from robokin.motion import Trajectory, plan_joint_move
from tests.support.servo_rest import rest


def _target(robot, fraction: float = 0.3) -> np.ndarray:
    """A goal within limits and clear of the table and the arm itself, ``fraction`` of the way from
    the middle of each range to its bottom (for the OMX the arm leans back and up; towards the
    tops the tool would go into the table), else to its top."""
    from robokin.collision.check import first_contact

    mid = (robot.lower + robot.upper) / 2.0
    starts = [np.zeros(robot.dof)] + [robot.pose("home")] * ("home" in robot.poses)
    for scale in (1.0, 0.5, 0.25):  # the UR5e at 0.6 of its bottoms has its wrist in the table
        for end in (robot.lower, robot.upper):
            goal = mid + scale * fraction * (end - mid)
            # clear on the straight way from where a backend starts (zeros or home)
            if all(first_contact(robot, np.array([0.0, 1.0]), np.stack([s, goal])) is None for s in starts):
                return goal
    raise AssertionError(f"no clear contract goal at {fraction} for {robot.name}")


class BackendContract:
    """Reusable tests; subclasses provide the ``robot`` and ``make_backend`` fixtures."""

    #: how close (rad or m) a finished move must end to its goal
    POSITION_TOLERANCE = 2e-3
    #: how close (m) a backend's tool pose must be to robokin's FK of its joints
    TOOL_TOLERANCE = 1e-3
    #: the arm rests off its goal by the sag its servos' stiffness predicts under gravity
    #: (:func:`robokin.motion.torque.predicted_sag`), give or take :attr:`FRICTION_BAND` (rad or m)
    SAGS = False
    FRICTION_BAND = 0.0

    def assert_rests_at(self, robot, q, goal) -> None:
        """``q`` (measured) is where a finished move to ``goal`` leaves the arm."""
        expected = rest(robot, goal) if self.SAGS else np.asarray(goal, dtype=float)
        np.testing.assert_allclose(q, expected, rtol=0, atol=self.POSITION_TOLERANCE + self.FRICTION_BAND)

    def prepare(self, backend: Backend) -> None:
        """Called on each new, connected backend before its test (e.g. to put a shared arm where a
        fresh one stands); nothing by default."""

    @pytest.fixture
    def backend(self, robot, make_backend):
        b = make_backend(robot)
        b.connect()
        try:
            self.prepare(b)
        except BaseException:
            b.close()  # and its lock: the next test's backend may connect
            raise
        yield b
        b.close()

    # ------------------------------------------------------------------ lifecycle
    def test_reading_before_connecting_is_a_backend_error(self, robot, make_backend):
        b = make_backend(robot)
        with pytest.raises(BackendError, match="connect"):
            b.read_joints()

    def test_a_closed_backend_refuses_commands_and_closing_twice_is_harmless(self, backend):
        backend.close()
        backend.close()
        with pytest.raises(BackendError):
            backend.read_joints()
        with pytest.raises(BackendError):
            backend.connect()

    def test_it_works_as_a_context_manager(self, robot, make_backend):
        with make_backend(robot) as b:
            assert b.read_joints().shape == (robot.dof,)
        with pytest.raises(BackendError):
            b.read_joints()

    # ------------------------------------------------------------------ reading
    def test_joints_read_back_as_n_finite_values_within_the_limits(self, robot, backend):
        q = backend.read_joints()
        assert q.shape == (robot.dof,)
        assert np.all(np.isfinite(q))
        assert np.all(q >= robot.lower - 1e-3) and np.all(q <= robot.upper + 1e-3)

    def test_the_tool_pose_agrees_with_robokin_fk_of_the_joints(self, robot, backend):
        T = backend.tool_pose()
        assert T.shape == (4, 4)
        np.testing.assert_allclose(T[:3, 3], robot.fk(backend.read_joints())[:3, 3], atol=self.TOOL_TOLERANCE)

    # ------------------------------------------------------------------ moving
    def test_a_planned_move_ends_at_its_goal_and_reports_completion(self, robot, backend):
        goal = _target(robot)
        traj = plan_joint_move(robot, backend.commanded_joints(), goal)
        result = backend.execute(traj)
        assert isinstance(result, Execution)
        assert result.completed
        assert result.motion_time == pytest.approx(traj.duration, abs=0.05)
        self.assert_rests_at(robot, result.q, goal)
        self.assert_rests_at(robot, backend.read_joints(), goal)
        # the servos hold the goal, where the next plan starts
        np.testing.assert_allclose(backend.commanded_joints(), goal, rtol=0, atol=self.POSITION_TOLERANCE)

    def test_progress_rises_from_zero_to_one(self, robot, backend):
        seen: list[float] = []
        traj = plan_joint_move(robot, backend.commanded_joints(), _target(robot))
        backend.execute(traj, progress=seen.append)
        assert seen and seen[0] >= 0.0 and seen[-1] == pytest.approx(1.0)
        assert all(b >= a for a, b in itertools.pairwise(seen))
        assert all(0.0 <= f <= 1.0 for f in seen)

    def test_cancelling_ends_the_move_early_with_the_arm_holding_between_start_and_goal(self, robot, backend):
        start = backend.commanded_joints()
        goal = _target(robot, 0.6)
        traj = plan_joint_move(robot, start, goal)
        cancel = threading.Event()

        def halfway(fraction: float) -> None:
            if fraction >= 0.5:
                cancel.set()

        result = backend.execute(traj, progress=halfway, cancel=cancel)
        assert not result.completed
        assert 0.0 < result.motion_time < traj.duration
        moved = np.linalg.norm(result.q - start)
        assert 0.05 * np.linalg.norm(goal - start) < moved < 0.98 * np.linalg.norm(goal - start)
        held = backend.read_joints()
        np.testing.assert_allclose(held, result.q, atol=self.POSITION_TOLERANCE)

    def test_stop_from_another_thread_ends_the_move_early(self, robot, backend):
        traj = plan_joint_move(robot, backend.commanded_joints(), _target(robot, 0.6))
        stopped = threading.Event()

        def stop_once(fraction: float) -> None:
            if fraction >= 0.3 and not stopped.is_set():
                stopped.set()
                t = threading.Thread(target=backend.stop)
                t.start()
                t.join()

        result = backend.execute(traj, progress=stop_once)
        assert not result.completed

    def test_stop_when_idle_is_harmless_and_the_next_move_runs(self, robot, backend):
        backend.stop()
        traj = plan_joint_move(robot, backend.commanded_joints(), _target(robot))
        assert backend.execute(traj).completed

    def test_a_move_to_where_the_arm_is_completes_at_once(self, robot, backend):
        q = backend.commanded_joints()
        result = backend.execute(plan_joint_move(robot, q, q))
        assert result.completed
        self.assert_rests_at(robot, result.q, q)

    # ------------------------------------------------------------------ refusing (nothing moves)
    def _refuses(self, backend, traj, error):
        before = backend.read_joints()
        with pytest.raises(error):
            backend.execute(traj)
        # a physics simulator holding its arm drifts by ~1e-9 rad on a loaded machine; any command would
        # move it by far more than a microradian
        np.testing.assert_allclose(backend.read_joints(), before, atol=1e-6)

    def test_a_trajectory_outside_the_joint_limits_is_refused_before_anything_moves(self, robot, backend):
        start = backend.commanded_joints()
        good = plan_joint_move(robot, start, _target(robot), duration=5.0)
        q = good.q.copy()
        q[len(q) // 2, 0] = robot.upper[0] + 0.1
        self._refuses(backend, Trajectory(good.t, q, good.qd), JointLimitError)

    def test_a_trajectory_faster_than_the_velocity_limits_is_refused(self, robot, backend):
        start = backend.commanded_joints()
        good = plan_joint_move(robot, start, _target(robot))
        self._refuses(backend, Trajectory(good.t / 10.0, good.q, good.qd * 10.0), JointLimitError)

    def test_a_trajectory_that_does_not_start_where_the_arm_is_is_refused(self, robot, backend):
        start = backend.commanded_joints()
        elsewhere = np.clip(start + 0.2, robot.lower, robot.upper)
        if np.allclose(elsewhere, start):
            elsewhere = np.clip(start - 0.2, robot.lower, robot.upper)
        self._refuses(backend, plan_joint_move(robot, elsewhere, _target(robot)), InputError)

    def test_a_malformed_trajectory_is_refused(self, robot, backend):
        q = backend.read_joints()
        bad = Trajectory(np.array([0.0, 0.0]), np.stack([q, q]), np.zeros((2, robot.dof)))
        self._refuses(backend, bad, InputError)

    # ------------------------------------------------------------------ gripper
    def test_the_gripper_opens_closes_and_reports_its_position(self, robot, backend):
        if robot.gripper is None:
            assert backend.read_gripper() is None
            with pytest.raises(RobokinError, match="no gripper"):
                backend.gripper(0.0)
            return
        g = robot.gripper
        for x in (g.upper, g.lower, (g.lower + g.upper) / 2.0):
            reached = backend.gripper(x)
            assert reached == pytest.approx(x, abs=1e-3)
            assert backend.read_gripper() == pytest.approx(x, abs=1e-3)

    def test_a_gripper_position_outside_its_range_is_refused(self, robot, backend):
        if robot.gripper is None:
            assert backend.read_gripper() is None
            return
        before = backend.read_gripper()
        with pytest.raises(InputError, match="outside its range"):
            backend.gripper(robot.gripper.upper + 0.01)
        assert backend.read_gripper() == pytest.approx(before, abs=1e-9)

    def test_backend_is_a_backend(self, backend):
        assert isinstance(backend, Backend)
        assert backend.name

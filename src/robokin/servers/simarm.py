"""The MuJoCo arm stepped in real time by one thread, driven the way a ROS controller drives a
real arm: a new trajectory replaces the one running, an empty one holds, the gripper moves at
the same time as the arm, and the joints are reported at a fixed rate whether anything moves or not.

The model, its servos and their gains are the ``sim`` backend's (:class:`~robokin.backends.sim.SimBackend`,
whose MJCF names each joint's actuators ``<joint>/q`` and ``<joint>/qd``); this module only
replaces its blocking command loop by a controller that accepts commands from other threads.
Every trajectory is validated against the robot's limits before the arm follows it, exactly as
:meth:`robokin.backends.base.Backend.execute` does.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robokin import extras, gripper
from robokin.backends.mjcf import DEFAULT_TIMESTEP, FINGERS
from robokin.backends.sim import Scene, SimBackend, robot_servos
from robokin.backends.state import SimState, save_state
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.limits import validate_trajectory
from robokin.motion.torque import predicted_sag
from robokin.motion.trajectory import Trajectory

#: joint states per second, unless the caller asks for another rate
DEFAULT_RATE = 100.0
#: a first point this close (s) to the start is the start itself
SAME_TIME = 1e-6


class ArmState(NamedTuple):
    """The simulated arm at one instant.

    Attributes
    ----------
    stamp : float
        Wall-clock time (s since the epoch).
    q, qd : (n,) arrays
        Joint positions and velocities.
    gripper, gripper_velocity : float or None
        None for a robot without a gripper.
    """

    stamp: float
    q: Array
    qd: Array
    gripper: float | None
    gripper_velocity: float | None


def trajectory_from_points(
    robot: Robot, start: Array, times: Sequence[float] | Array, positions: Array, *, measured: Array | None = None
) -> Trajectory:
    """The validated trajectory through ``positions`` ``(K, n)`` at ``times`` ``(K,)`` s, from
    ``start`` ``(n,)`` (where the servos hold the arm) at time 0, as a joint-trajectory controller
    follows one.

    A first point at time 0 must be where the servos hold the arm, or where it is (``measured``,
    when given: a sagging arm rests short of its servos' goal); otherwise the move from ``start``
    to the first point is part of the trajectory. Velocities are finite differences, at rest at both ends.

    Raises
    ------
    InputError, JointLimitError
        As :func:`robokin.motion.limits.validate_trajectory` does.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    q = np.asarray(positions, dtype=float).reshape(len(t), robot.dof)
    if len(t) == 0:
        raise InputError("a trajectory needs at least one point")
    if t[0] > SAME_TIME:
        t = np.concatenate([[0.0], t])
        q = np.vstack([start, q])
    else:
        t[0] = 0.0
        if measured is not None and np.max(np.abs(q[0] - measured)) < np.max(np.abs(q[0] - start)):
            start = measured  # a first point where the arm is (sagged), not where its servos hold it
    qd = np.zeros_like(q)
    if len(t) > 2:
        qd[1:-1] = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    traj = Trajectory(t, q, qd)
    validate_trajectory(robot, traj, start=start)
    return traj


class Desired(NamedTuple):
    """What the arm's controller wants now (see :meth:`SimArm.desired`).

    Attributes
    ----------
    elapsed : float
        Seconds since the present trajectory started (0 when holding).
    q, qd : (n,) arrays
        The trajectory's position and velocity now (the held position and 0 when holding).
    moving : bool
        True while a trajectory runs; False once it has ended (or was stopped) and the arm holds.
    serial : int
        Which trajectory this is: it grows by one with every trajectory the arm adopts, and with
        every :meth:`SimArm.hold`.
    late : float
        Seconds since the trajectory ended (0 while it runs).
    """

    elapsed: float
    q: Array
    qd: Array
    moving: bool
    serial: int
    late: float = 0.0


class GripperState(NamedTuple):
    """The gripper now: ``position`` (m), ``velocity`` (m/s), ``effort`` (N: the first finger's
    actuator force), ``moving`` (its command still ramps), ``goal`` (m, what it was last sent)."""

    position: float
    velocity: float
    effort: float
    moving: bool
    goal: float


class SimArm:
    """A simulated arm that follows commands from any thread, stepped in real time.

    Parameters
    ----------
    robot : Robot
    on_state : callable, optional
        Called with an :class:`ArmState` after every tick (``rate`` times a second), on the
        stepping thread.
    rate : float
        Ticks per second (each runs ``1 / (rate * timestep)`` physics steps).
    state_dir : str or Path, optional
        Where the ``sim`` backend keeps the arm between processes; the arm starts where it was
        left and is saved there when :meth:`close` is called.
    timestep : float
        Physics step (s).
    mode : {"servo", "ideal"}, optional
        The servos' model, as the ``sim`` backend's (default: its default, the robot file's servos
        where it names them). With ``"servo"`` the controller streams the trajectory to the servos at
        their control rate, one cycle late, as a host does, and the arm sags and lags as the
        ``sim`` backend's does; with ``"ideal"`` the PD servos track the trajectory's position and
        velocity at every physics step.
    scene : Scene, optional
        A scene builder around the arm, as the ``sim`` backend takes it (e.g.
        :func:`robokin.tasks.scene.pick_place_mjcf`: a free cube on the table, for the gripper to
        close on); default: the arm in ``robot.world`` alone.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        on_state: Callable[[ArmState], None] | None = None,
        rate: float = DEFAULT_RATE,
        state_dir: str | Path | None = None,
        timestep: float = DEFAULT_TIMESTEP,
        mode: str | None = None,
        scene: Scene | None = None,
    ) -> None:
        r = float(rate)
        if not (np.isfinite(r) and 1.0 <= r <= 1000.0):
            raise InputError(f"the joint-state rate must be between 1 and 1000 per second, got {rate}")
        self.robot = robot
        self.on_state = on_state
        self._started = False
        self._sim = SimBackend(robot, state_dir=state_dir, timestep=timestep, mode=mode, scene=scene)
        self.mode: str = self._sim.mode
        #: the scene builder the simulator runs, None for the arm in its world alone
        self.scene: Scene | None = scene
        self._sim.connect()
        self.steps_per_tick = max(1, round(1.0 / (r * timestep)))
        self.tick = self.steps_per_tick * timestep
        self._mj = self._mujoco()
        m = self._sim.model
        names = robot.joint_names
        self._qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self._vadr = np.array([m.joint(n).dofadr[0] for n in names])
        if robot.gripper is not None:
            self._fq = m.joint(FINGERS[0]).qposadr[0]
            self._fv = m.joint(FINGERS[0]).dofadr[0]
            self._fa = np.array([m.actuator(f"{f}/q").id for f in FINGERS])
            self._force_limited = m.actuator_forcelimited[self._fa].copy()
            self._force_range = m.actuator_forcerange[self._fa].copy()
        d = self._sim.data
        # the servo model: goals streamed at the servos' control rate, each acted on `latency` cycles later
        if self.mode == "servo":
            servo = robot_servos(robot)[0]
            self._period, latency = 1.0 / servo.control_rate, servo.latency
        else:
            self._period, latency = 0.0, 0
        self._stream: deque[tuple[Array, Array]] = deque(maxlen=latency + 1)
        self._next_cycle = float(d.time)
        self._lock = threading.Lock()
        self._path: Trajectory | None = None
        self._path_t0 = 0.0
        self._end = float(d.time)
        self._ended_at = 0.0  # how far into its trajectory the arm was when it last stopped following one
        self._serial = 0
        # the joints the servos hold: with the servo model the goal the arm sags short of
        self._hold: Array = self._sim.commanded_joints().copy()
        self._grip: tuple[float, float, float, float] | None = None  # start, goal, t0, duration
        self._grip_goal = float(d.ctrl[self._fa[0]]) if robot.gripper is not None else 0.0
        self._quit = threading.Event()
        self._ticked = threading.Condition()
        self._ticks = 0
        self._thread: threading.Thread | None = None
        self._closed = False

    @staticmethod
    def _mujoco() -> Any:
        return extras.require("mujoco", "the served simulator", "sim")

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start stepping (on a thread of its own)."""
        if self._thread is None:
            self._started = True
            self._thread = threading.Thread(target=self._loop, name="robokin sim arm", daemon=True)
            self._thread.start()

    def close(self) -> None:
        """Stop stepping and save where the arm is and the joints its servos hold (idempotent); an
        arm that never started (serving could not begin) has not moved, and saves nothing."""
        self._quit.set()
        with self._ticked:
            self._ticked.notify_all()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if not self._closed:
            self._closed = True
            if self._started:
                with self._lock:
                    s = self._snapshot()
                    held = self._path.goal if self._path is not None else self._hold
                goal = tuple(float(x) for x in held) if self.mode == "servo" else None
                state = SimState(self.robot.name, self.robot.joint_names, tuple(s.q), s.gripper, goal)
                save_state(self._sim.path, state)
            self._sim.close()

    def __enter__(self) -> SimArm:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ reading
    def state(self) -> ArmState:
        """Where the arm is now."""
        with self._lock:
            return self._snapshot()

    def desired(self) -> Desired:
        """Where the controller wants the arm now (the trajectory sampled at this instant)."""
        with self._lock:
            return self._desired_now()

    def held(self) -> Array:
        """The joints the servos hold (or follow) now: the trajectory's present point while one
        runs, else the held position (with the servo model the arm sags short of it)."""
        return self.desired().q

    def gripper_state(self) -> GripperState:
        """The gripper now (a robot with a gripper only)."""
        gripper.of(self.robot)
        with self._lock:
            d = self._sim.data
            return GripperState(
                float(d.qpos[self._fq]),
                float(d.qvel[self._fv]),
                float(d.actuator_force[self._fa[0]]),
                self._grip is not None,
                self._grip_goal,
            )

    def wait_tick(self, timeout: float) -> bool:
        """Wait (at most ``timeout`` s) until the arm has stepped once more; False if it did not
        (or the arm is closing)."""
        with self._ticked:
            seen = self._ticks
            return self._ticked.wait_for(lambda: self._ticks != seen or self._quit.is_set(), timeout) and (
                not self._quit.is_set()
            )

    # ------------------------------------------------------------------ commands
    def follow(self, times: Sequence[float] | Array, positions: Array) -> Trajectory:
        """Replace the present motion by the trajectory through ``positions`` ``(K, n)`` at
        ``times`` ``(K,)`` s from now; returns it. Raises (and changes nothing) when it is not
        allowed (:func:`trajectory_from_points`; a first point at time 0 must be where the arm is
        or where its servos hold it)."""
        with self._lock:
            measured = self._sim.data.qpos[self._qadr].copy()
            traj = trajectory_from_points(self.robot, self._desired_now().q, times, positions, measured=measured)
            self._adopt(traj)
        return traj

    def run(self, trajectory: Trajectory) -> None:
        """Replace the present motion by ``trajectory``, which must start where the servos hold the
        arm (with ideal servos: where it is)."""
        with self._lock:
            validate_trajectory(self.robot, trajectory, start=self._desired_now().q)
            self._adopt(trajectory)

    def run_from_held(self, plan: Callable[[Array], Trajectory]) -> Trajectory:
        """Replace the present motion by ``plan(start)``, planned from where the servos hold (or
        follow) the arm at this instant, ``start``; returns it. Raises (and changes nothing) when
        planning or validating fails. The arm does not step while ``plan`` runs."""
        with self._lock:
            start = self._desired_now().q
            trajectory = plan(start)
            validate_trajectory(self.robot, trajectory, start=start)
            self._adopt(trajectory)
        return trajectory

    def _adopt(self, traj: Trajectory) -> None:
        self._serial += 1
        now = float(self._sim.data.time)
        if len(traj.t) == 1:
            self._path, self._hold, self._end, self._ended_at = None, traj.goal, now, 0.0
        else:
            self._path, self._path_t0, self._end = traj, now, now + traj.duration

    def hold(self) -> None:
        """Stop the present motion and hold where the arm is. With the servo model the servos are
        sent where the arm is less the sag they would let it sink by (:func:`predicted_sag`), so
        that it neither sinks nor runs on to the trajectory's point it lagged behind."""
        with self._lock:
            q = self._sim.data.qpos[self._qadr].copy()
            if self.mode == "servo":
                q = np.clip(q - np.nan_to_num(predicted_sag(self.robot, q)), self.robot.lower, self.robot.upper)
            self._ended_at = self._desired_now().elapsed
            self._hold, self._path, self._end = q, None, float(self._sim.data.time)
            self._serial += 1

    def gripper(self, position: float, max_effort: float = 0.0) -> float:
        """Move the gripper to ``position`` (m) at its velocity limit, each finger pushing with at most
        ``max_effort`` N (0: the model's own force, unlimited); returns how long it takes (s)."""
        g = gripper.of(self.robot)
        x = float(position)
        if not (np.isfinite(x) and g.lower <= x <= g.upper):
            raise InputError(f"gripper position {x} m is outside its range {g.lower:.4f} m to {g.upper:.4f} m")
        effort = float(max_effort)
        if not (np.isfinite(effort) and effort >= 0.0):
            raise InputError(f"the gripper's max effort must be 0 (no limit) or a positive force in N, got {effort}")
        with self._lock:
            d, m = self._sim.data, self._sim.model
            if effort > 0.0:
                m.actuator_forcelimited[self._fa] = 1
                m.actuator_forcerange[self._fa] = (-effort, effort)
            else:
                m.actuator_forcelimited[self._fa] = self._force_limited
                m.actuator_forcerange[self._fa] = self._force_range
            start = float(d.ctrl[self._fa[0]])
            duration = abs(x - start) / g.velocity
            self._grip = (start, x, float(d.time), duration)
            self._grip_goal = x
        return duration

    def gripper_hold(self) -> None:
        """Stop the gripper where it is."""
        with self._lock:
            d = self._sim.data
            x = float(d.qpos[self._fq])
            self._grip = None
            self._grip_goal = x
            d.ctrl[self._fa] = x

    # ------------------------------------------------------------------ stepping
    def _desired_now(self) -> Desired:
        """(under the lock)"""
        now = float(self._sim.data.time)
        late = max(0.0, now - self._end)
        if self._path is not None:
            t = now - self._path_t0
            if t < self._path.duration:
                q, qd = self._path.interpolate([t])
                return Desired(t, q[0], qd[0], True, self._serial)
            return Desired(self._path.duration, self._path.goal, np.zeros(self.robot.dof), False, self._serial, late)
        return Desired(self._ended_at, self._hold.copy(), np.zeros(self.robot.dof), False, self._serial, late)

    def sample(self) -> tuple[Desired, ArmState]:
        """What the controller wants and where the arm is, at the same instant."""
        with self._lock:
            return self._desired_now(), self._snapshot()

    def _control(self) -> None:
        d = self._sim.data
        now = float(d.time)
        if self._path is not None and now - self._path_t0 >= self._path.duration:
            self._hold, self._ended_at = self._path.goal, self._path.duration
            self._path = None
        if self.mode == "servo":
            if now >= self._next_cycle - 1e-9:  # a control cycle: the host streams the next goal
                self._next_cycle += self._period
                if self._next_cycle < now:
                    self._next_cycle = now + self._period
                want = self._desired_now()
                self._stream.append((want.q, want.qd))
                self._sim._command(*self._stream[0])
            self._sim._control()
        else:
            want = self._desired_now()
            self._sim._command(want.q, want.qd)
        if self._grip is not None:
            start, goal, t0, duration = self._grip
            f = 1.0 if duration <= 0.0 else min(1.0, (now - t0) / duration)
            d.ctrl[self._fa] = start + (goal - start) * f
            if f >= 1.0:
                self._grip = None

    def _snapshot(self) -> ArmState:
        d = self._sim.data
        g = gv = None
        if self.robot.gripper is not None:
            g, gv = float(d.qpos[self._fq]), float(d.qvel[self._fv])
        return ArmState(time.time(), d.qpos[self._qadr].copy(), d.qvel[self._vadr].copy(), g, gv)

    def _loop(self) -> None:
        mj, m, d = self._mj, self._sim.model, self._sim.data
        deadline = time.perf_counter()
        while not self._quit.is_set():
            with self._lock:
                for _ in range(self.steps_per_tick):
                    self._control()
                    mj.mj_step(m, d)
                snapshot = self._snapshot()
            with self._ticked:
                self._ticks += 1
                self._ticked.notify_all()
            if self.on_state is not None:
                self.on_state(snapshot)
            deadline += self.tick
            late = time.perf_counter() - deadline
            if late < 0.0:
                self._quit.wait(-late)
            elif late > 10.0 * self.tick:
                deadline = time.perf_counter()  # fell far behind (a paused process): do not rush to catch up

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
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robokin import extras, gripper
from robokin.backends.mjcf import DEFAULT_TIMESTEP, FINGERS
from robokin.backends.sim import SimBackend
from robokin.backends.state import SimState, save_state
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.limits import validate_trajectory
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


def trajectory_from_points(robot: Robot, start: Array, times: Sequence[float], positions: Array) -> Trajectory:
    """The validated trajectory through ``positions`` ``(K, n)`` at ``times`` ``(K,)`` s, from
    ``start`` ``(n,)`` (where the arm is) at time 0, as a joint-trajectory controller follows one.

    A first point at time 0 must be where the arm is; otherwise the move from ``start`` to the
    first point is part of the trajectory. Velocities are finite differences, at rest at both ends.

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
    qd = np.zeros_like(q)
    if len(t) > 2:
        qd[1:-1] = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    traj = Trajectory(t, q, qd)
    validate_trajectory(robot, traj, start=start)
    return traj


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
    """

    def __init__(
        self,
        robot: Robot,
        *,
        on_state: Callable[[ArmState], None] | None = None,
        rate: float = DEFAULT_RATE,
        state_dir: str | Path | None = None,
        timestep: float = DEFAULT_TIMESTEP,
    ) -> None:
        r = float(rate)
        if not (np.isfinite(r) and 1.0 <= r <= 1000.0):
            raise InputError(f"the joint-state rate must be between 1 and 1000 per second, got {rate}")
        self.robot = robot
        self.on_state = on_state
        self._started = False
        # the ideal servos: this controller drives the position/velocity actuators itself
        self._sim = SimBackend(robot, state_dir=state_dir, timestep=timestep, mode="ideal")
        self._sim.connect()
        self.steps_per_tick = max(1, round(1.0 / (r * timestep)))
        self.tick = self.steps_per_tick * timestep
        self._mj = self._mujoco()
        m = self._sim.model
        names = robot.joint_names
        self._qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self._vadr = np.array([m.joint(n).dofadr[0] for n in names])
        self._apos = np.array([m.actuator(f"{n}/q").id for n in names])
        self._avel = np.array([m.actuator(f"{n}/qd").id for n in names])
        if robot.gripper is not None:
            self._fq = m.joint(FINGERS[0]).qposadr[0]
            self._fv = m.joint(FINGERS[0]).dofadr[0]
            self._fa = np.array([m.actuator(f"{f}/q").id for f in FINGERS])
        d = self._sim.data
        self._lock = threading.Lock()
        self._path: Trajectory | None = None
        self._path_t0 = 0.0
        self._hold: Array = d.qpos[self._qadr].copy()
        self._grip: tuple[float, float, float, float] | None = None  # start, goal, t0, duration
        self._quit = threading.Event()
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
        """Stop stepping and save where the arm is (idempotent); an arm that never started
        (serving could not begin) has not moved, and saves nothing."""
        self._quit.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if not self._closed:
            self._closed = True
            if self._started:
                s = self.state()
                save_state(self._sim.path, SimState(self.robot.name, self.robot.joint_names, tuple(s.q), s.gripper))
            self._sim.close()

    def __enter__(self) -> SimArm:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ commands
    def state(self) -> ArmState:
        """Where the arm is now."""
        with self._lock:
            return self._snapshot()

    def follow(self, times: Sequence[float], positions: Array) -> Trajectory:
        """Replace the present motion by the trajectory through ``positions`` ``(K, n)`` at
        ``times`` ``(K,)`` s from now; returns it. Raises (and changes nothing) when it is not
        allowed (:func:`trajectory_from_points`)."""
        with self._lock:
            traj = trajectory_from_points(self.robot, self._sim.data.qpos[self._qadr].copy(), times, positions)
            self._adopt(traj)
        return traj

    def run(self, trajectory: Trajectory) -> None:
        """Replace the present motion by ``trajectory``, which must start where the arm is."""
        with self._lock:
            validate_trajectory(self.robot, trajectory, start=self._sim.data.qpos[self._qadr])
            self._adopt(trajectory)

    def _adopt(self, traj: Trajectory) -> None:
        if len(traj.t) == 1:
            self._path, self._hold = None, traj.goal
        else:
            self._path, self._path_t0 = traj, float(self._sim.data.time)

    def hold(self) -> None:
        """Stop the present motion and hold where the arm is."""
        with self._lock:
            self._path = None
            self._hold = self._sim.data.qpos[self._qadr].copy()

    def gripper(self, position: float) -> float:
        """Move the gripper to ``position`` (m) at its velocity limit; returns how long it takes (s)."""
        g = gripper.of(self.robot)
        x = float(position)
        if not (np.isfinite(x) and g.lower <= x <= g.upper):
            raise InputError(f"gripper position {x} m is outside its range {g.lower:.4f} m to {g.upper:.4f} m")
        with self._lock:
            d = self._sim.data
            start = float(d.ctrl[self._fa[0]])
            duration = abs(x - start) / g.velocity
            self._grip = (start, x, float(d.time), duration)
        return duration

    # ------------------------------------------------------------------ stepping
    def _control(self) -> None:
        d = self._sim.data
        now = float(d.time)
        if self._path is not None:
            t = now - self._path_t0
            if t >= self._path.duration:
                self._hold, self._path = self._path.goal, None
            else:
                q, qd = self._path.interpolate([t])
                d.ctrl[self._apos] = q[0]
                d.ctrl[self._avel] = qd[0]
        if self._path is None:
            d.ctrl[self._apos] = self._hold
            d.ctrl[self._avel] = 0.0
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
            if self.on_state is not None:
                self.on_state(snapshot)
            deadline += self.tick
            late = time.perf_counter() - deadline
            if late < 0.0:
                self._quit.wait(-late)
            elif late > 10.0 * self.tick:
                deadline = time.perf_counter()  # fell far behind (a paused process): do not rush to catch up

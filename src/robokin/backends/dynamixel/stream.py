"""Moving the joints: a trajectory streamed to the servos, watched every cycle, and holding.

Streaming, with the profiles as a safety cap
    A trajectory is executed by streaming it: every cycle (``rate`` Hz, 100 by default) one
    SYNC_WRITE sends the trajectory's position at the present time to every joint and one
    SYNC_READ brings back Moving, present current, velocity and position. robokin's planners
    already shape the motion within each joint's velocity and acceleration limits and keep the
    joints synchronised; streaming keeps that shape (separate per-servo profile moves would arrive
    at different times), lets every sample be checked against the limits before it is written,
    and lets the move be watched and stopped at any cycle. The servos' Profile Velocity and
    Profile Acceleration are set as a cap (by default 1.25 times each joint's velocity limit and
    10 times its acceleration limit, but never above the servo's own Velocity and Acceleration
    Limits, which also bound the planners' limits on this backend:
    :mod:`~robokin.backends.dynamixel.servo_limits`), not as the shape: a wrong setpoint still cannot whip a joint
    around, and the cap is high enough that the servo follows the stream closely. When the bus is
    slower than ``rate``, each cycle sends the position for the time it is sent at, so the move
    keeps its timing with fewer setpoints; the trajectory's clock advances at most
    :data:`MAX_CLOCK_STEP` (or two periods) per cycle, so that a longer pause of the computer or
    the bus slows the move down instead of making the setpoint jump ahead.

Stopping
    A move stops, with the arm holding, when a joint lags more than ``max_lag`` behind the
    trajectory without catching up, when a servo reports a hardware error, when a servo stops
    answering (the others hold and the lost ones are named) and when cancelled; on Ctrl-C
    (KeyboardInterrupt) the arm is told to hold and the interrupt goes on.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import numpy as np

from robokin.backends.base import Progress
from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel import ticks
from robokin.backends.dynamixel.bus import Bus, decode
from robokin.backends.dynamixel.config import DynamixelConfig
from robokin.backends.dynamixel.connect import hardware_error
from robokin.backends.dynamixel.errors import (
    CorruptReplyError,
    DynamixelError,
    NoReplyError,
    ServoLostError,
    TrackingError,
)
from robokin.backends.dynamixel.ticks import TickMap
from robokin.errors import BackendError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.trajectory import Trajectory

#: the most trajectory time (s) one streaming cycle may advance: after a longer pause of this
#: process or of the bus, the move slows down instead of jumping ahead
MAX_CLOCK_STEP = 0.05


class Reading(NamedTuple):
    """One servo's reply to the streaming SYNC_READ, in register units."""

    position: int
    velocity: int
    current: int
    moving: bool
    error: int  # the status packet's error byte (bit 7: a hardware error is set)


class MoveReport(NamedTuple):
    """How the last :meth:`~robokin.backends.base.Backend.execute` went on the servos.

    Attributes
    ----------
    cycles : int
        Write + read cycles streamed.
    rate : float
        Cycles per second reached while streaming.
    max_lag : (n,) array
        The largest gap (rad) between a joint's measured position and its command, per joint.
    final_error : (n,) array
        Measured minus goal (rad) per joint when the move ended (after settling).
    settled : bool
        Every joint ended within ``tolerance`` of its goal.
    completed : bool
        The whole trajectory was streamed (False: cancelled or stopped).
    """

    cycles: int
    rate: float
    max_lag: Array
    final_error: Array
    settled: bool
    completed: bool


def read_state(bus: Bus, ids: Sequence[int]) -> dict[int, Reading]:
    """Every servo of ``ids`` in one SYNC_READ (Moving to Present Position)."""
    replies = bus.sync_read(ct.STATE_START, ct.STATE_LENGTH, list(ids))
    return {
        dxl_id: Reading(
            decode(data, ct.STATE_START, ct.PRESENT_POSITION),
            decode(data, ct.STATE_START, ct.PRESENT_VELOCITY),
            decode(data, ct.STATE_START, ct.PRESENT_CURRENT),
            bool(decode(data, ct.STATE_START, ct.MOVING)),
            error,
        )
        for dxl_id, (data, error) in replies.items()
    }


class Streamer:
    """The joints' servos on one open bus: read them, hold them, stream a trajectory to them.

    ``rate`` (cycles per second), ``tolerance`` and ``max_lag`` (rad), ``settle_timeout`` (s) and
    ``retries`` are the backend's options (:class:`~robokin.backends.dynamixel.DynamixelBackend`).
    """

    def __init__(
        self,
        bus: Bus,
        robot: Robot,
        cfg: DynamixelConfig,
        tick_map: TickMap,
        *,
        rate: float,
        tolerance: float,
        settle_timeout: float,
        max_lag: float,
        retries: int,
    ) -> None:
        self.bus, self.robot, self.config, self.ticks = bus, robot, cfg, tick_map
        self.rate, self.tolerance, self.settle_timeout = rate, tolerance, settle_timeout
        self.max_lag, self.retries = max_lag, retries

    def read_joints(self) -> Array:
        """The joints' present positions (rad)."""
        ids = self.config.joint_ids
        state = read_state(self.bus, ids)
        return self.ticks.ticks_to_joints([state[i].position for i in ids])

    def hold(self, ids: Sequence[int] | None = None) -> dict[int, int]:
        """Make the present position the goal of the joints among ``ids`` (default: all joints);
        returns the goals written, ``{id: ticks}``."""
        cfg = self.config
        targets = list(cfg.joint_ids if ids is None else ids)
        if not targets:
            return {}
        state = read_state(self.bus, targets)
        goals = {}
        for dxl_id in targets:
            goals[dxl_id] = self.ticks.clip(cfg.joint_ids.index(dxl_id), state[dxl_id].position)
        self.bus.sync_write(ct.GOAL_POSITION, goals)
        return goals

    def safe_hold(self, ids: Sequence[int]) -> bool:
        """Hold ``ids``; True when it worked (used while already handling another failure)."""
        try:
            self.hold(ids)
        except BackendError:
            return False
        return True

    def wait_still(self, goals: Mapping[int, int], timeout: float) -> tuple[Array, bool]:
        """Wait until every joint of ``goals`` is within ``tolerance`` of its goal and not moving.

        Returns the last measured joints (all joints, rad) and whether they arrived in time.
        """
        ids = self.config.joint_ids
        tol = self.tolerance * ticks.TICKS_PER_RAD
        deadline = time.perf_counter() + timeout
        while True:
            state = read_state(self.bus, ids)
            q = self.ticks.ticks_to_joints([state[i].position for i in ids])
            arrived = all(abs(state[i].position - g) <= tol and not state[i].moving for i, g in goals.items())
            if arrived or time.perf_counter() > deadline:
                return q, arrived
            time.sleep(0.005)

    def run(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float, MoveReport]:
        """Stream ``trajectory`` (already validated); returns whether it completed, how far (s) it
        got and the :class:`MoveReport`. A failure raises, with the arm told to hold."""
        ids = self.config.joint_ids
        n = self.robot.dof
        duration = trajectory.duration
        goal_q = np.asarray(trajectory.q[-1], dtype=float)
        goal_ticks = self.ticks.joints_to_ticks(goal_q)
        period = 1.0 / self.rate
        max_lag = np.zeros(n)
        last_lag = np.zeros(n)
        cycles = 0
        t = 0.0  # the trajectory's clock: wall time, but at most max_step per cycle
        max_step = max(2.0 * period, MAX_CLOCK_STEP)
        previous = np.asarray(trajectory.q[0], dtype=float)  # the command the servos had a cycle to follow
        t0 = last = time.perf_counter()
        try:
            while True:
                now = time.perf_counter()
                if cancelled():
                    return False, t, self._stop_and_report(ids, cycles, t0, max_lag, goal_q)
                if cycles:
                    t = min(duration, t + min(now - last, max_step))
                last = now
                q_cmd, _ = trajectory.interpolate([t])
                self.bus.sync_write(
                    ct.GOAL_POSITION, dict(zip(ids, self.ticks.joints_to_ticks(q_cmd[0]).tolist(), strict=True))
                )
                self._watch(ids, previous, max_lag, last_lag, t, now - t0)
                previous = q_cmd[0]
                cycles += 1
                if progress is not None:
                    progress(t / duration if duration > 0 else 1.0)
                if t >= duration:
                    break
                wait = last + period - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            stream_time = time.perf_counter() - t0
            final, settled = self.wait_still(dict(zip(ids, goal_ticks.tolist(), strict=True)), self.settle_timeout)
            report = MoveReport(
                cycles, cycles / stream_time if stream_time > 0 else 0.0, max_lag, final - goal_q, settled, True
            )
            return True, duration, report
        except DynamixelError:
            raise  # the arm was already told to hold (or cannot be told anything)
        except BaseException:  # Ctrl-C (KeyboardInterrupt), or an error in a progress callback
            self.safe_hold(ids)
            raise

    def _watch(
        self, ids: Sequence[int], q_cmd: Array, max_lag: Array, last_lag: Array, t: float, elapsed: float
    ) -> Array:
        """One SYNC_READ during a move: lost servos, hardware errors and lag stop it (holding).

        The lag is measured against ``q_cmd``, the command of the previous cycle: the one the
        servos have had a cycle to follow. A joint stops the move when it is more than
        ``max_lag`` behind on two readings in a row without closing the gap (``last_lag`` holds
        the previous reading's lags): a joint catching up after a late cycle on our side (the
        command then jumps ahead) closes the gap at the profile velocity; a blocked one does not.
        """
        try:
            state = read_state(self.bus, ids)
        except (NoReplyError, CorruptReplyError) as e:
            raise self._lost(ids, e, elapsed) from None
        alerts = [i for i in ids if state[i].error & ct.ALERT_BIT]
        if alerts:
            self.safe_hold(ids)
            errors = {i: self.bus.read(i, ct.HARDWARE_ERROR_STATUS) for i in alerts}
            raise hardware_error(
                self.bus,
                {i: s for i, s in errors.items() if s} or errors,
                f", {elapsed:.2f} s into the move, so the arm stopped and holds; reboot that servo once the cause "
                "is fixed",
            )
        q = self.ticks.ticks_to_joints([state[i].position for i in ids])
        lag = np.abs(q - q_cmd)
        np.maximum(max_lag, lag, out=max_lag)
        stuck = (lag > self.max_lag) & (last_lag > self.max_lag) & (lag >= last_lag - 1e-4)
        last_lag[:] = lag
        if np.any(stuck):
            self.safe_hold(ids)
            k = int(np.argmax(np.where(stuck, lag, -1.0)))
            j = self.robot.chain.joints[k]
            raise TrackingError(
                f"{j.name} is {lag[k]:.3f} rad away from where the trajectory puts it {t:.2f} s into the move and "
                f"not catching up (max_lag = {self.max_lag} rad), so the arm stopped and holds; check that nothing "
                "blocks it and that its servo is not overloaded"
            )
        return q

    def _lost(self, ids: Sequence[int], error: BackendError, elapsed: float) -> BackendError:
        """Find which servos stopped answering, hold the others, and say so."""
        lost = [i for i in ids if self.bus.find(i, attempts=self.retries + 1) is None]
        if not lost:
            self.safe_hold(ids)
            return error
        others = [i for i in ids if i not in lost]
        held = self.safe_hold(others)
        who = ", ".join(self.bus.who(i) for i in lost)
        verb = "stopped" if len(lost) == 1 else "all stopped"
        rest = "the other servos hold where they are" if held else "the other servos could not be told to hold"
        return ServoLostError(
            f"{who} {verb} answering {elapsed:.2f} s into the move; {rest}; check that servo's cable and power, "
            "then run robokin scan",
            lost,
        )

    def _stop_and_report(self, ids: Sequence[int], cycles: int, t0: float, max_lag: Array, goal_q: Array) -> MoveReport:
        """Hold after a cancel, wait for the arm to stand still and report how far the move got."""
        elapsed = time.perf_counter() - t0
        q, _ = self.wait_still(self.hold(ids), self.settle_timeout)
        rate = cycles / elapsed if elapsed > 0 else 0.0
        return MoveReport(cycles, rate, max_lag, q - goal_q, False, False)

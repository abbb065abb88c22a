"""What the simulated arm did against what was planned: measured joints, their error from the plan,
and the torque each joint's actuator delivered, with what its servo can give.

A :class:`RunSampler` is an observer of a :class:`~robokin.backends.sim.SimBackend` (called after
every physics step) that keeps, ``rate`` times a second of simulated time, the joints (``qpos``),
their speeds and the torque the actuators put on each joint (``qfrc_actuator``: the motor's torque
with the servo model, the PD servo's with gravity compensation with the ideal one).
:func:`plot_run` draws it against a planned trajectory.

With the servo model each joint's motor gives ``stall_torque * duty - back_emf * speed`` with the
duty in [-1, 1] (:mod:`robokin.backends.servo`): at a speed ``w`` its torque lies between
``-stall_torque - back_emf * w`` and ``stall_torque - back_emf * w``, the torque-speed line; the
sampler keeps the speed the step's force was computed at (MuJoCo's ``actuator_velocity``), so that
the band holds exactly.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from robokin.errors import InputError
from robokin.geometry import Array
from robokin.viz.figure import BAD_COLOR, STILL_SUFFIXES, new_figure, output_path, save
from robokin.viz.watch import SimWatch

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from robokin.backends.sim import SimBackend
    from robokin.model import Robot, Servo

#: samples a second of simulated time
DEFAULT_RATE = 200.0


class RunSamples(NamedTuple):
    """A simulated run, sampled: ``t (K,)`` simulated time (s), ``q (K, n)`` the joints (rad or m),
    ``qd (K, n)`` their speeds, ``torque (K, n)`` the actuators' torque on each joint (N m),
    ``speed (K, n)`` the speed each torque was computed at (the step's start), ``mode`` the
    simulator's servo model and ``servos`` each joint's servo (servo model) or None."""

    t: Array
    q: Array
    qd: Array
    torque: Array
    speed: Array
    mode: str
    servos: tuple[Servo, ...] | None


class RunSampler(SimWatch):
    """Samples of a simulated run, ``rate`` times a second of simulated time.

    :meth:`start` (or entering ``with``) takes the first sample (the arm as it is) and attaches to
    ``backend.observers``; :meth:`stop` detaches; :meth:`samples` returns the arrays.
    """

    def __init__(self, backend: SimBackend, *, rate: float = DEFAULT_RATE) -> None:
        if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0.0):
            raise InputError(f"a sampling rate must be a positive number of samples a second, got {rate!r}")
        super().__init__(backend)
        self.rate = float(rate)
        self._rows: list[tuple[float, Array, Array, Array, Array]] = []
        self._t0 = 0.0

    def _indices(self) -> None:
        m = self.backend.model
        names = self.backend.robot.joint_names
        self._qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self._dadr = np.array([m.joint(n).dofadr[0] for n in names])
        self._duty = np.array([m.actuator(f"{n}/duty").id for n in names]) if self.backend.mode == "servo" else None

    def _take(self, t: float) -> None:
        d = self.backend.data
        qd = d.qvel[self._dadr].copy()
        speed = d.actuator_velocity[self._duty].copy() if self._duty is not None else qd
        self._rows.append((t, d.qpos[self._qadr].copy(), qd, d.qfrc_actuator[self._dadr].copy(), speed))

    def _begin(self) -> None:
        self._indices()
        t = float(self.backend.data.time)
        if not self._rows:
            self._t0 = t
            self._take(t)

    def __call__(self, t: float) -> None:
        due = self._t0 + len(self._rows) / self.rate
        if t >= due - 0.5 * self.backend.timestep:
            self._take(t)

    def samples(self) -> RunSamples:
        """Everything sampled so far."""
        if not self._rows:
            raise InputError("the run has no sample yet: start the sampler before the move")
        t, q, qd, tau, w = (np.array(col) for col in zip(*self._rows, strict=True))
        servos: tuple[Servo, ...] | None = None
        if self.backend.mode == "servo":
            from robokin.backends.sim import robot_servos

            servos = tuple(robot_servos(self.backend.robot))
        return RunSamples(t, q, qd, tau, w, self.backend.mode, servos)


def torque_band(servo: Servo, speed: object) -> tuple[Array, Array]:
    """The lowest and highest torque (N m) ``servo`` can give at ``speed`` (rad/s, any shape):
    ``-stall - back_emf * speed`` and ``stall - back_emf * speed`` (full duty either way)."""
    w = np.asarray(speed, dtype=float)
    lo: Array = -servo.stall_torque - servo.back_emf * w
    hi: Array = servo.stall_torque - servo.back_emf * w
    return lo, hi


def plot_run(
    robot: Robot,
    run: RunSamples,
    planned_t: object,
    planned_q: object,
    path: str | os.PathLike[str] | None = None,
    *,
    degrees: bool = True,
    dpi: float = 100.0,
) -> Figure:
    """Per joint: the planned and the measured value against time with the error between them, and
    the torque delivered with the servo's stall torque and its torque-speed band.

    Parameters
    ----------
    robot : Robot
    run : RunSamples
        What the simulator did (:meth:`RunSampler.samples`).
    planned_t : (P,) array_like
        The plan's times (s), on the simulator's clock (``run.t[0]`` when it started there).
    planned_q : (P, n) array_like
        The planned joints; after its end the plan holds its last row.
    path : str or PathLike, optional
        Where to write the picture (.png, .svg, .pdf, ...); None only returns the figure.
    degrees : bool
        Revolute joints in degrees (prismatic in millimetres); False: rad and m.

    Returns
    -------
    matplotlib.figure.Figure
        Columns labelled ``"q:<joint>"`` and ``"torque:<joint>"``; lines with gids
        ``"planned:<joint>"``, ``"measured:<joint>"``, ``"error:<joint>"``, ``"torque:<joint>"``,
        ``"stall:<joint>:lower"``/``upper``.
    """
    if path is not None:
        output_path(path, STILL_SUFFIXES)
    tp = np.asarray(planned_t, dtype=float)
    qp = np.asarray(planned_q, dtype=float)
    n = robot.dof
    if tp.ndim != 1 or qp.shape != (tp.size, n) or tp.size < 1:
        raise InputError(f"a plan is times (P,) and joints (P, {n}), got shapes {tp.shape} and {qp.shape}")
    t = run.t
    rel = t - t[0]
    planned = np.stack([np.interp(t, tp, qp[:, i]) for i in range(n)], axis=1)
    fig = new_figure(12.0, 2.0 * n + 1.4, dpi)
    gs = fig.add_gridspec(
        n,
        2,
        left=0.08,
        right=0.97,
        top=1.0 - 0.8 / (2.0 * n + 1.4),
        bottom=0.55 / (2.0 * n + 1.4),
        hspace=0.35,
        wspace=0.32,
    )
    servos = run.servos
    ideal = servos is None
    first: Any = None
    for i, j in enumerate(robot.chain.joints):
        revolute = j.kind == "revolute"
        k = (180.0 / math.pi if revolute else 1000.0) if degrees else 1.0
        unit = ("°" if revolute else "mm") if degrees else ("rad" if revolute else "m")
        ax = fig.add_subplot(gs[i, 0], label=f"q:{j.name}", sharex=first)
        first = first or ax
        ax.plot(rel, planned[:, i] * k, color="#7f7f7f", ls="--", lw=1.4, label="planned", gid=f"planned:{j.name}")
        ax.plot(rel, run.q[:, i] * k, color="#1f77b4", lw=1.6, label="measured", gid=f"measured:{j.name}")
        ax.set_ylabel(f"{j.name}\n({unit})", fontsize=9)
        ex = ax.twinx()
        err = (run.q[:, i] - planned[:, i]) * 1000.0  # mrad or mm
        ex.plot(rel, err, color=BAD_COLOR, lw=1.0, alpha=0.8, label="error", gid=f"error:{j.name}")
        ex.set_ylabel("error (mrad)" if revolute else "error (mm)", fontsize=8, color=BAD_COLOR)
        ex.tick_params(labelsize=7, colors=BAD_COLOR)
        span = max(float(np.max(np.abs(err))), 1e-3) * 1.2
        ex.set_ylim(-span, span)
        tx = fig.add_subplot(gs[i, 1], label=f"torque:{j.name}", sharex=first)
        tx.plot(rel, run.torque[:, i], color="#2ca02c", lw=1.5, label="delivered", gid=f"torque:{j.name}")
        if servos is not None:
            servo = servos[i]
            lo, hi = torque_band(servo, run.speed[:, i])
            tx.fill_between(rel, lo, hi, color="#2ca02c", alpha=0.08, lw=0, label="available at the speed")
            for sign, end in ((-1.0, "lower"), (1.0, "upper")):
                tx.axhline(
                    sign * servo.stall_torque,
                    color=BAD_COLOR,
                    ls="--",
                    lw=1.1,
                    gid=f"stall:{j.name}:{end}",
                    label=f"± stall {servo.stall_torque:g} N·m" if end == "upper" else None,
                )
            peak = max(float(np.max(np.abs(run.torque[:, i]))), servo.stall_torque)
            tx.set_ylim(-1.15 * peak, 1.15 * peak)
        tx.set_ylabel("(N·m)" if revolute else "(N)", fontsize=9)
        for a in (ax, tx):
            a.grid(True, color="#e6e6e6", lw=0.7)
            a.tick_params(labelsize=8)
            if i < n - 1:
                a.tick_params(labelbottom=False)
        if i == 0:
            handles = ax.get_legend_handles_labels()
            more = ex.get_legend_handles_labels()
            ax.legend(handles[0] + more[0], handles[1] + more[1], fontsize=7, loc="best")
            tx.legend(fontsize=7, loc="best", title="ideal servo: no torque limit" if ideal else None)
            ax.set_title("joints: planned, measured, error (right axis)", fontsize=10)
            tx.set_title(
                "torque delivered (ideal servo: no torque limit)"
                if servos is None
                else f"torque delivered; the {servos[0].model} stall torque and torque-speed band",
                fontsize=10,
            )
        if i == n - 1:
            ax.set_xlabel("time (s)", fontsize=9)
            tx.set_xlabel("time (s)", fontsize=9)
    fig.suptitle(
        f"{robot.name} on the simulator ({'ideal servos' if ideal else 'servo model'}): measured against planned",
        fontsize=11,
    )
    if path is not None:
        save(fig, path)
    return fig


__all__ = ["DEFAULT_RATE", "RunSampler", "RunSamples", "plot_run", "torque_band"]

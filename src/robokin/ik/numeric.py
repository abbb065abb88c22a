"""Numeric IK for any serial arm: Levenberg-Marquardt with adaptive damping inside the joint box.

One start, on Python floats (the batched twin is :mod:`robokin.ik.numeric_batch`; the loop itself
is generated per robot and task, :mod:`robokin.ik.lm_loop_codegen`, and with the accelerator on
runs compiled by numba, the same expressions, :mod:`robokin.ik.lm_compiled`; the constants are in
:mod:`robokin.ik.settings`, with :class:`~robokin.ik.settings.NumericOptions`):

1. Evaluate the tool pose and Jacobian at ``q``; the residual ``e`` (position rows divided by the
   chain's length, orientation as the rotation vector of ``R_target R^T``, or the pitch error; see
   :mod:`robokin.ik.residual`) and the cost ``E = |e|^2 / 2``.
2. Stop with success when the position error is within ``tol`` (m) and the orientation (or pitch)
   error within ``tol_angle`` (rad).
3. Joints on a limit whose descent direction ``g = J^T e`` points outward are held for this step
   (their row and column of ``A = J^T J`` become the identity's, their ``g`` 0); the step solves
   ``(A + lam I) d = g`` (LDL^T), is scaled down to a largest joint motion of ``MAX_STEP`` and
   clipped into the joint box. Circular joints (a whole turn of range or more) run free and are
   wrapped at the end, so every iterate is within the limits.
4. Accept the step when it lowers ``E``: then ``lam *= max(LAM_DOWN, 1 - (2 rho - 1)^3)``, ``rho``
   the actual over the predicted decrease (Nielsen's schedule), floored at ``LAM_MIN``. Reject it
   otherwise: ``lam *= nu; nu *= 2``.
5. End the start after ``max_iterations`` steps, when ``lam`` exceeds ``LAM_MAX``, when the step
   is below ``STEP_MIN``, or at a local minimum: ``SLOW_STEPS`` accepted steps in a row that each
   lower ``E`` by less than ``SLOW`` of it, or ``FLAT_STEPS`` whose predicted decrease is below
   ``FLAT`` of it.

A target farther from joint 1 than the arm reaches (:meth:`NumericModel.beyond_reach`, a bound
from the link lengths) cannot succeed: when it is more than :data:`HOPELESS` times the reach
beyond, no search is made at all (its numbers would overflow); either way the reason says "beyond
reach" and by how much.

:func:`solve` makes the first start from ``q0``, else ``near``, else the nearest row of the seeded
start table, then restarts from other rows (:mod:`robokin.ik.starts`) until one succeeds.
Circular joints are moved by whole turns to the representative nearest ``near``. The answer is
measured again with the ``fk`` kernel (what ``robot.fk`` runs) and the joint limits, and only that
decides ``success``; a failed search returns the closest configuration found.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robokin import accel
from robokin.chain import LIMIT_TOLERANCE
from robokin.geometry import Array
from robokin.ik import residual
from robokin.ik.lm_loop_codegen import WHY
from robokin.ik.numeric_result import NumericIKResult, not_found
from robokin.ik.problem import NumericModel
from robokin.ik.settings import NumericOptions
from robokin.ik.starts import StartTable, restart_order, start_table
from robokin.ik.targets import Mask


def project(q: list[float], model: NumericModel) -> list[float]:
    """``q`` clipped into the box, except circular joints."""
    return [
        v if c else (lo if v < lo else (hi if v > hi else v))
        for v, lo, hi, c in zip(q, model.lower, model.upper, model.circular, strict=True)
    ]


def wrap_near(q: list[float], near: Sequence[float], model: NumericModel) -> list[float]:
    """Circular joints moved by whole turns to the representative within limits nearest ``near``."""
    tau, pi = residual.TAU, math.pi
    for i in model.circular_index:
        v, lo, hi, t = q[i], model.lower[i], model.upper[i], near[i]
        if lo <= v <= hi and -pi <= v - t <= pi:
            continue  # already the nearest representative
        k = round((t - v) / tau)
        cand = v + k * tau  # the representative nearest t: the answer when it is within limits
        if lo - LIMIT_TOLERANCE <= cand <= hi + LIMIT_TOLERANCE:
            q[i] = cand
            continue
        best = None
        for kk in (k, k - 1, k + 1, k - 2, k + 2):
            cand = v + kk * tau
            if lo - LIMIT_TOLERANCE <= cand <= hi + LIMIT_TOLERANCE and (best is None or abs(cand - t) < abs(best - t)):
                best = cand
        q[i] = best if best is not None else lo + (v - lo) % tau
    return q


def within_limits(q: Sequence[float], model: NumericModel) -> bool:
    """Every joint within its limits up to LIMIT_TOLERANCE (what ``robot.check_limits`` tests)."""
    for v, lo, hi in zip(q, model.lower, model.upper, strict=True):
        if not lo - LIMIT_TOLERANCE <= v <= hi + LIMIT_TOLERANCE:
            return False
    return True


@dataclass(slots=True)
class Attempt:
    """Where one start ended: ``q``, its cost and errors, the steps taken, and whether it met
    the tolerances (``why`` it stopped otherwise)."""

    q: list[float]
    cost: float
    err_p: float
    err_o: float
    iterations: int
    converged: bool
    why: str


@dataclass(slots=True)
class State:
    """A start in progress: the accepted ``q`` with its cost, errors and ``A``, ``g`` (``ag``),
    the damping ``lam`` and its growth ``nu``, the slow and flat step counts, the steps taken."""

    q: list[float]
    E: float
    ep: float
    eo: float
    ag: Sequence[float]
    lam: float
    nu: float
    slow: int
    flat: int
    it: int


def iterate(model: NumericModel, mask: Mask, target: Sequence[float], st: State, opts: NumericOptions) -> Attempt:
    """Levenberg-Marquardt steps from ``st`` until the start ends (see the module docstring), by
    the generated loop of :mod:`robokin.ik.lm_loop_codegen` (compiled when the accelerator is on,
    :mod:`robokin.ik.lm_compiled`)."""
    fn = _compiled(model, mask)
    if fn is not None:
        r = fn(tuple(st.q), tuple(target), tuple(st.ag), st.E, st.ep, st.eo, st.lam, st.nu, st.slow, st.flat, st.it,
               min(opts.max_iterations, _INT_MAX), float(opts.tol), float(opts.tol_angle), False)  # fmt: skip
        return _attempt(r, model.n)
    run = model.looper(mask)[0]

    def go() -> tuple[object, ...]:
        return run(st.q, target, st.E, st.ep, st.eo, st.ag, st.lam, st.nu, st.slow, st.flat, st.it,
                   opts.max_iterations, opts.tol, opts.tol_angle)  # fmt: skip

    return Attempt(*_python(go))


def attempt(model: NumericModel, mask: Mask, target: Sequence[float], q: list[float], opts: NumericOptions) -> Attempt:
    """One whole start from ``q`` (within the box), by the generated loop (compiled when the
    accelerator is on)."""
    fn = _compiled(model, mask)
    if fn is not None:
        r = fn(tuple(q), tuple(target), model.zero_ag, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0,
               min(opts.max_iterations, _INT_MAX), float(opts.tol), float(opts.tol_angle), True)  # fmt: skip
        return _attempt(r, model.n)
    start = model.looper(mask)[1]
    return Attempt(*_python(lambda: start(q, target, opts.max_iterations, opts.tol, opts.tol_angle)))


#: the compiled start counts steps in 64 bits: a larger max_iterations is as good as this one
_INT_MAX = 2**62


def _compiled(model: NumericModel, mask: Mask) -> Callable[..., tuple[Any, ...]] | None:
    """The compiled start of :mod:`robokin.ik.lm_compiled` when the accelerator is on and it is
    made (or worth making); else None."""
    if not accel.enabled():
        return None
    from robokin.ik import lm_compiled

    return lm_compiled.kernel(model, mask)


def _python(run: Callable[[], tuple[Any, ...]]) -> tuple[Any, ...]:
    """``run()``; with the accelerator on, its time counts towards compiling the start."""
    if not accel.enabled():
        return run()
    from robokin.ik import lm_compiled

    return lm_compiled.timed_python(run)


def _attempt(r: tuple[Any, ...], n: int) -> Attempt:
    """The :class:`Attempt` of a compiled start's ``(*q, E, ep, eo, it, code)``."""
    code = r[n + 4]
    return Attempt(list(r[:n]), r[n], r[n + 1], r[n + 2], r[n + 3], code == 0, WHY[code])


def measure(model: NumericModel, mask: Mask, target: Sequence[float], q: list[float]) -> tuple[float, float]:
    """Position error (m) and angle error (rad) of ``q``, from the ``fk`` kernel (what
    ``robot.fk`` runs) and the reference residuals of :mod:`robokin.ik.residual`."""
    out = model.fk(q, math.cos, math.sin)
    if mask == "pose":
        _, ep, eo = residual.pose(out, target, 1.0)
    elif mask == "position":
        _, ep, eo = residual.position(out, target, 1.0)
    else:
        _, ep, eo = residual.position_pitch(out, target, 1.0, q, model.pitch0, model.require_pitch())
    return ep, eo


def solve(
    model: NumericModel,
    mask: Mask,
    target: Sequence[float],
    opts: NumericOptions,
    *,
    q0: Sequence[float] | None = None,
    near: Sequence[float] | None = None,
    home: Sequence[float] | None = None,
) -> NumericIKResult:
    """Numeric IK of one target (see the module docstring).

    Parameters
    ----------
    model : NumericModel
    mask : "pose", "position" or "position+pitch"
    target : sequence of float
        Position (3), then the rotation (9, row-major) for ``"pose"`` or the pitch for
        ``"position+pitch"``.
    opts : NumericOptions
    q0 : (n,) sequence, optional
        The first start (projected into the box).
    near : (n,) sequence, optional
        The configuration the answer should be near: the first start when ``q0`` is not given,
        and circular joints end on the whole turn nearest it.
    home : (n,) sequence, optional
        Where circular joints end up near when neither ``near`` nor ``q0`` is given (default 0).

    Without ``q0`` and ``near`` the first start is the start-table row nearest the target; the
    restarts are other rows of the table (:func:`robokin.ik.starts.restart_order`).
    """
    first = q0 if q0 is not None else near
    anchor = near if near is not None else (q0 if q0 is not None else (home or [0.0] * model.n))
    miss = hopeless(model, target, opts.tol)
    if miss is not None:
        return beyond_reach(model, mask, target, opts, first, list(anchor), miss)
    search = Search(model, mask, target, opts, list(anchor))
    if first is None:
        search.dist = search.starts().distances_one(mask, target, model.scale)
        search.skip = int(search.dist.argmin())
        q_first = list(search.starts().rows[search.skip])
    else:
        q_first = project([float(v) for v in first], model)
    return search.run(attempt(model, mask, target, q_first, opts))


@dataclass(slots=True)
class Search:
    """The starts of one target: records each finished start, keeps the closest, picks the next
    start from the table (:func:`robokin.ik.starts.restart_order`, never ``skip``, the row used as
    the first start) and makes the result. The batch hands its last few rows over to this, mid-way."""

    model: NumericModel
    mask: Mask
    target: Sequence[float]
    opts: NumericOptions
    anchor: list[float]
    skip: int = -1
    k: int = 0  # index of the current start
    total: int = 0
    closest_q: list[float] | None = None
    closest_cost: float = math.inf
    dist: Array | None = None
    order: list[int] | None = None

    table: StartTable | None = None

    def starts(self) -> StartTable:
        if self.table is None:
            self.table = start_table(self.model, self.opts.restarts, self.opts.seed)
        return self.table

    def next_start(self) -> list[float]:
        """The table row of start ``k`` (``k >= 1``)."""
        if self.order is None:
            if self.dist is None:
                self.dist = self.starts().distances_one(self.mask, self.target, self.model.scale)
            self.order = restart_order(self.dist, self.skip, self.opts.restarts)
        return list(self.starts().rows[self.order[self.k - 1]])

    def finish(self, att: Attempt) -> NumericIKResult | None:
        """Record a finished start; the result when it succeeded (measured, within limits)."""
        model, target, opts = self.model, self.target, self.opts
        self.total += att.iterations
        if att.converged:
            q = wrap_near(list(att.q), self.anchor, model)
            ep, eo = measure(model, self.mask, target, q)
            if ep <= opts.tol and eo <= opts.tol_angle and within_limits(q, model):
                return NumericIKResult(np.array(q), True, self.total, ep, eo, None, self.k, self.mask)
        if att.cost < self.closest_cost:
            self.closest_q, self.closest_cost = att.q, att.cost
        return None

    def run(self, att: Attempt) -> NumericIKResult:
        """Finish start ``k`` with ``att``, then make the remaining starts; the result."""
        model, opts = self.model, self.opts
        while True:
            done = self.finish(att)
            if done is not None:
                return done
            self.k += 1
            if self.k > opts.restarts:
                break
            att = attempt(model, self.mask, self.target, self.next_start(), opts)
        assert self.closest_q is not None
        q = wrap_near(list(self.closest_q), self.anchor, model)
        ep, eo = measure(model, self.mask, self.target, q)
        why = failure_reason(model, self.mask, self.target, q, ep, eo, opts.restarts + 1, self.total, opts)
        return NumericIKResult(np.array(q), False, self.total, ep, eo, why, opts.restarts, self.mask)


def length_text(m: float) -> str:
    """A length for a message: mm below a metre, m above, "more than 1.8e+308 m" past a float."""
    if not math.isfinite(m):
        return f"more than {sys.float_info.max:.2g} m"
    return f"{m * 1000:.3g} mm" if m < 1.0 else f"{m:.4g} m"


#: a target beyond reach by more than this many times the reach (or metres, for a short arm) is
#: not searched: nothing could come of it, and its squared distances would overflow
HOPELESS = 1e3


def hopeless(model: NumericModel, target: Sequence[float], tol: float) -> float | None:
    """How far (m) the target is beyond reach when it is too far to search (:data:`HOPELESS`)."""
    miss = model.beyond_reach(target[0], target[1], target[2], tol)
    return miss if miss is not None and miss > HOPELESS * max(model.reach, 1.0) else None


def reach_sentence(model: NumericModel, target: Sequence[float], miss: float, which: str = "the target") -> str:
    """The start of a sentence: "the target (x, y, z) m is beyond reach: it lies ... from joint 1
    and the tool reaches at most ... from there" (``miss`` from :meth:`NumericModel.beyond_reach`)."""
    x, y, z = target[:3]
    return (
        f"{which} ({x:.4g}, {y:.4g}, {z:.4g}) m is beyond reach: it lies {length_text(miss + model.reach)} from "
        f"{model.joints[0].name} and the tool reaches at most {length_text(model.reach)} from there"
    )


def beyond_reach(
    model: NumericModel,
    mask: Mask,
    target: Sequence[float],
    opts: NumericOptions,
    first: Sequence[float] | None,
    anchor: list[float],
    miss: float,
    which: str = "the target",
) -> NumericIKResult:
    """The result for a target too far beyond reach to search (:func:`hopeless`; ``miss`` m
    beyond): ``q`` is the first start the search would make towards the point of the reach
    sphere nearest the target, and ``reason`` says by how much every configuration misses it.
    The position residual is capped at the largest float (a target farther than that from the
    tool, e.g. at (1.7e308, 1.7e308, 0), has no finite distance)."""
    cx, cy, cz = model.centre
    dx, dy, dz = target[0] - cx, target[1] - cy, target[2] - cz
    big = max(abs(dx), abs(dy), abs(dz))  # > 0: the target is beyond reach
    ux, uy, uz = dx / big, dy / big, dz / big
    h = math.hypot(ux, uy, uz)
    r = model.reach
    edge = [cx + r * ux / h, cy + r * uy / h, cz + r * uz / h, *target[3:]]
    if first is None:
        table = start_table(model, opts.restarts, opts.seed)
        q = list(table.rows[int(table.distances_one(mask, edge, model.scale).argmin())])
    else:
        q = project([float(v) for v in first], model)
    q = wrap_near(q, anchor, model)
    _, eo = measure(model, mask, edge, q)
    out = model.fk(q, math.cos, math.sin)
    # past the largest float the distance is not representable: report that (a finite lower bound)
    ep = min(math.hypot(target[0] - out[3], target[1] - out[7], target[2] - out[11]), sys.float_info.max)
    by = f"at least {length_text(miss)}" if math.isfinite(miss) else length_text(miss)
    why = f"{reach_sentence(model, target, miss, which)}, so every configuration misses it by {by}"
    return NumericIKResult(np.array(q), False, 0, ep, eo, why, 0, mask)


def failure_reason(
    model: NumericModel,
    mask: Mask,
    target: Sequence[float],
    q: Sequence[float],
    ep: float,
    eo: float,
    starts: int,
    iterations: int,
    opts: NumericOptions,
) -> str:
    """One sentence: that the target is beyond reach, when it is (:meth:`NumericModel.beyond_reach`),
    and how close the best try came; else what was asked, how close the best try came, which
    joints it leaves on a limit, and that more restarts may still find a configuration (the search
    is not exhaustive)."""
    miss = model.beyond_reach(target[0], target[1], target[2], opts.tol)
    if miss is not None:
        return f"{reach_sentence(model, target, miss)}; the closest configuration found misses it by {length_text(ep)}"
    at_limit = [
        j.name
        for j, v, c in zip(model.joints, q, model.circular, strict=True)
        if not c and (v <= j.lower + 1e-9 or v >= j.upper - 1e-9)
    ]
    return not_found(mask, opts.tol, opts.tol_angle, starts, iterations, ep, eo, at_limit)

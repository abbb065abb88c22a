"""Numeric IK of N targets at once: :mod:`robokin.ik.numeric` on arrays.

Every row follows exactly the single-target algorithm (same starts, same damping decisions, the
generated evaluator and solve in their vector form, hence the same numbers up to the last bit, where
NumPy's SIMD kernels and ``math`` may differ: answers agree within about 1e-12), but the rows advance
together: each pass over the loop evaluates the kernel once for every row still working, as one
NumPy call on ``(n, M)`` arrays. A row that succeeds, or runs out of starts, leaves the working
set and stops counting iterations; a row whose start fails moves on to its next start while the
others continue.

When only :data:`HANDOFF` rows are left working, NumPy's per-call cost outweighs the work, and
each of them finishes on the float path, from exactly where it is (the same state).

State is kept transposed, one contiguous row per quantity (``Q`` is ``(n, N)``, ``AG`` holds
``A`` and ``g`` as ``(n (n + 1) / 2 + n, N)``), because the generated code reads ``q[i]`` and
``ag[k]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robokin.chain import LIMIT_TOLERANCE
from robokin.geometry import Array
from robokin.ik import numeric as single
from robokin.ik import residual, settings
from robokin.ik.lm_codegen import upper_index
from robokin.ik.numeric_result import NumericIKBatch
from robokin.ik.problem import NumericModel
from robokin.ik.settings import MAX_STEP, NumericOptions
from robokin.ik.starts import StartTable, restart_order, start_table
from robokin.ik.targets import Mask

Bools = NDArray[np.bool_]
Ints = NDArray[np.intp]

#: when this few rows are still working, each finishes on the float path (from the same state)
HANDOFF = 48
#: targets ranked against the start table per chunk (keeps the (chunk, K) distances in cache)
RANK_CHUNK = 1024


def _step(model: NumericModel, Q: Array, AG: Array, lam: Array) -> tuple[Array, Array, Array]:
    """The step of the generated float loop (:mod:`robokin.ik.lm_loop_codegen`) on arrays: trial
    ``(n, M)``, largest move ``(M,)``, predicted decrease ``(M,)``."""
    n = model.n
    na = n * (n + 1) // 2
    index = upper_index(n)
    m = AG.copy()
    for i in range(n):
        if model.circular[i]:
            continue
        g = AG[na + i]
        f = ((Q[i] <= model.lower[i]) & (g < 0.0)) | ((Q[i] >= model.upper[i]) & (g > 0.0))
        if not f.any():
            continue
        for j in range(n):
            if j != i:
                m[index[i, j]][f] = 0.0
        m[na + i][f] = 0.0
        m[index[i, i]][f] = (1.0 - lam)[f]
    d = model.solve(m, lam)
    dm = np.abs(d[0])
    for i in range(1, n):
        dm = np.maximum(dm, np.abs(d[i]))
    with np.errstate(divide="ignore"):
        a = np.where(dm > MAX_STEP, MAX_STEP / dm, 1.0)
    dg = d[0] * m[na]
    dd = d[0] * d[0]
    for i in range(1, n):
        dg = dg + d[i] * m[na + i]
        dd = dd + d[i] * d[i]
    pred = a * dg - 0.5 * a * a * (dg - lam * dd)
    V = np.empty_like(Q)
    big = np.zeros(Q.shape[1])
    for i in range(n):
        v = Q[i] + a * d[i]
        if not model.circular[i]:
            v = np.minimum(np.maximum(v, model.lower[i]), model.upper[i])
        V[i] = v
        big = np.maximum(big, np.abs(v - Q[i])) if i else np.abs(v - Q[i])
    return V, big, pred


def _evaluate(fn: Any, X: Array, T: Array) -> tuple[Array, Array, Array, Array]:
    """``E, ep, eo (M,)`` and ``AG`` of the vector evaluator at ``X (n, M)`` for targets ``T (k, M)``."""
    r = fn(X, T)
    M = X.shape[1]
    AG = np.empty((len(r) - 3, M))
    for k in range(3, len(r)):
        AG[k - 3] = r[k]
    return np.broadcast_to(r[0], (M,)), np.broadcast_to(r[1], (M,)), np.broadcast_to(r[2], (M,)), AG


def wrap_near(Q: Array, near: Array, model: NumericModel) -> Array:
    """:func:`robokin.ik.numeric.wrap_near` on ``(n, M)`` arrays (``near`` the same shape)."""
    out = Q.copy()
    tau, pi = residual.TAU, math.pi
    for i in model.circular_index:
        v, t, lo, hi = Q[i], near[i], model.lower[i], model.upper[i]
        keep = (lo <= v) & (v <= hi) & (-pi <= v - t) & (v - t <= pi)
        k = np.round((t - v) / tau)
        best = np.full_like(v, np.nan)
        for kk in (k, k - 1, k + 1, k - 2, k + 2):
            cand = v + kk * tau
            ok = (lo - LIMIT_TOLERANCE <= cand) & (cand <= hi + LIMIT_TOLERANCE)
            better = ok & (np.isnan(best) | (np.abs(cand - t) < np.abs(best - t)))
            best = np.where(better, cand, best)
        best = np.where(np.isnan(best), lo + np.mod(v - lo, tau), best)
        out[i] = np.where(keep, v, best)
    return out


def measure(model: NumericModel, mask: Mask, T: Array, Q: Array) -> tuple[Array, Array]:
    """Position and angle errors ``(M,)`` of ``Q (n, M)`` from the ``fk`` kernel and the reference
    residuals (as :func:`robokin.ik.numeric.measure`)."""
    out = model.fk([Q[i] for i in range(model.n)], np.cos, np.sin)
    if mask == "pose":
        _, ep, eo = residual.pose_batch(out, T, 1.0)
    elif mask == "position":
        _, ep, eo = residual.position_batch(out, T, 1.0)
    else:
        _, ep, eo = residual.position_pitch_batch(out, T, 1.0, Q, model.pitch0, model.require_pitch())
    return np.broadcast_to(ep, Q.shape[1:]), np.broadcast_to(eo, Q.shape[1:])


def within_limits(model: NumericModel, Q: Array) -> Bools:
    """``(M,)``: every joint of ``Q (n, M)`` within its limits up to LIMIT_TOLERANCE."""
    lo = np.array(model.lower)[:, None] - LIMIT_TOLERANCE
    hi = np.array(model.upper)[:, None] + LIMIT_TOLERANCE
    ok: Bools = np.all((lo <= Q) & (hi >= Q), axis=0)
    return ok


class _Restarts:
    """Each row's restart order in the start table (nearest first, without the row used as the
    first start), computed for a row only when it first needs a restart."""

    def __init__(self, table: StartTable, mask: Mask, targets: Array, scale: float, skip: Ints, count: int) -> None:
        self.table, self.mask, self.targets, self.scale, self.skip = table, mask, targets, scale, skip
        self.count = count
        self.order: dict[int, Ints] = {}

    def rows(self, rows: Ints, k: Ints) -> Ints:
        """The start-table index of restart ``k (M,)`` (1-based) for each of ``rows (M,)``."""
        need = [int(r) for r in rows if int(r) not in self.order]
        for s in range(0, len(need), RANK_CHUNK):
            chunk = np.array(need[s : s + RANK_CHUNK])
            d = self.table.distances(self.mask, self.targets[chunk], self.scale)
            for r, dr in zip(chunk.tolist(), d, strict=True):
                self.order[r] = np.array(restart_order(dr, int(self.skip[r]), self.count), dtype=np.intp)
        out: Ints = np.array([self.order[int(r)][int(j) - 1] for r, j in zip(rows, k, strict=True)], dtype=np.intp)
        return out


class _Rows:
    """The state of every row, transposed (one contiguous array per quantity; see the module
    docstring), and the starts of each row."""

    def __init__(self, model: NumericModel, mask: Mask, targets: Array, opts: NumericOptions, Q0: Array,
                 anchor: Array, skip: Ints) -> None:  # fmt: skip
        n, N = model.n, targets.shape[0]
        na = n * (n + 1) // 2
        self.model, self.mask, self.opts = model, mask, opts
        self.fn = model.evaluator(mask, vector=True)
        self.table = start_table(model, opts.restarts, opts.seed)
        self.T = np.ascontiguousarray(targets.T)
        self.anchor, self.skip = anchor, skip
        self.restarts = _Restarts(self.table, mask, targets, model.scale, skip, opts.restarts)
        self.Q = np.ascontiguousarray(Q0.T, dtype=float)
        self.AG = np.zeros((na + n, N))
        self.E, self.ep, self.eo = np.zeros(N), np.zeros(N), np.zeros(N)
        self.lam, self.nu = np.zeros(N), np.zeros(N)
        self.slow, self.flat, self.it = np.zeros(N, int), np.zeros(N, int), np.zeros(N, int)
        self.fresh = np.ones(N, bool)  # at the start of an attempt: evaluate, no step yet
        self.attempt = np.zeros(N, int)
        self.total = np.zeros(N, int)
        self.best_E = np.full(N, np.inf)
        self.best_Q = self.Q.copy()
        self.done = np.zeros(N, bool)
        self.success = np.zeros(N, bool)
        self.final = np.zeros(N, bool)  # result_Q holds the answer
        self.result_Q = np.zeros((n, N))
        self.diag = [i * n - i * (i - 1) // 2 for i in range(n)]

    def run(self) -> None:
        active = np.arange(self.Q.shape[1])
        while active.size:
            if active.size <= HANDOFF:  # a few rows left: the float path beats NumPy's call overhead
                for r in active.tolist():
                    self.hand_over(r)
                return
            self.advance(active)
            active = active[~self.done[active]]

    def advance(self, active: Ints) -> None:
        """One pass: every row in ``active`` evaluates its start or takes one step."""
        opts, tol, tol_a = self.opts, self.opts.tol, self.opts.tol_angle
        fr = self.fresh[active]
        # an attempt past its step budget ends before stepping (as `while it < limit`)
        ended = ~fr & (self.it[active] >= opts.max_iterations)
        conv = np.zeros(active.size, bool)
        stepping = ~fr & ~ended
        X = self.Q[:, active].copy()
        pred = np.zeros(active.size)
        if stepping.any():
            st = np.flatnonzero(stepping)
            rows = active[st]
            V, big, pr = _step(self.model, self.Q[:, rows], self.AG[:, rows], self.lam[rows])
            still = big <= settings.STEP_MIN
            ended[st[still]] = True
            stepping[st[still]] = False
            X[:, st[~still]] = V[:, ~still]
            pred[st] = pr
        ev = np.flatnonzero(fr | stepping)
        if ev.size:
            rows = active[ev]
            Et, ept, eot, AGt = _evaluate(self.fn, X[:, ev], self.T[:, rows])
            f_loc = fr[ev]
            if f_loc.any():  # the start of an attempt
                fr_rows = rows[f_loc]
                self.E[fr_rows], self.ep[fr_rows], self.eo[fr_rows] = Et[f_loc], ept[f_loc], eot[f_loc]
                self.AG[:, fr_rows] = AGt[:, f_loc]
                hit = (ept[f_loc] <= tol) & (eot[f_loc] <= tol_a)
                conv[ev[f_loc][hit]] = True
                ended[ev[f_loc][hit]] = True
                begin = fr_rows[~hit]
                dmax = self.AG[self.diag[0], begin]
                for d in self.diag[1:]:
                    dmax = np.maximum(dmax, self.AG[d, begin])
                self.lam[begin] = np.maximum(settings.LAM_INIT * dmax, settings.LAM_MIN)
                self.nu[begin] = 2.0
                self.slow[begin] = self.flat[begin] = 0
                self.it[fr_rows] = 0
                self.fresh[fr_rows] = False
            s_loc = ~f_loc
            if s_loc.any():  # a step: accept or reject it
                self.judge(
                    rows[s_loc], ev[s_loc], Et[s_loc], ept[s_loc], eot[s_loc], AGt[:, s_loc], X, pred, conv, ended
                )
        e_loc = np.flatnonzero(ended)
        if e_loc.size:
            self.end_attempts(active[e_loc], conv[e_loc])

    def judge(self, rows: Ints, loc: Ints, Et: Array, ept: Array, eot: Array, AGt: Array, X: Array, pred: Array,
              conv: Bools, ended: Bools) -> None:  # fmt: skip
        """Accept (lower cost) or reject the trial of each stepping row, as
        :func:`robokin.ik.numeric.iterate` does."""
        tol, tol_a = self.opts.tol, self.opts.tol_angle
        self.it[rows] += 1
        acc = Et < self.E[rows]
        a_rows, a_loc = rows[acc], loc[acc]
        if a_rows.size:
            Ea, Eta, pa = self.E[a_rows], Et[acc], pred[a_loc]
            with np.errstate(divide="ignore", invalid="ignore"):
                rho = np.where(pa > 0.0, (Ea - Eta) / pa, 0.0)
            self.slow[a_rows] = np.where(Ea - Eta < settings.SLOW * Ea, self.slow[a_rows] + 1, 0)
            self.flat[a_rows] = np.where(pa < settings.FLAT * Ea, self.flat[a_rows] + 1, 0)
            self.Q[:, a_rows] = X[:, a_loc]
            self.E[a_rows], self.ep[a_rows], self.eo[a_rows] = Eta, ept[acc], eot[acc]
            hit = (self.ep[a_rows] <= tol) & (self.eo[a_rows] <= tol_a)
            stall = ~hit & ((self.slow[a_rows] >= settings.SLOW_STEPS) | (self.flat[a_rows] >= settings.FLAT_STEPS))
            conv[a_loc[hit]] = True
            ended[a_loc[hit | stall]] = True
            go = ~(hit | stall)
            g_rows = a_rows[go]
            self.AG[:, g_rows] = AGt[:, acc][:, go]
            u = 2.0 * rho[go] - 1.0
            self.lam[g_rows] = np.maximum(
                self.lam[g_rows] * np.maximum(settings.LAM_DOWN, 1.0 - u * u * u), settings.LAM_MIN
            )
            self.nu[g_rows] = 2.0
        r_rows, r_loc = rows[~acc], loc[~acc]
        if r_rows.size:
            self.lam[r_rows] = self.lam[r_rows] * self.nu[r_rows]
            self.nu[r_rows] = self.nu[r_rows] * 2.0
            ended[r_loc[self.lam[r_rows] > settings.LAM_MAX]] = True

    def end_attempts(self, rows: Ints, conv: Bools) -> None:
        """Rows whose start ended: count its steps, check a converged one, keep the closest,
        move on to the next start or finish (as :meth:`robokin.ik.numeric.Search.finish`)."""
        model, tol, tol_a = self.model, self.opts.tol, self.opts.tol_angle
        self.total[rows] += self.it[rows]
        ok = np.zeros(rows.size, bool)
        if conv.any():
            cr = rows[conv]
            Wq = wrap_near(self.Q[:, cr], self.anchor[:, cr], model)
            mp, mo = measure(model, self.mask, self.T[:, cr], Wq)
            good = (mp <= tol) & (mo <= tol_a) & within_limits(model, Wq)
            ok[np.flatnonzero(conv)[good]] = True
            self.result_Q[:, cr[good]] = Wq[:, good]
        win = rows[ok]
        self.success[win] = self.done[win] = self.final[win] = True
        lose = rows[~ok]
        better = lose[self.E[lose] < self.best_E[lose]]
        self.best_E[better] = self.E[better]
        self.best_Q[:, better] = self.Q[:, better]
        self.attempt[lose] += 1
        over = self.attempt[lose] > self.opts.restarts
        self.done[lose[over]] = True
        nxt = lose[~over]
        if nxt.size:
            idx = self.restarts.rows(nxt, self.attempt[nxt])
            self.Q[:, nxt] = self.table.Q[idx].T
            self.fresh[nxt] = True
            self.it[nxt] = 0

    def hand_over(self, r: int) -> None:
        """Finish row ``r`` on the float path of :mod:`robokin.ik.numeric`, from where it is: its
        current start and its remaining starts (what the vector path would do, to within the last bit)."""
        model, opts = self.model, self.opts
        search = single.Search(
            model, self.mask, self.T[:, r].tolist(), opts, self.anchor[:, r].tolist(), int(self.skip[r])
        )
        search.k, search.total = int(self.attempt[r]), int(self.total[r])
        if self.best_E[r] < math.inf:
            search.closest_q, search.closest_cost = self.best_Q[:, r].tolist(), float(self.best_E[r])
        order = self.restarts.order.get(r)
        if order is not None:
            search.order = order.tolist()
        q = self.Q[:, r].tolist()
        if self.fresh[r]:
            res = search.run(single.attempt(model, self.mask, search.target, q, opts))
        else:
            st = single.State(
                q,
                float(self.E[r]),
                float(self.ep[r]),
                float(self.eo[r]),
                self.AG[:, r].tolist(),
                float(self.lam[r]),
                float(self.nu[r]),
                int(self.slow[r]),
                int(self.flat[r]),
                int(self.it[r]),
            )
            res = search.run(single.iterate(model, self.mask, search.target, st, opts))
        self.result_Q[:, r] = res.q
        self.success[r], self.total[r], self.attempt[r] = res.success, res.iterations, res.restarts
        self.done[r] = self.final[r] = True


def solve_batch(
    model: NumericModel,
    mask: Mask,
    targets: Array,
    opts: NumericOptions,
    *,
    q0: Array | None = None,
    near: Array | None = None,
    home: Sequence[float] | None = None,
) -> NumericIKBatch:
    """Numeric IK of ``targets (N, k)`` (rows as the ``target`` of :func:`robokin.ik.numeric.solve`).

    ``q0`` and ``near`` are ``(N, n)`` (or None) with the meaning they have there; row ``i`` of
    the answer is what ``solve`` returns for target ``i``.
    """
    n, N = model.n, targets.shape[0]
    far = _beyond_reach(model, targets, opts.tol)
    limit = single.HOPELESS * max(model.reach, 1.0)
    if any(m > limit for m in far.values()):
        return _with_hopeless_rows(model, mask, targets, opts, far, q0, near, home)
    table = start_table(model, opts.restarts, opts.seed)
    first = q0 if q0 is not None else near
    if near is not None:
        anchor = np.ascontiguousarray(near.T)
    elif q0 is not None:
        anchor = np.ascontiguousarray(q0.T)
    else:
        anchor = np.broadcast_to(np.asarray(home if home is not None else [0.0] * n, dtype=float)[:, None], (n, N))
    skip = np.full(N, -1, dtype=np.intp)
    if first is None:
        Q0 = np.empty((N, n))
        for s in range(0, N, RANK_CHUNK):
            k0 = np.argmin(table.distances(mask, targets[s : s + RANK_CHUNK], model.scale), axis=1)
            skip[s : s + RANK_CHUNK] = k0
            Q0[s : s + RANK_CHUNK] = table.Q[k0]
    else:
        lo, hi = np.array(model.lower), np.array(model.upper)
        Q0 = np.where(np.array(model.circular), first, np.minimum(np.maximum(first, lo), hi))
    rows = _Rows(model, mask, targets, opts, Q0, anchor, skip)
    rows.run()
    rest = ~rows.final  # rows that ran out of starts in the vector path: their closest
    if rest.any():
        rows.result_Q[:, rest] = wrap_near(rows.best_Q[:, rest], anchor[:, rest], model)
    res_p, res_o = measure(model, mask, rows.T, rows.result_Q)
    used = np.where(rows.success, rows.attempt, opts.restarts)
    reasons = {i: _far_reason(model, targets, i, m, float(res_p[i])) for i, m in far.items() if not rows.success[i]}
    return NumericIKBatch(
        np.ascontiguousarray(rows.result_Q.T),
        rows.success,
        rows.total,
        np.array(res_p),
        np.array(res_o),
        used,
        mask,
        opts.tol,
        opts.tol_angle,
        reasons,
    )


def _far_reason(model: NumericModel, targets: Array, i: int, miss: float, ep: float) -> str:
    """Why target ``i``, ``miss`` m beyond reach, was not reached, as the single solve says it
    (:func:`robokin.ik.numeric.failure_reason`); ``ep`` is the closest configuration's miss."""
    start = single.reach_sentence(model, targets[i].tolist(), miss, f"target {i}")
    return f"{start}; the closest configuration found misses it by {single.length_text(ep)}"


def _beyond_reach(model: NumericModel, targets: Array, tol: float) -> dict[int, float]:
    """The rows whose target no configuration can bring the tool point within ``tol`` of, with
    how far beyond reach they are (m), as :meth:`robokin.ik.problem.NumericModel.beyond_reach`
    decides: that test, on the rows that a fast vector test does not rule out."""
    c = np.array(model.centre)
    with np.errstate(over="ignore", invalid="ignore"):
        d = targets[:, :3] - c
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))  # inf past 1e154 m: then surely far
    out: dict[int, float] = {}
    for i in np.flatnonzero(~(dist - model.reach <= tol * 0.5)).tolist():  # the others are within reach
        x, y, z = targets[i, :3].tolist()
        miss = model.beyond_reach(x, y, z, tol)
        if miss is not None:
            out[i] = miss
    return out


def _with_hopeless_rows(
    model: NumericModel,
    mask: Mask,
    targets: Array,
    opts: NumericOptions,
    far: dict[int, float],
    q0: Array | None,
    near: Array | None,
    home: Sequence[float] | None,
) -> NumericIKBatch:
    """The batch when some targets are too far beyond reach to search (:func:`robokin.ik.numeric.hopeless`):
    those rows as the single solve makes them (:func:`robokin.ik.numeric.beyond_reach`), the
    others solved together."""
    N, n = targets.shape[0], model.n
    limit = single.HOPELESS * max(model.reach, 1.0)
    skip = {i: m for i, m in far.items() if m > limit}
    keep = np.array([i for i in range(N) if i not in skip], dtype=np.intp)
    q = np.zeros((N, n))
    success = np.zeros(N, bool)
    iterations, used = np.zeros(N, int), np.zeros(N, int)
    res_p, res_o = np.zeros(N), np.zeros(N)
    reasons: dict[int, str] = {}
    if keep.size:
        sub = solve_batch(
            model,
            mask,
            targets[keep],
            opts,
            q0=None if q0 is None else q0[keep],
            near=None if near is None else near[keep],
            home=home,
        )
        q[keep], success[keep], iterations[keep], used[keep] = sub.q, sub.success, sub.iterations, sub.restarts
        res_p[keep], res_o[keep] = sub.residual_position_m, sub.residual_orientation_rad
        reasons = {i: _far_reason(model, targets, i, m, float(res_p[i])) for i, m in far.items() if i not in skip}
    home_q = list(home) if home is not None else [0.0] * n
    for i, miss in skip.items():
        t = targets[i].tolist()
        first = q0[i].tolist() if q0 is not None else (near[i].tolist() if near is not None else None)
        anchor = near[i].tolist() if near is not None else (q0[i].tolist() if q0 is not None else home_q)
        r = single.beyond_reach(model, mask, t, opts, first, anchor, miss, f"target {i}")
        q[i], res_p[i], res_o[i] = r.q, r.residual_position_m, r.residual_orientation_rad
        reasons[i] = r.reason or ""
    reasons = dict(sorted(reasons.items()))
    return NumericIKBatch(q, success, iterations, res_p, res_o, used, mask, opts.tol, opts.tol_angle, reasons)

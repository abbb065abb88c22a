"""Numeric IK: robokin against RTB's C++ ``ik_LM``, a pinocchio LM loop and ikpy, on the OMX and the UR5e.

    python benchmarks/bench_numeric_ik.py [--quick] [--json out.json]

Every solver gets the same targets: ``T = fk(q)`` of seeded random in-limit configurations, so
every target is reachable. Each answer is checked here, independently of the solver's own flag:
finite, within the joint limits (``robot.check_limits``), and ``fk`` within a position and an
angle tolerance of the target. The angle is ``2 asin(|R_t - R|_F / sqrt(8))`` (exact for small
angles, unlike ``acos`` of the trace).

Peers: Robotics Toolbox for Python 1.5 (``ets.ik_LM``, C++ Levenberg-Marquardt; the OMX from
``tests/data/omx_x.urdf``, the UR5e as a ``DHRobot`` built from robokin's DH table, since RTB's
``models.UR5`` has the UR5's numbers, not the UR5e's) and ikpy 4 (position only, OMX, a few
targets: it is slow), and pinocchio 3 through a Levenberg-Marquardt loop written here as its
documentation's inverse-kinematics example writes one (:class:`PinocchioLM`: damped least squares
on ``computeFrameJacobian`` and ``Jlog6``, full steps, clamped to the joint limits, seeded random
restarts), on models built from robokin's chains (checked to agree to 1e-12). Progress goes to
stderr, the report (Markdown) to stdout. ``rows(quick)`` gives benchmarks/run.py its rows.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import sys
import time
import types
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import robokin

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "tests" / "data" / "omx_x.urdf"
SEED = 20250601
STRICT = (1e-9, 1e-9)  # m, rad: robokin's default tolerances
LOOSE = (1e-5, 1e-5)  # m, rad: what RTB's tol=1e-12 on E = |e|^2 / 2 (|e| <= 1.4e-6) passes
perf_counter = time.perf_counter


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def angle_between(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return 2.0 * math.asin(min(1.0, float(np.linalg.norm(Ra - Rb)) / math.sqrt(8.0)))


def verified(arm: robokin.Robot, q: Any, T: np.ndarray, tol: tuple[float, float], position_only: bool = False) -> bool:
    """The answer ``q`` really puts the tool on ``T`` (position only, or the whole pose) within
    ``tol`` and every joint within its limits."""
    q = np.asarray(q, dtype=float)
    if q.shape != (arm.dof,) or not np.all(np.isfinite(q)) or arm.check_limits(q):
        return False
    F = arm.fk(q)
    if np.linalg.norm(F[:3, 3] - T[:3, 3]) > tol[0]:
        return False
    return position_only or angle_between(F[:3, :3], T[:3, :3]) <= tol[1]


def timed(fn: Callable[[Any], Any], items: list[Any]) -> tuple[list[float], list[Any]]:
    """Seconds per call of ``fn(item)`` (each call timed on its own, GC off) and the answers."""
    fn(items[0])  # warm-up
    was = gc.isenabled()
    gc.disable()
    try:
        ts, out = [], []
        for it in items:
            t0 = perf_counter()
            r = fn(it)
            ts.append(perf_counter() - t0)
            out.append(r)
    finally:
        if was:
            gc.enable()
    return ts, out


def stats(ts: list[float]) -> dict[str, float]:
    a = np.asarray(ts)
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "n": int(a.size)}


def us(s: float) -> str:
    return f"{s * 1e6:.1f} µs"


def pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


# ---------------------------------------------------------------------------------- peers
def rtb_models(omx: robokin.Robot, ur5e: robokin.Robot) -> dict[str, Any]:
    import roboticstoolbox as rtb

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rtb 1.5 deprecates Robot.URDF() in favour of URDF_read()
        omx_ets = rtb.ERobot.URDF(str(URDF)).ets(end="end_effector_link")
    assert ur5e.dh is not None
    links = [
        rtb.RevoluteDH(d=r.d, a=r.a, alpha=r.alpha, offset=r.theta_offset, qlim=[lo, hi])
        for r, lo, hi in zip(ur5e.dh.rows, ur5e.lower, ur5e.upper, strict=True)
    ]
    ur_ets = rtb.DHRobot(links, name="UR5e (robokin DH)").ets()
    return {"omx": omx_ets, "ur5e": ur_ets}


def check_models(arms: dict[str, robokin.Robot], ets: dict[str, Any]) -> dict[str, float]:
    """Largest |T_robokin - T_rtb| over 1000 configurations, per arm (must be ~1e-15)."""
    out = {}
    for name, arm in arms.items():
        Q = arm.random_configurations(1000, rng=SEED + 1)
        d = max(float(np.abs(arm.fk(q) - ets[name].eval(q)).max()) for q in Q)
        assert d < 1e-12, f"robokin and RTB disagree on the {name} by {d}"
        out[name] = d
    return out


class PinocchioLM:
    """Numeric IK with pinocchio as its users write it (its documentation's damped-least-squares
    example, with Levenberg-Marquardt's damping): per iteration ``forwardKinematics``,
    ``updateFramePlacement``, the error ``log(oMf^-1 T)`` in the tool frame, ``computeFrameJacobian``
    (LOCAL) times ``-Jlog6``, the step ``-J^T (J J^T + damping I)^-1 e``, ``integrate``, then the
    joint limits by clamping; a step that lowers the error is taken and the damping divided by 10,
    else the damping is multiplied by 10; a seeded random restart within the limits when
    ``max_iterations`` pass (30 and 100 restarts: RTB's ``ilimit`` and ``slimit``). Tolerance:
    ``|e| < tol``, the 6-vector (m, rad), as robokin's 1e-9."""

    def __init__(self, arm: robokin.Robot, seed: int = SEED) -> None:
        import pinocchio as pin

        self.pin = pin
        model = pin.Model()
        parent = 0
        for i, j in enumerate(arm.chain.joints):
            origin = arm.chain.base @ j.origin if i == 0 else j.origin
            axis = np.asarray(j.axis, dtype=float)
            if j.kind == "prismatic":
                jm: Any = pin.JointModelPrismaticUnaligned(axis)
            elif np.array_equal(axis, [1.0, 0.0, 0.0]):
                jm = pin.JointModelRX()
            elif np.array_equal(axis, [0.0, 1.0, 0.0]):
                jm = pin.JointModelRY()
            elif np.array_equal(axis, [0.0, 0.0, 1.0]):
                jm = pin.JointModelRZ()
            else:
                jm = pin.JointModelRevoluteUnaligned(axis)
            parent = model.addJoint(parent, jm, pin.SE3(origin[:3, :3].copy(), origin[:3, 3].copy()), j.name)
        T = arm.chain.tool
        self.fid = model.addFrame(
            pin.Frame("tool", parent, pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()), pin.FrameType.OP_FRAME)
        )
        model.lowerPositionLimit = np.asarray(arm.lower, dtype=float)
        model.upperPositionLimit = np.asarray(arm.upper, dtype=float)
        self.model, self.data = model, model.createData()
        self.lower, self.upper = arm.lower.copy(), arm.upper.copy()
        self.rng = np.random.default_rng(seed)
        self.eye = np.eye(6)

    def fk(self, q: np.ndarray) -> np.ndarray:
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.fid)
        return np.array(self.data.oMf[self.fid].homogeneous)

    def solve(self, T: np.ndarray, tol: float = 1e-9, max_iterations: int = 30, restarts: int = 100) -> Any:
        pin, model, data, fid = self.pin, self.model, self.data, self.fid
        target = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
        q = np.clip(np.zeros(model.nq), self.lower, self.upper)
        iterations = 0
        for start in range(restarts + 1):
            damping = 1e-3
            err, iMd = self._error(q, target)
            e2 = float(err @ err)
            for _ in range(max_iterations):
                if e2 < tol * tol:
                    return types.SimpleNamespace(q=q, success=True, iterations=iterations, restarts=start)
                iterations += 1
                J = -pin.Jlog6(iMd.inverse()) @ pin.computeFrameJacobian(model, data, q, fid)
                v = -J.T @ np.linalg.solve(J @ J.T + damping * self.eye, err)
                q_new = np.clip(pin.integrate(model, q, v), self.lower, self.upper)
                err_new, iMd_new = self._error(q_new, target)
                e2_new = float(err_new @ err_new)
                if e2_new < e2:  # accepted: trust the linear model more
                    q, err, iMd, e2 = q_new, err_new, iMd_new, e2_new
                    damping = max(damping * 0.1, 1e-12)
                else:
                    damping *= 10.0
            if e2 < tol * tol:
                return types.SimpleNamespace(q=q, success=True, iterations=iterations, restarts=start)
            q = self.rng.uniform(self.lower, self.upper)
        return types.SimpleNamespace(q=q, success=False, iterations=iterations, restarts=restarts)

    def _error(self, q: np.ndarray, target: Any) -> tuple[np.ndarray, Any]:
        """``log(oMf(q)^-1 target)`` (6,) and ``oMf^-1 target``; leaves ``data`` at ``q``."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.fid)
        iMd = self.data.oMf[self.fid].actInv(target)
        return pin.log(iMd).vector, iMd


def pinocchio_models(arms: dict[str, robokin.Robot]) -> dict[str, PinocchioLM]:
    """One :class:`PinocchioLM` per arm, its model checked against robokin's FK (max |ΔT| < 1e-12)."""
    out = {}
    for name, arm in arms.items():
        lm = PinocchioLM(arm)
        Q = arm.random_configurations(200, rng=SEED + 4)
        d = max(float(np.abs(arm.fk(q) - lm.fk(q)).max()) for q in Q)
        assert d < 1e-12, f"robokin and the pinocchio model disagree on the {name} by {d}"
        out[name] = lm
    return out


# ---------------------------------------------------------------------------------- measurements
def single(
    arm: robokin.Robot, ets: Any, Ts: list[np.ndarray], n_rtb: int, rounds: int, lm: PinocchioLM | None = None
) -> dict[str, Any]:
    """Single-target solves of the same poses: robokin numeric (and auto), RTB ik_LM at tol 1e-12
    and at its default tol, the pinocchio LM loop. Rounds interleave the libraries so that a slow
    spell hits all."""
    solvers: dict[str, Callable[[np.ndarray], Any]] = {
        "robokin numeric": lambda T: arm.ik_numeric(T),
        "robokin numeric, near=home": lambda T: arm.ik_numeric(T, near=arm.pose("home")),
        "robokin numeric, tol=1e-6": lambda T: arm.ik_numeric(T, tol=1e-6, tol_angle=1e-6),
        "rtb ik_LM tol=1e-12": lambda T: ets.ik_LM(T, tol=1e-12, joint_limits=True),
        "rtb ik_LM default tol": lambda T: ets.ik_LM(T, joint_limits=True),
    }
    if arm.has_closed_form:
        solvers["robokin ik (auto: closed form)"] = lambda T: arm.ik(T)
    if lm is not None:
        solvers["pinocchio LM"] = lm.solve
    times: dict[str, list[float]] = {k: [] for k in solvers}
    answers: dict[str, list[Any]] = {}
    for r in range(rounds):
        for name, fn in solvers.items():
            items = Ts[:n_rtb] if name.startswith(("rtb", "pinocchio")) else Ts
            ts, out = timed(fn, items)
            times[name] += ts
            answers.setdefault(name, out)
            log(f"  {arm.name} round {r + 1}/{rounds}: {name}: median {np.median(ts) * 1e6:.1f} µs")
    res: dict[str, Any] = {}
    for name, out in answers.items():
        items = Ts[: len(out)]
        if name.startswith("rtb"):
            reported = [bool(s.success) for s in out]
            qs = [s.q for s in out]
            iters = [int(s.iterations) for s in out]
            starts = [int(s.searches) for s in out]
        else:
            reported = [bool(s.success) for s in out]
            qs = [s.q for s in out]
            iters = [int(s.iterations) for s in out]
            starts = [int(s.restarts) + 1 for s in out]
        strict = [verified(arm, q, T, STRICT) for q, T in zip(qs, items, strict=True)]
        loose = [verified(arm, q, T, LOOSE) for q, T in zip(qs, items, strict=True)]
        res[name] = {
            "time": stats(times[name]),
            "targets": len(out),
            "reported": float(np.mean(reported)),
            "verified_strict": float(np.mean(strict)),
            "verified_loose": float(np.mean(loose)),
            "false_success_loose": int(sum(r and not v for r, v in zip(reported, loose, strict=True))),
            "false_success_strict": int(sum(r and not v for r, v in zip(reported, strict, strict=True))),
            "iterations_median": float(np.median(iters)),
            "starts_mean": float(np.mean(starts)),
        }
    return res


def ikpy_position(arm: robokin.Robot, Ts: list[np.ndarray]) -> dict[str, Any]:
    import ikpy.chain

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ikpy warns about the fixed links' mask entries
        chain = ikpy.chain.Chain.from_urdf_file(
            str(URDF), base_elements=["world"], active_links_mask=[False, False, True, True, True, True, False]
        )
    ps = [T[:3, 3] for T in Ts]
    ts, xs = timed(lambda p: chain.inverse_kinematics(p), ps)
    ik_q = [np.asarray(x)[2:6] for x in xs]
    ok = [verified(arm, q, T, (1e-6, 0.0), position_only=True) for q, T in zip(ik_q, Ts, strict=True)]
    ok9 = [verified(arm, q, T, STRICT, position_only=True) for q, T in zip(ik_q, Ts, strict=True)]
    rts, rs = timed(lambda p: arm.ik_numeric(p), ps)
    rk_ok = [verified(arm, r.q, T, STRICT, position_only=True) for r, T in zip(rs, Ts, strict=True)]
    return {
        "ikpy": {"time": stats(ts), "verified_1e-6": float(np.mean(ok)), "verified_strict": float(np.mean(ok9))},
        "robokin": {
            "time": stats(rts),
            "reported": float(np.mean([r.success for r in rs])),
            "verified_strict": float(np.mean(rk_ok)),
        },
        "targets": len(Ts),
    }


def batch(arm: robokin.Robot, N: int, repeats: int) -> dict[str, Any]:
    """``ik_numeric_batch`` of N pose targets: targets/s (best of ``repeats``), success, check."""
    Q = arm.random_configurations(N, rng=SEED + 2)
    T = arm.fk(Q)
    arm.ik_numeric_batch(T[:100])  # warm-up
    best = math.inf
    b = None
    for _ in range(repeats):
        t0 = perf_counter()
        b = arm.ik_numeric_batch(T)
        best = min(best, perf_counter() - t0)
    assert b is not None
    # independent check of every row, vectorised: fk, angle, limits
    F = arm.fk(b.q)
    ep = np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=1)
    eo = 2.0 * np.arcsin(np.minimum(1.0, np.linalg.norm(F[:, :3, :3] - T[:, :3, :3], axis=(1, 2)) / math.sqrt(8.0)))
    ok = (ep <= STRICT[0]) & (eo <= STRICT[1]) & arm.within_limits(b.q) & np.all(np.isfinite(b.q), axis=1)
    return {
        "targets": N,
        "seconds": best,
        "targets_per_s": N / best,
        "reported": float(np.mean(b.success)),
        "verified_strict": float(np.mean(ok)),
        "false_success": int(np.sum(b.success & ~ok)),
        "iterations_mean": float(np.mean(b.iterations)),
    }


# ---------------------------------------------------------------------------------- report
def report(raw: dict[str, Any]) -> str:
    lines = [
        "| metric | robokin | RTB ik_LM tol=1e-12 | ratio (RTB / robokin) | target | met? |",
        "|---|---|---|---|---|---|",
    ]
    for name in ("omx", "ur5e"):
        s = raw["single"][name]
        rk, rt = s["robokin numeric"], s["rtb ik_LM tol=1e-12"]
        for key, label in (("median", "median"), ("p99", "p99")):
            ratio = rt["time"][key] / rk["time"][key]
            target = "≥ 0.5× (robokin ≤ 2× RTB)" if key == "median" else "—"
            met = ("yes" if ratio >= 0.5 else "**NO**") if key == "median" else "—"
            lines.append(
                f"| {name} pose, one solve, {label} (numeric) | {us(rk['time'][key])} | {us(rt['time'][key])} "
                f"| {ratio:.2f}× | {target} | {met} |"
            )
        if "robokin ik (auto: closed form)" in s:
            au = s["robokin ik (auto: closed form)"]
            ratio = rt["time"]["median"] / au["time"]["median"]
            lines.append(
                f"| {name} pose, one solve, median (`ik`, auto = closed form) | {us(au['time']['median'])} "
                f"| {us(rt['time']['median'])} | {ratio:.2f}× | — | — |"
            )
        mt = s["robokin numeric, tol=1e-6"]
        lines.append(
            f"| {name} pose, one solve, median (numeric, tol=1e-6 m and rad: at least as strict as RTB's) "
            f"| {us(mt['time']['median'])} | {us(rt['time']['median'])} "
            f"| {rt['time']['median'] / mt['time']['median']:.2f}× | — | — |"
        )
        hm = s["robokin numeric, near=home"]
        lines.append(
            f"| {name} pose, one solve, median (numeric, near=home) | {us(hm['time']['median'])} "
            f"| {us(rt['time']['median'])} | {rt['time']['median'] / hm['time']['median']:.2f}× | — | — |"
        )
        if "pinocchio LM" in s:
            pl = s["pinocchio LM"]
            lines.append(
                f"| {name} pose, one solve, median (numeric) vs pinocchio LM loop "
                f"({pct(pl['verified_strict'])} verified 1e-9 m+rad) | {us(rk['time']['median'])} "
                f"| pinocchio: {us(pl['time']['median'])} | {pl['time']['median'] / rk['time']['median']:.2f}× "
                "(pinocchio / robokin) | — | — |"
            )
        rd = s["rtb ik_LM default tol"]
        lines.append(
            f"| {name} success, reported / verified 1e-9 m+rad / verified 1e-5 m+rad | "
            f"{pct(rk['reported'])} / {pct(rk['verified_strict'])} / {pct(rk['verified_loose'])} | "
            f"{pct(rt['reported'])} / {pct(rt['verified_strict'])} / {pct(rt['verified_loose'])} "
            f"(default tol: {pct(rd['reported'])} / {pct(rd['verified_strict'])} / {pct(rd['verified_loose'])}) "
            f"| — | ≥ 99.9 % verified, 0 false | {'yes' if rk['verified_strict'] >= 0.999 else '**NO**'} |"
        )
        lines.append(
            f"| {name} reported successes that fail the independent 1e-9 m+rad check | {rk['false_success_strict']} "
            f"of {rk['targets']} | {rt['false_success_strict']} of {rt['targets']}, within RTB's own tol (that fail "
            f"the 1e-5 check: {rt['false_success_loose']}; default tol: {rd['false_success_loose']}) | — | 0 | "
            f"{'yes' if rk['false_success_strict'] == 0 else '**NO**'} |"
        )
    ip = raw["ikpy"]
    lines.append(
        f"| omx position only, one solve, median (vs ikpy) | {us(ip['robokin']['time']['median'])}, "
        f"{pct(ip['robokin']['verified_strict'])} within 1e-9 m | ikpy: {us(ip['ikpy']['time']['median'])}, "
        f"{pct(ip['ikpy']['verified_1e-6'])} within 1e-6 m ({ip['targets']} targets) "
        f"| {ip['ikpy']['time']['median'] / ip['robokin']['time']['median']:.1f}× (ikpy / robokin) | — | — |"
    )
    for name in ("omx", "ur5e"):
        b = raw["batch"][name]
        target = "≥ 20,000 /s" if name == "omx" else "—"
        met = ("yes" if b["targets_per_s"] >= 20_000 else "**NO**") if name == "omx" else "—"
        lines.append(
            f"| {name} batched pose targets/s ({b['targets']:,} targets), verified / false | "
            f"{b['targets_per_s']:,.0f} /s, {pct(b['verified_strict'])} / {b['false_success']} | — | — "
            f"| {target} | {met} |"
        )
    return "\n".join(lines)


def notes(raw: dict[str, Any]) -> str:
    out = ["", "Notes:"]
    for name in ("omx", "ur5e"):
        s = raw["single"][name]
        for k, v in s.items():
            out.append(
                f"- {name}, {k}: {v['targets']} targets, median {us(v['time']['median'])}, p99 {us(v['time']['p99'])}; "
                f"iterations median {v['iterations_median']:.0f}, starts per target {v['starts_mean']:.2f}"
            )
    out.append(
        "- robokin's tolerances are 1e-9 m and 1e-9 rad on the measured pose; RTB's `tol` bounds "
        "E = |e|^2 / 2, so tol=1e-12 lets |e| reach 1.4e-6 and the default (1e-6) lets it reach 1.4e-3."
    )
    out.append(
        "- RTB restarts from configurations drawn by its C++ code (std::rand), which this script does not seed; "
        "robokin's starts come from its seeded start table."
    )
    out.append(f"- model agreement robokin vs RTB (max |ΔT| over 1000 configurations): {raw['model_check']}")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer targets and rounds")
    ap.add_argument("--json", type=Path, help="also write every number to this file")
    args = ap.parse_args()
    n_single = 300 if args.quick else 1000
    n_rtb = 300 if args.quick else 1000
    rounds = 1 if args.quick else 2
    n_batch = 20_000 if args.quick else 50_000

    raw = measure(n_single, n_rtb, rounds, n_batch)
    print(report(raw))
    print(notes(raw))
    if args.json:
        args.json.write_text(json.dumps(raw, indent=2))


def prepare_compiled(arms: dict[str, robokin.Robot], position: bool) -> None:
    """With the accelerator on (run.py turns it on), compile or load the single solve's numba start
    of each task timed here now, as a process that means to make many solves would
    (:func:`robokin.ik.lm_compiled.prepare`), rather than after its first seconds of pure-Python
    solves."""
    from robokin import accel

    if not accel.enabled():
        return
    from robokin.ik import lm_compiled

    for name, arm in arms.items():
        t0 = perf_counter()
        lm_compiled.prepare(arm._ik.numeric, "pose")
        if position and name == "omx":
            lm_compiled.prepare(arm._ik.numeric, "position")
        log(f"{name}: compiled single-solve start ready in {perf_counter() - t0:.2f} s")


def measure(n_single: int, n_rtb: int, rounds: int, n_batch: int, ikpy: bool = True) -> dict[str, Any]:
    """Every number of the report (see :func:`main` for the sizes)."""
    arms = {"omx": robokin.load("omx"), "ur5e": robokin.load("ur5e")}
    prepare_compiled(arms, ikpy)
    ets = rtb_models(arms["omx"], arms["ur5e"])
    lms = pinocchio_models(arms)
    raw: dict[str, Any] = {"model_check": check_models(arms, ets), "single": {}, "batch": {}}
    for name, arm in arms.items():
        Q = arm.random_configurations(n_single, rng=SEED)
        Ts = list(arm.fk(Q))
        log(f"{name}: {n_single} single-target solves")
        raw["single"][name] = single(arm, ets[name], Ts, n_rtb, rounds, lms[name])
    if ikpy:
        log("omx: ikpy, position only")
        Q = arms["omx"].random_configurations(100, rng=SEED + 3)
        raw["ikpy"] = ikpy_position(arms["omx"], list(arms["omx"].fk(Q)))
    for name, arm in arms.items():
        log(f"{name}: batch of {n_batch}")
        raw["batch"][name] = batch(arm, n_batch, 3)
    return raw


def rows(quick: bool) -> list[dict[str, Any]]:
    """benchmarks/run.py's rows: one numeric solve (median) and batched targets/s, robokin against RTB's
    ``ik_LM`` (C++, tol=1e-12, joint limits) and the pinocchio LM loop, per arm; a peer without a
    batch solver is counted one target after another (1 / its median)."""
    raw = measure(150 if quick else 400, 150 if quick else 400, 1 if quick else 2, 5_000 if quick else 20_000, False)
    out: list[dict[str, Any]] = []

    def row(metric: str, robokin_: str, peer: str, ratio: float | None, target: str, met: bool | None) -> None:
        out.append({"metric": metric, "robokin": robokin_, "peer": peer, "ratio": ratio, "target": target, "met": met})

    for name in ("omx", "ur5e"):
        s = raw["single"][name]
        rk = s["robokin numeric"]
        t = rk["time"]["median"]
        ok = f"{pct(rk['verified_strict'])} verified"
        for key, label, target, need in (
            ("rtb ik_LM tol=1e-12", "RTB C++ `ik_LM(T, tol=1e-12, joint_limits=True)`", "≥ 0.5×", 0.5),
            ("pinocchio LM", "pinocchio LM loop (`computeFrameJacobian`, in bench_numeric_ik.py)", "info", None),
        ):
            p = s[key]
            pt = p["time"]["median"]
            row(
                f"6. numeric IK, {name} pose, one solve (µs, median) vs {label}",
                f"{t * 1e6:.1f} ({ok})",
                f"{pt * 1e6:.1f} ({pct(p['verified_strict'])} verified 1e-9, {pct(p['verified_loose'])} 1e-5)",
                pt / t,
                target,
                None if need is None else pt / t >= need,
            )
        b = raw["batch"][name]
        rate = b["targets_per_s"]
        rt_rate = 1.0 / s["rtb ik_LM tol=1e-12"]["time"]["median"]
        pin_rate = 1.0 / s["pinocchio LM"]["time"]["median"]
        row(
            f"6. numeric IK, {name}, `ik_numeric_batch` of {b['targets']:,} poses (targets/s) vs RTB, pinocchio "
            "one by one",
            f"{rate:,.0f} ({pct(b['verified_strict'])} verified)",
            f"RTB {rt_rate:,.0f}, pinocchio {pin_rate:,.0f}",
            rate / rt_rate,
            "≥ 20,000 /s" if name == "omx" else "info",
            rate >= 20_000 if name == "omx" else None,
        )
    return out


if __name__ == "__main__":
    main()

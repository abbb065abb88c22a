"""robokin against its peers on the OpenMANIPULATOR-X, in one run.

    python benchmarks/run.py [--quick] [--json out.json]

Peers: pinocchio (single FK, numeric IK), Robotics Toolbox for Python (batched FK, IK), ikpy
(numeric IK), a hand-written NumPy closed-form FK of the OMX and the same closed form compiled by
numba on one core (both defined below). Every library solves the same problems (same seeded
configurations and targets) on the same machine, in one process; the results are checked to agree
before anything is timed. See benchmarks/README.md for how to read the table.

robokin's compiled kernels (the ``fast`` extra, numba) run where numba is installed, unless
``ROBOKIN_ACCEL=0``: a long-running process such as this one is past the automatic switch's rent
time, so the script turns them on from the start (``robokin.accel.use(True)``); the
batched rows also time the NumPy path.
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import math
import os
import platform
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "tests" / "data" / "omx_x.urdf"
TOOL = "end_effector_link"
SEED = 20250101
#: RTB's ik_LM(T, q0=zeros, joint_limits=True) on the machine of issue 18's table (s): what its
#: absolute IK target (5 µs) was set against
RTB_IK_REFERENCE = 23e-6
N_BATCH = 100_000
ENV_PREFIXES = ("OPENBLAS", "OMP_", "MKL_", "NVPL", "GOTO", "BLIS", "PYTHON")  # printed when set

perf_counter = time.perf_counter


def compiled_available() -> tuple[bool, str]:
    """Whether robokin's compiled kernels run in this benchmark, and why not."""
    from robokin import accel, extras

    if os.environ.get(accel.ENV, "").strip().lower() in ("0", "off", "false", "no"):
        return False, f"{accel.ENV}=0"
    if not extras.installed("numba"):
        return False, "numba not installed"
    return True, ""


def use_compiled(flag: bool) -> None:
    """Run robokin's batched kinematics compiled (True) or on NumPy (False)."""
    from robokin import accel

    accel.use(flag)


def numba_threads(k: int | None) -> int:
    """Set numba's thread count (None: all of them); the count in use."""
    import numba

    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS if k is None else k)
    return int(numba.get_num_threads())


# ---------------------------------------------------------------------------------- settings
class Settings:
    """How hard to try: the full run, or --quick (same problems, fewer repetitions)."""

    def __init__(self, quick: bool) -> None:
        self.quick = quick
        self.fk_inner = 2_000  # calls per timed block (single FK)
        self.fk_blocks = 30 if quick else 200  # timed blocks (median over blocks)
        self.batch_repeats = 5 if quick else 21  # timed runs of each 100k batch
        self.ik_targets = 1_000 if quick else 5_000  # robokin single-target IK
        self.ik_passes = 2 if quick else 3
        self.rtb_targets = 200 if quick else 1_000  # RTB ik_LM, same targets (first ones)
        self.ikpy_targets = 20 if quick else 100  # ikpy is slow: a few targets only


# ---------------------------------------------------------------------------------- timing
def _no_gc(fn: Callable[[], Any]) -> Any:
    """Run ``fn`` with the garbage collector off (as timeit does), for every library alike."""
    was = gc.isenabled()
    gc.disable()
    try:
        return fn()
    finally:
        if was:
            gc.enable()


def time_blocks(loop: Callable[[int], None], inner: int, blocks: int) -> list[float]:
    """Seconds per call, one value per block of ``inner`` calls made by ``loop(inner)``."""
    loop(inner)  # warm-up
    loop(inner)

    def run() -> list[float]:
        out = []
        for _ in range(blocks):
            t0 = perf_counter()
            loop(inner)
            out.append((perf_counter() - t0) / inner)
        return out

    result: list[float] = _no_gc(run)
    return result


def time_runs(fn: Callable[[], Any], repeats: int, warmup: int = 2) -> list[float]:
    """Seconds per call of ``fn()``, ``repeats`` times after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()

    def run() -> list[float]:
        out = []
        for _ in range(repeats):
            t0 = perf_counter()
            fn()
            out.append(perf_counter() - t0)
        return out

    result: list[float] = _no_gc(run)
    return result


def timer_overhead() -> float:
    """Median cost (s) of an empty ``t0 = perf_counter(); perf_counter() - t0``."""
    ts = []
    for _ in range(20_000):
        t0 = perf_counter()
        ts.append(perf_counter() - t0)
    return statistics.median(ts)


def ik_times(ik: Callable[..., Any], targets: list[Any], near: list[float], passes: int) -> list[float]:
    """Seconds per ``ik(p, w, near=near)`` call, each call timed on its own, ``passes`` times."""

    def run() -> list[float]:
        ts = []
        for _ in range(passes):
            for p, w in targets:
                t0 = perf_counter()
                ik(p, w, near=near)
                ts.append(perf_counter() - t0)
        return ts

    result: list[float] = _no_gc(run)
    return result


def stats(ts: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(ts, dtype=float)
    return {
        "median": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "min": float(a.min()),
        "max": float(a.max()),
        "n": int(a.size),
    }


# ---------------------------------------------------------------------------------- reference FK
def handwritten_fk(Q: np.ndarray) -> np.ndarray:
    """Closed-form FK of the OMX (tool end_effector_link), written out by hand for NumPy.

    Base (0.012, 0, 0.017), yaw q1, joint 2 0.0595 above joint 1, then three pitch joints about
    +y: link 2 (0.024, 0, 0.128), link 3 (0.124, 0, 0), tool (0.126, 0, 0). With R = Rz(q1)
    Ry(q2 + q3 + q4) and the reach r / height z in the arm's plane.
    """
    q1, q2 = Q[:, 0], Q[:, 1]
    q23 = q2 + Q[:, 2]
    q234 = q23 + Q[:, 3]
    c1, s1 = np.cos(q1), np.sin(q1)
    c2, s2 = np.cos(q2), np.sin(q2)
    c23, s23 = np.cos(q23), np.sin(q23)
    c234, s234 = np.cos(q234), np.sin(q234)
    r = 0.024 * c2 + 0.128 * s2 + 0.124 * c23 + 0.126 * c234
    z = 0.0765 - 0.024 * s2 + 0.128 * c2 - 0.124 * s23 - 0.126 * s234
    T = np.empty((Q.shape[0], 4, 4))
    T[:, 0, 0] = c1 * c234
    T[:, 0, 1] = -s1
    T[:, 0, 2] = c1 * s234
    T[:, 0, 3] = 0.012 + c1 * r
    T[:, 1, 0] = s1 * c234
    T[:, 1, 1] = c1
    T[:, 1, 2] = s1 * s234
    T[:, 1, 3] = s1 * r
    T[:, 2, 0] = -s234
    T[:, 2, 1] = 0.0
    T[:, 2, 2] = c234
    T[:, 2, 3] = z
    T[:, 3, :3] = 0.0
    T[:, 3, 3] = 1.0
    return T


_CLOSED: list[Callable[[np.ndarray], np.ndarray]] = []


def numba_closed_form_fk() -> Callable[[np.ndarray], np.ndarray]:
    """:func:`handwritten_fk`'s formulas compiled by numba, one loop on one core (compiled on first
    use, not cached: nothing is written to the checkout)."""
    if _CLOSED:
        return _CLOSED[0]
    from numba import njit

    @njit(nogil=True)
    def loop(Q: np.ndarray, T: np.ndarray) -> None:  # pragma: no cover - compiled
        for k in range(Q.shape[0]):
            q1, q2 = Q[k, 0], Q[k, 1]
            q23 = q2 + Q[k, 2]
            q234 = q23 + Q[k, 3]
            c1, s1 = math.cos(q1), math.sin(q1)
            c2, s2 = math.cos(q2), math.sin(q2)
            c23, s23 = math.cos(q23), math.sin(q23)
            c234, s234 = math.cos(q234), math.sin(q234)
            r = 0.024 * c2 + 0.128 * s2 + 0.124 * c23 + 0.126 * c234
            z = 0.0765 - 0.024 * s2 + 0.128 * c2 - 0.124 * s23 - 0.126 * s234
            T[k, 0, 0], T[k, 0, 1], T[k, 0, 2], T[k, 0, 3] = c1 * c234, -s1, c1 * s234, 0.012 + c1 * r
            T[k, 1, 0], T[k, 1, 1], T[k, 1, 2], T[k, 1, 3] = s1 * c234, c1, s1 * s234, s1 * r
            T[k, 2, 0], T[k, 2, 1], T[k, 2, 2], T[k, 2, 3] = -s234, 0.0, c234, z
            T[k, 3, 0], T[k, 3, 1], T[k, 3, 2], T[k, 3, 3] = 0.0, 0.0, 0.0, 1.0

    def fk(Q: np.ndarray) -> np.ndarray:
        T = np.empty((Q.shape[0], 4, 4))
        loop(Q, T)
        return T

    fk(np.zeros((2, 4)))  # compile
    _CLOSED.append(fk)
    return fk


def wrapped(a: np.ndarray) -> np.ndarray:
    """Angles (or angle differences) wrapped to (-pi, pi]."""
    return math.pi - np.mod(math.pi - a, 2.0 * math.pi)


# ---------------------------------------------------------------------------------- the suite
class Suite:
    def __init__(self, settings: Settings) -> None:
        self.s = settings
        self.rows: list[dict[str, Any]] = []
        self.raw: dict[str, Any] = {}
        self.notes: list[str] = []

        import robokin

        self.arm = robokin.load("omx")
        self.rng = np.random.default_rng(SEED)
        self.Q = self.arm.random_configurations(N_BATCH, self.rng)  # in-limit, seeded

    # ------------------------------------------------------------------ output rows
    def row(
        self,
        metric: str,
        robokin: str,
        peer: str = "—",
        ratio: float | None = None,
        target: str = "—",
        met: bool | None = None,
    ) -> None:
        self.rows.append(
            {
                "metric": metric,
                "robokin": robokin,
                "peer": peer,
                "ratio": ratio,
                "target": target,
                "met": met,
            }
        )

    def log(self, msg: str) -> None:
        print(f"[bench] {msg}", file=sys.stderr, flush=True)

    # ------------------------------------------------------------------ 1. single FK
    def single_fk(self) -> None:
        import pinocchio as pin

        arm = self.arm
        model = pin.buildModelFromUrdf(str(URDF))
        data = model.createData()
        fid = model.getFrameId(TOOL)
        q_np = self.Q[0].copy()
        q_list = [float(v) for v in q_np]

        pin.forwardKinematics(model, data, q_np)
        pin.updateFramePlacement(model, data, fid)
        T_pin = data.oMf[fid].homogeneous
        for q in self.Q[:1000]:  # agreement on many configurations, not just the timed one
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            d = np.abs(arm.fk(q.tolist()) - data.oMf[fid].homogeneous).max()
            assert d < 1e-12, f"robokin and pinocchio FK differ by {d}"
        assert np.abs(arm.fk(q_list) - T_pin).max() < 1e-12
        assert np.abs(arm.fk(q_np) - T_pin).max() < 1e-12

        fk = arm.fk
        fkin, upd, oMf = pin.forwardKinematics, pin.updateFramePlacement, data.oMf

        def loop_list(n: int) -> None:
            for _ in range(n):
                fk(q_list)

        def loop_array(n: int) -> None:
            for _ in range(n):
                fk(q_np)

        def loop_pin(n: int) -> None:
            for _ in range(n):
                fkin(model, data, q_np)
                upd(model, data, fid)
                _ = oMf[fid]

        def loop_pin_matrix(n: int) -> None:
            for _ in range(n):
                fkin(model, data, q_np)
                upd(model, data, fid)
                _ = oMf[fid].homogeneous

        inner, blocks = self.s.fk_inner, self.s.fk_blocks
        # interleave the libraries block by block, so that a slow phase of the machine hits all
        res: dict[str, list[float]] = {"list": [], "array": [], "pin": [], "pin_matrix": []}
        loops = {"list": loop_list, "array": loop_array, "pin": loop_pin, "pin_matrix": loop_pin_matrix}
        for _ in range(5):
            for name, loop in loops.items():
                res[name] += time_blocks(loop, inner, max(1, blocks // 5))
        st = {k: stats(v) for k, v in res.items()}
        self.raw["fk_single"] = {
            "unit": "s per call",
            "calls_per_block": inner,
            "robokin_fk_list": st["list"],
            "robokin_fk_ndarray": st["array"],
            "pinocchio_fk_updateFramePlacement_oMf": st["pin"],
            "pinocchio_same_plus_homogeneous": st["pin_matrix"],
        }
        pin_t = st["pin"]["median"]
        for key, label in (("list", "Python list"), ("array", "1-D ndarray")):
            t = st[key]["median"]
            ratio = pin_t / t
            self.row(
                f"1. single `fk(q)`, q a {label} (µs, median)",
                f"{t * 1e6:.2f}",
                f"{pin_t * 1e6:.2f} (pinocchio)",
                ratio,
                "≥ 0.67× (≤ 1.5× pin's time)",
                ratio >= 1.0 / 1.5,
            )
        self.notes.append(
            "1: pinocchio = forwardKinematics + updateFramePlacement + data.oMf[id] (an SE3, no copy); "
            f"with .homogeneous (a 4x4 ndarray, as robokin returns) it takes {st['pin_matrix']['median'] * 1e6:.2f} µs."
        )

    # ------------------------------------------------------------------ 2. batched FK
    @functools.cached_property
    def ets(self) -> Any:
        """RTB's model of the OMX (the URDF, tool end_effector_link)."""
        import roboticstoolbox as rtb

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # rtb 1.5 deprecates Robot.URDF() in favour of URDF_read()
            return rtb.ERobot.URDF(str(URDF)).ets(end=TOOL)

    def batch_fk(self) -> None:
        arm, Q, ets = self.arm, self.Q, self.ets
        compiled, why = compiled_available()

        use_compiled(False)
        T_np = arm.fk(Q)
        T_rtb = ets.eval(Q)  # rtb 1.5: an (N, n) array is a trajectory, evaluated in C -> (N, 4, 4)
        T_hand = handwritten_fk(Q)
        assert T_np.shape == T_rtb.shape == T_hand.shape == (N_BATCH, 4, 4), (T_np.shape, T_rtb.shape)
        diffs = {"rtb": float(np.abs(T_np - T_rtb).max()), "hand": float(np.abs(T_np - T_hand).max())}
        fns: dict[str, Callable[[], Any]] = {
            "numpy": lambda: (use_compiled(False), arm.fk(Q)),
            "rtb": lambda: ets.eval(Q),
            "hand": lambda: handwritten_fk(Q),
        }
        threads = 0
        if compiled:
            closed = numba_closed_form_fk()
            use_compiled(True)
            threads = numba_threads(None)
            diffs["compiled"] = float(np.abs(arm.fk(Q) - T_np).max())
            diffs["numba_closed_form"] = float(np.abs(closed(Q) - T_np).max())
            fns["compiled"] = lambda: (use_compiled(True), arm.fk(Q))
            fns["closed"] = lambda: closed(Q)
        for k, d in diffs.items():
            assert d < 1e-12, f"robokin and {k} batched FK differ by {d}"
        del T_np, T_rtb, T_hand

        reps = self.s.batch_repeats
        res: dict[str, list[float]] = {k: [] for k in fns}
        for _ in range(reps):  # interleaved, one run each per round
            for name, fn in fns.items():
                res[name] += time_runs(fn, 1, warmup=1 if not res[name] else 0)
        use_compiled(compiled)
        st = {k: stats(v) for k, v in res.items()}
        self.raw["fk_batch"] = {
            "unit": "s per batch",
            "N": N_BATCH,
            "max_abs_diff_vs_robokin_numpy": diffs,
            "robokin_fk_numpy": st["numpy"],
            "rtb_ets_eval": st["rtb"],
            "handwritten_numpy": st["hand"],
        }
        t_np = st["numpy"]["median"]
        rtb_t, hand_t = st["rtb"]["median"], st["hand"]["median"]
        if compiled:
            t = st["compiled"]["median"]
            closed_t = st["closed"]["median"]
            self.raw["fk_batch"].update(
                {"robokin_fk_compiled": st["compiled"], "numba_closed_form_one_core": st["closed"], "threads": threads}
            )
            self.row(
                f"2. batched FK, 100k configs, (N, 4, 4) (ms, median; compiled, {threads} threads) vs RTB `ets.eval`",
                f"{t * 1e3:.2f} ({N_BATCH / t / 1e6:.1f} M/s)",
                f"{rtb_t * 1e3:.2f}",
                rtb_t / t,
                "≥ 5×",
                rtb_t / t >= 5.0,
            )
            self.row(
                "2. same vs the OMX's closed form compiled by numba, one core",
                f"{t * 1e3:.2f}",
                f"{closed_t * 1e3:.2f} ({N_BATCH / closed_t / 1e6:.1f} M/s)",
                closed_t / t,
                "≥ 0.5×",
                closed_t / t >= 0.5,
            )
        else:
            for label in ("vs RTB `ets.eval(Q)`", "vs the closed form compiled by numba, one core"):
                self.row(f"2. batched FK, 100k configs (compiled) {label}", f"n/a ({why})")
        self.row(
            "2. batched FK, NumPy path (ms, median) vs RTB `ets.eval(Q)`",
            f"{t_np * 1e3:.2f} ({N_BATCH / t_np / 1e6:.1f} M/s)",
            f"{rtb_t * 1e3:.2f}",
            rtb_t / t_np,
            "info" if compiled else "≥ 5×",
            None if compiled else rtb_t / t_np >= 5.0,
        )
        self.row(
            "2. batched FK, NumPy path vs hand-written NumPy",
            f"{t_np * 1e3:.2f}",
            f"{hand_t * 1e3:.2f}",
            hand_t / t_np,
            "info" if compiled else "≥ 0.9×",
            None if compiled else hand_t / t_np >= 0.9,
        )
        self.notes.append(
            "2: RTB 1.5's ets.eval batches natively: an (N, 4) array is a trajectory, looped over in its C "
            "extension and returned as (N, 4, 4). The compiled closed form is `handwritten_fk`'s formulas in a "
            "numba loop (no parallelism: one core), writing the same (N, 4, 4). robokin compiled: "
            "`robokin.ik._numba_kin`, any chain, rows split over numba's threads. Max |ΔT| vs robokin's NumPy path: "
            + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items())
            + "."
        )
        self.raw["fk_batch"]["configs_per_s_robokin"] = N_BATCH / (st["compiled"]["median"] if compiled else t_np)

    # ------------------------------------------------------------------ 3. single-target IK
    def single_ik(self) -> None:
        import ikpy.chain

        arm, ets = self.arm, self.ets
        n = self.s.ik_targets
        Qt = self.arm.random_configurations(n, np.random.default_rng(SEED + 3))
        Tt = arm.fk(Qt)
        W = arm.pitch(Qt)
        targets = [(Tt[i, :3, 3].tolist(), float(W[i])) for i in range(n)]
        near = arm.pose("home").tolist()

        # correctness first: does every target get a best solution that reproduces it?
        rk_ok = []
        for p, w in targets:
            res = arm.ik(p, w, near=near)
            rk_ok.append(res.best is not None and float(np.abs(arm.fk(res.best)[:3, 3] - p).max()) < 1e-9)
        rk_success = float(np.mean(rk_ok))

        ik = arm.ik
        overhead = timer_overhead()

        for p, w in targets[:200]:  # warm-up
            ik(p, w, near=near)
        rk = stats(ik_times(ik, targets, near, self.s.ik_passes))

        # RTB's C++ Levenberg-Marquardt, on the first rtb_targets of the same targets
        m = self.s.rtb_targets
        ik_LM = ets.ik_LM
        T_list = [np.ascontiguousarray(Tt[i]) for i in range(m)]
        zeros = np.zeros(arm.dof)
        for T in T_list[:20]:  # warm-up
            ik_LM(T, q0=zeros, joint_limits=True)
            ik_LM(T, tol=1e-12, joint_limits=True)
        lower, upper = arm.lower - 1e-9, arm.upper + 1e-9

        def run_rtb() -> tuple[list[float], list[float], list[float], list[Any], list[Any]]:
            """RTB and robokin in alternating blocks of 50 targets, so that both see the same machine
            (block by block rather than call by call, so that neither runs with the other's caches).
            RTB as its users call it: ``ik_LM(T, q0=zeros, joint_limits=True)`` (T a 4x4 ndarray, the
            default tol), and as the old table did, with ``tol=1e-12`` and random starts."""
            ts: list[float] = []
            strict_ts: list[float] = []
            rk_ts: list[float] = []
            sols, strict_sols = [], []
            for start in range(0, m, 50):
                rk_ts += ik_times(ik, targets[start : min(start + 50, m)], near, self.s.ik_passes)
                for T in T_list[start : start + 50]:
                    t0 = perf_counter()
                    sol = ik_LM(T, q0=zeros, joint_limits=True)
                    ts.append(perf_counter() - t0)
                    sols.append(sol)
                for T in T_list[start : start + 50]:
                    t0 = perf_counter()
                    sol = ik_LM(T, tol=1e-12, joint_limits=True)
                    strict_ts.append(perf_counter() - t0)
                    strict_sols.append(sol)
            return ts, strict_ts, rk_ts, sols, strict_sols

        rtb_ts, rtb_strict_ts, rk_same_ts, sols, strict_sols = _no_gc(run_rtb)
        rt = stats(rtb_ts)
        rt_strict = stats(rtb_strict_ts)
        rtb_success = float(np.mean([bool(s.success) for s in sols]))
        verified, rtb_err = [], []
        for sol, T in zip(sols, T_list, strict=True):
            q = np.asarray(sol.q, dtype=float)
            err = float(np.linalg.norm(arm.fk(q)[:3, 3] - T[:3, 3]))
            rtb_err.append(err)
            # the default tol = 1e-6 on E = e.e / 2 lets |e| reach 1.4e-3: 2e-3 m checks limits, not precision
            verified.append(bool(sol.success) and bool(np.all((q >= lower) & (q <= upper))) and err < 2e-3)
        rtb_err_a = np.array(rtb_err)
        rtb_verified = float(np.mean(verified))
        rk_same = stats(rk_same_ts)

        # ikpy, position only, on the first ikpy_targets of the same targets
        k = self.s.ikpy_targets
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # ikpy warns about the fixed links' mask entries
            chain = ikpy.chain.Chain.from_urdf_file(
                str(URDF),
                base_elements=["world"],
                active_links_mask=[False, False, True, True, True, True, False],
            )
        chain.inverse_kinematics(targets[0][0])  # warm-up

        def run_ikpy() -> tuple[list[float], list[Any]]:
            ts, sols = [], []
            for p, _ in targets[:k]:
                t0 = perf_counter()
                x = chain.inverse_kinematics(p)
                ts.append(perf_counter() - t0)
                sols.append(x)
            return ts, sols

        ikpy_ts, xs = _no_gc(run_ikpy)
        ip = stats(ikpy_ts)
        ikpy_err = np.array(
            [
                np.linalg.norm(chain.forward_kinematics(x)[:3, 3] - np.array(p))
                for x, (p, _) in zip(xs, targets, strict=False)
            ]
        )
        ikpy_ok = float(np.mean(ikpy_err < 1e-6))

        self.raw["ik_single"] = {
            "unit": "s per call",
            "timer_overhead_s": overhead,
            "robokin_ik": rk,
            "robokin_ik_targets": n,
            "robokin_success_1e-9m": rk_success,
            "robokin_ik_passes": self.s.ik_passes,
            "robokin_ik_on_rtb_targets": rk_same,
            "rtb_ik_LM_q0_zeros_default_tol": rt,
            "rtb_ik_LM_tol_1e-12": rt_strict,
            "rtb_tol_1e-12_success_reported": float(np.mean([bool(x.success) for x in strict_sols])),
            "rtb_targets": m,
            "rtb_success_reported": rtb_success,
            "rtb_success_verified": rtb_verified,
            "rtb_position_error_median_m": float(np.median(rtb_err_a)),
            "rtb_position_error_max_m": float(rtb_err_a.max()),
            "rtb_within_1e-9m": float(np.mean(rtb_err_a < 1e-9)),
            "rtb_searches_median": float(np.median([s.searches for s in sols])),
            "rtb_iterations_median": float(np.median([s.iterations for s in sols])),
            "ikpy_inverse_kinematics": ip,
            "ikpy_targets": k,
            "ikpy_success_1e-6m": ikpy_ok,
            "ikpy_position_error_median_m": float(np.median(ikpy_err)),
            "ikpy_position_error_max_m": float(ikpy_err.max()),
        }
        t = rk["median"]
        self.row(
            "3. `ik(xyz, pitch, near=…)`, one target, all branches (µs, median)",
            f"{t * 1e6:.2f} (p99 {rk['p99'] * 1e6:.1f})",
            "—",
            None,
            "≤ 5 µs",
            t <= 5e-6,
        )
        ratio = rt["median"] / rk_same["median"]
        self.row(
            f"3. `ik` vs RTB C++ `ik_LM(T, q0=zeros, joint_limits=True)` (µs, median, {m} targets)",
            f"{rk_same['median'] * 1e6:.2f}",
            f"{rt['median'] * 1e6:.2f} (p99 {rt['p99'] * 1e6:.0f})",
            ratio,
            "≥ 4×",
            ratio >= 4.0,
        )
        self.row(
            "3. same vs RTB `ik_LM(T, tol=1e-12, joint_limits=True)` (random restarts; the old table's call)",
            f"{rk_same['median'] * 1e6:.2f}",
            f"{rt_strict['median'] * 1e6:.2f}",
            rt_strict["median"] / rk_same["median"],
            "info",
            None,
        )
        self.row(
            "3. success rate (robokin: `best` reproduces the target to 1e-9 m)",
            f"{rk_success:.1%}",
            f"RTB {rtb_success:.1%} reported, {rtb_verified:.1%} verified",
            None,
            "info",
            None,
        )
        self.row(
            f"3. vs ikpy `inverse_kinematics`, position only (µs, median, {k} targets)",
            f"{t * 1e6:.2f}",
            f"{ip['median'] * 1e6:.0f}; success {ikpy_ok:.0%} (|Δp| < 1e-6 m)",
            ip["median"] / t,
            "info",
            None,
        )
        self.notes.append(
            f"3: per-call times from perf_counter around each call (timer overhead {overhead * 1e9:.0f} ns, "
            "included); robokin near = the home pose, pure Python whatever the accelerator (a numba call costs "
            "more than the solve). RTB as its users call it: ik_LM(T, q0=zeros, joint_limits=True), T a 4x4 "
            "ndarray, the default tol 1e-6 on E = |e|^2 / 2 (|Δp| up to ~1.4e-3 m; robokin's answers are exact to "
            "~1e-15 m). RTB 'verified' = success, within limits and |Δp| < 2e-3 m. The tol=1e-12 row restarts "
            "from Eigen's Random (std::rand), which this script does not seed. "
            "ikpy starts from zeros and solves position only (3 equations, 4 joints)."
        )
        self.notes.append(
            "3: the absolute target (≤ 5 µs) was set where RTB's ik_LM(T, q0=zeros, joint_limits=True) took "
            f"{RTB_IK_REFERENCE * 1e6:.0f} µs (issue 18's table); a shared 2-core host runs at different speeds "
            f"from one phase to the next (this run: RTB {rt['median'] * 1e6:.1f} µs). Scaled by RTB's time in this "
            f"run to that machine, robokin's median is {t * RTB_IK_REFERENCE / rt['median'] * 1e6:.1f} µs (an "
            "estimate, for the phase; the ratio rows are the measurement)."
        )

    # ------------------------------------------------------------------ 4. batched IK
    def batch_ik(self) -> None:
        arm, Q = self.arm, self.Q
        T = arm.fk(Q)
        P = np.ascontiguousarray(T[:, :3, 3])
        W = arm.pitch(Q)

        compiled, why = compiled_available()
        fns: dict[str, Callable[[], Any]] = {"numpy": lambda: (use_compiled(False), arm.ik_batch(P, W))}
        counts: list[int] = []
        if compiled:
            import numba

            most = int(numba.config.NUMBA_NUM_THREADS)
            counts = sorted({1, min(2, most), most})
            for k in counts:
                fns[f"compiled_{k}"] = lambda k=k: (use_compiled(True), numba_threads(k), arm.ik_batch(P, W))
            use_compiled(True)
            arm.ik_batch(P[:10], W[:10])  # load the kernels
        res_t: dict[str, list[float]] = {k: [] for k in fns}
        for _ in range(self.s.batch_repeats):  # interleaved
            for name, fn in fns.items():
                res_t[name] += time_runs(fn, 1, warmup=1 if not res_t[name] else 0)
        if compiled:
            numba_threads(None)
        use_compiled(compiled)
        sts = {k: stats(v) for k, v in res_t.items()}
        st = sts[f"compiled_{counts[-1]}"] if compiled else sts["numpy"]
        rate = N_BATCH / st["median"]

        res = arm.ik_batch(P, W, near=Q)
        if compiled:  # the compiled answers are NumPy's (to 1e-12; tests/test_kinematics_accel.py)
            use_compiled(False)
            ref = arm.ik_batch(P, W, near=Q)
            use_compiled(True)
            assert np.array_equal(ref.has_best, res.has_best)
            d = float(np.nanmax(np.abs(ref.best - res.best)))
            assert d < 1e-12, f"compiled and NumPy ik_batch differ by {d}"
        assert res.q.shape == (N_BATCH, 4, 4), res.q.shape
        diff = np.abs(wrapped(res.q - Q[:, None, :]))  # NaN for unreachable branches -> no match
        match = np.any(np.all(diff <= 1e-6, axis=-1), axis=1)
        strict = np.any(np.all(np.abs(res.q - Q[:, None, :]) <= 1e-6, axis=-1), axis=1)
        frac_q = float(match.mean())

        has = res.has_best
        pos_err = np.full(N_BATCH, np.inf)
        if has.any():
            Tb = arm.fk(res.best[has])
            pos_err[has] = np.abs(Tb[:, :3, 3] - P[has]).max(axis=1)
            pitch_err = float(np.abs(wrapped(arm.pitch(res.best[has]) - W[has])).max())
        else:
            pitch_err = math.nan
        ok_p = pos_err <= 1e-9
        frac_p = float(ok_p.mean())
        self.raw["ik_batch"] = {
            "unit": "s per batch",
            "N": N_BATCH,
            "robokin_ik_batch": sts,
            "targets_per_s": rate,
            "roundtrip_branch_equals_q_1e-6rad": frac_q,
            "roundtrip_branch_equals_q_unwrapped": float(strict.mean()),
            "roundtrip_misses": int((~match).sum()),
            "has_best": float(has.mean()),
            "fk_best_equals_target_1e-9m": frac_p,
            "fk_best_max_position_error_m": float(pos_err[has].max()) if has.any() else math.nan,
            "fk_best_max_pitch_error_rad": pitch_err,
        }
        if not match.all():
            i = int(np.argmin(match))
            self.raw["ik_batch"]["first_roundtrip_miss"] = {"q": Q[i].tolist(), "branches": res.q[i].tolist()}
        if not ok_p.all():
            i = int(np.argmin(ok_p))
            self.raw["ik_batch"]["first_fk_miss"] = {"q": Q[i].tolist(), "error_m": float(pos_err[i])}
        np_rate = N_BATCH / sts["numpy"]["median"]
        if compiled:
            one = sts["compiled_1"]["median"]
            for k in counts:
                tk = sts[f"compiled_{k}"]["median"]
                every = k == counts[-1]
                self.row(
                    f"4. `ik_batch(P, W)`, 100k targets, compiled on {k} thread{'s' if k > 1 else ''}"
                    f"{' (all cores)' if every else ''} (M targets/s)",
                    f"{N_BATCH / tk / 1e6:.2f} ({tk * 1e3:.1f} ms)",
                    f"1 thread {one * 1e3:.1f} ms" if k > 1 else f"NumPy {sts['numpy']['median'] * 1e3:.1f} ms",
                    (one / tk) if k > 1 else sts["numpy"]["median"] / tk,
                    "≥ 1.5 M/s" if every else "info",
                    rate >= 1.5e6 if every else None,
                )
        else:
            self.row("4. `ik_batch(P, W)`, 100k targets, compiled (M targets/s)", f"n/a ({why})")
        self.row(
            "4. `ik_batch(P, W)`, 100k targets, NumPy path (M targets/s)",
            f"{np_rate / 1e6:.2f} ({sts['numpy']['median'] * 1e3:.1f} ms)",
            "—",
            None,
            "info" if compiled else "≥ 1.5 M/s",
            None if compiled else np_rate >= 1.5e6,
        )
        self.row(
            "4. round trip: some branch of `ik_batch(fk(q))` = q within 1e-6 rad",
            f"{frac_q:.3%}",
            "—",
            None,
            "100.000%",
            frac_q == 1.0,
        )
        self.row(
            "4. round trip: fk(best) = target within 1e-9 m",
            f"{frac_p:.3%}",
            "—",
            None,
            "100.000%",
            frac_p == 1.0,
        )
        self.notes.append(
            "4: ratio of the compiled rows = the 1-thread time over this one (the speed-up of the threads; the "
            "1-thread row: NumPy's time over its own); numba.set_num_threads between runs. "
            "q differences are compared wrapped to (-pi, pi] (joint 1 spans the full turn); "
            f"unwrapped, {float(strict.mean()):.3%} match. Max pitch error of best: {pitch_err:.1e} rad."
        )


# ---------------------------------------------------------------------------------- report
def environment() -> dict[str, Any]:
    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    blas_env = {k: v for k, v in sorted(os.environ.items()) if k.startswith(ENV_PREFIXES)}
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "robokin": version("robokin"),
        "pin": version("pin"),
        "roboticstoolbox-python": version("roboticstoolbox-python"),
        "ikpy": version("ikpy"),
        "env_vars": blas_env,
        "seed": SEED,
    }


def markdown(rows: list[dict[str, Any]]) -> str:
    head = ["metric", "robokin", "peer", "ratio", "target", "met?"]
    body = []
    for r in rows:
        ratio = "—" if r["ratio"] is None else f"{r['ratio']:.2f}×"
        met = {True: "yes", False: "**NO**", None: "—"}[r["met"]]
        body.append([r["metric"], r["robokin"], r["peer"], ratio, r["target"], met])
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(head), sep, *(line(b) for b in body)])


def _collision_rows(quick: bool) -> list[dict[str, Any]]:
    """benchmarks/bench_collision.py's rows: distances per kind pair against coal and MuJoCo."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_collision

    return [
        {k: r[k] for k in ("metric", "robokin", "peer", "ratio", "target", "met")} for r in bench_collision.run(quick)
    ]


def _numeric_rows(quick: bool) -> list[dict[str, Any]]:
    """benchmarks/bench_numeric_ik.py's rows: the numeric solver against RTB and a pinocchio LM loop."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_numeric_ik

    return bench_numeric_ik.rows(quick)


def _startup_rows(quick: bool) -> list[dict[str, Any]]:
    """benchmarks/bench_startup.py's rows: ``robokin fk`` as a whole process, installed with bytecode."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_startup

    return [
        {k: r[k] for k in ("metric", "robokin", "peer", "ratio", "target", "met")} for r in bench_startup.run(quick)
    ]


def _check_rows(quick: bool) -> list[dict[str, Any]]:
    """benchmarks/bench_check.py's row: checking a planned move against coal on the same shapes."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_check

    return bench_check.run(quick)


README_START, README_END = "<!-- benchmarks:start -->", "<!-- benchmarks:end -->"


def update_readme(readme: Path, report: str) -> None:
    """Put ``report`` between the README's markers (the README's speed section)."""
    text = readme.read_text(encoding="utf-8")
    a, b = text.find(README_START), text.find(README_END)
    if a < 0 or b < a:
        raise SystemExit(f"{readme} has no {README_START} ... {README_END} section")
    readme.write_text(text[: a + len(README_START)] + "\n" + report + "\n" + text[b:], encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (about a minute at most)")
    ap.add_argument("--json", metavar="OUT", type=Path, help="also write every number to this JSON file")
    ap.add_argument(
        "--readme",
        metavar="PATH",
        type=Path,
        help=f"also put the header, the table and the notes between {README_START} and {README_END} in PATH",
    )
    ap.add_argument(
        "--only",
        metavar="NAMES",
        help="comma-separated steps to run (fk,fk_batch,ik,ik_batch,process,numeric,collision,check)",
    )
    args = ap.parse_args(argv)

    start = perf_counter()
    settings = Settings(args.quick)
    env = environment()
    compiled, why = compiled_available()
    use_compiled(compiled)  # a long run is past the automatic switch: compiled from the start
    env["compiled_kernels"] = "on" if compiled else f"off ({why})"
    suite = Suite(settings)
    only = set(args.only.split(",")) if args.only else None
    for key, name, step in (
        ("fk", "single FK vs pinocchio", suite.single_fk),
        ("fk_batch", "batched FK vs RTB, hand-written NumPy and a compiled closed form", suite.batch_fk),
        ("ik", "single-target IK vs RTB and ikpy", suite.single_ik),
        ("ik_batch", "batched IK and round trip", suite.batch_ik),
        ("process", "whole-process times", lambda: suite.rows.extend(_startup_rows(args.quick))),
        ("numeric", "numeric IK vs RTB and pinocchio", lambda: suite.rows.extend(_numeric_rows(args.quick))),
        ("collision", "collision distances vs coal and MuJoCo", lambda: suite.rows.extend(_collision_rows(args.quick))),
        ("check", "collision check of planned moves vs coal", lambda: suite.rows.extend(_check_rows(args.quick))),
    ):
        if only is not None and key not in only:
            continue
        suite.log(f"{name} ...")
        t0 = perf_counter()
        step()
        suite.log(f"{name}: {perf_counter() - t0:.1f} s")
    total = perf_counter() - start

    blas = ", ".join(f"{k}={v}" for k, v in env["env_vars"].items()) or "none set"
    missed = [r["metric"] for r in suite.rows if r["met"] is False]
    report = [
        f"robokin benchmarks on the OMX ({'quick' if args.quick else 'full'} run, {total:.1f} s, "
        f"{time.strftime('%Y-%m-%d')})",
        "",
        f"Python {env['python']}, NumPy {env['numpy']}, robokin {env['robokin']}, pin {env['pin']}, "
        f"roboticstoolbox-python {env['roboticstoolbox-python']}, ikpy {env['ikpy']}; {env['cpu']} "
        f"({env['cpus']} CPUs), {env['platform']}. robokin's compiled kernels (numba): {env['compiled_kernels']}. "
        f"BLAS, threading and Python start-up environment variables ({', '.join(ENV_PREFIXES)}...), left as found "
        f"and the same for every library: {blas}. "
        f"Seed {SEED}; garbage collector off while timing.",
        "",
        "ratio = peer time / robokin time (> 1: robokin is faster).",
        "",
        markdown(suite.rows),
        "",
        *(f"- {note}" for note in suite.notes),
        "",
        f"{len(missed)} target(s) missed." if missed else "Every target met.",
    ]
    print("# " + report[0])
    print("\n".join(report[1:-1]))
    print("## Raw numbers (seconds unless named otherwise)")
    print()
    print("```json")
    print(json.dumps(suite.raw, indent=2))
    print("```")

    print()
    print(report[-1])
    if args.readme is not None:
        update_readme(args.readme, "\n".join(report))
    if args.json is not None:
        out = {
            "mode": "quick" if args.quick else "full",
            "total_s": total,
            "environment": env,
            "rows": suite.rows,
            "notes": suite.notes,
            "raw": suite.raw,
        }
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

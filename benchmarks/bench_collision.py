"""robokin.collision.distance against coal and MuJoCo, pair kind by pair kind.

    python benchmarks/bench_collision.py [--quick]

For each kind pair: robokin's pairs per second in one 100k batch and its time per call for a batch
of 300 pairs (the size of one collision check), against coal and MuJoCo called in a Python loop the
way their users call them on the same shapes and poses:

- coal: one preallocated ``coal.ComputeDistance(shape1, shape2)`` functor, two preallocated
  ``Transform3s`` whose rotation and translation are set per pair, one ``DistanceRequest``
  (signed distance on) and ``DistanceResult``;
- MuJoCo: a two-geom model; per pair ``geom_xpos``/``geom_xmat`` are written into ``MjData`` and
  ``mj_geomDistance(m, d, 0, 1, distmax, fromto)`` is called.

The shapes are robot-part sized (one size per kind pair, so coal's functor is built once), the poses
random with B from deep inside A to ~100 mm away (about a third overlapping). Distances are checked
to agree (0.1 mm) before anything is timed. Timing follows benchmarks/run.py: garbage collector off,
warm-up calls, the median (and best) of repeated runs, ``time.perf_counter``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

from robokin import accel  # noqa: E402
from robokin.collision.distance import halfspace_distance, pair_distance  # noqa: E402
from robokin.extras import installed  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run import time_runs  # noqa: E402  (the suite's timing: gc off, warm-up, repeats)

SEED = 20250101
N_BATCH = 100_000
N_SMALL = 300
perf_counter = time.perf_counter

#: (kind A, kind B); "halfspace" as B is the table
PAIRS = [
    ("capsule", "capsule"),
    ("box", "capsule"),
    ("box", "box"),
    ("box", "sphere"),
    ("sphere", "sphere"),
    ("sphere", "capsule"),
    ("cylinder", "sphere"),
    ("cylinder", "capsule"),
    ("cylinder", "box"),
    ("cylinder", "cylinder"),
    ("box", "halfspace"),
    ("capsule", "halfspace"),
    ("cylinder", "halfspace"),
]
HALF = {
    "sphere": np.array([0.02, 0.0, 0.0]),
    "capsule": np.array([0.018, 0.03, 0.0]),
    "cylinder": np.array([0.02, 0.025, 0.0]),
    "box": np.array([0.015, 0.025, 0.03]),
}


# ---------------------------------------------------------------------------------- problems
def rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)), -1),
            np.stack((2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)), -1),
            np.stack((2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)), -1),
        ),
        1,
    )


def problems(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    Ta = np.tile(np.eye(4), (n, 1, 1))
    Tb = np.tile(np.eye(4), (n, 1, 1))
    Ta[:, :3, :3], Tb[:, :3, :3] = rotations(rng, n), rotations(rng, n)
    Ta[:, :3, 3] = rng.uniform(-0.2, 0.2, (n, 3))
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    Tb[:, :3, 3] = Ta[:, :3, 3] + u * (rng.uniform(0.0, 1.0, n) ** 1.5 * 0.2)[:, None]
    return Ta, Tb


# ---------------------------------------------------------------------------------- peers
def coal_shape(kind: str) -> Any:
    import coal

    h = HALF[kind]
    if kind == "sphere":
        return coal.Sphere(h[0])
    if kind == "capsule":
        return coal.Capsule(h[0], 2 * h[1])
    if kind == "cylinder":
        return coal.Cylinder(h[0], 2 * h[1])
    return coal.Box(*(2 * h))


def coal_loop(ka: str, kb: str, Ta: np.ndarray, Tb: np.ndarray) -> Callable[[], np.ndarray]:
    """A loop over the pairs with coal, called the way its users call it (see the module docstring)."""
    import coal

    sa = coal_shape(ka)
    sb = coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0) if kb == "halfspace" else coal_shape(kb)
    fn = coal.ComputeDistance(sa, sb)
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    t1, t2 = coal.Transform3s(), coal.Transform3s()
    Ra, pa = [np.ascontiguousarray(R) for R in Ta[:, :3, :3]], [p.copy() for p in Ta[:, :3, 3]]
    Rb, pb = [np.ascontiguousarray(R) for R in Tb[:, :3, :3]], [p.copy() for p in Tb[:, :3, 3]]
    out = np.empty(len(Ta))
    halfspace = kb == "halfspace"

    keep = (sa, sb)  # the functor holds raw pointers to the shapes: keep them alive with the loop

    def loop() -> np.ndarray:
        assert keep
        for i in range(len(Ra)):
            t1.setRotation(Ra[i])
            t1.setTranslation(pa[i])
            if not halfspace:
                t2.setRotation(Rb[i])
                t2.setTranslation(pb[i])
            res.clear()  # a result keeps the least distance it has seen
            out[i] = fn(t1, t2, req, res)
        return out

    return loop


def mujoco_loop(ka: str, kb: str, Ta: np.ndarray, Tb: np.ndarray) -> Callable[[], np.ndarray]:
    import mujoco

    def geom(kind: str) -> str:
        if kind == "halfspace":
            return '<geom type="plane" size="0 0 1"/>'
        size = " ".join(f"{x:.6g}" for x in HALF[kind] if x > 0)
        return f'<geom type="{kind}" size="{size}"/>'

    m = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{geom(ka)}{geom(kb)}</worldbody></mujoco>")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    pa = [p.copy() for p in Ta[:, :3, 3]]
    Ra = [R.ravel().copy() for R in Ta[:, :3, :3]]
    pb = [p.copy() for p in Tb[:, :3, 3]]
    Rb = [R.ravel().copy() for R in Tb[:, :3, :3]]
    xpos, xmat = d.geom_xpos, d.geom_xmat
    ft = np.zeros(6)
    out = np.empty(len(Ta))
    halfspace = kb == "halfspace"
    dist = mujoco.mj_geomDistance

    def loop() -> np.ndarray:
        for i in range(len(pa)):
            xpos[0] = pa[i]
            xmat[0] = Ra[i]
            if not halfspace:
                xpos[1] = pb[i]
                xmat[1] = Rb[i]
            out[i] = dist(m, d, 0, 1, 10.0, ft)
        return out

    return loop


def coal_wrong(ka: str, kb: str, Ta: np.ndarray, Tb: np.ndarray) -> np.ndarray:
    """Where coal 3.0.3 is wrong (tests/collision/test_distance.py): a sphere centred inside a
    cylinder nearer a cap than the side gets the side's depth, not the cap's (shallower, true)."""
    if (ka, kb) != ("cylinder", "sphere"):
        return np.zeros(len(Ta), dtype=bool)
    q = np.einsum("nji,nj->ni", Ta[:, :3, :3], Tb[:, :3, 3] - Ta[:, :3, 3])
    dr = HALF["cylinder"][0] - np.hypot(q[:, 0], q[:, 1])
    dz = HALF["cylinder"][1] - np.abs(q[:, 2])
    out: np.ndarray = (dr > 0) & (dz > 0) & (dz < dr)
    return out


def robokin_call(ka: str, kb: str, Ta: np.ndarray, Tb: np.ndarray) -> Callable[[], np.ndarray]:
    if kb == "halfspace":
        return lambda: halfspace_distance(ka, HALF[ka], Ta).distance
    return lambda: pair_distance(ka, HALF[ka], Ta, kb, HALF[kb], Tb).distance


# ---------------------------------------------------------------------------------- the run
def run(quick: bool) -> list[dict[str, Any]]:
    """One row per kind pair: robokin batch and small-call speed against coal and MuJoCo loops."""
    repeats = 3 if quick else 9
    n_peer = 3_000 if quick else 20_000
    rows: list[dict[str, Any]] = []
    compiled = installed("numba")  # the fast extra: the compiled path from the start
    accel.use(compiled)
    Ta, Tb = problems(N_BATCH, SEED)
    for ka, kb in PAIRS:
        # agreement first, on the pairs the peers are timed on
        ref_a, ref_b = Ta[:n_peer], Tb[:n_peer]
        ours = robokin_call(ka, kb, ref_a, ref_b)()
        by_coal = coal_loop(ka, kb, ref_a, ref_b)().copy()
        by_mj = mujoco_loop(ka, kb, ref_a, ref_b)().copy()
        trusted = ~coal_wrong(ka, kb, ref_a, ref_b)
        err_coal = float(np.abs(ours - by_coal)[trusted].max())
        sep = (ours > 0) & (by_mj > 0)
        err_mj = float(np.abs(ours - by_mj)[sep].max())
        if err_coal > 1e-4 or err_mj > 1e-4:
            raise SystemExit(f"{ka}-{kb}: robokin disagrees (coal {err_coal:.1e} m, MuJoCo {err_mj:.1e} m)")
        # interleaved rounds: each library once per round
        big = robokin_call(ka, kb, Ta, Tb)
        small = robokin_call(ka, kb, Ta[:N_SMALL], Tb[:N_SMALL])
        c_loop = coal_loop(ka, kb, ref_a, ref_b)
        m_loop = mujoco_loop(ka, kb, ref_a, ref_b)
        t_big, t_small, t_coal, t_mj, t_numpy = [], [], [], [], []
        for _ in range(repeats):
            t_big += time_runs(big, 1, warmup=1 if not t_big else 0)
            if compiled:  # the NumPy reference alone, in the same round
                accel.use(False)
                t_numpy += time_runs(big, 1, warmup=0)
                accel.use(compiled)
            t_small += time_runs(small, 20, warmup=2)
            t_coal += time_runs(c_loop, 1, warmup=1 if not t_coal else 0)
            t_mj += time_runs(m_loop, 1, warmup=1 if not t_mj else 0)
        big_rate = N_BATCH / statistics.median(t_big)
        coal_rate = n_peer / statistics.median(t_coal)
        mj_rate = n_peer / statistics.median(t_mj)
        overlapping = float(np.mean(robokin_call(ka, kb, Ta[:n_peer], Tb[:n_peer])() < 0))
        rows.append(
            {
                "metric": f"distance {ka}-{kb}",
                "robokin": f"{big_rate:,.0f} pairs/s (100k batch)",
                "peer": f"coal {coal_rate:,.0f} pairs/s, MuJoCo {mj_rate:,.0f} pairs/s (loops)",
                "ratio": big_rate / coal_rate,
                "target": "≥ 100,000 pairs/s",
                "met": big_rate >= 100_000,
                "pair": f"{ka}-{kb}",
                "robokin_pairs_per_s": big_rate,
                "numpy_pairs_per_s": N_BATCH / statistics.median(t_numpy) if t_numpy else big_rate,
                "robokin_best_pairs_per_s": N_BATCH / min(t_big),
                "robokin_300_ms": 1e3 * statistics.median(t_small),
                "coal_pairs_per_s": coal_rate,
                "mujoco_pairs_per_s": mj_rate,
                "ratio_coal": big_rate / coal_rate,
                "ratio_mujoco": big_rate / mj_rate,
                "max_diff_coal_m": err_coal,
                "max_diff_mujoco_separated_m": err_mj,
                "overlapping": overlapping,
            }
        )
        print(f"[bench] {ka}-{kb} done", file=sys.stderr, flush=True)
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| pair | overlapping | robokin 100k batch (pairs/s) | NumPy alone (pairs/s) | robokin 300 pairs (ms/call) "
        "| coal loop (pairs/s) | MuJoCo loop (pairs/s) | × coal | × MuJoCo | max diff coal / MuJoCo (m) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['pair']} | {100 * r['overlapping']:.0f} % | {r['robokin_pairs_per_s']:,.0f} "
            f"| {r['numpy_pairs_per_s']:,.0f} "
            f"| {r['robokin_300_ms']:.3f} | {r['coal_pairs_per_s']:,.0f} | {r['mujoco_pairs_per_s']:,.0f} "
            f"| {r['ratio_coal']:.1f} | {r['ratio_mujoco']:.1f} "
            f"| {r['max_diff_coal_m']:.0e} / {r['max_diff_mujoco_separated_m']:.0e} |"
        )
    lines.append("")
    lines.append(
        "robokin: the default path, with the numba kernels (the fast extra) where installed and compiled "
        "for the pair (box-box, cylinder-box, cylinder-cylinder); NumPy alone: the reference with the accelerator "
        "off, in the same rounds. "
        "coal: one preallocated `ComputeDistance(shape1, shape2)` functor per pair kind, `Transform3s` "
        "rotation/translation set per pair, signed distance on; MuJoCo: `mj_geomDistance` on a two-geom "
        "model with `geom_xpos`/`geom_xmat` written per pair (distmax 10 m); both in a Python loop over "
        "the first pairs of the batch. MuJoCo differences over separated pairs only; coal's over all "
        "but its wrong sphere-in-cylinder corner (a sphere centred inside a cylinder, nearer a cap)."
    )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions and peer pairs")
    args = ap.parse_args()
    print(table(run(args.quick)))


if __name__ == "__main__":
    main()

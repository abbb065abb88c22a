"""Motion and the simulator: planning + validation time, MuJoCo's real-time factor, `robokin move`.

    python benchmarks/bench_motion.py [--quick] [--json out.json]

Measures, on the OpenMANIPULATOR-X:

1. planning + validation of a 2 s joint move at 100 Hz (``plan_joint_move``, 201 samples);
2. planning + validation of a 20 cm Cartesian line at 100 Hz (``plan_line``: dense IK path, timing
   from the limits, IK at every sample, validation);
3. the simulator's real-time factor on a 2 s joint move, headless (simulated seconds per wall
   second, settling included; goal >= 50x);
4. ``robokin move 0.2 0 0.1 90 --deg`` as a whole process (wall seconds, a fresh state directory
   each run so every run really moves), with ``robokin fk`` and ``python -c "import robokin"`` for
   reference, and the heavy modules each command imports.

Medians over repeated runs; progress on stderr, the report on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import robokin
from robokin.backends.sim import SimBackend
from robokin.motion import plan_joint_move, plan_line

HEAVY = ("mujoco", "prompt_toolkit", "matplotlib", "sympy", "scipy", "viser", "rich")


def median_ms(fn: Callable[[], Any], repeats: int) -> tuple[float, list[float]]:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(ts), ts


def planning(arm: robokin.Robot, repeats: int) -> dict[str, Any]:
    home = arm.pose("home")
    goal = np.array([0.8, -0.3, 0.6, 0.9])
    joint_ms, joint_all = median_ms(lambda: plan_joint_move(arm, home, goal, duration=2.0, rate=100.0), repeats)
    traj = plan_joint_move(arm, home, goal, duration=2.0, rate=100.0)

    start = arm.ik([0.15, -0.1, 0.1], math.pi / 2, near=home).require()
    end = [0.15, 0.1, 0.1]  # 20 cm along y, the tool pointing down
    line_ms, line_all = median_ms(lambda: plan_line(arm, start, end, math.pi / 2, rate=100.0), repeats)
    line = plan_line(arm, start, end, math.pi / 2, rate=100.0)
    length = float(np.linalg.norm(arm.fk(line.goal)[:3, 3] - arm.fk(start)[:3, 3]))
    return {
        "joint_move_ms": joint_ms,
        "joint_move_samples": len(traj.t),
        "joint_move_all_ms": joint_all,
        "line_ms": line_ms,
        "line_length_m": length,
        "line_duration_s": line.duration,
        "line_samples": len(line.t),
        "line_all_ms": line_all,
    }


def real_time_factor(arm: robokin.Robot, repeats: int) -> dict[str, Any]:
    factors = []
    with tempfile.TemporaryDirectory(prefix="robokin-bench-") as tmp, SimBackend(arm, state_dir=tmp) as sim:
        a, b = arm.pose("home"), np.array([0.8, -0.3, 0.6, 0.9])
        sim.execute(plan_joint_move(arm, sim.read_joints(), b, duration=2.0))  # warm-up (builds the model)
        for i in range(repeats):
            goal = a if i % 2 == 0 else b
            result = sim.execute(plan_joint_move(arm, sim.read_joints(), goal, duration=2.0))
            factors.append(result.real_time_factor)
        timestep = sim.timestep
    return {"median": statistics.median(factors), "min": min(factors), "all": factors, "timestep_s": timestep}


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("robokin")
    found = str(exe) if exe.exists() else shutil.which("robokin")
    return [found] if found else [sys.executable, "-m", "robokin"]


def processes(runs: int) -> dict[str, Any]:
    cli = _cli()

    def wall(cmd: list[str]) -> tuple[float, subprocess.CompletedProcess[str]]:
        ts = []
        last = None
        for i in range(runs + 1):
            with tempfile.TemporaryDirectory(prefix="robokin-bench-state-") as tmp:
                env = dict(os.environ, ROBOKIN_STATE_DIR=tmp)
                t0 = time.perf_counter()
                last = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
                if i > 0:  # the first run warms the file cache
                    ts.append(time.perf_counter() - t0)
            if last.returncode != 0:
                raise SystemExit(f"{' '.join(cmd)} failed: {last.stderr.strip()}")
        assert last is not None
        return statistics.median(ts), last

    out: dict[str, Any] = {"cli": " ".join(cli)}
    move_s, move = wall([*cli, "move", "0.2", "0", "0.1", "90", "--deg"])
    out["move_s"], out["move_stdout"] = move_s, move.stdout
    out["fk_s"], _ = wall([*cli, "fk", "0", "0", "0", "0"])
    out["move_help_s"], _ = wall([*cli, "move", "--help"])
    out["import_s"], _ = wall([sys.executable, "-c", "import robokin"])
    probe = (
        "import sys, contextlib, io\n"
        "from robokin.cli.main import main\n"
        "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(sys.argv[1:])\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    for name, args in (("fk", ["fk", "0", "0", "0", "0", "--json"]), ("move_help", ["move", "--help"])):
        r = subprocess.run([sys.executable, "-c", probe, *args], capture_output=True, text=True, check=False)
        out[f"{name}_heavy_imports"] = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--json", metavar="PATH", help="also write every number to this JSON file")
    args = ap.parse_args(argv)
    repeats, rtf_runs, runs = (20, 4, 3) if args.quick else (200, 10, 7)
    arm = robokin.load("omx")

    sys.stderr.write("planning ...\n")
    plan = planning(arm, repeats)
    sys.stderr.write("simulating ...\n")
    rtf = real_time_factor(arm, rtf_runs)
    sys.stderr.write("processes ...\n")
    proc = processes(runs)

    rows = [
        ("1. plan + validate a 2 s joint move at 100 Hz", f"{plan['joint_move_ms']:.3f} ms", "info", ""),
        (
            f"2. plan + validate a {plan['line_length_m'] * 100:.0f} cm Cartesian line at 100 Hz "
            f"({plan['line_samples']} samples, {plan['line_duration_s']:.2f} s)",
            f"{plan['line_ms']:.2f} ms",
            "info",
            "",
        ),
        (
            f"3. simulator real-time factor, 2 s joint move, headless (timestep {rtf['timestep_s'] * 1000:g} ms)",
            f"{rtf['median']:.0f}x (min {rtf['min']:.0f}x)",
            ">= 50x",
            "yes" if rtf["median"] >= 50 else "NO",
        ),
        (
            f"4. `robokin move 0.2 0 0.1 90 --deg`, whole process (median of {runs})",
            f"{proc['move_s']:.3f} s",
            "info",
            "",
        ),
        ("4. `robokin fk 0 0 0 0`, whole process", f"{proc['fk_s']:.3f} s", "< 0.3 s", ""),
        ("4. `robokin move --help`, whole process", f"{proc['move_help_s']:.3f} s", "info", ""),
        ('4. `python -c "import robokin"`', f"{proc['import_s']:.3f} s", "info", ""),
        ("4. heavy modules imported by `robokin fk`", proc["fk_heavy_imports"] or "none", "no mujoco", ""),
        (
            "4. heavy modules imported by `robokin move --help`",
            proc["move_help_heavy_imports"] or "none",
            "no mujoco",
            "",
        ),
    ]
    rows[4] = (*rows[4][:3], "yes" if proc["fk_s"] < 0.3 else "NO")
    for i in (7, 8):
        rows[i] = (*rows[i][:3], "no" if "mujoco" in rows[i][1] or "prompt_toolkit" in rows[i][1] else "yes")
    print("| metric | result | target | met |")
    print("| --- | --- | --- | --- |")
    for metric, result, target, met in rows:
        print(f"| {metric} | {result} | {target} | {met} |")
    print()
    print("`robokin move 0.2 0 0.1 90 --deg` printed:")
    print()
    print("\n".join("    " + line for line in proc["move_stdout"].rstrip().splitlines()))
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print()
        print(
            "note: PYTHONDONTWRITEBYTECODE is set here, so every process compiles robokin's source "
            "(no .pyc cache): process times are higher than in a normal install."
        )
    if args.json:
        Path(args.json).write_text(json.dumps({"planning": plan, "real_time_factor": rtf, "process": proc}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

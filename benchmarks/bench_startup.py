"""Start-up: ``robokin fk 0 0 0 0`` as a whole process, the way users run it.

    python benchmarks/bench_startup.py [--quick] [--runs N] [--against REV]

``pip install robokin`` compiles every module to bytecode at install time, so a user's process
reads ``.pyc`` files. This checkout is an editable install and its environment may set
PYTHONDONTWRITEBYTECODE=1, so here every process would compile robokin's source again (tens of
milliseconds no user pays). So robokin is measured as installed: ``src/robokin`` copied to a
temporary directory and compiled there with ``python -m compileall`` (what pip does with the
files of the wheel), put first on the path with PYTHONPATH, and run through a console script
written as pip writes it. Nothing is written to the checkout. (PYTHONDONTWRITEBYTECODE only stops
writing ``.pyc`` files, not reading them: numpy's, compiled at its install, are read as usual.)

Each command: one warm-up run, then the median wall time of ``runs`` runs, every command once per
round (interleaved, so that a busy moment slows all of them alike). References in the same
rounds: ``python -c pass`` (the interpreter alone), ``python -c "import numpy"`` (the one
dependency the kinematics need), ``python -c "import robokin"``. Also measured: ``robokin ik``, ``fk``
on a terminal (a pseudo-terminal: rich draws styles there), and ``fk`` as this checkout runs it
(editable, compiling the source every time: for reference only). ``--against REV`` also installs
robokin as it was at the git revision REV of this checkout (``git archive``) and runs its ``fk``, to a
pipe and on a terminal, in the same rounds: a before/after comparison on the same busy machine.
"""

from __future__ import annotations

import argparse
import compileall
import os
import pty
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from time import perf_counter
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "src" / "robokin"
#: what pip writes for ``[project.scripts] robokin = "robokin.cli.main:main"``
CONSOLE_SCRIPT = """#!{python}
import sys
from robokin.cli.main import main
if __name__ == '__main__':
    sys.argv[0] = sys.argv[0].removesuffix('.exe')
    sys.exit(main())
"""
FK = ["fk", "0", "0", "0", "0"]
IK = ["ik", "0.2", "0", "0.1", "90", "--deg"]
TARGET = 0.2  # s, issue 18


class Installed:
    """robokin installed with its bytecode in a temporary directory, and the environment to run it."""

    def __init__(self, tmp: Path, source: Path = SOURCE) -> None:
        site = tmp / "site"
        shutil.copytree(source, site / "robokin", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        if not compileall.compile_dir(site / "robokin", quiet=1, legacy=False):
            raise SystemExit(f"compileall failed in {site}")
        self.script = tmp / "bin" / "robokin"
        self.script.parent.mkdir()
        self.script.write_text(CONSOLE_SCRIPT.format(python=sys.executable))
        self.script.chmod(0o755)
        state = tmp / "state"
        state.mkdir()
        base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONPYCACHEPREFIX")}
        base["ROBOKIN_STATE_DIR"] = str(state)
        self.env = base | {"PYTHONPATH": str(site)}
        #: the checkout as it is (editable install, the environment's PYTHONDONTWRITEBYTECODE as set)
        self.editable_env = base
        self.site = site


def wall(cmd: list[str], env: dict[str, str]) -> tuple[float, subprocess.CompletedProcess[bytes]]:
    """One run's wall time (s), output captured through pipes."""
    t0 = perf_counter()
    done = subprocess.run(cmd, capture_output=True, env=env, stdin=subprocess.DEVNULL, check=False)
    return perf_counter() - t0, done


def wall_on_terminal(cmd: list[str], env: dict[str, str]) -> tuple[float, subprocess.CompletedProcess[bytes]]:
    """One run's wall time (s) with stdout and stderr on a pseudo-terminal, as in an interactive shell."""
    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # the slave closed: EIO
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        t0 = perf_counter()
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, env=env, check=False)
        t = perf_counter() - t0
    finally:
        os.close(slave)
        reader.join(timeout=10.0)
        os.close(master)
    return t, subprocess.CompletedProcess(cmd, proc.returncode, b"".join(chunks), b"")


Runner = Callable[[list[str], dict[str, str]], tuple[float, subprocess.CompletedProcess[bytes]]]


def measure(commands: dict[str, tuple[list[str], dict[str, str], Runner]], runs: int) -> dict[str, list[float]]:
    """Wall times of every command, ``runs`` interleaved rounds after one warm-up round; SystemExit
    if one fails."""
    times: dict[str, list[float]] = {k: [] for k in commands}
    for rnd in range(runs + 1):
        for name, (cmd, env, runner) in commands.items():
            t, done = runner(cmd, env)
            if done.returncode != 0:
                err = (done.stderr or done.stdout).decode(errors="replace").strip().splitlines()
                raise SystemExit(f"{name}: exit code {done.returncode}: {err[-1] if err else ''}")
            if rnd:
                times[name].append(t)
    return times


def source_at(rev: str, into: Path) -> Path:
    """``src/robokin`` as it was at the git revision ``rev`` of this checkout, extracted under ``into``."""
    into.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/robokin"], capture_output=True, check=False)
    if archive.returncode != 0:
        raise SystemExit(f"git archive {rev}: {archive.stderr.decode(errors='replace').strip()}")
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into / "src" / "robokin"


def run(quick: bool, runs: int | None = None, against: str | None = None) -> list[dict[str, Any]]:
    """The start-up rows: ``robokin fk 0 0 0 0`` (target: at most 0.2 s), ``robokin ik``, and the
    references, medians of interleaved runs of robokin installed with its bytecode; with
    ``against``, also ``fk`` of robokin as it was at that git revision."""
    runs = runs or (10 if quick else 20)
    py = sys.executable
    with tempfile.TemporaryDirectory(prefix="robokin-bench-startup-") as tmp:
        inst = Installed(Path(tmp))
        fk_cmd = [str(inst.script), *FK]
        commands: dict[str, tuple[list[str], dict[str, str], Runner]] = {
            "pass": ([py, "-c", "pass"], inst.env, wall),
            "numpy": ([py, "-c", "import numpy"], inst.env, wall),
            "import": ([py, "-c", "import robokin"], inst.env, wall),
            "fk": (fk_cmd, inst.env, wall),
            "fk_tty": (fk_cmd, inst.env, wall_on_terminal),
            "ik": ([str(inst.script), *IK], inst.env, wall),
            "fk_editable": ([py, "-m", "robokin", *FK], inst.editable_env, wall),
        }
        if against is not None:
            old = Installed(Path(tmp) / "before", source_at(against, Path(tmp) / "before-source"))
            old_fk = [str(old.script), *FK]
            commands["fk_before"] = (old_fk, old.env, wall)
            commands["fk_tty_before"] = (old_fk, old.env, wall_on_terminal)
            if wall(old_fk, old.env)[1].stdout != wall(fk_cmd, inst.env)[1].stdout:
                raise SystemExit(f"robokin fk at {against} prints something else than the checkout's")
        # the installed copy is the one that runs, and answers as the checkout does
        where = subprocess.run(
            [py, "-c", "import robokin; print(robokin.__file__)"], capture_output=True, text=True, env=inst.env
        )
        if not where.stdout.strip().startswith(str(inst.site)):
            raise SystemExit(f"the installed copy is not the one imported: {where.stdout.strip()} {where.stderr}")
        ours, theirs = wall(fk_cmd, inst.env)[1], wall([py, "-m", "robokin", *FK], inst.editable_env)[1]
        if ours.stdout != theirs.stdout:
            raise SystemExit("the installed copy's `robokin fk` prints something else than the checkout's")
        times = measure(commands, runs)
    med = {k: statistics.median(v) for k, v in times.items()}
    base = med["pass"]

    def over(t: float) -> str:
        return f"{t:.3f} s ({t / base:.1f}× `python -c pass`)"

    ref = f"`python -c pass` {base:.3f} s"
    how = f"median of {runs}, installed with bytecode"
    rows = [
        {
            "metric": f"5. `robokin fk 0 0 0 0`, whole process, output to a pipe (s, {how})",
            "robokin": over(med["fk"]),
            "peer": ref,
            "ratio": None,
            "target": f"≤ {TARGET} s",
            "met": med["fk"] <= TARGET,
        },
        {
            "metric": "5. the same on a terminal (a pseudo-terminal: rich styles the output)",
            "robokin": over(med["fk_tty"]),
            "peer": ref,
            "ratio": None,
            "target": f"≤ {TARGET} s",
            "met": med["fk_tty"] <= TARGET,
        },
        {
            "metric": f"5. `robokin {' '.join(IK)}`, whole process (s)",
            "robokin": over(med["ik"]),
            "peer": ref,
            "ratio": None,
            "target": "info",
            "met": None,
        },
        {
            "metric": '5. `python -c "import robokin"`, whole process (s)',
            "robokin": over(med["import"]),
            "peer": f'{ref}; `python -c "import numpy"` {med["numpy"]:.3f} s',
            "ratio": None,
            "target": "info",
            "met": None,
        },
        {
            "metric": "5. `robokin fk 0 0 0 0` as this checkout runs it (editable: no .pyc when they are not written)",
            "robokin": over(med["fk_editable"]),
            "peer": ref,
            "ratio": None,
            "target": "info",
            "met": None,
        },
    ]
    if against is not None:
        for key, what in (("fk_before", "output to a pipe"), ("fk_tty_before", "on a terminal")):
            rows.append(
                {
                    "metric": f"5. `robokin fk 0 0 0 0` as it was at {against}, {what} (same rounds)",
                    "robokin": over(med[key]),
                    "peer": ref,
                    "ratio": None,
                    "target": "info",
                    "met": None,
                }
            )
    rows[0]["times_s"] = {k: [round(t, 4) for t in v] for k, v in times.items()}  # every run, for the JSON
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    head = ["metric", "robokin", "peer", "target", "met?"]
    body = [
        [r["metric"], r["robokin"], r["peer"], r["target"], {True: "yes", False: "**NO**", None: "—"}[r["met"]]]
        for r in rows
    ]
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    return "\n".join([line(head), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *(line(b) for b in body)])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="10 rounds instead of 20")
    ap.add_argument("--runs", type=int, default=None, help="rounds of every command (default 20, 10 with --quick)")
    ap.add_argument(
        "--against", metavar="REV", default=None, help="also time fk of robokin at this git revision, interleaved"
    )
    args = ap.parse_args(argv)
    print(markdown(run(args.quick, args.runs, args.against)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

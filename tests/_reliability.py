"""Counts for ``docs/reliability.md``, recorded by the fuzz, concurrency and fault tests as they run.

Tests call :func:`fuzzed` and :func:`fault` (and :func:`known`); the counts live in this module,
which is loaded as a pytest plugin in every run (``-p tests._reliability`` in pyproject's addopts).
At the end of a session:

- ``ROBOKIN_RELIABILITY_COUNTS=DIR`` writes this run's counts to ``DIR/<suite>.json`` (suite =
  ``main``, ``ros1`` or ``ros2``); ``scripts/check.sh`` collects all three and renders
  ``docs/reliability.md`` from them with ``scripts/reliability_report.py --counts DIR``;
- ``ROBOKIN_RELIABILITY_REPORT=PATH`` writes the report of this run alone to PATH.

Without either variable nothing is written.
"""

from __future__ import annotations

import datetime
import os
import platform
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

#: entry point -> {"inputs": n, "tracebacks": n, "unexpected_motions": n, "corrupt_states": n}
FUZZ: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
#: (backend, fault) -> {"injected": n, "unexpected_motions": n, "tracebacks": n, "corrupt_states": n}
FAULTS: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: defaultdict(int))
#: bugs of code outside this suite's files that the fuzzing found, still open: text -> hits
KNOWN: dict[str, int] = defaultdict(int)
_OUTCOME: dict[str, int] = defaultdict(int)

BAD = ("tracebacks", "unexpected_motions", "corrupt_states")


def fuzzed(entry: str, *, tracebacks: int = 0, unexpected_motions: int = 0, corrupt_states: int = 0) -> None:
    """One fuzzed input of ``entry`` and what went wrong with it (usually nothing)."""
    row = FUZZ[entry]
    row["inputs"] += 1
    row["tracebacks"] += tracebacks
    row["unexpected_motions"] += unexpected_motions
    row["corrupt_states"] += corrupt_states


def fault(
    backend: str, what: str, *, tracebacks: int = 0, unexpected_motions: int = 0, corrupt_states: int = 0
) -> None:
    """One fault injected into ``backend`` and what went wrong after it."""
    row = FAULTS[(backend, what)]
    row["injected"] += 1
    row["tracebacks"] += tracebacks
    row["unexpected_motions"] += unexpected_motions
    row["corrupt_states"] += corrupt_states


def known(text: str) -> None:
    """An input that hit a reported, still open bug outside this suite's files."""
    KNOWN[text] += 1


def pytest_runtest_logreport(report: Any) -> None:
    if report.when == "call" or (report.when == "setup" and report.outcome != "passed"):
        _OUTCOME[report.outcome] += 1


def counts(duration: float) -> dict[str, Any]:
    """This run's counts as JSON-ready data (one suite: main, ros1 or ros2)."""
    return {
        "suite": os.environ.get("ROBOKIN_ROS_TESTS") or "main",
        "python": platform.python_version(),
        "platform": sys.platform,
        "duration_s": round(duration, 1),
        "outcomes": {k: _OUTCOME.get(k, 0) for k in ("passed", "failed", "skipped")},
        "fuzz": {name: {k: row.get(k, 0) for k in ("inputs", *BAD)} for name, row in FUZZ.items()},
        "faults": [
            {"backend": b, "fault": w, **{k: row.get(k, 0) for k in ("injected", *BAD)}}
            for (b, w), row in FAULTS.items()
        ],
        "known": dict(KNOWN),
    }


SUITES = {
    "main": "`python -m pytest` in the main venv (simulator, DYNAMIXEL emulator, CLI, API)",
    "ros1": "`tests/ros` on ROS 1 against a real rosmaster (Debian's rospy)",
    "ros2": "`tests/ros` on ROS 2 in a loopback-only network namespace (PyPI's rclpy wheels)",
}


def merge(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Several suites' counts as one (entry points and faults of the same name add up)."""
    fuzz: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    faults: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: defaultdict(int))
    known_: dict[str, int] = defaultdict(int)
    outcomes: dict[str, int] = defaultdict(int)
    for run in runs:
        for name, row in run["fuzz"].items():
            for k, v in row.items():
                fuzz[name][k] += int(v)
        for row in run["faults"]:
            key = (row["backend"], row["fault"])
            for k in ("injected", *BAD):
                faults[key][k] += int(row[k])
        for text, n in run["known"].items():
            known_[text] += int(n)
        for k, v in run["outcomes"].items():
            outcomes[k] += int(v)
    return {
        "suites": [r["suite"] for r in runs],
        "duration_s": sum(float(r["duration_s"]) for r in runs),
        "python": ", ".join(sorted({f"{r['python']} ({r['suite']})" for r in runs})),
        "platform": runs[0]["platform"] if runs else sys.platform,
        "outcomes": dict(outcomes),
        "fuzz": {k: dict(v) for k, v in fuzz.items()},
        "faults": {k: dict(v) for k, v in faults.items()},
        "known": dict(known_),
    }


def bad_total(merged: dict[str, Any]) -> int:
    """Tracebacks + unexpected motions + corrupt states over every entry point and fault."""
    rows = [*merged["fuzz"].values(), *merged["faults"].values()]
    return sum(int(r.get(k, 0)) for r in rows for k in BAD)


def summary_line(merged: dict[str, Any]) -> str:
    """One sentence of the figures, for the README."""
    fuzz, faults = merged["fuzz"], merged["faults"]
    inputs = sum(r.get("inputs", 0) for r in fuzz.values())
    per: dict[str, int] = defaultdict(int)
    for (backend, _), r in faults.items():
        per[backend] += r.get("injected", 0)
    bad = {k: sum(r.get(k, 0) for r in (*fuzz.values(), *faults.values())) for k in BAD}
    backends = ", ".join(f"{b} {n}" for b, n in sorted(per.items(), key=lambda kv: -kv[1]))
    return (
        f"{inputs} fuzzed inputs over {len(fuzz)} entry points and {sum(per.values())} faults injected "
        f"({backends}): {bad['tracebacks']} tracebacks, {bad['unexpected_motions']} unexpected motions, "
        f"{bad['corrupt_states']} corrupt states ({datetime.date.today().isoformat()}, suites "
        f"{', '.join(merged['suites'])})"
    )


def render(merged: dict[str, Any], *, command: str) -> str:
    fuzz, faults = merged["fuzz"], merged["faults"]
    total = {k: sum(r.get(k, 0) for r in fuzz.values()) for k in ("inputs", *BAD)}
    ftotal = {k: sum(r.get(k, 0) for r in faults.values()) for k in ("injected", *BAD)}
    out = merged["outcomes"]
    lines = [
        "# Reliability",
        "",
        f"Generated by `{command}` from the counts its tests recorded while they ran",
        "(`tests/_reliability.py`); do not edit by hand. Hypothesis runs derandomized with fixed",
        "example counts, so a rerun fuzzes the same inputs.",
        "",
        f"- run: {datetime.date.today().isoformat()}, Python {merged['python']} on {merged['platform']}, "
        f"{merged['duration_s']:.1f} s of tests; passed {out.get('passed', 0)}, failed {out.get('failed', 0)}, "
        f"skipped {out.get('skipped', 0)}",
        "- suites: " + "; ".join(f"{s}: {SUITES.get(s, s)}" for s in merged["suites"]),
        f"- **{total['inputs']} fuzzed inputs: {total['tracebacks']} tracebacks, "
        f"{total['unexpected_motions']} unexpected motions, {total['corrupt_states']} corrupt states**",
        f"- **{ftotal['injected']} faults injected: {ftotal['tracebacks']} tracebacks, "
        f"{ftotal['unexpected_motions']} unexpected motions, {ftotal['corrupt_states']} corrupt states**",
        "",
        "A traceback is any output that is not one `robokin: error: ...` line with a documented exit",
        "code, or any exception other than a `RobokinError` from the Python API (an internal error",
        "counts). An unexpected motion is a change of the simulator's state file or measured joints",
        "after a refused command, a goal the DYNAMIXEL emulator received after a refusal or outside",
        "the limit registers, or a ROS controller's joints moving when they should hold. A corrupt",
        "state is a state file that does not load.",
        "",
        "## Fuzzed inputs per entry point",
        "",
        "| entry point | inputs | tracebacks | unexpected motions | corrupt states |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name in sorted(fuzz):
        r = fuzz[name]
        lines.append(
            f"| `{name}` | {r.get('inputs', 0)} | {r.get('tracebacks', 0)} | {r.get('unexpected_motions', 0)} "
            f"| {r.get('corrupt_states', 0)} |"
        )
    lines += [
        f"| **total** | **{total['inputs']}** | **{total['tracebacks']}** | **{total['unexpected_motions']}** "
        f"| **{total['corrupt_states']}** |",
        "",
        "## Faults injected per backend",
        "",
        "| backend | fault | injected | tracebacks | unexpected motions | corrupt states |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for backend, what in sorted(faults):
        r = faults[(backend, what)]
        lines.append(
            f"| {backend} | {what} | {r.get('injected', 0)} | {r.get('tracebacks', 0)} "
            f"| {r.get('unexpected_motions', 0)} | {r.get('corrupt_states', 0)} |"
        )
    lines += [
        f"| **total** | | **{ftotal['injected']}** | **{ftotal['tracebacks']}** | "
        f"**{ftotal['unexpected_motions']}** | **{ftotal['corrupt_states']}** |",
        "",
        "## Open bugs the fuzzing reaches (outside these tests' files; kept out of the fuzz pools)",
        "",
    ]
    if merged["known"]:
        lines += [f"- {text} ({n} probe{'s' if n != 1 else ''})" for text, n in sorted(merged["known"].items())]
    else:
        lines.append("- none")
    missing = [s for s in SUITES if s not in merged["suites"]]
    if missing:
        lines += ["", "Not in this run: " + "; ".join(f"{s} ({SUITES[s]})" for s in missing) + "."]
    lines.append("")
    return "\n".join(lines)


_START: list[float] = []


def pytest_sessionstart(session: Any) -> None:
    import time

    _START.append(time.perf_counter())


def pytest_sessionfinish(session: Any, exitstatus: int) -> None:
    """Write this run's counts (``ROBOKIN_RELIABILITY_COUNTS=DIR``: ``DIR/<suite>.json``) and/or
    its report alone (``ROBOKIN_RELIABILITY_REPORT=PATH``)."""
    import json
    import time

    duration = time.perf_counter() - (_START[0] if _START else time.perf_counter())
    data = counts(duration)
    directory = os.environ.get("ROBOKIN_RELIABILITY_COUNTS")
    if directory:
        Path(directory).mkdir(parents=True, exist_ok=True)
        (Path(directory) / f"{data['suite']}.json").write_text(json.dumps(data, indent=1), encoding="utf-8")
    target = os.environ.get("ROBOKIN_RELIABILITY_REPORT")
    if target:
        command = os.environ.get("ROBOKIN_RELIABILITY_COMMAND", "python scripts/reliability_report.py")
        Path(target).write_text(render(merge([data]), command=command), encoding="utf-8")

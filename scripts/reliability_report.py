"""Write docs/reliability.md from the counts the fuzz, concurrency and fault tests recorded.

    python scripts/reliability_report.py --counts DIR     # render DIR/*.json (what check.sh does)
    python scripts/reliability_report.py                  # run the main venv's reliability tests, render
    python scripts/reliability_report.py --ros            # ... and the ROS suites (scripts/test-ros.sh)
    python scripts/reliability_report.py -o OUT.md        # somewhere else

The counts come from the tests themselves (``tests/_reliability.py``, a pytest plugin in every
run). The exit code is non-zero when a test run failed, a suite left no counts, or any count of
tracebacks, unexpected motions or corrupt states is not 0 (the report is written anyway).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests import _reliability  # noqa: E402 - the repository root is on sys.path only now

#: the main venv's tests that record counts (the full pytest run records the same ones)
SUITE = sorted(
    str(p.relative_to(ROOT))
    for pattern in ("test_fuzz*.py", "test_concurrency.py", "test_faults*.py")
    for p in (ROOT / "tests").rglob(pattern)
    if p.relative_to(ROOT / "tests").parts[0] != "ros"  # the ROS suites run in their own venvs (--ros)
)


START, END = "<!-- reliability:start -->", "<!-- reliability:end -->"


def update_readme(readme: Path, line: str) -> None:
    """Put ``line`` between the README's reliability markers (nothing to do without them)."""
    text = readme.read_text(encoding="utf-8")
    a, b = text.find(START), text.find(END)
    if a < 0 or b < a:
        return
    readme.write_text(text[: a + len(START)] + line + text[b:], encoding="utf-8")


def render_from(directory: Path, output: Path, command: str, readme: Path | None = None) -> int:
    runs = [json.loads(p.read_text(encoding="utf-8")) for p in sorted(directory.glob("*.json"))]
    if not runs:
        print(f"no counts in {directory}: run the tests with ROBOKIN_RELIABILITY_COUNTS={directory}", file=sys.stderr)
        return 1
    order = list(_reliability.SUITES)
    runs.sort(key=lambda r: order.index(r["suite"]) if r["suite"] in order else len(order))
    merged = _reliability.merge(runs)
    output.write_text(_reliability.render(merged, command=command), encoding="utf-8")
    if readme is not None:
        update_readme(readme, _reliability.summary_line(merged))
    bad = _reliability.bad_total(merged)
    failed = merged["outcomes"].get("failed", 0)
    inputs = sum(r.get("inputs", 0) for r in merged["fuzz"].values())
    faults = sum(r.get("injected", 0) for r in merged["faults"].values())
    print(
        f"wrote {output}: {inputs} fuzzed inputs, {faults} faults injected, "
        f"{bad} tracebacks/unexpected motions/corrupt states, {failed} failed tests"
    )
    return 1 if bad or failed else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "reliability.md"))
    parser.add_argument("--counts", metavar="DIR", help="render the counts in DIR/*.json instead of running tests")
    parser.add_argument("--ros", action="store_true", help="also run the ROS suites (scripts/test-ros.sh)")
    parser.add_argument("--command", help="the command named in the report's first line")
    parser.add_argument("--readme", metavar="PATH", help=f"also put the figures between {START} and {END} in PATH")
    parser.add_argument("pytest_args", nargs="*", help="more pytest arguments")
    args = parser.parse_args(argv)
    output = Path(args.output)
    if args.counts:
        readme = Path(args.readme) if args.readme else None
        return render_from(Path(args.counts), output, args.command or "bash scripts/check.sh", readme)
    with tempfile.TemporaryDirectory(prefix="robokin-counts-") as tmp:
        env = dict(os.environ, ROBOKIN_RELIABILITY_COUNTS=tmp)
        cmd = [sys.executable, "-m", "pytest", "-q", *SUITE, *args.pytest_args]
        code = subprocess.run(cmd, cwd=ROOT, env=env, check=False).returncode  # noqa: S603 - our own pytest
        if args.ros:
            ros = subprocess.run(["bash", "scripts/test-ros.sh"], cwd=ROOT, env=env, check=False)  # noqa: S607
            code = code or ros.returncode
        command = args.command or "python scripts/reliability_report.py" + (" --ros" if args.ros else "")
        return render_from(Path(tmp), output, command) or code


if __name__ == "__main__":
    raise SystemExit(main())

"""Run the fuzz, concurrency and fault tests and write docs/reliability.md from that run's counts.

    python scripts/reliability_report.py            # writes docs/reliability.md
    python scripts/reliability_report.py -o OUT.md  # somewhere else

The counts come from the tests themselves (``tests/_reliability.py``, loaded as a pytest plugin);
the exit code is pytest's, so a failing test fails this script too (the report is written anyway,
with the failures counted in it).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SUITE = sorted(
    str(p.relative_to(ROOT))
    for pattern in ("test_fuzz_*.py", "test_concurrency.py", "test_faults*.py")
    for p in (ROOT / "tests").glob(pattern)
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "reliability.md"))
    parser.add_argument("pytest_args", nargs="*", help="more pytest arguments")
    args = parser.parse_args(argv)
    env = dict(os.environ, ROBOKIN_RELIABILITY_REPORT=str(Path(args.output).resolve()))
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "tests._reliability", *SUITE, *args.pytest_args]
    code = subprocess.run(cmd, cwd=ROOT, env=env, check=False).returncode  # noqa: S603 - our own pytest
    print(f"wrote {args.output}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())

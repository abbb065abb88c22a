#!/usr/bin/env bash
# Install everything the tests need (into .venv) and run every check: lint, format, types, tests.
# This is the README's test command and exactly what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages the tests use for real: Chromium (the viewer is tested in a headless browser)
if ! command -v chromium >/dev/null 2>&1; then
    echo "== apt-get install chromium"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi

python3 -m venv .venv
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
python -m pip install --quiet -e ".[test,dev]" 2>&1 | { grep -v "^WARNING: Location" || true; }

echo "== ruff check"
ruff check src tests benchmarks examples scripts
echo "== ruff format --check"
ruff format --check src tests benchmarks examples scripts
echo "== mypy (strict) over src/"
mypy
# every test run records its fuzzed inputs and injected faults (tests/_reliability.py) here;
# docs/reliability.md is rendered from them at the end
export ROBOKIN_RELIABILITY_COUNTS="$PWD/build/reliability"
rm -rf "$ROBOKIN_RELIABILITY_COUNTS"

echo "== pytest"
# under CI=true a skipped test fails the run (tests/conftest.py)
python -m pytest

echo "== ROS 1 and ROS 2 tests (their own environments; ROS 2 in a loopback-only network namespace)"
bash scripts/test-ros.sh

echo "== docs/reliability.md from this run's counts (fails on any traceback, unexpected motion or corrupt state)"
python scripts/reliability_report.py --counts "$ROBOKIN_RELIABILITY_COUNTS" --command "bash scripts/check.sh" \
    --readme README.md
deactivate

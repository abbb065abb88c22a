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
echo "== pytest"
# under CI=true a skipped test fails the run (tests/conftest.py)
python -m pytest
deactivate

echo "== ROS 1 and ROS 2 tests (their own environments; ROS 2 in a loopback-only network namespace)"
bash scripts/test-ros.sh

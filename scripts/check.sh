#!/usr/bin/env bash
# Install everything the tests need (into .venv) and run every check: lint, format, types, tests.
# This is the README's test command and exactly what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages the tests use for real: Chromium (the viewer is tested in a headless browser) and
# Mesa's EGL (--record renders the simulator offscreen with MuJoCo's renderer, MUJOCO_GL=egl)
APT_PACKAGES=(chromium libegl1 libegl-mesa0 libgl1-mesa-dri)
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || missing+=("$pkg")
done
if [ "${#missing[@]}" -gt 0 ]; then
    echo "== apt-get install ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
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
# CI=true: a skipped test fails the run, and hypothesis runs its "ci" profile (tests/conftest.py)
export CI=true
python -m pytest

# NumPy picks its SIMD kernels (np.sin, np.arctan2, ...) by CPU, and on AVX-512 they differ from the
# AVX2 ones and from math.* in the last bit. Run the tests that compare two code paths (batch vs
# single, numeric vs closed form) again with NumPy's AVX-512 kernels off, so both paths are tested on
# every run. Naming a feature this CPU lacks is harmless (NumPy ignores it with an ImportWarning);
# the check below makes sure none is left on, e.g. after NumPy renames its features.
echo "== pytest: the batch-vs-single tests again without NumPy's AVX-512 kernels"
export NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR"
python -c '
from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
left = [f for f in __cpu_dispatch__ if __cpu_features__[f] and f.startswith(("X86_V4", "AVX512"))]
assert not left, f"NPY_DISABLE_CPU_FEATURES left {left} on"
'
# not counted for docs/reliability.md: these tests ran above
env -u ROBOKIN_RELIABILITY_COUNTS python -m pytest -q -p no:cacheprovider \
    tests/ik/test_numeric.py tests/ik/test_closed_form.py tests/test_fk.py tests/test_jacobian.py \
    tests/test_kinematics_accel.py
unset NPY_DISABLE_CPU_FEATURES

echo "== ROS 1 and ROS 2 tests (their own environments; ROS 2 in a loopback-only network namespace)"
bash scripts/test-ros.sh

echo "== docs/reliability.md from this run's counts (fails on any traceback, unexpected motion or corrupt state)"
python scripts/reliability_report.py --counts "$ROBOKIN_RELIABILITY_COUNTS" --command "bash scripts/check.sh" \
    --readme README.md
deactivate

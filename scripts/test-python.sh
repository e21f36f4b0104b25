#!/usr/bin/env bash
# Builds the Python wheel, installs it into .venv (created on first use) and runs the pytest
# suite against the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check -r tests/python/requirements.txt
# The abi3 wheel (CPython >= 3.11), built once; the suite tests the installed wheel and
# installs it again into a clean venv without Rust (test_package.py).
rm -rf target/wheels
.venv/bin/maturin build --release --locked --quiet -m crates/pybind/Cargo.toml -o target/wheels
WHEEL=$(ls target/wheels/hvrs-*-abi3-*.whl)
.venv/bin/python -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$WHEEL"
cargo build --release --locked -p hvrs-cli
HVRS_WHEEL="$PWD/$WHEEL" HVRS_BIN="$PWD/target/release/hvrs" .venv/bin/python -m pytest -q tests/python "$@"

#!/usr/bin/env bash
# Builds the Python extension into .venv (created on first use) and runs the pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check -r tests/python/requirements.txt
.venv/bin/python -m pip install -q --disable-pip-version-check ./crates/pybind
cargo build --release --locked -p hvrs-cli
HVRS_BIN="$PWD/target/release/hvrs" .venv/bin/python -m pytest -q tests/python "$@"

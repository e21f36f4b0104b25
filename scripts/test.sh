#!/usr/bin/env bash
# The whole test suite, Rust and Python: the README's test command. Installs what it needs.
# HVRS_FUZZ_SECONDS sets the fuzzing time per target (default 3 s; CI uses 60 s).
set -euo pipefail
cd "$(dirname "$0")/.."
rm -f target/tmp/reliability-*.txt
echo "== python package and tests"
bash scripts/test-python.sh
echo "== cargo test (workspace)"
# The reliability table also drives the Python API through the interpreter just built.
HVRS_PYTHON="$PWD/.venv/bin/python" cargo test --workspace --locked
echo "== reliability report"
cat target/tmp/reliability-*.txt 2>/dev/null || echo "(no reliability report written)"

#!/usr/bin/env bash
# The whole test suite, Rust and Python: the README's test command. Installs what it needs.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo test (workspace)"
cargo test --workspace --locked
if [ -f scripts/test-python.sh ]; then
  echo "== python tests"
  bash scripts/test-python.sh
fi

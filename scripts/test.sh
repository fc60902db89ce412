#!/usr/bin/env bash
# The test command of the README: sets up everything on a fresh machine (Rust
# build, the FEniCSx virtual environment) and runs all tests, Rust and Python,
# after the formatting and lint checks.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup-python.sh
export IKSPH_PYTHON_VENV="$ROOT/.venv/bin/python"
cargo fmt --check
cargo clippy --release --locked --all-targets -- -D warnings
cargo build --release --locked
cargo test --release --locked
"$ROOT/.venv/bin/python" -m pytest -q fenics_ref/tests

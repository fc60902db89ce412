#!/usr/bin/env bash
# The main job of the README: builds everything, installs the FEniCSx
# environment if missing, and writes the default comparison report (SPH against
# FEM for the design cases crack-block and lined-tunnel, and for lined-circular and
# kirsch, which have exact solutions too) under reports/latest/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup-python.sh
export IKSPH_PYTHON_VENV="$ROOT/.venv/bin/python"
cargo build --release --locked
./target/release/iksph verify crack-block lined-tunnel lined-circular kirsch --out reports/latest "$@"
echo "report: $ROOT/reports/latest/index.html"

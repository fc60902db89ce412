#!/usr/bin/env bash
# The main job of the README: builds everything, installs the FEniCSx
# environment if missing, and writes the default comparison report (SPH against
# FEM for the design cases crack-block and lined-tunnel, and for lined-circular and
# kirsch, which have exact solutions too) under reports/latest/, and the CI-gated
# configurations under reports/gates/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup-python.sh
export IKSPH_PYTHON_VENV="$ROOT/.venv/bin/python"
cargo build --release --locked
./target/release/iksph verify crack-block lined-tunnel lined-circular kirsch --out reports/latest "$@"
# the lining stage alone (no water: what the support release puts on the lining), beside the
# pressurized state of reports/latest
./target/release/iksph verify lined-tunnel --set case.internal_pressure=0 --out reports/lining-stage --quiet "$@"
# the gated configurations of reference/crosscheck.toml: their reports carry the verdict of every CI gate
./target/release/iksph verify crack-block --set domain.dx=0.005 --set solver.tolerance=1e-3 \
    --out reports/gates/crack-block --quiet
./target/release/iksph verify lined-tunnel --set domain.width=30.0 --set domain.height=30.0 \
    --set domain.dx=0.3 --set solver.tolerance=1e-3 --out reports/gates/lined-tunnel --quiet
echo "report: $ROOT/reports/latest/index.html (lining stage alone: $ROOT/reports/lining-stage/index.html)"
echo "gates:  $ROOT/reports/gates/crack-block/index.html, $ROOT/reports/gates/lined-tunnel/index.html"

#!/usr/bin/env bash
# The main job of the README: builds everything, installs the FEniCSx
# environment if missing, and writes the default comparison report (SPH against
# FEM for the design cases crack-block and lined-tunnel, and for lined-circular and
# kirsch, which have exact solutions too) under reports/latest/, and the CI-gated
# configurations under reports/gates/. With --study (first argument) it then runs the Guzeng
# study (`iksph study run`, all conditions, 5 Weibull seeds; STUDY_ARGS adds options, e.g.
# "--seeds 2") into reports/study/, resuming where an earlier study run stopped.
# reports/index.html links every report there is.
set -euo pipefail
STUDY=0
if [[ "${1:-}" == "--study" ]]; then
    STUDY=1
    shift
fi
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
./target/release/iksph verify crack-block --set solver.tolerance=1e-3 --out reports/gates/crack-block --quiet
./target/release/iksph verify lined-tunnel --set domain.width=30.0 --set domain.height=30.0 \
    --set domain.dx=0.3 --set solver.tolerance=1e-3 --out reports/gates/lined-tunnel --quiet
if [[ $STUDY == 1 ]]; then
    read -r -a study_args <<< "${STUDY_ARGS:-}"
    # a stopped job does not stop the index below; the study's exit status is the script's
    ./target/release/iksph study run --out reports/study "${study_args[@]}" || study_status=$?
fi
{
    echo '<!DOCTYPE html><html><head><meta charset="utf-8"><title>iksph reports</title></head><body>'
    echo '<h1>iksph: the main job'"'"'s reports</h1><ul>'
    echo '<li><a href="latest/index.html">SPH against the FEM: crack-block, lined-tunnel, lined-circular, kirsch</a></li>'
    echo '<li><a href="lining-stage/index.html">the lined tunnel'"'"'s lining stage alone (no water)</a></li>'
    echo '<li><a href="gates/crack-block/index.html">CI gate: crack-block</a>, <a href="gates/lined-tunnel/index.html">CI gate: lined-tunnel</a></li>'
    if [[ -f reports/study/index.html ]]; then
        echo '<li><a href="study/index.html">the Guzeng study: critical pressures, failure modes, the paper'"'"'s findings checked</a></li>'
    else
        echo '<li>the Guzeng study: not run yet (<code>bash scripts/main-job.sh --study</code>)</li>'
    fi
    echo '</ul></body></html>'
} > reports/index.html
echo "reports: $ROOT/reports/index.html"
echo "report: $ROOT/reports/latest/index.html (lining stage alone: $ROOT/reports/lining-stage/index.html)"
echo "gates:  $ROOT/reports/gates/crack-block/index.html, $ROOT/reports/gates/lined-tunnel/index.html"
if [[ $STUDY == 1 ]]; then
    echo "study:  $ROOT/reports/study/index.html"
fi
exit "${study_status:-0}"

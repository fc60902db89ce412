#!/usr/bin/env bash
# The Guzeng study on a Slurm cluster: one array task per job of `iksph study jobs`.
#
#   ./target/release/iksph study jobs --out reports/study [--seeds N ...] | wc -l   # the number of jobs, J
#   sbatch --array=0-$((J - 1)) scripts/study-slurm.sh                               # one task per job
#   ./target/release/iksph study merge reports/study                                 # when they have finished
#
# Environment (all optional): IKSPH (the binary, default ./target/release/iksph), STUDY_DIR (default
# reports/study), STUDY_ARGS (the options given to `study jobs`, e.g. "--seeds 5 --conditions A,B").
# A task whose job finished earlier exits at once (the job skips its finished output), so a
# resubmitted array redoes only what did not finish. The FEM jobs need the Python venv
# (scripts/setup-python.sh; IKSPH_PYTHON_VENV to point elsewhere).
#SBATCH --job-name=iksph-study
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=iksph-study-%A_%a.log
set -euo pipefail
IKSPH="${IKSPH:-./target/release/iksph}"
STUDY_DIR="${STUDY_DIR:-reports/study}"
read -r -a study_args <<< "${STUDY_ARGS:-}"
if [[ -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    echo "error: SLURM_ARRAY_TASK_ID is not set: submit with sbatch --array=0-(jobs - 1)" >&2
    exit 2
fi
mapfile -t commands < <("$IKSPH" study jobs --out "$STUDY_DIR" "${study_args[@]}")
if (( SLURM_ARRAY_TASK_ID < 0 || SLURM_ARRAY_TASK_ID >= ${#commands[@]} )); then
    echo "error: SLURM_ARRAY_TASK_ID = $SLURM_ARRAY_TASK_ID, but the study has ${#commands[@]} jobs (0 to $(( ${#commands[@]} - 1 )))" >&2
    exit 2
fi
echo "job $SLURM_ARRAY_TASK_ID: ${commands[$SLURM_ARRAY_TASK_ID]}"
eval "${commands[$SLURM_ARRAY_TASK_ID]}"

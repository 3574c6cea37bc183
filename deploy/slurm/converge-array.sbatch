#!/bin/bash
# `caustica converge` as a job array: task I studies method I of METHODS
# (comma-separated) against one shared reference, into $OUT/converge-<method>/.
# Render the reference first, itself in parts (submit.sh with a large SPP,
# then REFERENCE=$OUT/merged.exr): that is the expensive render of a study.
# The rungs are wall-time budgets, so compare methods only from identical
# nodes: the script asks for whole nodes (--exclusive).
#
#   sbatch --array=0-2 --export=ALL,SCENE=s.xml,METHODS=path,photonmapper,irrcache,BUDGET=60,REFERENCE=ref.exr converge-array.sbatch
#SBATCH --job-name=caustica-converge
#SBATCH --exclusive
#SBATCH --output=caustica-converge-%A_%a.log
set -euo pipefail
: "${SCENE:?}" "${METHODS:?}" "${BUDGET:?}" "${REFERENCE:?render it first}"
OUT=${OUT:-converge}
CAUSTICA=${CAUSTICA:-caustica}
IFS=, read -r -a methods <<<"$METHODS"
m=${methods[${SLURM_ARRAY_TASK_ID:?}]}
# shellcheck disable=SC2086
"$CAUSTICA" converge "$SCENE" --methods "$m" --budget "$BUDGET" \
    --reference "$REFERENCE" -o "$OUT/converge-$m" --quiet ${ARGS:-}

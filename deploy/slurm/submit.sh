#!/bin/bash
# Submit a whole render: [preprocess] -> array of N parts -> merge.
#
#   deploy/slurm/submit.sh SCENE SPP N [OUT] [--preprocess]
#
# PRE_CPUS: cores of the preprocess job (default 1). ARGS, CAUSTICA and the sbatch defaults (SBATCH_PARTITION, ...) come from
# the environment. Prints the job ids; the merged image is OUT/merged.exr.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
SCENE=$1 SPP=$2 N=$3 OUT=${4:-parts}
pre=${5:-}
export SCENE SPP OUT PARTS=$N ARGS=${ARGS:-} CAUSTICA=${CAUSTICA:-caustica}
dep=()
if [ "$pre" = --preprocess ]; then
    pj=$(sbatch --parsable --chdir="$PWD" --export=ALL --cpus-per-task="${PRE_CPUS:-1}" "$here/preprocess.sbatch")
    echo "preprocess job $pj"
    dep=(--dependency=afterok:$pj)
    export PREPROCESS=$OUT/preprocess.bin
fi
aj=$(sbatch --parsable --chdir="$PWD" --export=ALL --array=0-$((N - 1)) "${dep[@]}" "$here/render-part.sbatch")
echo "array job $aj"
mj=$(sbatch --parsable --chdir="$PWD" --export=ALL --dependency=afterok:$aj "$here/merge.sbatch")
echo "merge job $mj"

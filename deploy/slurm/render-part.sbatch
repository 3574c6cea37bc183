#!/bin/bash
# One part of a caustica render, as a Slurm job array task: task I of N
# renders the I-th of N equal sample ranges of the total spp into
# $OUT/part-I.exr (a part file, see `caustica merge`).
#
#   sbatch --array=0-3 --export=ALL,SCENE=scene.xml,SPP=1024,OUT=/shared/run1 render-part.sbatch
#
# Environment: SCENE (required), SPP (required: the total the parts divide),
# OUT (shared folder, default ./parts), CAUSTICA (the binary, default
# `caustica` on PATH), ARGS (more render flags, e.g. "--integrator
# photonmapper -D res=512"), PREPROCESS (a file made by preprocess.sbatch:
# the photon maps / irradiance cache are loaded instead of rebuilt).
# A part that was preempted or hit its time limit is resumed from its own
# file on requeue (`--resume`), so `sbatch --requeue` loses no samples.
#SBATCH --job-name=caustica-part
#SBATCH --cpus-per-task=1
#SBATCH --output=caustica-part-%A_%a.log
set -euo pipefail
: "${SCENE:?set SCENE}" "${SPP:?set SPP}"
OUT=${OUT:-parts}
CAUSTICA=${CAUSTICA:-caustica}
I=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N)}
# SLURM_ARRAY_TASK_COUNT is the number of tasks; with --array=0-(N-1) the
# task ids are 0..N-1, the part numbers caustica expects.
N=${PARTS:-${SLURM_ARRAY_TASK_COUNT:?}}
mkdir -p "$OUT"
part="$OUT/part-$I.exr"
extra=()
[ -n "${PREPROCESS:-}" ] && extra+=(--load-preprocess "$PREPROCESS")
[ -f "$part" ] && extra+=(--resume "$part")
echo "caustica part $I/$N of $SCENE ($SPP spp) on $(hostname), $(date -u +%FT%TZ)"
start=$(date +%s.%N)
# shellcheck disable=SC2086 # ARGS is a list of flags
"$CAUSTICA" render "$SCENE" --spp "$SPP" --part "$I/$N" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --report "$OUT/part-$I.json" \
    -o "$part" "${extra[@]}" $ARGS
end=$(date +%s.%N)
echo "part $I/$N wall $(awk "BEGIN{printf \"%.2f\", $end - $start}") s"

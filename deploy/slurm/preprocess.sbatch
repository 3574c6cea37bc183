#!/bin/bash
# Build the photon maps / irradiance cache once, for every part of the
# array to load (render-part.sbatch with PREPROCESS=$OUT/preprocess.bin).
# It renders one sample per pixel on the way (to $OUT/preprocess-check.exr),
# a quick look at the scene. Same environment as render-part.sbatch; the
# seed and integrator flags in ARGS must be the parts'.
#SBATCH --job-name=caustica-preprocess
#SBATCH --output=caustica-preprocess-%j.log
set -euo pipefail
: "${SCENE:?set SCENE}"
OUT=${OUT:-parts}
CAUSTICA=${CAUSTICA:-caustica}
mkdir -p "$OUT"
start=$(date +%s.%N)
# shellcheck disable=SC2086
"$CAUSTICA" render "$SCENE" --spp 1 --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --save-preprocess "$OUT/preprocess.bin" --report "$OUT/preprocess.json" \
    -o "$OUT/preprocess-check.exr" $ARGS
end=$(date +%s.%N)
echo "preprocess wall $(awk "BEGIN{printf \"%.2f\", $end - $start}") s"

#!/bin/bash
# Merge the parts in $OUT into $OUT/merged.exr (and a PNG to look at).
# Submitted with --dependency=afterok:<array job>, so it runs only when
# every part succeeded; `caustica merge` refuses missing, duplicated and
# foreign parts anyway (MERGE_ARGS=--allow-missing to merge what is there).
#SBATCH --job-name=caustica-merge
#SBATCH --output=caustica-merge-%j.log
set -euo pipefail
OUT=${OUT:-parts}
CAUSTICA=${CAUSTICA:-caustica}
start=$(date +%s.%N)
# shellcheck disable=SC2086
"$CAUSTICA" merge "$OUT"/part-*.exr -o "$OUT/merged.exr" ${MERGE_ARGS:-}
"$CAUSTICA" merge "$OUT"/part-*.exr -o "$OUT/merged.png" ${MERGE_ARGS:-}
end=$(date +%s.%N)
echo "merge wall $(awk "BEGIN{printf \"%.2f\", $end - $start}") s"

#!/bin/sh
# Entry point of one pod of the Indexed Job: part JOB_COMPLETION_INDEX of
# PARTS into /data/$RUN/part-I.exr, resuming its own file if a previous pod
# of this index was evicted (the pod's restart or a new pod continues it).
set -eu
I=${JOB_COMPLETION_INDEX:?run in an Indexed Job}
OUT=/data/${RUN:?}
mkdir -p "$OUT"
part="$OUT/part-$I.exr"
set -- render "${SCENE:?}" --spp "${SPP:?}" --part "$I/${PARTS:?}" -o "$part" \
    --report "$OUT/part-$I.json"
[ -f "$part" ] && set -- "$@" --resume "$part"
[ -n "${PREPROCESS:-}" ] && set -- "$@" --load-preprocess "$PREPROCESS"
# shellcheck disable=SC2086 # ARGS is a list of flags
exec caustica "$@" ${ARGS:-}

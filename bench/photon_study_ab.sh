#!/bin/sh
# Interleaved A/B of examples/photon_study: binary A, B, B, A, twice (ABBA
# rounds), REPS=3 each, the load average and time before each run.
# Usage: bench/photon_study_ab.sh OLD_PHOTON_STUDY NEW_PHOTON_STUDY > out.txt
# (run from the repository root: the scenes are read from scenes/). An old
# binary that still knows TRACERS gets TRACERS=scalar (the default tracer).
set -e
a=${1:?old photon_study binary}
b=${2:?new photon_study binary}
for round in 1 2; do
  for who in A B B A; do
    [ $who = A ] && bin=$a || bin=$b
    echo "### round $round $who ($bin) load $(cut -d' ' -f1-3 /proc/loadavg) $(date -u +%T)"
    TRACERS=scalar REPS=${REPS:-3} "$bin"
  done
done
echo "### end load $(cut -d' ' -f1-3 /proc/loadavg) $(date -u +%T)"

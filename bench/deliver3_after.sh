#!/bin/sh
# bench/deliver3_after.sh (BENCHMARKS.md, section "deliver3"): irrcache under --time before (B) and
# after (C) the caustic-share pilot ran inside it, on the three scenes of bench/deliver3_study.sh:
# one `converge --budget 4 --seeds 2` per binary and scene (B first in odd repetitions), rungs auto
# and auto with the inner photon_share 0.15 (the best hand row of the study on the metal ring).
# R=repetition OUT=dir B=base binary C=this tree's. Run from the repository's root.
C=${C:-target/release/caustica}
B=${B:-/tmp/d3-base-caustica}
R=${R:-1}
OUT=${OUT:-/tmp/d3after}
REF=${REF:-/work/refs/deliver3}
mkdir -p $OUT
for n in metal-ring cognac-glass sphereflake; do
  python3 - $n <<'PY'
import re, sys
n = sys.argv[1]
t = open(f"scenes/{n}.xml").read()
t = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>", '<integrator type="photonmapper"/>', t, count=1, flags=re.S)
open(f"scenes/_d3a_{n}.xml", "w").write(t)
PY
  echo "$n start $(date -u +%T) $(uptime | sed 's/.*load/load/')"
  for bin in $( [ $((R % 2)) = 1 ] && echo "$B:base $C:new" || echo "$C:new $B:base" ); do
    $( echo $bin | cut -d: -f1 ) converge scenes/_d3a_$n.xml -D res=32 -D height=24 --reference $REF/$n-ref-diffuse.exr \
      --methods irrcache --budget 4 --seeds 2 --seed $((100 * R + 50)) -o $OUT/run$R-$n-$( echo $bin | cut -d: -f2 ) -q \
      --sweep irrcache.photonmapper.photon_share=default,0.15
  done
  rm -f scenes/_d3a_$n.xml
  echo "$n end $(date -u +%T) $(uptime | sed 's/.*load/load/')"
done

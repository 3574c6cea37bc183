#!/bin/sh
# bench/photon_gather_study.sh (BENCHMARKS.md, "photonmapper: gather rays from the pilot's variance and
# cost"). The study of bench/photon_caustic_share_study.sh, with the base binary's automatic choice as a
# row of its own: for each scene, `converge --budget 4 --seeds 2` at 32² (the seed's scenes 32x24) of
#   B (base binary, e.g. /work/base/caustica-fc27eae): automatic;
#   C (this tree's binary): automatic, and the hand settings gather_rays 1, 2, 4, 4 with photon_share
#     0.15, 4 with 0.3, each with caustic_photons=4194304 (the budget's own target, which turns the
#     caustic pilot off).
# The two binaries alternate per scene (B first in odd repetitions, C first in even ones).
# Needs the 32² references in /tmp/pmf (made as in the BENCHMARKS.md section). R=repetition OUT=dir.
# Run from the repository's root.
C=${C:-target/release/caustica}
B=${B:-/work/base/caustica-fc27eae}
R=${R:-1}
OUT=${OUT:-/tmp/pmgather}
M=4194304
S="--sweep photonmapper.gather_rays=default,1,2,4,4,4 \
   --sweep photonmapper.photon_share=default,default,default,default,0.15,0.3 \
   --sweep photonmapper.caustic_photons=default,$M,$M,$M,$M,$M"
SB="--sweep photonmapper.gather_rays=default"
python3 - <<'PY'
import re
for name in ["cube-caustic", "glossy-caustic", "cornell-both-maps"]:
    t = open(f"scenes/{name}.xml").read()
    t = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>", '<integrator type="photonmapper"/>', t, count=1, flags=re.S)
    open(f"scenes/_pmg_{name}.xml", "w").write(t)
PY
mkdir -p $OUT
uptime
for sc in "cube scenes/_pmg_cube-caustic.xml -D res=32 -D height=24 --reference /tmp/pmf/cube-caustic-ref-32.exr" \
          "glossy scenes/_pmg_glossy-caustic.xml -D res=32 -D height=24 --reference /tmp/pmf/glossy-caustic-ref-32.exr" \
          "box scenes/cornell-box.xml -D res=32 --reference /tmp/pmf/cornell-ref-32.exr" \
          "both scenes/_pmg_cornell-both-maps.xml -D res=32 --reference /tmp/pmf/both-ref-32.exr" \
          "glass scenes/glass-sphere-caustic.xml -D res=32 --reference tests/reference/glass-sphere-caustic-path-32.exr --crop 0,18,32,26"; do
  set -- $sc; n=$1; shift
  if [ $((R % 2)) = 1 ]; then
    $B converge "$@" --methods photonmapper $SB --budget 4 --seeds 2 -o $OUT/run$R-$n-base -q
    $C converge "$@" --methods photonmapper $S --budget 4 --seeds 2 -o $OUT/run$R-$n-new -q
  else
    $C converge "$@" --methods photonmapper $S --budget 4 --seeds 2 -o $OUT/run$R-$n-new -q
    $B converge "$@" --methods photonmapper $SB --budget 4 --seeds 2 -o $OUT/run$R-$n-base -q
  fi
  uptime
done
rm -f scenes/_pmg_cube-caustic.xml scenes/_pmg_glossy-caustic.xml scenes/_pmg_cornell-both-maps.xml

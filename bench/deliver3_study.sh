#!/bin/sh
# bench/deliver3_study.sh (BENCHMARKS.md, section "deliver3"): issue 12 Deliver 3 on the seed's scenes
# never compared before: the metal ring, the cognac glass, the sphereflake (32x24). One
# `caustica converge --budget 4 --seeds 2` per scene with both methods, so that every setting of
# photonmapper and irrcache alternates with the others render by render (converge loops seeds ->
# settings -> methods) and the machine's load falls alike on all rows; the scene order rotates per
# repetition. Rung j renders photonmapper's j-th and irrcache's j-th setting:
#   photonmapper: auto; gather_rays 1, 2, 4, 4 with photon_share 0.15, 4 with 0.3, 2 with 0.15 (each
#     with caustic_photons=4194304, the budget's own target, which turns the caustic pilot off); the
#     scene file's own hand settings (counts, max_radius, 32 gather rays: bounded by the budget's shares).
#   irrcache: auto; accuracy/sample_rays 0.1/256, 0.15/256, 0.25/256, 0.15/1008, 0.25/128, 0.2/512;
#     auto with the inner photon_share 0.15 (more caustic photons).
# References: /work/refs/deliver3/NAME-ref.exr (bench/reference/deliver3_ref.py). R=repetition OUT=dir.
# Run from the repository's root.
C=${C:-target/release/caustica}
R=${R:-1}
OUT=${OUT:-/tmp/d3study}
REF=${REF:-/work/refs/deliver3}
SUF=${SUF:--ref-diffuse}
M=4194304
python3 - <<'PY'
import re
for name in ["metal-ring", "cognac-glass", "sphereflake"]:
    t = open(f"scenes/{name}.xml").read()
    t = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>", '<integrator type="photonmapper"/>', t, count=1, flags=re.S)
    open(f"scenes/_d3_{name}.xml", "w").write(t)
PY
mkdir -p $OUT
case $((R % 3)) in
  1) order="metal-ring cognac-glass sphereflake" ;;
  2) order="cognac-glass sphereflake metal-ring" ;;
  *) order="sphereflake metal-ring cognac-glass" ;;
esac
for n in ${SCENES:-$order}; do
  # the scene file's own settings (what it renders without --time)
  case $n in
    sphereflake) GP=100000 CP=100000 MR=0.4 ;;
    *) GP=100000 CP=200000 MR=0.08 ;;
  esac
  echo "$n start $(date -u +%T) $(uptime | sed 's/.*load/load/')"
  $C converge scenes/_d3_$n.xml -D res=32 -D height=24 --reference $REF/$n$SUF.exr \
    --methods photonmapper,irrcache --budget 4 --seeds 2 --seed $((100 * R)) -o $OUT/run$R-$n -q \
    --sweep photonmapper.gather_rays=default,1,2,4,4,4,2,32 \
    --sweep photonmapper.photon_share=default,default,default,default,0.15,0.3,0.15,default \
    --sweep photonmapper.caustic_photons=default,$M,$M,$M,$M,$M,$M,$CP \
    --sweep photonmapper.global_photons=default,default,default,default,default,default,default,$GP \
    --sweep photonmapper.max_radius=default,default,default,default,default,default,default,$MR \
    --sweep irrcache.accuracy=default,0.1,0.15,0.25,0.15,0.25,0.2,default \
    --sweep irrcache.sample_rays=default,256,256,256,1008,128,512,default \
    --sweep irrcache.photonmapper.photon_share=default,default,default,default,default,default,default,0.15
  echo "$n end $(date -u +%T) $(uptime | sed 's/.*load/load/')"
done
rm -f scenes/_d3_metal-ring.xml scenes/_d3_cognac-glass.xml scenes/_d3_sphereflake.xml

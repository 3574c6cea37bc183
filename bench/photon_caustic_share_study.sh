#!/bin/sh
# bench/photon_caustic_share_study.sh (BENCHMARKS.md, "photonmapper: the caustic share from the pilot").
# Needs the 32² references named below (made as in the section "photonmapper: the figures issue 12
# left open"). R=repetition OUT=dir. Run from the repository's root.
# Equal time (--budget 4 per render, 2 seeds, 32²): automatic (the caustic share from the pilot) against
# the old automatic (caustic_photons=4194304 = the budget's own target, which turns the pilot off: the
# pilot pass's share is kept) and hand settings of gather_rays and photon_share (with the pilot off).
C=${C:-target/release/caustica}
R=${R:-1}
M=4194304
S="--sweep photonmapper.gather_rays=default,default,1,4,4,4 \
   --sweep photonmapper.photon_share=default,default,default,default,0.15,0.3 \
   --sweep photonmapper.caustic_photons=default,$M,$M,$M,$M,$M"
# The scenes with their integrator block replaced by a bare photonmapper (so that `default` is the
# budget's own choice).
python3 - <<'PY'
import re
for name in ["cube-caustic", "glossy-caustic", "cornell-both-maps"]:
    t = open(f"scenes/{name}.xml").read()
    t = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>", '<integrator type="photonmapper"/>', t, count=1, flags=re.S)
    open(f"scenes/_pmf_{name}.xml", "w").write(t)
PY
uptime
for sc in "cube scenes/_pmf_cube-caustic.xml -D res=32 -D height=24 --reference /tmp/pmf/cube-ref-32.exr" \
          "glossy scenes/_pmf_glossy-caustic.xml -D res=32 -D height=24 --reference /tmp/pmf/glossy-caustic-ref-32.exr" \
          "box scenes/cornell-box.xml -D res=32 --reference /tmp/pmf/cornell-ref-32.exr" \
          "both scenes/_pmf_cornell-both-maps.xml -D res=32 --reference /tmp/pmf/both-ref-32.exr" \
          "glass scenes/glass-sphere-caustic.xml -D res=32 --reference tests/reference/glass-sphere-caustic-path-32.exr --crop 0,18,32,26"; do
  set -- $sc; n=$1; shift
  $C converge "$@" --methods photonmapper $S --budget 4 --seeds 2 -o ${OUT:-/tmp/pmc2}/run$R-$n -q
  uptime
done
rm -f scenes/_pmf_cube-caustic.xml scenes/_pmf_glossy-caustic.xml scenes/_pmf_cornell-both-maps.xml

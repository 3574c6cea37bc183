#!/bin/sh
# second batch (ptracer only: the diffuse-first pixels' reference), merged with the first by spp
export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
for s in metal-ring:262144 cognac-glass:131072; do
  n=${s%%:*}; spp=${s##*:}
  for seed in 11 12; do
    nice python3 /work/refs/deliver3/make_ref.py $n.xml /work/refs/deliver3/$n-b$seed $spp 0 $seed
  done
done

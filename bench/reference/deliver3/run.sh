#!/bin/sh
# made once, 2026-12-25, from /work/wt/deliver3/scenes (branch deliver3): two independent halves per scene
export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
for s in metal-ring cognac-glass sphereflake; do
  for seed in 1 2; do
    nice python3 /work/refs/deliver3/make_ref.py $s.xml /work/refs/deliver3/$s-s$seed 32768 8192 $seed
  done
done

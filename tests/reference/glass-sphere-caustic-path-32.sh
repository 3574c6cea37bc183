#!/bin/sh
# Made tests/reference/glass-sphere-caustic-path-32.exr (used by tests/sppm.rs):
# caustica's unbiased path tracer at 65536 spp, 32x32 (about 1 CPU-minute).
set -e
cargo build --release
target/release/caustica render scenes/glass-sphere-caustic.xml -D res=32 \
    --integrator path --spp 65536 --seed 4242 \
    -o tests/reference/glass-sphere-caustic-path-32.exr

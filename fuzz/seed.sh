#!/usr/bin/env bash
# Seed the fuzz corpora from scenes/ (and the test references), then run e.g.
#   cargo +nightly fuzz run xml -- -max_total_time=600
# from fuzz/. The corpora (fuzz/corpus/) are generated, not committed.
set -euo pipefail
cd "$(dirname "$0")"
mkdir -p corpus/xml corpus/value corpus/obj corpus/ply corpus/image corpus/serialized
cp ../scenes/*.xml ../scenes/stress/*.xml corpus/xml/
for v in "0.5" "0.2 0.4 0.6" "1e-3, 2, 3" "true" "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1" "400:0.5 500:1" "-7" "nan" "1e39"; do
    printf '%s' "$v" > "corpus/value/$(printf '%s' "$v" | md5sum | cut -c1-12)"
done
cp ../scenes/meshes/*.obj corpus/obj/
cp ../scenes/meshes/*.ply corpus/ply/
# serialized: the first byte is the shape index (see caustica::fuzzing::serialized).
for f in ../tests/serialized/*.serialized; do
    for k in 00 01; do
        { printf "\\x$k"; cat "$f"; } > "corpus/serialized/$(basename "$f")-$k"
    done
done
# Small images (a large seed slows every run): 4x4 and 5x5 renders of the
# Cornell box by caustica itself, and a hand-written 2x2 HDR.
cargo run --release --manifest-path ../Cargo.toml -q -- render ../scenes/cornell-box.xml -D res=4 --spp 1 -q -o "$PWD/corpus/image/tiny.exr"
cargo run --release --manifest-path ../Cargo.toml -q -- render ../scenes/cornell-box.xml -D res=5 --spp 1 -q -o "$PWD/corpus/image/tiny.png"
python3 - <<'PY'
# A 2x2 Radiance HDR (flat RGBE scanlines).
hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n" + bytes([128, 64, 32, 129] * 4)
open("corpus/image/tiny.hdr", "wb").write(hdr)
PY

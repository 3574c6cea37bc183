"""Mitsuba 3.9.1 references for tests/media.rs.

Run from this directory:
    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 python3 make_references.py
(falls back to scalar_rgb without LLVM). Writes blob.vol (the 8^3 density
grid of grid.xml: a Gaussian blob, exp(-8 r^2) in [0,1]^3 around its
centre, plus a zero-density corner octant) and, for slab.xml, glass.xml and
grid.xml (or the names given as arguments), <name>.exr: 64 x 64, 4096 spp,
box filter, volpath.
"""
import struct
import sys
import time

import mitsuba as mi
import numpy as np

try:
    mi.set_variant("llvm_ad_rgb")
except Exception:
    mi.set_variant("scalar_rgb")

n = 8
c = (np.arange(n) + 0.5) / n
z, y, x = np.meshgrid(c, c, c, indexing="ij")
d = np.exp(-8.0 * ((x - 0.5) ** 2 + (y - 0.5) ** 2 + (z - 0.5) ** 2))
d[(x > 0.5) & (y > 0.5) & (z > 0.5)] = 0.0
with open("blob.vol", "wb") as f:
    f.write(b"VOL" + bytes([3]))
    f.write(struct.pack("<5i", 1, n, n, n, 1))
    f.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
    f.write(d.astype("<f4").tobytes())

for name in sys.argv[1:] or ["slab", "glass", "grid"]:
    scene = mi.load_file(name + ".xml")
    t = time.time()
    img = mi.render(scene, spp=4096, seed=1)
    arr = np.array(img)
    mi.Bitmap(img).write(name + ".exr")
    print(mi.variant(), name, "mean", arr.mean(axis=(0, 1)), "%.1f s" % (time.time() - t))

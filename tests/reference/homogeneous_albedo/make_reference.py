#!/usr/bin/env python3
"""Writes albedo.vol (a 4^3 checker, 0.2 / 0.95, over [0, 1]^3, one
channel) and homogeneous-albedo-mitsuba-48.exr beside this script (used by
tests/homogeneous_albedo.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
llvm_ad_rgb, scene.xml at 48 x 48, 4096 spp, seed 7. Run from anywhere:

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 tests/reference/homogeneous_albedo/make_reference.py
"""
import os
import struct

import mitsuba as mi

here = os.path.dirname(os.path.abspath(__file__))
n = 4
vals = [0.95 if (x + y + z) % 2 == 0 else 0.2
        for z in range(n) for y in range(n) for x in range(n)]
with open(os.path.join(here, "albedo.vol"), "wb") as f:
    f.write(b"VOL" + bytes([3]) + struct.pack("<i", 1) + struct.pack("<iiii", n, n, n, 1))
    f.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
    f.write(struct.pack("<%df" % len(vals), *vals))
mi.set_variant("llvm_ad_rgb")
scene = mi.load_file(os.path.join(here, "scene.xml"), spp=4096, res=48)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "homogeneous-albedo-mitsuba-48.exr"))

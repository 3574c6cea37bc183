#!/usr/bin/env python3
"""Writes colours.vol, grey.vol and volume-texture-mitsuba-48.exr beside
this script (used by tests/coverage_loader6.rs): the grids from fixed
formulas (no random numbers), then Mitsuba 3.9.1 (pip install
mitsuba==3.9.1), llvm_ad_rgb, scene.xml at 48 x 48, 4096 spp, seed 7.
Run from anywhere (about a minute on two loaded cores):

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 tests/reference/volume_texture/make_reference.py
"""
import os
import struct

import mitsuba as mi

here = os.path.dirname(os.path.abspath(__file__))


def write_vol(name, res, channels, bbox, values):
    x, y, z = res
    assert len(values) == x * y * z * channels
    with open(os.path.join(here, name), "wb") as f:
        f.write(b"VOL\x03")
        f.write(struct.pack("<5i", 1, x, y, z, channels))
        f.write(struct.pack("<6f", *bbox[0], *bbox[1]))
        f.write(struct.pack("<%df" % len(values), *values))


# colours.vol: 4 x 4 x 4 RGB, each channel a different pattern in [0.1, 0.9].
colours = []
for k in range(4):
    for j in range(4):
        for i in range(4):
            colours += [0.1 + 0.8 * i / 3, 0.1 + 0.8 * ((j + 2 * k) % 4) / 3,
                        0.1 + 0.8 * ((i * j + k) % 4) / 3]
write_vol("colours.vol", (4, 4, 4), 3, ((0, 0, 0), (1, 1, 1)), colours)
# grey.vol: 3 x 3 x 3, one channel, over the sphere's box.
grey = [0.15 + 0.7 * ((i + 2 * j + k) % 3) / 2
        for k in range(3) for j in range(3) for i in range(3)]
write_vol("grey.vol", (3, 3, 3), 1, ((-0.1, -0.35, 0.1), (0.8, 0.55, 1.0)), grey)

mi.set_variant("llvm_ad_rgb")
scene = mi.load_file(os.path.join(here, "scene.xml"), spp=4096, res=48)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "volume-texture-mitsuba-48.exr"))

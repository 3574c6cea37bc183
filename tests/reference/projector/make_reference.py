#!/usr/bin/env python3
"""Made tests/reference/projector/{projector,spot}-mitsuba-48.exr (used by
tests/projector_mitsuba.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
scalar_rgb, `direct` integrator, 4096 spp, 48x48, box filter, from
projector.xml and spot.xml beside this script (pattern.png: an 8x6 sRGB
image with a white top-left and a black bottom-right texel). Run from the
repository root:

    python3 tests/reference/projector/make_reference.py
"""
import os
import mitsuba as mi

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
for name in ("projector", "spot"):
    scene = mi.load_file(os.path.join(here, name + ".xml"), spp=4096, res=48)
    img = mi.render(scene, seed=7)
    mi.Bitmap(img).write(os.path.join(here, name + "-mitsuba-48.exr"))

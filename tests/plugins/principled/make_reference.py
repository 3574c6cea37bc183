#!/usr/bin/env python3
"""Made tests/plugins/principled/mitsuba-64.exr (used by tests/plugins.rs):
Mitsuba 3.9.1 (pip install mitsuba==3.9.1), scalar_rgb, path tracer at
4096 spp, 64x64, from scene.xml beside this script. Run from the repository root:

    python3 tests/plugins/principled/make_reference.py
"""
import os
import mitsuba as mi

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
scene = mi.load_file(os.path.join(here, "scene.xml"), spp=4096, res=64)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "mitsuba-64.exr"))

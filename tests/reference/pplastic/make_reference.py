#!/usr/bin/env python3
"""Made tests/reference/pplastic/pplastic-mitsuba-48.exr (used by
tests/pplastic_mitsuba.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
scalar_rgb (pplastic's non-polarized evaluation), path tracer at 4096 spp,
48x48, from pplastic.xml beside this script. Run from the repository root:

    python3 tests/reference/pplastic/make_reference.py
"""
import os
import mitsuba as mi

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
scene = mi.load_file(os.path.join(here, "pplastic.xml"), spp=4096, res=48)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "pplastic-mitsuba-48.exr"))

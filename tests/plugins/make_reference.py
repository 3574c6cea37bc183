#!/usr/bin/env python3
"""Made tests/plugins/NAME/mitsuba-64.exr (used by tests/plugins.rs) for each
NAME given (normalmap_bumpmap, principled, textured_roughness): Mitsuba 3.9.1
(pip install mitsuba==3.9.1), scalar_rgb, path tracer at 4096 spp, 64x64,
seed 7, from NAME/scene.xml beside this script. Run from the repository root:

    python3 tests/plugins/make_reference.py normalmap_bumpmap principled textured_roughness
"""
import os
import sys

import mitsuba as mi

if len(sys.argv) < 2:
    sys.exit(__doc__)
mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
for name in sys.argv[1:]:
    d = os.path.join(here, name)
    scene = mi.load_file(os.path.join(d, "scene.xml"), spp=4096, res=64)
    img = mi.render(scene, seed=7)
    mi.Bitmap(img).write(os.path.join(d, "mitsuba-64.exr"))

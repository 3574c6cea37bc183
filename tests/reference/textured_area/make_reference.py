#!/usr/bin/env python3
"""Made tests/reference/textured_area/textured-mitsuba-48.exr (used by
tests/coverage_loader5.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
scalar_rgb (llvm_ad_rgb aborts compiling this `direct`), `direct` with
`emitter_samples` 0 and `bsdf_samples` 16 (the emitters found only by
hitting them: direct light without Mitsuba's sampling of textured
emitters, which is biased on a cube, see scene.xml), 512 spp, 48x48, box
filter, seed 7, from scene.xml beside this script with its integrator
replaced. Run from the repository root (12 s):

    python3 tests/reference/textured_area/make_reference.py
"""
import os
import re
import mitsuba as mi

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
text = open(os.path.join(here, "scene.xml")).read()
text = re.sub(r'<integrator type="\$integrator">.*?</integrator>',
              '<integrator type="direct"><integer name="emitter_samples" value="0"/>'
              '<integer name="bsdf_samples" value="16"/></integrator>', text, flags=re.S)
tmp = os.path.join(here, "_reference.xml")
open(tmp, "w").write(text)
try:
    scene = mi.load_file(tmp, spp=512, res=48)
finally:
    os.remove(tmp)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "textured-mitsuba-48.exr"))

#!/usr/bin/env python3
"""Made tests/reference/principledthin/thin-mitsuba-48.exr (used by
tests/principledthin_mitsuba.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
scalar_rgb, `path` (max_depth 6), 4096 spp, 48x48, box filter, from thin.xml
beside this script. Run from the repository root:

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 tests/reference/principledthin/make_reference.py
"""
import os
import mitsuba as mi

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
scene = mi.load_file(os.path.join(here, "thin.xml"), spp=4096, res=48)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "thin-mitsuba-48.exr"))

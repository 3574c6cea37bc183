#!/usr/bin/env python3
"""Writes wide-spot-mitsuba-48.exr beside this script (used by
tests/bitterli_loader7.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
llvm_ad_rgb, scene.xml at 48 x 48, 4096 spp, seed 7. Run from anywhere:

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 tests/reference/wide_spot/make_reference.py
"""
import os

import mitsuba as mi

here = os.path.dirname(os.path.abspath(__file__))
mi.set_variant("llvm_ad_rgb")
scene = mi.load_file(os.path.join(here, "scene.xml"), spp=4096, res=48)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "wide-spot-mitsuba-48.exr"))

#!/usr/bin/env python3
"""Writes mask-window-mitsuba-48.exr beside this script (used by
tests/mask_window.rs): Mitsuba 3.9.1 (pip install mitsuba==3.9.1),
llvm_ad_rgb, scene.xml at 48 x 48, 8192 spp, seed 7; and opacity.exr, the
4 x 1 opacity bitmap (0.25, 0.5, 0.75, 1). Run from anywhere:

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 tests/reference/mask_window/make_reference.py
"""
import os

import mitsuba as mi
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
mi.set_variant("llvm_ad_rgb")
bands = np.array([[0.25, 0.5, 0.75, 1.0]], dtype=np.float32)
mi.Bitmap(np.repeat(bands[:, :, None], 3, axis=2)).write(os.path.join(here, "opacity.exr"))
scene = mi.load_file(os.path.join(here, "scene.xml"), spp=8192, res=48)
img = mi.render(scene, seed=7)
mi.Bitmap(img).write(os.path.join(here, "mask-window-mitsuba-48.exr"))

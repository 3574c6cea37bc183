#!/usr/bin/env python3
"""Writes ramp.pfm and ramp-as-mitsuba-reads-it.exr beside this script (used
by tests/bitterli_loader7.rs): a 6 x 4 RGB image of distinct values written
as PFM by Mitsuba 3.9.1 (pip install mitsuba==3.9.1), then read back by
Mitsuba's Bitmap (read_pfm) and written as OpenEXR (f32), so the EXR holds
the pixels Mitsuba takes from the PFM, row 0 at the top.

    python3 tests/reference/pfm/make_reference.py
"""
import os

import mitsuba as mi
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
mi.set_variant("scalar_rgb")
h, w = 4, 6
a = np.zeros((h, w, 3), dtype=np.float32)
for y in range(h):
    for x in range(w):
        a[y, x] = [0.125 * x + 0.0625, 0.5 + 0.25 * y, 3.0 + x + 10.0 * y]
pfm = os.path.join(here, "ramp.pfm")
mi.Bitmap(a).write(pfm)
back = mi.Bitmap(pfm)
assert back.pixel_format() == mi.Bitmap.PixelFormat.RGB
back.write(os.path.join(here, "ramp-as-mitsuba-reads-it.exr"))

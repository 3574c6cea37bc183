#!/usr/bin/env python3
"""Writes normals.exr and height.exr (32x32, linear float) beside this script:
a tangent-space normal map of sinusoidal ridges, n = normalize(-dh/du, -dh/dv, 1)
encoded as (n + 1) / 2, and the height field h itself (in all three channels: caustica reads
no one-channel EXR yet), for the normalmap and
bumpmap scenes of tests/plugins.rs. Needs Mitsuba 3 (for its EXR writer):

    python3 tests/plugins/normalmap_bumpmap/make_map.py
"""
import math
import os
import mitsuba as mi

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
N = 32
nrm, hgt = [], []
for j in range(N):
    for i in range(N):
        u, v = (i + 0.5) / N, (j + 0.5) / N
        h = 0.5 + 0.25 * math.sin(2 * math.pi * 2 * u) * math.cos(2 * math.pi * v)
        du = 0.25 * 2 * math.pi * 2 * math.cos(2 * math.pi * 2 * u) * math.cos(2 * math.pi * v)
        dv = -0.25 * 2 * math.pi * math.sin(2 * math.pi * 2 * u) * math.sin(2 * math.pi * v)
        x, y, z = -0.3 * du, -0.3 * dv, 1.0
        l = math.sqrt(x * x + y * y + z * z)
        nrm += [(x / l + 1) / 2, (y / l + 1) / 2, (z / l + 1) / 2]
        hgt += [h, h, h]
mi.Bitmap(mi.TensorXf(nrm, shape=(N, N, 3))).write(os.path.join(here, "normals.exr"))
mi.Bitmap(mi.TensorXf(hgt, shape=(N, N, 3))).write(os.path.join(here, "height.exr"))

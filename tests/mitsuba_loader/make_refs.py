#!/usr/bin/env python3
"""Makes the reference files of tests/mitsuba_loader.rs with Mitsuba 3.9.1
(`pip install mitsuba==3.9.1`), run from this folder:

    python3 make_refs.py

y.exr:  a 3 x 2 one-channel (PixelFormat.Y, float32) OpenEXR image, rows
        (0.25, 0.5, 1) and (2, 0.125, 4), as Mitsuba's Bitmap writes it.
ya.exr: the same values with an alpha channel (PixelFormat.YA, alpha 0.5).
sphere_uv.txt: rays at the sphere of rotated_sphere.xml (rotated, scaled,
        moved) and the uv, dp_du, dp_dv and normal of Mitsuba's hit, one
        ray a line: o (3), d (3), uv (2), dp_du (3), dp_dv (3), n (3).
cylinder_uv.txt: the same for the cylinder of elliptic_cylinder.xml (a
        non-uniform scale: an elliptic cylinder), rays at its side.
y_values.txt: what Mitsuba's `bitmap` texture returns at each texel centre
        (nearest filter), read back through Mitsuba: one line per texel,
        row-major from the top row.
"""
import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
vals = np.array([[0.25, 0.5, 1.0], [2.0, 0.125, 4.0]], dtype=np.float32)
mi.Bitmap(vals[:, :, None], mi.Bitmap.PixelFormat.Y).write("y.exr")
ya = np.stack([vals, np.full_like(vals, 0.5)], axis=2)
mi.Bitmap(ya, mi.Bitmap.PixelFormat.YA).write("ya.exr")
tex = mi.load_dict({"type": "bitmap", "filename": "y.exr", "filter_type": "nearest"})
out = []
for j in range(2):
    for i in range(3):
        si = mi.SurfaceInteraction3f()
        si.uv = [(i + 0.5) / 3, (j + 0.5) / 2]
        out.append(f"{tex.eval_1(si):.9g}")
open("y_values.txt", "w").write("\n".join(out) + "\n")



def hits(xml, out, n=24):
    """Rays from random points at random points inside the shape's box, and
    Mitsuba's hit of each (misses skipped)."""
    scene = mi.load_file(xml)
    box = scene.shapes()[0].bbox()
    lo, hi = np.array(box.min), np.array(box.max)
    c, ext = (lo + hi) / 2, (hi - lo) / 2
    rng = np.random.default_rng(7)
    lines = []
    while len(lines) < n:
        o = c + rng.normal(size=3) * 4.0 * np.linalg.norm(ext)
        target = c + rng.uniform(-0.5, 0.5, size=3) * ext
        d = target - o
        d /= np.linalg.norm(d)
        si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*d)))
        if not si.is_valid():
            continue
        vals = list(o) + list(d) + list(si.uv) + list(si.dp_du) + list(si.dp_dv) + list(si.n)
        lines.append(" ".join(f"{float(v):.9g}" for v in vals))
    open(out, "w").write("\n".join(lines) + "\n")


hits("rotated_sphere.xml", "sphere_uv.txt")
hits("elliptic_cylinder.xml", "cylinder_uv.txt")

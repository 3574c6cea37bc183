#!/usr/bin/env python3
"""Makes the reference of tests/mesh_attribute.rs with Mitsuba 3.9.1
(`pip install mitsuba==3.9.1`), run from this folder:

    python3 make_reference.py

grid.ply: a 2 x 1 grid of unit squares (6 vertices, 4 triangles) in the
          z = 0 plane, with a vertex colour (color_0..2: vertex_color) and
          a face weight (weight_0: face_weight) per triangle.
scene.xml: two copies of grid.ply under a directional light, one diffuse
          with reflectance = vertex_color, one a blendbsdf of red and blue
          diffuse with weight = face_weight; `direct` integrator, box
          filter, 48 x 24 pixels.
ref.exr:  Mitsuba's render of scene.xml at 4096 spp (scalar_rgb, seed 0).
"""
import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
verts = [(-1, -0.5, 0), (0, -0.5, 0), (1, -0.5, 0), (-1, 0.5, 0), (0, 0.5, 0), (1, 0.5, 0)]
cols = [(0.9, 0.1, 0.1), (0.1, 0.9, 0.1), (0.1, 0.1, 0.9), (0.8, 0.8, 0.2), (0.5, 0.5, 0.5), (0.2, 0.7, 0.9)]
faces = [(0, 1, 4), (0, 4, 3), (1, 2, 5), (1, 5, 4)]
weights = [0.0, 0.25, 0.75, 1.0]
lines = ["ply", "format ascii 1.0", f"element vertex {len(verts)}",
         "property float x", "property float y", "property float z",
         "property float color_0", "property float color_1", "property float color_2",
         f"element face {len(faces)}", "property list uchar int vertex_indices",
         "property float weight_0", "end_header"]
for v, c in zip(verts, cols):
    lines.append(" ".join(str(x) for x in (*v, *c)))
for f, w in zip(faces, weights):
    lines.append(f"3 {f[0]} {f[1]} {f[2]} {w}")
open("grid.ply", "w").write("\n".join(lines) + "\n")
scene = mi.load_file("scene.xml", spp=4096)
img = mi.render(scene, seed=0)
mi.Bitmap(img).write("ref.exr")

"""Converged Mitsuba 3.9.1 reference of scene.xml for tests/mitsuba_shapes.rs.

Run from this directory:
    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 python3 make_reference.py
(falls back to scalar_rgb without LLVM). Writes reference.exr (64 x 64,
4096 spp, box filter).
"""
import mitsuba as mi

try:
    mi.set_variant("llvm_ad_rgb")
except Exception:
    mi.set_variant("scalar_rgb")
scene = mi.load_file("scene.xml")
img = mi.render(scene, spp=4096, seed=1)
mi.Bitmap(img).write("reference.exr")
print(mi.variant(), "wrote reference.exr")

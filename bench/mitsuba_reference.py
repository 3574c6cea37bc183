#!/usr/bin/env python3
"""Converged Mitsuba 3 `path` reference of a caustica scene file whose own
integrator Mitsuba lacks (photonmapper, irrcache): the <integrator> element
is replaced by Mitsuba's `path` (max_depth -1) before loading.

usage: bench/mitsuba_reference.py SCENE OUT.exr SPP [-D k=v ...]
Not used by CI.
"""
import os, re, sys, tempfile
os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
import mitsuba as mi

args = sys.argv[1:]
defines, rest, i = {}, [], 0
while i < len(args):
    if args[i] == "-D":
        k, v = args[i + 1].split("=", 1); defines[k] = v; i += 2
    else:
        rest.append(args[i]); i += 1
scene_path, out, spp = rest[0], rest[1], int(rest[2])
mi.set_variant(os.environ.get("MI_VARIANT", "llvm_ad_rgb"))
text = open(scene_path).read()
text = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>",
              '<integrator type="path"><integer name="max_depth" value="-1"/></integrator>',
              text, count=1, flags=re.S)
d = os.path.dirname(os.path.abspath(scene_path))
with tempfile.NamedTemporaryFile("w", suffix=".xml", dir=d, delete=False) as f:
    f.write(text)
try:
    scene = mi.load_file(f.name, **defines)
finally:
    os.unlink(f.name)
# SEED_OFFSET (environment) gives independent renders, e.g. two halves
# whose difference measures the reference's own noise.
seed_offset = int(os.environ.get("SEED_OFFSET", "0"))
# Render in chunks of 256 spp with different seeds and average (bounded memory).
acc, n = None, 0
while n < spp:
    s = min(256, spp - n)
    img = mi.render(scene, spp=s, seed=n + 17 + seed_offset) * s
    acc = img if acc is None else acc + img
    n += s
mi.Bitmap(acc / n).write(out)
print(f"wrote {out}: {spp} spp")

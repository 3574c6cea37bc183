#!/usr/bin/env python3
"""Equal-time error of caustica's `path` against Mitsuba 3's `path` on one
scene file, interleaved in one run (the machine is shared and noisy).

Needs `pip install mitsuba==3.9.1 numpy`, and for the LLVM variant Debian's
libllvm19 with DRJIT_LIBLLVM_PATH (see shared notes). Not used by CI.

usage: bench/mitsuba_equal_time.py SCENE REFERENCE.exr [spp ...] [-D k=v ...]
(INTEGRATOR=volpath in the environment renders caustica with that integrator
instead of path; Mitsuba renders the scene file's own.)
"""
import os, subprocess, sys, time, re
import numpy as np

os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
import mitsuba as mi

args = sys.argv[1:]
defines = {}
rest = []
i = 0
while i < len(args):
    if args[i] == "-D":
        k, v = args[i + 1].split("=", 1)
        defines[k] = v
        i += 2
    else:
        rest.append(args[i])
        i += 1
scene_path, ref_path = rest[0], rest[1]
spps = [int(s) for s in rest[2:]] or [16, 64, 256]
variant = os.environ.get("MI_VARIANT", "llvm_ad_rgb")
mi.set_variant(variant)
ref = np.array(mi.Bitmap(ref_path))[..., :3].astype(np.float64)

def relmse(img):
    return float(np.mean((img - ref) ** 2 / (ref ** 2 + 0.01)))

scene = mi.load_file(scene_path, **defines)
exe = os.environ.get("CAUSTICA", "target/release/caustica")
rows = []
for spp in spps:
    # Mitsuba: warm up at this spp (LLVM kernels compile per spp value).
    np.array(mi.render(scene, spp=spp, seed=1))
    t = time.time()
    img = np.array(mi.render(scene, spp=spp, seed=2))[..., :3]
    mt = time.time() - t
    me = relmse(img)
    # caustica: wall time of the render itself, from its summary line.
    out = "/tmp/caustica-equal-time.exr"
    cmd = [exe, "render", scene_path, "--integrator", os.environ.get("INTEGRATOR", "path"), "--spp", str(spp), "--seed", "2", "-o", out]
    for k, v in defines.items():
        cmd += ["-D", f"{k}={v}"]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    ct = float(re.search(r" in ([0-9.]+) s:", r.stderr).group(1))
    ce = relmse(np.array(mi.Bitmap(out))[..., :3].astype(np.float64))
    rows.append((spp, mt, me, ct, ce))
    print(f"spp {spp:5d}  mitsuba {mt:7.3f} s relMSE {me:.3e}   caustica {ct:7.3f} s relMSE {ce:.3e}", flush=True)

# Equal time: error x time is constant for an unbiased estimator (error ~ 1/spp,
# time ~ spp), so the ratio of the products is the speed-up at equal error.
m = np.median([r[1] * r[2] for r in rows])
c = np.median([r[3] * r[4] for r in rows])
print(f"variant {variant}; median relMSE x seconds: mitsuba {m:.3e}, caustica {c:.3e}; "
      f"caustica reaches equal error {m / c:.2f}x faster")

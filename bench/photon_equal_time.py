#!/usr/bin/env python3
"""Issue 12's headline: caustica's photon methods given Mitsuba 3's 256-spp
wall time as `--time`, against Mitsuba's own relMSE, on one scene.

usage: bench/photon_equal_time.py SCENE REF_A.exr REF_B.exr RES METHOD... [--mitsuba-spp N]

REF_A and REF_B are two independent Mitsuba references of the scene
(`SEED_OFFSET=0` and `SEED_OFFSET=100000` with bench/mitsuba_reference.py).
Their mean is the reference; their difference measures its own noise, which
is subtracted from every relMSE: with A, B independent and x independent of
both, E[(x - (A+B)/2)^2] = E[(x - truth)^2] + Var((A+B)/2), and
(A - B)^2 / 4 estimates that variance per pixel channel. So a reference
whose own relMSE is larger than the errors measured still gives unbiased
figures (with weights 1 / (ref^2 + 0.01) from the noisy mean).

METHOD is `NAME` (caustica `--integrator NAME`, the scene's parameter block
dropped) or `NAME:k=v,k=v` (with -P k=v). Each caustica run gets Mitsuba's
timed 256-spp render (after a warm-up render) as `--time`; its wall clock
is the subprocess's. Mitsuba and caustica runs are interleaved once.
Not used by CI.
"""
import json, os, re, subprocess, sys, tempfile, time
import numpy as np

os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
import mitsuba as mi

args = sys.argv[1:]
mspp = 256
if "--mitsuba-spp" in args:
    i = args.index("--mitsuba-spp")
    mspp = int(args[i + 1])
    del args[i:i + 2]
scene_path, ra, rb, res = args[0], args[1], args[2], args[3]
methods = args[4:]
mi.set_variant(os.environ.get("MI_VARIANT", "llvm_ad_rgb"))
A = np.array(mi.Bitmap(ra))[..., :3].astype(np.float64)
B = np.array(mi.Bitmap(rb))[..., :3].astype(np.float64)
ref = 0.5 * (A + B)
ref_var = (A - B) ** 2 / 4.0
w = 1.0 / (ref ** 2 + 0.01)
print(f"reference noise (relMSE of the mean of the two halves): {np.mean(ref_var * w):.3e}")


def relmse(img):
    return float(np.mean(((img - ref) ** 2 - ref_var) * w))


text = open(scene_path).read()
d = os.path.dirname(os.path.abspath(scene_path))
mtext = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>",
               '<integrator type="path"><integer name="max_depth" value="-1"/></integrator>',
               text, count=1, flags=re.S)
with tempfile.NamedTemporaryFile("w", suffix=".xml", dir=d, delete=False) as f:
    f.write(mtext)
try:
    scene = mi.load_file(f.name, res=res)
finally:
    os.unlink(f.name)
np.array(mi.render(scene, spp=mspp, seed=1))
t = time.time()
img = np.array(mi.render(scene, spp=mspp, seed=2))[..., :3].astype(np.float64)
mt = time.time() - t
me = relmse(img)
print(f"mitsuba path {mspp} spp: {mt:.2f} s, relMSE {me:.4e}", flush=True)

# caustica's scene with the integrator block left to the method.
ctext = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>",
               '<integrator type="path"/>', text, count=1, flags=re.S)
cf = tempfile.NamedTemporaryFile("w", suffix=".xml", dir=d, delete=False)
cf.write(ctext)
cf.close()
exe = os.environ.get("CAUSTICA", "target/release/caustica")
rows = []
try:
    for m in methods:
        name, _, params = m.partition(":")
        out = f"/tmp/photon-equal-time-{os.getpid()}.exr"
        rep = out + ".json"
        cmd = [exe, "render", cf.name, "-D", f"res={res}", "--integrator", name,
               "--time", f"{mt:.3f}", "-o", out, "--report", rep, "--seed", "2"]
        for kv in filter(None, params.split(",")):
            cmd += ["-P", kv]
        t = time.time()
        r = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.time() - t
        if r.returncode != 0:
            print(m, "failed:", r.stderr[-2000:])
            continue
        e = relmse(np.array(mi.Bitmap(out))[..., :3].astype(np.float64))
        v = json.load(open(rep))
        ph = ", ".join(f"{k} {p['share'] * 100:.0f}%" for k, p in v["phases"].items())
        print(f"{m}: wall {wall:.2f} s ({wall / mt * 100:.0f}% of the budget), {v['spp']} spp, "
              f"relMSE {e:.4e} = {e / me:.3f} x Mitsuba's; phases: {ph}", flush=True)
        for line in v["log"]:
            if ("budget" in line or "precomputed" in line or "irradiance cache:" in line
                    or line.startswith("allocation:")):
                print("   ", line)
        rows.append((m, wall, e))
finally:
    os.unlink(cf.name)

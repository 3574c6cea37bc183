#!/usr/bin/env python3
"""Equal-time error of caustica's `path` against Mitsuba 3's `path` on one
scene file, interleaved in one run (the machine is shared and noisy).

Needs `pip install mitsuba==3.9.1 numpy`, and for the LLVM variant Debian's
libllvm19 with DRJIT_LIBLLVM_PATH (see shared notes). Not used by CI.

usage: bench/mitsuba_equal_time.py SCENE REFERENCE.exr [spp ...] [-D k=v ...]
                                   [-r REPS] [--threads N]

A scene whose own integrator Mitsuba lacks (photonmapper, irrcache) is
loaded with its <integrator> replaced by Mitsuba's `path` (max_depth -1),
as bench/mitsuba_reference.py does; caustica renders it with
`--integrator path`. With `-r REPS` every spp is rendered REPS times by
each renderer, alternating (Mitsuba, caustica, Mitsuba, ...), and the
medians are reported. `--threads N` is passed to caustica; Mitsuba's LLVM
variant uses every core (on the project's 2-core machine, N = 2 is equal).
caustica's seconds are its render's (from `--report`: no process start,
scene load or image write, as Mitsuba's exclude its scene load).
CAUSTICA names the binary (default target/release/caustica); several
separated by ':' are all run in each repetition (before/after a change).
INTEGRATOR=volpath in the environment renders caustica with that integrator
instead of path; Mitsuba renders the scene file's own.
"""
import os, subprocess, sys, time, re, tempfile, json
import numpy as np

os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")
import mitsuba as mi

args = sys.argv[1:]
defines = {}
rest = []
reps = 1
threads = None
i = 0
while i < len(args):
    if args[i] == "-D":
        k, v = args[i + 1].split("=", 1)
        defines[k] = v
        i += 2
    elif args[i] == "-r":
        reps = int(args[i + 1])
        i += 2
    elif args[i] == "--threads":
        threads = int(args[i + 1])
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

def load_as_path(path):
    text = open(path).read()
    # Only integrators Mitsuba lacks are replaced (volpath, path stay).
    m = re.search(r'<integrator type="([^"]*)"', text)
    if not m or m.group(1) not in ("photonmapper", "irrcache", "sppm"):
        return mi.load_file(path, **defines)
    text = re.sub(r"<integrator .*?</integrator>|<integrator [^>]*/>",
                  '<integrator type="path"><integer name="max_depth" value="-1"/></integrator>',
                  text, count=1, flags=re.S)
    d = os.path.dirname(os.path.abspath(path))
    with tempfile.NamedTemporaryFile("w", suffix=".xml", dir=d, delete=False) as f:
        f.write(text)
    try:
        return mi.load_file(f.name, **defines)
    finally:
        os.unlink(f.name)

scene = load_as_path(scene_path)
# CAUSTICA may list several binaries separated by ':' (e.g. before and after
# a change): each is run after Mitsuba in every repetition.
exes = os.environ.get("CAUSTICA", "target/release/caustica").split(":")
rows = []
npix = ref.shape[0] * ref.shape[1]
for spp in spps:
    # Mitsuba: warm up at this spp (LLVM kernels compile per spp value).
    np.array(mi.render(scene, spp=spp, seed=1))
    ms, cs = [], {e: [] for e in exes}
    for rep in range(reps):
        t = time.time()
        img = np.array(mi.render(scene, spp=spp, seed=2 + rep))[..., :3]
        mt = time.time() - t
        ms.append((mt, relmse(img)))
        for exe in exes:
            # caustica: wall time of the render itself, from its summary line.
            out = f"/tmp/caustica-equal-time-{os.getpid()}.exr"
            report = f"/tmp/caustica-equal-time-{os.getpid()}.json"
            cmd = [exe, "render", scene_path, "--integrator", os.environ.get("INTEGRATOR", "path"),
                   "--spp", str(spp),
                   "--seed", str(2 + rep), "-o", out, "--report", report]
            if threads:
                cmd += ["--threads", str(threads)]
            for k, v in defines.items():
                cmd += ["-D", f"{k}={v}"]
            r = subprocess.run(cmd, capture_output=True, text=True, check=True)
            # The render's seconds at full precision from the report (the
            # summary line's "in X s" has two decimals: +-8% on a 0.06 s render).
            ct = float(json.load(open(report))["seconds"])
            rays = re.search(r"\(([0-9]+) rays, ([0-9]+) shadow rays\)", r.stderr)
            nrays = int(rays.group(1)) + int(rays.group(2))
            ce = relmse(np.array(mi.Bitmap(out))[..., :3].astype(np.float64))
            cs[exe].append((ct, ce, nrays))
    mt, me = np.median([m[0] for m in ms]), np.median([m[1] for m in ms])
    mp = np.median([m[0] * m[1] for m in ms])
    line = (f"spp {spp:5d}  mitsuba {mt:7.3f} s relMSE {me:.3e} "
            f"({npix * spp / mt / 1e6:.2f} Mpaths/s)")
    row = [spp, mp]
    for exe in exes:
        c = cs[exe]
        ct, ce = np.median([x[0] for x in c]), np.median([x[1] for x in c])
        nrays = np.median([x[2] for x in c])
        cp = np.median([x[0] * x[1] for x in c])
        row.append(cp)
        line += (f" | {os.path.basename(exe)} {ct:7.3f} s relMSE {ce:.3e} "
                 f"({npix * spp / ct / 1e6:.2f} Mpaths/s, {nrays / ct / 1e6:.2f} Mrays/s) "
                 f"relMSE*s vs mitsuba {cp / mp:.2f}")
    rows.append(row)
    print(line + f"  [{reps} reps, medians]", flush=True)

# Equal time: error x time is constant for an unbiased estimator (error ~ 1/spp,
# time ~ spp), so the ratio of the products is the speed-up at equal error.
m = np.median([r[1] for r in rows])
for k, exe in enumerate(exes):
    c = np.median([r[2 + k] for r in rows])
    print(f"variant {variant}; median relMSE x seconds: mitsuba {m:.3e}, {exe} {c:.3e}; "
          f"caustica/mitsuba {c / m:.2f} (caustica reaches equal error {m / c:.2f}x faster)")

#!/usr/bin/env python3
"""The irradiance cache's frozen error (bias^2) on the plain Cornell box and
where it sits, as BENCHMARKS.md's irradiance-cache sections measure it.

usage: bench/irrcache_frozen.py REF_A.exr REF_B.exr NORMAL.exr [--bin CAUSTICA]
           [--spp N] [--part-offset K] [--res R] [--scene S] [-- RENDER_ARGS...]

One cache is built and saved (`--save-preprocess`, RENDER_ARGS given to that
render, e.g. `-P sample_rays=768` or `--time 16`), then two halves of N spp
(default 512 in all) are rendered from it (`--part K/M`, `--part K+1/M` with
M = 2 + K, so `--part-offset 2` takes other camera samples from the same
seed). With REF_A, REF_B two independent Mitsuba references and the halves
x0, x1: per pixel channel, bias^2 = (mean(x) - ref)^2 - Var(ref) - Var(mean x),
Var(ref) from (A - B)^2 / 4 and Var(mean x) from (x0 - x1)^2 / 4, weighted
by 1 / (ref^2 + 0.01) (relMSE). Regions: "light fixture" the 5x5
neighbourhoods of reference pixels brighter than 1; "edges" the pixels where
NORMAL.exr (a caustica `--aov normal` image of the scene) changes by more
than 0.3 to a 4-neighbour, dilated by one pixel; "rest" the others.
The halves are rendered without --time (RENDER_ARGS other than -P are only
given to the cache's render). Not used by CI.
"""
import os, subprocess, sys, tempfile
import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")
args = sys.argv[1:]
extra = []
if "--" in args:
    i = args.index("--")
    args, extra = args[:i], args[i + 1:]


def opt(name, default):
    if name in args:
        i = args.index(name)
        v = args[i + 1]
        del args[i:i + 2]
        return v
    return default


exe = opt("--bin", "target/release/caustica")
spp = int(opt("--spp", "512"))
k = int(opt("--part-offset", "0"))
res = opt("--res", "128")
scene = opt("--scene", "scenes/cornell-box.xml")
ra, rb, normal = args[:3]
# -P pairs go to every render, the rest (--time ...) to the cache's only.
p_args, fill_args = [], []
i = 0
while i < len(extra):
    (p_args if extra[i] == "-P" else fill_args).extend(extra[i:i + 2])
    i += 2
d = tempfile.mkdtemp(prefix="irrcache-frozen-")
base = [exe, "render", scene, "-D", f"res={res}", "--integrator", "irrcache", "--seed", "2", "-q"] + p_args
pre = os.path.join(d, "cache.pre")
subprocess.run(base + fill_args + ["--spp", "1", "-o", os.path.join(d, "f.exr"),
                                   "--save-preprocess", pre], check=True)
m = k + 2
halves = []
for p in (k, k + 1):
    out = os.path.join(d, f"h{p}.exr")
    subprocess.run(base + ["--spp", str(spp // 2 * m), "--part", f"{p}/{m}", "-o", out,
                           "--load-preprocess", pre], check=True)
    halves.append(out)

L = lambda f: np.array(mi.Bitmap(f))[..., :3].astype(np.float64)
A, B, x0, x1 = L(ra), L(rb), L(halves[0]), L(halves[1])
if A.shape != x0.shape:
    s, h = A.shape[0] // x0.shape[0], x0.shape[0]
    A, B = (z.reshape(h, s, h, s, 3).mean((1, 3)) for z in (A, B))
ref, rv = (A + B) / 2, (A - B) ** 2 / 4
w = 1 / (ref ** 2 + 0.01)
mean = (x0 + x1) / 2
e = (((mean - ref) ** 2 - rv) * w - (x0 - x1) ** 2 / 4 * w).mean(2)
noise = np.mean((x0 - x1) ** 2 / 2 * w)
lum = ref.mean(2)
light = np.zeros_like(lum, bool)
for y, x in zip(*np.where(lum > 1.0)):
    light[max(0, y - 2):y + 3, max(0, x - 2):x + 3] = True
N = L(normal)
if N.shape != x0.shape:
    s, h = N.shape[0] // x0.shape[0], x0.shape[0]
    N = N.reshape(h, s, h, s, 3).mean((1, 3))
dn = np.zeros_like(lum)
for dy, dx in [(0, 1), (1, 0), (0, -1), (-1, 0)]:
    dn = np.maximum(dn, np.abs(np.roll(N, (dy, dx), (0, 1)) - N).sum(2))
edge = dn > 0.3
grown = edge.copy()
for dy, dx in [(0, 1), (1, 0), (0, -1), (-1, 0)]:
    grown |= np.roll(edge, (dy, dx), (0, 1))
edge = grown & ~light
rest = ~light & ~edge
n = e.size
print(f"noise per half {noise:.3e}; frozen {e.mean():.3e} = light fixture {e[light].sum() / n:.2e} "
      f"({light.mean() * 100:.1f}% px) + edges {e[edge].sum() / n:.2e} ({edge.mean() * 100:.1f}% px) "
      f"+ rest {e[rest].sum() / n:.2e}")

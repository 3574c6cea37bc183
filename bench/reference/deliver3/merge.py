"""Merge the second ptracer batch into the halves (weighted by light paths): half 1 = s1 (32768) +
b11 (N), half 2 = s2 + b12; writes NAME-h1/h2-ptracer.exr, NAME-ref-diffuse.exr (mean of the halves,
NaN where any camera ray hits a delta BSDF first) and prints the halves' relMSE on those pixels.
usage: python3 merge.py NAME N"""
import sys
import numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
d = '/work/refs/deliver3/'
r = lambda n: np.array(mi.Bitmap(d + n + '.exr'))[:, :, :3].astype(np.float64)
s, N = sys.argv[1], int(sys.argv[2])
M = r(s + '-deltamask')[:, :, 0] == 0
h = []
for a, b in (("s1", "b11"), ("s2", "b12")):
    x = (r(f"{s}-{a}-ptracer") * 32768 + r(f"{s}-{b}-ptracer") * N) / (32768 + N)
    h.append(x)
m = (h[0] + h[1]) / 2
w = 1 / (m ** 2 + 0.01)
e = float(((h[0] - h[1]) ** 2 * w)[M].mean())
print(f"{s}: halves of {32768 + N} light paths per pixel each; relMSE(h1,h2) on the {int(M.sum())} diffuse-first pixels {e:.3e}, so the reference (their mean) has ~{e/4:.1e}")
for i, x in enumerate(h):
    mi.Bitmap(x.astype(np.float32)).write(f"{d}{s}-h{i+1}-ptracer.exr")
md = m.copy(); md[~M] = np.nan
mi.Bitmap(md.astype(np.float32)).write(d + s + '-ref-diffuse.exr')

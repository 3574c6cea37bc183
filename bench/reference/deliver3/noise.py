"""Reference noise: relMSE (caustica's (x-r)^2/(r^2+0.01)) between the two independent halves, over
all pixels and over the pixels whose camera rays all hit a non-delta surface first; the mean of the
halves has a quarter of it (var(A-B) = 2 var(half) = 4 var(mean)). Writes NAME-ref.exr (mean of the
halves) and NAME-ref-diffuse.exr (NaN where any camera ray hits glass/metal first)."""
import sys
import numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
d = '/work/refs/deliver3/'
r = lambda n: np.array(mi.Bitmap(d + n + '.exr'))[:, :, :3].astype(np.float64)
for s in sys.argv[1:]:
    A, B, M = r(s + '-s1-ref'), r(s + '-s2-ref'), r(s + '-deltamask')
    m = (A + B) / 2
    w = 1 / (m ** 2 + 0.01)
    diff = M[:, :, 0] == 0
    e = lambda a, b, mask: float(((a - b) ** 2 * w)[mask].mean())
    allm = np.ones_like(diff)
    pa, pb, ra, rb = r(s + '-s1-ptracer'), r(s + '-s2-ptracer'), r(s + '-s1-deltafirst'), r(s + '-s2-deltafirst')
    print(f"{s}: relMSE(A,B) all pixels {e(A,B,allm):.3e} (ptracer part {e(pa,pb,allm):.3e}, delta-first part {e(ra,rb,allm):.3e}); "
          f"diffuse-first pixels ({int(diff.sum())}) {e(A,B,diff):.3e}; mean of the halves: a quarter of these; image mean {m.mean():.4f}")
    mi.Bitmap(m.astype(np.float32)).write(d + s + '-ref.exr')
    md = m.copy(); md[~diff] = np.nan
    mi.Bitmap(md.astype(np.float32)).write(d + s + '-ref-diffuse.exr')

"""Reference for deliver3 (issue 12 Deliver 3): Mitsuba 3.9.1, 32x24, max_depth 16.
ref = ptracer (light tracing: every path whose first camera vertex is not delta, caustics seen
directly included) + path restricted to camera rays whose first hit is a delta BSDF (glass/metal).
usage: python3 make_ref.py SCENE.xml OUTSTEM PT_SPP PATH_SPP SEED"""
import sys, time, os
import numpy as np
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
scene_file, stem, pt_spp, path_spp, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
W, H = 32, 24
def load(integ):
    import re
    t = open(scene_file).read()
    t = re.sub(r"<integrator .*?</integrator>", integ, t, count=1, flags=re.S)
    tmp = os.path.join(os.path.dirname(os.path.abspath(scene_file)), f"_d3ref_{os.getpid()}.xml")
    open(tmp, "w").write(t)
    try:
        return mi.load_file(tmp, res=W, height=H, spp=1)
    finally:
        os.remove(tmp)
def render(integ, spp, seed):
    s = load(integ)
    out = np.zeros((H, W, 3)); n = 0; chunk = 1024
    while n < spp:
        k = min(chunk, spp - n)
        img = np.array(mi.render(s, spp=k, seed=seed * 100003 + n))[:, :, :3]
        out += img * k; n += k
    return out / spp
import drjit as dr
class DeltaFirst(mi.SamplingIntegrator):
    """path (max_depth 16) on camera rays whose first hit has a delta BSDF, 0 elsewhere:
    exactly the part of the image ptracer cannot reach."""
    def __init__(self, props):
        super().__init__(props)
        self.inner = mi.load_dict({'type': 'path', 'max_depth': 16})
    def sample(self, scene, sampler, ray, medium=None, active=True):
        si = scene.ray_intersect(ray, active)
        d = mi.Bool(active) & si.is_valid() & mi.has_flag(si.bsdf().flags(), mi.BSDFFlags.Delta)
        L, valid, _ = self.inner.sample(scene, sampler, ray, medium, d)
        return dr.select(d, L, mi.Spectrum(0.0)), valid, []
    def aov_names(self):
        return []
mi.register_integrator("deltafirst", lambda props: DeltaFirst(props))
t0 = time.time()
P = render('<integrator type="ptracer"><integer name="max_depth" value="16"/></integrator>', pt_spp, seed)
t1 = time.time()
R = render('<integrator type="deltafirst"/>', path_spp, seed + 7) if path_spp > 0 else np.zeros_like(P)  # 0: ptracer only
t2 = time.time()
ref = P + R
def save(a, name):
    mi.Bitmap(a.astype(np.float32)).write(f"{stem}-{name}.exr")
save(ref, "ref"); save(P, "ptracer"); save(R, "deltafirst")
print(f"{scene_file} seed {seed}: ptracer {pt_spp} spp {t1-t0:.0f}s, path {path_spp} spp {t2-t1:.0f}s", flush=True)

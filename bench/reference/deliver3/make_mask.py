"""Fraction of each pixel's camera rays (box filter, 4096 spp) whose first hit has a delta BSDF
(glass/metal), Mitsuba 3.9.1, 32x24: NAME-deltamask.exr. usage: python3 make_mask.py SCENE.xml OUTSTEM"""
import sys, os, re
import numpy as np
import mitsuba as mi
import drjit as dr
mi.set_variant('llvm_ad_rgb')
scene_file, stem = sys.argv[1], sys.argv[2]
class DeltaMask(mi.SamplingIntegrator):
    def __init__(self, props):
        super().__init__(props)
    def sample(self, scene, sampler, ray, medium=None, active=True):
        si = scene.ray_intersect(ray, active)
        d = mi.Bool(active) & si.is_valid() & mi.has_flag(si.bsdf().flags(), mi.BSDFFlags.Delta)
        return dr.select(d, mi.Spectrum(1.0), mi.Spectrum(0.0)), mi.Bool(True), []
    def aov_names(self):
        return []
mi.register_integrator("deltamask", lambda props: DeltaMask(props))
t = open(scene_file).read()
t = re.sub(r"<integrator .*?</integrator>", '<integrator type="deltamask"/>', t, count=1, flags=re.S)
tmp = os.path.join(os.path.dirname(os.path.abspath(scene_file)), f"_d3mask_{os.getpid()}.xml")
open(tmp, "w").write(t)
try:
    s = mi.load_file(tmp, res=32, height=24, spp=1)
finally:
    os.remove(tmp)
img = np.array(mi.render(s, spp=4096, seed=5))[:, :, :3]
mi.Bitmap(img.astype(np.float32)).write(f"{stem}-deltamask.exr")
print(scene_file, "pixels with any delta-first ray:", int((img[:, :, 0] > 0).sum()), "of", 32 * 24,
      "; all delta:", int((img[:, :, 0] > 0.999).sum()))

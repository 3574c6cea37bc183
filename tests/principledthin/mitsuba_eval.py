# Values of Mitsuba 3.9.1's `principledthin` eval() and pdf() (scalar_rgb) at
# fixed directions, printed as a Rust table for
# src/scene/bsdf/tests_principledthin.rs::principledthin_matches_mitsuba.
# Run: DRJIT_LIBLLVM_PATH=... python3 tests/principledthin/mitsuba_eval.py > tests/principledthin/mitsuba_eval.txt
import mitsuba as mi
mi.set_variant("scalar_rgb")
import math

BASE = {"type": "rgb", "value": [0.8, 0.5, 0.3]}
CASES = {
    "default": {"type": "principledthin", "base_color": BASE},
    "all": {"type": "principledthin", "base_color": BASE, "roughness": 0.4,
            "anisotropic": 0.5, "spec_trans": 0.6, "spec_tint": 0.3, "sheen": 0.7,
            "sheen_tint": 0.4, "flatness": 0.3, "diff_trans": 0.8, "eta": 1.33},
    "glass": {"type": "principledthin", "base_color": BASE, "roughness": 0.3,
              "spec_trans": 0.9, "eta": 1.5},
    "leaf": {"type": "principledthin", "base_color": BASE, "roughness": 0.6,
             "diff_trans": 1.4, "diffuse_transmittance_sampling_rate": 0.5},
}

def d(theta, phi):
    t = math.radians(theta)
    return [math.sin(t) * math.cos(phi), math.sin(t) * math.sin(phi), math.cos(t)]

PAIRS = [((30, 0.3), (40, 3.5)), ((60, 1.0), (20, 2.0)), ((10, 0.0), (15, 3.1)),
         ((45, 0.5), (135, 3.7)), ((150, 0.2), (160, 3.0)), ((150, 0.2), (30, 3.0)),
         ((20, 0.4), (165, 0.3))]

si = mi.SurfaceInteraction3f()
si.p = [0, 0, 0]
si.n = [0, 0, 1]
si.sh_frame = mi.Frame3f(mi.Vector3f(1, 0, 0), mi.Vector3f(0, 1, 0), mi.Vector3f(0, 0, 1))
si.uv = [0.5, 0.5]
ctx = mi.BSDFContext()
print("// (case, (theta_o, phi_o), (theta_i, phi_i), eval rgb, pdf)")
for name, desc in CASES.items():
    b = mi.load_dict(desc)
    for (a, c) in PAIRS:
        si.wi = mi.Vector3f(d(*a))
        wo = mi.Vector3f(d(*c))
        v = b.eval(ctx, si, wo)
        p = b.pdf(ctx, si, wo)
        print(f'("{name}", ({a[0]:.1f}, {a[1]:.1f}), ({c[0]:.1f}, {c[1]:.1f}), [{v[0]:.7e}, {v[1]:.7e}, {v[2]:.7e}], {float(p):.7e}),')

#!/usr/bin/env python3
"""caustica against Mitsuba 3 on the public corpus (tests/mitsuba_corpus/).

For each scene: a converged Mitsuba image (REF_SPP), then Mitsuba and
caustica at the same low spp (SPP), each compared with the converged image:
relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + 1e-2), and
the relative difference of the image means. The ratio caustica/Mitsuba
relMSE should be within 1.3 and the mean within 1%.

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 bench/mitsuba_corpus_parity.py [--ref-spp 1024] [--spp 16]

Run from the repository root after `cargo build --release`.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
import mitsuba as mi

CORPUS = "tests/mitsuba_corpus/mitsuba-data"
# (scene, -D defines common to both renderers)
SCENES = [
    ("scenes/cbox/cbox-rgb.xml", {"res": "64"}),
    ("scenes/cbox/cbox.xml", {"res": "64"}),
    ("docs/scenes/variants_cbox_rgb.xml", {}),
    ("docs/scenes/integrator_depth_3.xml", {}),
    ("scenes/hello.xml", {}),
    ("docs/scenes/integrator_direct_both.xml", {}),
]


def mitsuba(path, defines, spp, seed):
    scene = mi.load_file(path, **defines)
    img = mi.render(scene, spp=spp, seed=seed)
    return np.array(img)[:, :, :3].astype(np.float64)


def caustica(path, defines, spp, seed, out):
    cmd = ["target/release/caustica", "render", path, "--spp", str(spp),
           "--seed", str(seed), "-q", "-o", out]
    for k, v in defines.items():
        cmd += ["-D", f"{k}={v}"]
    subprocess.run(cmd, check=True)
    return np.array(mi.Bitmap(out))[:, :, :3].astype(np.float64)


def relmse(x, ref):
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + 1e-2)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    a = ap.parse_args()
    mi.set_variant(a.variant)
    print(f"| scene | loads | caustica relMSE | Mitsuba relMSE | ratio | mean diff |")
    print("|---|---|---|---|---|---|")
    tmp = tempfile.mkdtemp()
    for rel, d in SCENES:
        path = os.path.join(CORPUS, rel)
        out = os.path.join(tmp, os.path.basename(rel) + ".exr")
        try:
            c = caustica(path, d, a.spp, 1, out)
        except subprocess.CalledProcessError:
            print(f"| `{rel}` | no | | | | |")
            continue
        ref = mitsuba(path, d, a.ref_spp, 12345)
        m = mitsuba(path, d, a.spp, 1)
        rc, rm = relmse(c, ref), relmse(m, ref)
        md = c.mean() / ref.mean() - 1.0
        print(f"| `{rel}` | yes | {rc:.4g} | {rm:.4g} | {rc / rm:.3f} | {100 * md:+.2f}% |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()

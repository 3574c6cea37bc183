#!/usr/bin/env python3
"""Image means of caustica's volpath/volpathmis on mitsuba-data's 12
participating-media render tests against Mitsuba's references, with the
standard errors that say whether a gap is noise (branch volbias).

For each `tests/scenes/participating_media/test_*.xml` (as in
bench/mitsuba_refs.py: the integrator from the file name, the scene's own
48x48 film, the scene's `moment` wrapper) caustica renders SPP samples
(seed SEED); the reference is `refs/<stem>_ref_rgb.exr` with its per-sample
variance `_ref_rgb_var.exr`, rendered by Mitsuba at REF_SPP (32000,
test_renders.py's reference spp). Printed per scene: the ratio of the image
means (all channels, as mitsuba_refs.py's "mean ratio") and per RGB
channel, and the standard error of the luminance (Y) ratio,
  se = r * sqrt(se_c^2 / m_c^2 + se_ref^2 / m_ref^2),
  se_c = sqrt(sum_px var_Y,c / n_c) / px (caustica's own `moment` variance),
  se_ref = sqrt(sum_px var_Y,ref / REF_SPP) / px,
pixels taken as independent (they are: independent sampler, box filter),
and z = (r_Y - 1) / se.

    python3 bench/volpath_means.py --data /work/.mirror/mitsuba-renderer+mitsuba-data/repo \\
        [--bin target/release/caustica] [--spp 868] [--seed 0] [--only REGEX]

Run from the repository root after `cargo build --release`. Not used by CI.
"""
import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba as mi  # noqa: E402
from mitsuba_refs import extract, read_rgb, to_xyz  # noqa: E402

REF_SPP = 32000


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--bin", default="target/release/caustica")
    ap.add_argument("--spp", type=int, default=868)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only")
    ap.add_argument("--mitsuba", action="store_true",
                    help="also Mitsuba 3 (--variant) at the same spp: its Y ratio, se from the "
                         "reference's per-sample variance")
    ap.add_argument("--variant", default="scalar_rgb")
    a = ap.parse_args()
    mi.set_variant(a.variant if a.mitsuba else "scalar_rgb")
    mi.set_log_level(mi.LogLevel.Warn)
    tmp = tempfile.mkdtemp(prefix="volpath-means-")
    extract(a.data, tmp)
    root = os.path.join(tmp, "tests", "scenes", "participating_media")
    scenes = sorted(f for f in os.listdir(root) if re.match(r"test_.*\.xml$", f))
    if a.only:
        scenes = [s for s in scenes if re.search(a.only, s)]
    out = os.path.join(tmp, "out.exr")
    extra = " Mitsuba Y ratio | se | z |" if a.mitsuba else ""
    print("| scene | integrator | mean ratio | R | G | B | Y ratio | se(Y) | z |" + extra)
    print("|---|---|---|---|---|---|---|---|---|" + "---|" * (3 if a.mitsuba else 0))
    for s in scenes:
        stem = s[:-4]
        base, integ = stem.rsplit("_", 1)
        ref = read_rgb(os.path.join(root, "refs", base + "_ref_rgb.exr"))
        var_ref = read_rgb(os.path.join(root, "refs", base + "_ref_rgb_var.exr"))
        cmd = [a.bin, "render", os.path.join(root, s), "-o", out, "--spp", str(a.spp),
               "--seed", str(a.seed), "-q", "--threads", "2", "-D", f"spp={a.spp}",
               "-D", f"integrator={integ}"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"| `{stem}` | {integ} | refused: {r.stderr.strip().splitlines()[-1]} |")
            continue
        full = np.array(mi.Bitmap(out), dtype=np.float64)
        img = full[:, :, :3]
        mom = full[:, :, 3:9]  # moment: XYZ mean, XYZ second moment
        px = img.shape[0] * img.shape[1]
        var_c = np.maximum(mom[:, :, 4] - mom[:, :, 1] ** 2, 0.0)
        y_c = mom[:, :, 1].mean()
        y_ref_img = to_xyz(ref)[:, :, 1]
        var_y_ref = np.maximum(to_xyz(var_ref)[:, :, 1], 0.0)
        y_ref = y_ref_img.mean()
        se_c = math.sqrt(var_c.sum() / a.spp) / px
        se_ref = math.sqrt(var_y_ref.sum() / REF_SPP) / px
        ry = y_c / y_ref
        se = ry * math.sqrt((se_c / y_c) ** 2 + (se_ref / y_ref) ** 2)
        ch = img.mean(axis=(0, 1)) / ref.mean(axis=(0, 1))
        row = (f"| `{stem}` | {integ} | {img.mean() / ref.mean():.4f} | {ch[0]:.4f} | "
               f"{ch[1]:.4f} | {ch[2]:.4f} | {ry:.4f} | {se:.4f} | {(ry - 1) / se:+.1f} |")
        if a.mitsuba:
            sc = mi.load_file(os.path.join(root, s), spp=a.spp, integrator=integ)
            sc.integrator().render(sc, seed=a.seed, spp=a.spp, develop=True)
            bmp = sc.sensors()[0].film().bitmap(raw=False)
            m = np.array(bmp.split()[0][1], dtype=np.float64)[:, :, :3]
            ym = to_xyz(m)[:, :, 1].mean()
            se_m = math.sqrt(var_y_ref.sum() / a.spp) / px
            rm = ym / y_ref
            sem = rm * math.sqrt((se_m / ym) ** 2 + (se_ref / y_ref) ** 2)
            row += f" {rm:.4f} | {sem:.4f} | {(rm - 1) / sem:+.1f} |"
        print(row, flush=True)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

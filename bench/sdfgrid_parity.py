#!/usr/bin/env python3
"""caustica's `sdfgrid` against Mitsuba 3.9.1 (scalar_rgb): image mean ratio
with its standard error, and a per-pixel test, on scenes with an SDF grid.

Each renderer renders each scene SEEDS times at SPP samples (seeds 0..SEEDS-1;
caustica with both --accel embree and --accel bvh). From the SEEDS images of
one renderer: the mean image, the per-pixel standard error of that mean
(the spread of the seeds / sqrt(SEEDS)), and the image mean of each seed.

  - ratio: caustica's image mean over Mitsuba's (all pixels, RGB summed), its
    standard error from the seeds' image means (delta method, both
    renderers' seeds independent);
  - per pixel: z = |c - m| / sqrt(se_c^2 + se_m^2) per pixel and channel
    (channels kept separate), the share of |z| > 3 (where the two agree
    in expectation, z is about Student-t with 2 (SEEDS - 1) degrees of
    freedom, the se being estimated from the seeds: 2.4% for 4 seeds,
    0.27% for many), and
    relMSE = mean (c - m)^2 / (m^2 + 1e-2) beside Mitsuba's own relMSE of
    one half of its seeds against the other (the noise floor).

    python3 bench/sdfgrid_parity.py SCENE.xml [SCENE.xml ...] \\
        [--spp 64] [--seeds 4] [--binary target/release/caustica] \\
        [--region NAME:x0,y0,x1,y1] [--out DIR]

Run from the repository root after `cargo build --release`. Not used by CI.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")


def caustica(binary, path, spp, seed, accel, out):
    cmd = [binary, "render", path, "-o", out, "--spp", str(spp), "--seed", str(seed),
           "-q", "--accel", accel]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"caustica failed on {path}: {r.stderr.strip()}")
    return np.array(mi.Bitmap(out), dtype=np.float64)[:, :, :3]


def mitsuba(path, spp, seed):
    sc = mi.load_file(path)
    img = mi.render(sc, spp=spp, seed=seed)
    return np.array(img, dtype=np.float64)[:, :, :3]


def summary(name, imgs_c, imgs_m):
    c, m = np.mean(imgs_c, axis=0), np.mean(imgs_m, axis=0)
    k = len(imgs_c)
    se_c = np.std(imgs_c, axis=0, ddof=1) / np.sqrt(k)
    se_m = np.std(imgs_m, axis=0, ddof=1) / np.sqrt(len(imgs_m))
    mc = np.array([x.mean() for x in imgs_c])
    mm = np.array([x.mean() for x in imgs_m])
    ratio = mc.mean() / mm.mean()
    se_ratio = ratio * np.sqrt((mc.std(ddof=1) / np.sqrt(k) / mc.mean()) ** 2
                               + (mm.std(ddof=1) / np.sqrt(len(mm)) / mm.mean()) ** 2)
    z = np.abs(c - m) / np.sqrt(se_c ** 2 + se_m ** 2 + 1e-12)
    share = float(np.mean(z > 3.0))
    rel = float(np.mean((c - m) ** 2 / (m ** 2 + 1e-2)))
    h = len(imgs_m) // 2
    floor = float(np.mean((np.mean(imgs_m[:h], axis=0) - np.mean(imgs_m[h:], axis=0)) ** 2
                          / (m ** 2 + 1e-2)))
    print(f"{name}: mean ratio {ratio:.4f} +- {se_ratio:.4f} (se); |z|>3 in {100 * share:.2f}% "
          f"of pixel-channels; relMSE {rel:.3e} (Mitsuba half against half: {floor:.3e})")
    return c, m, z


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--binary", default="target/release/caustica")
    ap.add_argument("--out", default=None, help="directory for the mean images")
    ap.add_argument("--region", action="append", default=[],
                    help="NAME:x0,y0,x1,y1: the statistics also over this pixel window")
    a = ap.parse_args()
    binary = os.path.abspath(a.binary)
    with tempfile.TemporaryDirectory() as tmp:
        for path in a.scenes:
            stem = os.path.splitext(os.path.basename(path))[0]
            imgs_m = [mitsuba(path, a.spp, s) for s in range(a.seeds)]
            for accel in ("embree", "bvh"):
                out = os.path.join(tmp, "c.exr")
                imgs_c = [caustica(binary, path, a.spp, s, accel, out) for s in range(a.seeds)]
                c, m, z = summary(f"{stem} [{accel}]", imgs_c, imgs_m)
                for r in a.region:
                    name, box = r.split(":")
                    x0, y0, x1, y1 = map(int, box.split(","))
                    summary(f"{stem} [{accel}] {name} ({x0},{y0})-({x1},{y1})",
                            [x[y0:y1, x0:x1] for x in imgs_c], [x[y0:y1, x0:x1] for x in imgs_m])
                if a.out:
                    os.makedirs(a.out, exist_ok=True)
                    mi.Bitmap(c.astype(np.float32)).write(os.path.join(a.out, f"{stem}_{accel}.exr"))
                    mi.Bitmap(m.astype(np.float32)).write(os.path.join(a.out, f"{stem}_mitsuba.exr"))
                    mi.Bitmap(np.minimum(z / 3.0, 1.0).astype(np.float32)).write(
                        os.path.join(a.out, f"{stem}_{accel}_z.exr"))


if __name__ == "__main__":
    main()

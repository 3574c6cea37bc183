#!/usr/bin/env python3
"""caustica against Mitsuba 3's own render-test references, per pixel.

Mitsuba 3's render tests (`src/render/tests/test_renders.py` of mitsuba3)
render every `tests/scenes/*/test_*.xml` of mitsuba-data and compare the
image with `refs/<stem>_ref_rgb.exr`, where <stem> is the file name without
its last `_<integrator>` part, using the reference's per-sample variance
`refs/<stem>_ref_rgb_var.exr`. This script applies the same test to
caustica:

  - the integrator is the file name's suffix (`-D integrator=...`, as
    Mitsuba's `load_file(..., integrator=...)`), at the scene's own film;
  - spp = 2e6 // pixels (Mitsuba's sample budget) is the test's
    sample_count; caustica renders FACTOR * spp samples, as SEEDS renders
    with seeds 0..SEEDS-1 averaged (FACTOR 1, SEEDS 1: exactly Mitsuba's
    test). FACTOR > 1 gives caustica FACTOR times Mitsuba's samples and keeps
    the test's threshold at Mitsuba's budget: a pass then says caustica's
    image at FACTOR x the samples is within the error Mitsuba's test allows
    Mitsuba itself (an estimator with FACTOR x Mitsuba's per-sample variance
    passes as often as Mitsuba does);
  - image, reference and variance converted from RGB to XYZ (Mitsuba's
    `Bitmap.convert`), variance clamped to >= 1e-4;
  - z = |img - ref| * sqrt(sample_count / var), p = 2 (1 - Phi(z)) per pixel
    and channel; the Sidak-corrected level alpha = 1 - (1 - 0.01)^(1/pixels);
  - pass when at least 99.75% of the pixel-channels have p > alpha.

Besides: "own-var", the same z-test and level with caustica's own
per-sample variance (its `moment` AOV, where the integrator has one; not
for `ptracer`) and caustica's real sample count, plus the reference's noise
taken at 32000 spp (test_renders.py's default reference spp): a bias test at
caustica's own noise, z = |img - ref| / sqrt(var_c / n_c + var_ref / 32000),
each per-sample variance clamped to at least 1e-4 as Mitsuba's test does.
The image mean over the reference's (RGB), relMSE = mean of
(x - ref)^2 / (ref^2 + 1e-2), the failing share, the bounding box and centre
of the failing pixels, and per scene OUT/<scene>_{img,ref,fail}.exr (fail:
0.02 * image, failing pixels 1) to look at. --mitsuba also renders each file
with Mitsuba (scalar_rgb, the test's spp, seed 0) through the same test: a check
of this script and of which variant a reference matches.

    python3 bench/mitsuba_refs.py \\
        --data /work/.mirror/mitsuba-renderer+mitsuba-data/repo \\
        [--seeds 1] [--factor 1] [--only REGEX] [--mitsuba] [--out /tmp/mitsuba_refs]

--data takes a work tree or a bare git directory (only `tests/`, `common/` and `docs/scenes/sdfgrid/`
are extracted; a blob missing from a partial clone is skipped and named).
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
import mitsuba as mi

import mitsuba_coverage

BIN = "target/release/caustica"
SIGNIFICANCE = 0.01
BUDGET = int(2e6)


def extract(src, dst, prefixes=("tests/", "common/", "docs/scenes/sdfgrid/")):
    """`prefixes` of `src` (work tree or bare git dir) copied to `dst`; the
    paths of blobs that could not be read (`mitsuba_coverage.extract`).
    `docs/scenes/sdfgrid/` holds the grid `various_shapes` reads."""
    return mitsuba_coverage.extract(src, dst, prefixes)


def to_xyz(rgb):
    """RGB (h, w, 3) to XYZ as Mitsuba's test does it (Bitmap.convert)."""
    b = mi.Bitmap(np.ascontiguousarray(rgb, dtype=np.float32), mi.Bitmap.PixelFormat.RGB)
    return np.array(b.convert(mi.Bitmap.PixelFormat.XYZ, mi.Struct.Type.Float32, False))


def read_rgb(path):
    """The first three channels (R, G, B) of an EXR."""
    a = np.array(mi.Bitmap(path), dtype=np.float64)
    if a.ndim == 2:
        a = a[..., None]
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    return a[:, :, :3]


def z_test(img, spp, ref, var, floor=1e-4):
    """Mitsuba's per-pixel-channel p-values (test_renders.py z_test; the
    variance clamped to at least `floor`)."""
    var = np.maximum(var, floor)
    z = np.abs(img - ref) * np.sqrt(spp / var)
    return np.array([math.erfc(v / math.sqrt(2.0)) for v in z.ravel()]).reshape(z.shape)


def verdict(img_rgb, spp, ref_rgb, var_rgb, own=None):
    """(passes, failing pixel-channel share, failing mask (h, w), min p, alpha).
    Mitsuba's test; with `own` = (XYZ per-sample variance, sample count) the
    own-variance test instead (see the module documentation)."""
    pixels = ref_rgb.shape[0] * ref_rgb.shape[1]
    if own is None:
        p = z_test(to_xyz(img_rgb), spp, to_xyz(ref_rgb), to_xyz(var_rgb))
    else:
        var_c, n_c = own
        var = np.maximum(var_c, 1e-4) / n_c + np.maximum(to_xyz(var_rgb), 1e-4) / 32000
        p = z_test(to_xyz(img_rgb), 1.0, to_xyz(ref_rgb), var, floor=0.0)
    alpha = 1.0 - (1.0 - SIGNIFICANCE) ** (1.0 / pixels)
    ok = p > alpha
    passes = np.count_nonzero(ok) / 3 >= 0.9975 * pixels
    return passes, 1.0 - np.count_nonzero(ok) / ok.size, ~ok.all(axis=2), float(p.min()), alpha


def where(mask):
    """Bounding box and centre of the failing pixels, as text."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return "-"
    return (f"x {xs.min()}-{xs.max()} y {ys.min()}-{ys.max()} "
            f"(centre {xs.mean():.0f},{ys.mean():.0f})")


def relmse(x, ref):
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + 1e-2)))


def first_error(text):
    for line in text.splitlines():
        if "error" in line.lower() or "panicked" in line:
            return line.strip()
    return text.strip().splitlines()[-1] if text.strip() else "?"


def render_caustica(path, integ, spp, seeds, out, timeout, binary):
    """Mean image over `seeds` renders, or the refusal message."""
    acc, mom = None, None
    for s in range(seeds):
        cmd = [binary, "render", path, "-o", out, "--spp", str(spp), "--seed", str(s), "-q",
               "--threads", "2", "-D", f"spp={spp}", "-D", f"integrator={integ}"]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return None, None, f"timeout after {timeout:g} s"
        if r.returncode != 0:
            return None, None, first_error(r.stderr)
        full = np.array(mi.Bitmap(out), dtype=np.float64)
        img = read_rgb(out)
        acc = img if acc is None else acc + img
        if full.ndim == 3 and full.shape[2] >= 9:  # moment: XYZ mean and second moment
            m = full[:, :, 3:9]
            mom = m if mom is None else mom + m
    var = None
    if mom is not None:
        mom /= seeds
        var = mom[:, :, 3:6] - mom[:, :, 0:3] ** 2
    return acc / seeds, var, None


def render_mitsuba(path, integ, spp, seeds):
    acc = None
    for s in range(seeds):
        sc = mi.load_file(path, spp=spp, integrator=integ)
        sc.integrator().render(sc, seed=s, spp=spp, develop=True)
        bmp = sc.sensors()[0].film().bitmap(raw=False)
        img = np.array(bmp.split()[0][1], dtype=np.float64)[:, :, :3]  # the RGB root
        acc = img if acc is None else acc + img
    return acc / seeds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True, help="mitsuba-data work tree or bare git dir")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--factor", type=int, default=1,
                    help="caustica renders factor * (2e6 // pixels) samples in all, over the seeds")
    ap.add_argument("--only", help="only the scene files whose path matches this regex")
    ap.add_argument("--mitsuba", action="store_true", help="also test Mitsuba scalar_rgb renders")
    ap.add_argument("--out", default="/tmp/mitsuba_refs")
    ap.add_argument("--timeout", type=float, default=1200)
    ap.add_argument("--bin", default=BIN)
    ap.add_argument("--markdown", help="write the table to this file")
    a = ap.parse_args()
    mi.set_variant("scalar_rgb")
    mi.set_log_level(mi.LogLevel.Warn)
    os.makedirs(a.out, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix="mitsuba-refs-")
    missing = extract(a.data, tmp)
    root = os.path.join(tmp, "tests", "scenes")
    scenes = sorted(os.path.relpath(os.path.join(d, f), root)
                    for d, _, fs in os.walk(root) for f in fs
                    if re.match(r"test_.*\.xml$", f) and os.path.basename(d) not in
                    ("include", "fragments"))
    if a.only:
        scenes = [s for s in scenes if re.search(a.only, s)]
    head = ("| scene | integrator | px | test spp | caustica spp | caustica | failing | own-var failing "
            "| mean ratio | relMSE | failing pixels |" + (" Mitsuba | Mitsuba failing |" if a.mitsuba else ""))
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    print(head, flush=True)
    out = os.path.join(tmp, "out.exr")
    for s in scenes:
        path = os.path.join(root, s)
        stem = os.path.splitext(os.path.basename(s))[0]
        base, integ = stem.rsplit("_", 1)
        refs = os.path.join(os.path.dirname(path), "refs")
        ref_f = os.path.join(refs, base + "_ref_rgb.exr")
        var_f = os.path.join(refs, base + "_ref_rgb_var.exr")
        if not (os.path.exists(ref_f) and os.path.exists(var_f)):
            row = f"| `{s}` | {integ} | - | - | - | no reference | | | | | |"
            print(row, flush=True)
            lines.append(row)
            continue
        ref, var = read_rgb(ref_f), read_rgb(var_f)
        h, w = ref.shape[:2]
        spp = BUDGET // (w * h)
        per_seed = max(1, a.factor * spp // a.seeds)
        print(f"... {s} {w}x{h} {a.seeds} x {per_seed} spp", file=sys.stderr, flush=True)
        img, var_c, err = render_caustica(path, integ, per_seed, a.seeds, out, a.timeout, a.bin)
        if img is None:
            cells = f"refused: {err.replace(tmp + '/', '').replace('|', '/')} | | | | | |"
        elif img.shape != ref.shape:
            cells = f"film {img.shape[1]}x{img.shape[0]} != ref {w}x{h} | | | | | |"
        else:
            ok, share, mask, pmin, alpha = verdict(img, spp, ref, var)
            own = "-"
            if var_c is not None:
                own_ok, own_share, _, _, _ = verdict(img, spp, ref, var, (var_c, per_seed * a.seeds))
                own = f"{100 * own_share:.2f}% ({'pass' if own_ok else 'FAIL'})"
            name = s.replace("/", "_").replace(".xml", "")
            mi.Bitmap(img.astype(np.float32)).write(os.path.join(a.out, name + "_img.exr"))
            mi.Bitmap(ref.astype(np.float32)).write(os.path.join(a.out, name + "_ref.exr"))
            fail = 0.02 * img
            fail[mask] = 1.0
            mi.Bitmap(fail.astype(np.float32)).write(os.path.join(a.out, name + "_fail.exr"))
            ratio = img.mean() / ref.mean() if ref.mean() > 0 else float("nan")
            cells = (f"{'pass' if ok else 'FAIL'} | {100 * share:.2f}% | {own} | {ratio:.4f} | "
                     f"{relmse(img, ref):.3g} | {where(mask)} |")
        row = f"| `{s}` | {integ} | {w}x{h} | {spp} | {a.seeds}x{per_seed} | {cells}"
        if a.mitsuba:
            try:
                m = render_mitsuba(path, integ, spp, 1)
                mok, mshare, _, _, _ = verdict(m, spp, ref, var)
                row += f" {'pass' if mok else 'FAIL'} | {100 * mshare:.2f}% |"
            except Exception as e:  # noqa: BLE001
                row += f" error {str(e).splitlines()[0][:60]} | |"
        print(row, flush=True)
        lines.append(row)
    if missing:
        lines += ["", "Not in the snapshot (partial clone): " + ", ".join(missing)]
    text = "\n".join(lines) + "\n"
    if a.markdown:
        open(a.markdown, "w").write(text)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

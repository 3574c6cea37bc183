#!/usr/bin/env python3
"""caustica against Mitsuba 3 on ten public Mitsuba 3 scenes (issue 9).

The ten scenes were written outside this project: five from Mitsuba 3's own
data repository (mitsuba-data), two from the Mitsuba 3 tutorials and three of
Benedikt Bitterli's rendering resources as converted to Mitsuba 3. The table
SCENES below names each one and where it comes from. Scenes whose license
lets us redistribute them are committed under tests/mitsuba_corpus/ (see its
SOURCES.md) and read from there; the tutorial scenes (no license file) are
taken from a checkout of mitsuba-renderer/mitsuba-tutorials at the commit
named below (--tutorials DIR, a work tree or a bare git directory).

For each scene:
 1. load: `caustica info` on the file as published (only -D overrides of the
    file's own <default>s), and whether Mitsuba loads it;
 2. the file is rendered at WIDTH pixels across (by -D res/resx/resy when
    the file has such a default; otherwise a scratch copy of its folder gets
    the film's literal width/height rewritten, nothing else), by
    - Mitsuba at REF_SPP (the converged reference; cached in --cache),
    - Mitsuba and caustica at SPP, with SEEDS different seeds each;
 3. relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + 1e-2)
    against the reference, averaged over the seeds, for both renderers, and
    their ratio (issue 9 asks for caustica/Mitsuba <= 1.3); the mean of each
    image over the reference's mean, minus 1 (issue 9 asks for |.| <= 1%),
    averaged over the seeds, and once more from one caustica render at
    MEAN_SPP (the mean without the noise of SPP samples).

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \\
        python3 bench/mitsuba_corpus_parity.py \\
        --tutorials /path/to/mitsuba-tutorials [--ref-spp 4096] [--spp 16]

Run from the repository root after `cargo build --release`. Not used by CI.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import mitsuba as mi

CORPUS = "tests/mitsuba_corpus"
TUTORIALS_COMMIT = "a8dbee7e81b1039a983770ce1042f2d78688d0ae"
TUTORIAL_FILES = [
    "scenes/cbox.xml", "scenes/simple.xml", "scenes/meshes/teapot.ply",
] + [f"scenes/meshes/cbox_{n}.obj" for n in
     ("back", "ceiling", "floor", "greenwall", "redwall", "luminaire",
      "largebox", "smallbox")]

# name, source, root ("corpus" or "tutorials"), file under the root,
# -D defines for both renderers (besides the resolution), resolution keys.
SCENES = [
    ("cbox-rgb", "mitsuba-data `scenes/cbox/cbox-rgb.xml`", "corpus",
     "mitsuba-data/scenes/cbox/cbox-rgb.xml", {}, ["res"]),
    ("roughplastic-ggx", "mitsuba-data `docs/scenes/bsdf_roughplastic_ggx.xml`",
     "corpus", "mitsuba-data/docs/scenes/bsdf_roughplastic_ggx.xml", {}, None),
    ("checkerboard", "mitsuba-data `docs/scenes/texture_checkerboard.xml`",
     "corpus", "mitsuba-data/docs/scenes/texture_checkerboard.xml", {}, None),
    ("dielectric-glass", "mitsuba-data `docs/scenes/bsdf_dielectric_glass.xml`",
     "corpus", "mitsuba-data/docs/scenes/bsdf_dielectric_glass.xml", {}, None),
    ("homo-medium",
     "mitsuba-data `tests/scenes/participating_media/test_homo_area_light_volpath.xml`",
     "corpus",
     "mitsuba-data/tests/scenes/participating_media/test_homo_area_light_volpath.xml",
     {}, ["res"]),
    ("tutorial-cbox", "mitsuba-tutorials `scenes/cbox.xml`", "tutorials",
     "scenes/cbox.xml", {}, ["res"]),
    ("tutorial-simple", "mitsuba-tutorials `scenes/simple.xml`", "tutorials",
     "scenes/simple.xml", {}, ["res"]),
    ("bitterli-cornell-box", "Bitterli `cornell-box/scene_v3.xml`", "corpus",
     "bitterli/cornell-box/scene_v3.xml", {}, ["resx", "resy"]),
    ("bitterli-veach-mis", "Bitterli `veach-mis/scene.xml`", "corpus",
     "bitterli/veach-mis/scene.xml", {"integrator": "path"}, ["resx", "resy"]),
    ("bitterli-veach-bidir", "Bitterli `veach-bidir/scene.xml`", "corpus",
     "bitterli/veach-bidir/scene.xml", {"integrator": "path"}, ["resx", "resy"]),
]

FILM_INT = re.compile(
    r'(<integer\s+name="(width|height)"\s+value=")(\d+)(")')


def film_size(text):
    m = dict((k, int(v)) for _, k, v, _ in FILM_INT.findall(text))
    return m.get("width"), m.get("height")


def patch_tree(src_root, dst_root, width):
    """Copy src_root to dst_root and rewrite literal film sizes so the film
    is `width` pixels across (aspect kept)."""
    shutil.copytree(src_root, dst_root)
    for d, _, files in os.walk(dst_root):
        for f in files:
            if not f.endswith(".xml"):
                continue
            p = os.path.join(d, f)
            t = open(p, encoding="utf-8").read()
            w, h = film_size(t)
            if w is None or h is None:
                continue
            nh = max(1, round(h * width / w))
            t2 = FILM_INT.sub(
                lambda m: m.group(1) + str(width if m.group(2) == "width"
                                           else nh) + m.group(4), t)
            open(p, "w", encoding="utf-8").write(t2)


def tutorials_root(arg, tmp):
    """A work tree of the tutorials at TUTORIALS_COMMIT (arg: a work tree,
    or a bare git dir from which the files are extracted)."""
    if arg is None:
        return None
    if os.path.isfile(os.path.join(arg, "scenes", "cbox.xml")):
        return arg
    out = os.path.join(tmp, "mitsuba-tutorials")
    for f in TUTORIAL_FILES:
        data = subprocess.run(["git", "--git-dir", arg, "show",
                               f"{TUTORIALS_COMMIT}:{f}"], check=True,
                              capture_output=True).stdout
        os.makedirs(os.path.dirname(os.path.join(out, f)), exist_ok=True)
        open(os.path.join(out, f), "wb").write(data)
    return out


def rgb(arr):
    a = np.array(arr).astype(np.float64)
    return a[:, :, :3]


FILE_FORMAT = re.compile(r'\s*<string\s+name="file_format"\s+value="png"\s*/>')


def mitsuba_path(path, defines, tmp):
    """`path` if Mitsuba loads it, else a scratch copy of its folder with
    what Mitsuba 3.9.1 refuses and caustica reads taken out (only hdrfilm's
    file_format "png", which names the output file type and changes no
    pixel), and a note saying so."""
    try:
        mi.load_file(path, **defines)
        return path, None
    except RuntimeError as e:
        if "file_format" not in str(e):
            raise
    d = os.path.dirname(path)
    scratch = os.path.join(tmp, "mitsuba-" + os.path.basename(d))
    if not os.path.exists(scratch):
        shutil.copytree(d, scratch)
    p = os.path.join(scratch, os.path.basename(path))
    t = open(p, encoding="utf-8").read()
    open(p, "w", encoding="utf-8").write(FILE_FORMAT.sub("", t))
    return p, 'Mitsuba 3.9.1 refuses hdrfilm file_format "png": removed for Mitsuba only'


def mitsuba(path, defines, spp, seed):
    scene = mi.load_file(path, **defines)
    t = time.time()
    img = rgb(mi.render(scene, spp=spp, seed=seed))
    return img, time.time() - t


def caustica(path, defines, spp, seed, out):
    cmd = ["target/release/caustica", "render", path, "--spp", str(spp),
           "--seed", str(seed), "-q", "-o", out]
    for k, v in defines.items():
        cmd += ["-D", f"{k}={v}"]
    t = time.time()
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    dt = time.time() - t
    return rgb(mi.Bitmap(out)), dt


def relmse(x, ref):
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + 1e-2)))


def first_error(text):
    for line in text.splitlines():
        if "error" in line.lower():
            return line.strip()
    return text.strip().splitlines()[-1] if text.strip() else "?"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--mean-spp", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--tutorials", help="mitsuba-tutorials work tree or bare git dir")
    ap.add_argument("--cache", default="target/mitsuba_parity_cache")
    ap.add_argument("--only", nargs="*", help="scene names to run")
    ap.add_argument("--json", help="write the figures to this file")
    a = ap.parse_args()
    mi.set_variant(a.variant)
    os.makedirs(a.cache, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix="parity-")
    roots = {"corpus": CORPUS, "tutorials": tutorials_root(a.tutorials, tmp)}
    rows = []
    print(f"{a.width} px wide, {a.spp} spp x {a.seeds} seeds, reference "
          f"{a.ref_spp} spp, variant {a.variant}", flush=True)
    print("| scene | source | caustica loads | caustica relMSE | Mitsuba relMSE "
          "| relMSE ratio | mean (caustica, SPP) | mean (Mitsuba, SPP) "
          "| mean (caustica, MEAN_SPP) | pass |")
    print("|---|---|---|---|---|---|---|---|---|---|", flush=True)
    for name, source, root, rel, defs, res_keys in SCENES:
        if a.only and name not in a.only:
            continue
        row = {"scene": name, "source": source}
        rows.append(row)
        if roots[root] is None:
            row["loads"] = "not run (no --tutorials)"
            print(f"| {name} | {source} | not run | | | | | | | |", flush=True)
            continue
        path = os.path.join(roots[root], rel)
        # 1. Loading, unmodified.
        cmd = ["target/release/caustica", "info", path]
        for k, v in defs.items():
            cmd += ["-D", f"{k}={v}"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            row["loads"] = "no: " + first_error(r.stderr)
            print(f"| {name} | {source} | {row['loads']} | | | | | | | |", flush=True)
            continue
        row["loads"] = "yes"
        # 2. The file at the parity resolution.
        d = dict(defs)
        if res_keys:
            for k in res_keys:
                d[k] = str(a.width)
            ppath = path
        else:
            top = rel.split("/")[0]
            scratch = os.path.join(tmp, name)
            patch_tree(os.path.join(roots[root], top), scratch, a.width)
            ppath = os.path.join(scratch, os.path.relpath(rel, top))
        mpath, row["note"] = mitsuba_path(ppath, d, tmp)
        key = f"{name}-{a.width}-{a.ref_spp}-{a.variant}.npy"
        cpath = os.path.join(a.cache, key)
        if os.path.exists(cpath):
            ref = np.load(cpath)
            row["ref_s"] = None
        else:
            ref, row["ref_s"] = mitsuba(mpath, d, a.ref_spp, 12345)
            np.save(cpath, ref)
        rc, rm, mc, mm, tc, tm = [], [], [], [], [], []
        try:
            for s in range(1, a.seeds + 1):
                out = os.path.join(tmp, f"{name}-{s}.exr")
                c, t1 = caustica(ppath, d, a.spp, s, out)
                m, t2 = mitsuba(mpath, d, a.spp, s)
                if c.shape != ref.shape:
                    raise RuntimeError(f"caustica image {c.shape} vs Mitsuba {ref.shape}")
                rc.append(relmse(c, ref))
                rm.append(relmse(m, ref))
                mc.append(c.mean() / ref.mean() - 1.0)
                mm.append(m.mean() / ref.mean() - 1.0)
                tc.append(t1)
                tm.append(t2)
            out = os.path.join(tmp, f"{name}-mean.exr")
            cbig, _ = caustica(ppath, d, a.mean_spp, 99, out)
        except subprocess.CalledProcessError as e:
            row["loads"] = "renders no: " + first_error(e.stderr)
            print(f"| {name} | {source} | {row['loads']} | | | | | | | |", flush=True)
            continue
        row.update(caustica_relmse=float(np.mean(rc)), mitsuba_relmse=float(np.mean(rm)),
                   caustica_mean=float(np.mean(mc)), mitsuba_mean=float(np.mean(mm)),
                   caustica_mean_big=float(cbig.mean() / ref.mean() - 1.0),
                   caustica_s=float(np.median(tc)), mitsuba_s=float(np.median(tm)))
        ratio = row["caustica_relmse"] / row["mitsuba_relmse"]
        row["ratio"] = ratio
        ok = ratio <= 1.3 and abs(row["caustica_mean_big"]) <= 0.01
        row["pass"] = ok
        print(f"| {name} | {source} | yes | {row['caustica_relmse']:.4g} | "
              f"{row['mitsuba_relmse']:.4g} | {ratio:.3f} | "
              f"{100 * row['caustica_mean']:+.2f}% | {100 * row['mitsuba_mean']:+.2f}% | "
              f"{100 * row['caustica_mean_big']:+.2f}% | {'pass' if ok else 'FAIL'} |",
              flush=True)
    for row in rows:
        if row.get("note"):
            print(f"- {row['scene']}: {row['note']}")
        if row.get("ref_s") is not None:
            print(f"- {row['scene']}: reference {row['ref_s']:.1f} s; {a.spp} spp: caustica "
                  f"{row.get('caustica_s', 0):.2f} s, Mitsuba {row.get('mitsuba_s', 0):.2f} s (median)")
    if a.json:
        json.dump({"args": vars(a), "rows": rows}, open(a.json, "w"), indent=1)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

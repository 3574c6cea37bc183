#!/usr/bin/env python3
"""The emitter choice of next-event estimation (`-P emitter_choice=...`):
per-sample variance and efficiency of power, uniform and mixtures.

For each case and choice: two renders at SPP with seeds 0 and 1 (CPU time
of both taken from the children's rusage). With A and B the two images and
R a converged reference (Mitsuba's test reference where the case has one,
else the mean of every render of the case, all choices being unbiased),

    relVar = mean over pixel-channels of (A - B)^2 / 2 / (R^2 + 1e-2)

is the relMSE of one SPP-spp image without the reference's own noise, and
eff = relVar x CPU seconds per render (lower is better; equal-time error).
Where a Mitsuba reference exists, relMSE of (A + B) / 2 against it is given
too (a check: about relVar / 2 plus the reference's noise, no bias).

    python3 bench/light_choice.py --bin target/release/caustica \\
        --data /tmp/lp/md [--only REGEX] [--choices power,uniform,0.25,mixture]

--data: a mitsuba-data work tree (bench/mitsuba_refs.py's `extract`).
"""
import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile

import numpy as np
import mitsuba as mi

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def cases(data):
    """(label, scene, integrator, spp, reference or None, extra args)."""
    ts = os.path.join(data, "tests", "scenes")
    ref = lambda d, stem: os.path.join(ts, d, "refs", "test_" + stem + "_ref_rgb.exr")
    out = []
    for d, stem, integ in [
        ("spot_light", "spot", "direct"),
        ("spot_light", "spot", "path"),
        ("bsdf_spheres", "textured_diffuse", "path"),
        ("bsdf_spheres", "roughplastic_linear", "path"),
        ("participating_media", "homo_obj_inside_medium", "volpath"),
        ("participating_media", "surf_area_light", "volpath"),
        ("participating_media", "homo_emitter_inside_medium", "volpath"),
        ("various_emitters", "various_emitters", "path"),
    ]:
        f = [x for x in os.listdir(os.path.join(ts, d)) if x.startswith("test_" + stem + "_")][0]
        out.append((f"{d}/{stem}", os.path.join(ts, d, f), integ, 64, ref(d, stem), []))
    out += [
        ("scenes/cornell-box (1 emitter)", os.path.join(ROOT, "scenes/cornell-box.xml"), "path", 16, None,
         ["-D", "res=64"]),
        ("scenes/obj-scene", os.path.join(ROOT, "scenes/obj-scene.xml"), "path", 16, None, ["-D", "res=64"]),
        ("scenes/ply-scene", os.path.join(ROOT, "scenes/ply-scene.xml"), "path", 16, None, ["-D", "res=64"]),
        ("scenes/cornell-box (1 emitter) photonmapper", os.path.join(ROOT, "scenes/cornell-box.xml"),
         "photonmapper", 16, None, ["-D", "res=64"]),
        ("scenes/cornell-both-maps (1 emitter)", os.path.join(ROOT, "scenes/cornell-both-maps.xml"), "path", 16,
         None, ["-D", "res=64"]),
        ("hostile/wall", os.path.join(HERE, "light_choice/wall.xml"), "path", 16, None, []),
        ("hostile/window", os.path.join(HERE, "light_choice/window.xml"), "path", 16, None, []),
        ("hostile/window volpath", os.path.join(HERE, "light_choice/window.xml"), "volpath", 16, None, []),
        ("hostile/manylights", os.path.join(HERE, "light_choice/manylights.xml"), "path", 16, None, []),
        ("hostile/window photonmapper", os.path.join(HERE, "light_choice/window.xml"), "photonmapper", 16, None,
         []),
    ]
    return out


def read_rgb(path):
    a = np.array(mi.Bitmap(path), dtype=np.float64)
    return a[:, :, :3]


def render(binary, scene, integ, spp, seed, choice, extra, out):
    """Image and CPU seconds, or (None, message)."""
    cmd = [binary, "render", scene, "-o", out, "--spp", str(spp), "--seed", str(seed), "-q",
           "--threads", "2", "-D", f"spp={spp}", "-D", f"integrator={integ}", "--integrator", integ,
           "-P", f"emitter_choice={choice}", *extra]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run(cmd, capture_output=True, text=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        return None, r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "?"
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return read_rgb(out), cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target/release/caustica"))
    ap.add_argument("--data", required=True)
    ap.add_argument("--only")
    ap.add_argument("--choices", default="power,uniform,0.25,0.5,mixture,0.75")
    a = ap.parse_args()
    mi.set_variant("scalar_rgb")
    choices = a.choices.split(",")
    out = os.path.join(tempfile.mkdtemp(prefix="light-choice-"), "o.exr")
    print("| case | integrator | spp | " + " | ".join(f"{c} relVar (eff)" for c in choices)
          + " | worst eff / best of power, uniform | mixture relMSE vs Mitsuba | images identical |")
    print("|" + "---|" * (len(choices) + 6))
    for label, scene, integ, spp, ref_f, extra in cases(a.data):
        if a.only and not re.search(a.only, label):
            continue
        imgs, cpu, err = {}, {}, None
        for c in choices:
            pair, t = [], 0.0
            for seed in (0, 1):
                img, x = render(a.bin, scene, integ, spp, seed, c, extra, out)
                if img is None:
                    err = x
                    break
                pair.append(img)
                t += x
            if err:
                break
            imgs[c], cpu[c] = pair, t / 2
        if err:
            print(f"| {label} | {integ} | {spp} | refused: {err} |", flush=True)
            continue
        ref = read_rgb(ref_f) if ref_f and os.path.exists(ref_f) else None
        if ref is not None and ref.shape != imgs[choices[0]][0].shape:
            ref = None
        r = ref if ref is not None else np.mean([x for p in imgs.values() for x in p], axis=0)
        den = r ** 2 + 1e-2
        rv = {c: float(np.mean((p[0] - p[1]) ** 2 / 2 / den)) for c, p in imgs.items()}
        eff = {c: rv[c] * cpu[c] for c in choices}
        best = min(eff.get("power", np.inf), eff.get("uniform", np.inf))
        worst = max(eff[c] / best for c in choices) if best > 0 else float("nan")
        cells = " | ".join(f"{rv[c]:.3g} ({eff[c]:.3g})" for c in choices)
        chk = "-"
        if ref is not None and "mixture" in imgs:  # the default
            m = (imgs["mixture"][0] + imgs["mixture"][1]) / 2
            chk = f"{float(np.mean((m - ref) ** 2 / den)):.3g}"
        ratios = ", ".join(f"{c} {eff[c] / best:.2f}" for c in choices)
        # With one emitter every choice picks it with probability 1: the
        # images must be the same bit for bit.
        same = all(np.array_equal(imgs[c][k], imgs[choices[0]][k]) for c in choices for k in (0, 1))
        print(f"| {label} | {integ} | {spp} | {cells} | {worst:.2f} ({ratios}) | {chk} | {'yes' if same else 'no'} |",
              flush=True)
        sys.stdout.flush()


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Mitsuba scene coverage: every scene file of Mitsuba 3's data repository
(mitsuba-data: `tests/scenes`, `docs/scenes`, `scenes`) and of the Mitsuba 3
tutorials through `caustica render`, each classified as

  renders          loads and renders (exit 0)
  refused-clear    exit != 0 with `FILE:LINE:COL: ...` naming one thing
  refused-unclear  exit != 0 without a file and line
  crash            panic, abort, signal or timeout (hang)

and, where Mitsuba 3 (`import mitsuba`, scalar_rgb) is installed, whether
Mitsuba itself loads the file, and for the scenes both render a spot check of
the image mean (caustica against Mitsuba at --compare-spp on a WIDTH-pixel-wide
film, each renderer at seeds 1 and 2). `mean-off` flags a difference of the
two-seed means over 5% of Mitsuba's plus 4.3 standard errors, the standard
error of that difference estimated from both renderers' seed-to-seed
differences, SE = sqrt((c1 - c2)^2 + (m1 - m2)^2) / 2 (two degrees of
freedom; 4.3 is Student's t at 97.5% for two). Noise-dominated scenes (small
bright emitters, a few pixels of a luminaire) are then not flagged for noise
alone; the table gives z = difference / SE. (Until this session only
Mitsuba's spread entered, as 5% + 2 |m1 - m2|: the noise of caustica's single
render was left out, and a near-zero |m1 - m2| flagged noise.) Files under
`include/` or `fragments/` folders are pieces other scenes include, not
scenes, and are skipped. --only REGEX runs the files whose path matches.

    python3 bench/mitsuba_coverage.py \\
        --data /work/.mirror/mitsuba-renderer+mitsuba-data/repo \\
        --tutorials /work/.mirror/mitsuba-renderer+mitsuba-tutorials/repo \\
        [--width 32] [--spp 1] [--timeout 120] [--compare-spp 64] \\
        [--only REGEX] [--markdown out.md]

--data/--tutorials take a work tree or a bare git directory (the blobs are
extracted one by one: a blob missing from a partial clone is skipped and
named). The film is made WIDTH pixels wide by -D res/resx/resy when the file
has such a default, else by rewriting the literal width/height of every XML
file in the scratch copy, included files too (nothing else is changed). Run from the repository root after
`cargo build --release`. Not used by CI.
"""
import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile

BIN = "target/release/caustica"
FILM_INT = re.compile(r'(<integer\s+name="(width|height)"\s+value=")(\d+)(")')
DEFAULT = re.compile(r'<default\s+name="([^"]+)"\s+value="([^"]*)"')


def extract(src, dst, prefixes=()):
    """A copy of `src` (work tree or bare git dir) in `dst`, or of its
    `prefixes` only (folders, e.g. "tests/"); the paths of blobs that could
    not be read."""
    if os.path.isdir(os.path.join(src, "objects")) or src.endswith(".git"):
        missing = []
        tree = subprocess.run(["git", "--git-dir", src, "ls-tree", "-r", "-z", "HEAD", *prefixes],
                              check=True, capture_output=True).stdout
        for entry in tree.split(b"\0"):
            if not entry:
                continue
            meta, path = entry.split(b"\t", 1)
            _, kind, sha = meta.split()
            if kind != b"blob":
                continue
            path = path.decode()
            r = subprocess.run(["git", "--git-dir", src, "cat-file", "blob", sha.decode()],
                               capture_output=True)
            if r.returncode != 0:
                missing.append(path)
                continue
            out = os.path.join(dst, path)
            os.makedirs(os.path.dirname(out), exist_ok=True)
            open(out, "wb").write(r.stdout)
        return missing
    if prefixes:
        for p in prefixes:
            shutil.copytree(os.path.join(src, p), os.path.join(dst, p))
    else:
        shutil.copytree(src, dst)
    return []


def shrink(path, width):
    """-D overrides making the film `width` wide; rewrites the file's
    literal film size when it has no res default."""
    t = open(path, encoding="utf-8", errors="replace").read()
    defaults = dict(DEFAULT.findall(t))
    d = {}
    for k in ("res", "resx", "resy"):
        if k in defaults:
            d[k] = str(width)
    if d:
        return d
    w, h = defaults.get("width", ""), defaults.get("height", "")
    if w.isdigit() and h.isdigit():
        return {"width": str(width), "height": str(max(1, round(int(h) * width / int(w))))}
    m = dict((k, v) for _, k, v, _ in FILM_INT.findall(t))
    if "width" in m and "height" in m and m["width"].isdigit():
        w, h = int(m["width"]), int(m["height"])
        nh = max(1, round(h * width / w))
        t2 = FILM_INT.sub(lambda g: g.group(1) + str(width if g.group(2) == "width" else nh)
                          + g.group(4), t)
        open(path, "w", encoding="utf-8").write(t2)
    return d


def feature(msg):
    """The one missing thing an error message names, for the tally."""
    pats = [
        (r"unsupported (\w+) type '([^']+)'", lambda m: f"{m[1]} `{m[2]}`"),
        (r"unknown (integrator|sampler|rfilter|film|sensor) '([^']+)'", lambda m: f"{m[1]} `{m[2]}`"),
        (r'<emitter type="(\w+)"[^>]*> cannot contain <texture name="(\w+)"',
         lambda m: f"textured `{m[1]}` emitter ({m[2]})"),
        (r"unknown parameter '(\w+)' \(<(\w+)>\) for (\w+) type '(\w+)'",
         lambda m: f"{m[3]} `{m[4]}` parameter `{m[1]}`"),
        (r"volume type '(\w+)': only wrap_mode", lambda m: f"volume `{m[1]}` wrap_mode"),
        (r"(\w+) '[^']*': to_world must be a similarity", lambda m: f"{m[1]} non-uniform scale"),
        (r"undefined parameter", lambda m: "undefined `$parameter` (scene expects -D)"),
        (r"cannot open mesh file", lambda m: "mesh file missing from the data"),
    ]
    for p, f in pats:
        m = re.search(p, msg)
        if m:
            return f(m)
    return msg[:80]


def first_error(text):
    for line in text.splitlines():
        if "error" in line.lower() or "panicked" in line:
            return line.strip()
    return text.strip().splitlines()[-1] if text.strip() else "?"


def run(cmd, timeout):
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return r.returncode, r.stderr
    except subprocess.TimeoutExpired:
        return "timeout", ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--tutorials")
    ap.add_argument("--width", type=int, default=32)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--compare-spp", type=int, default=64,
                    help="spp of the mean spot check against Mitsuba (0: none)")
    ap.add_argument("--markdown", help="write the table to this file")
    ap.add_argument("--only", help="only the scene files whose path matches this regex")
    a = ap.parse_args()
    try:
        import mitsuba as mi
        import numpy as np
        mi.set_variant("scalar_rgb")
    except Exception:  # noqa: BLE001 - Mitsuba is optional
        mi = None
    tmp = tempfile.mkdtemp(prefix="coverage-")
    roots = [("mitsuba-data", a.data)]
    if a.tutorials:
        roots.append(("mitsuba-tutorials", a.tutorials))
    rows, missing = [], []
    for name, src in roots:
        dst = os.path.join(tmp, name)
        missing += [f"{name}/{m}" for m in extract(src, dst)]
        for d, _, files in sorted(os.walk(dst)):
            for f in files:
                if f.endswith(".xml"):
                    shrink(os.path.join(d, f), a.width)
            parts = os.path.relpath(d, dst).split(os.sep)
            if "include" in parts or "fragments" in parts:
                continue
            for f in sorted(files):
                if f.endswith(".xml"):
                    rows.append({"file": os.path.join(name, os.path.relpath(os.path.join(d, f), dst))})
    if a.only:
        rows = [r for r in rows if re.search(a.only, r["file"])]
    out = os.path.join(tmp, "out.exr")
    for row in rows:
        path = os.path.join(tmp, row["file"])
        defs = shrink(path, a.width)
        print(f"... {row['file']}", file=sys.stderr, flush=True)
        cmd = [BIN, "render", path, "-o", out, "--spp", str(a.spp), "-q", "--threads", "2"]
        for k, v in defs.items():
            cmd += ["-D", f"{k}={v}"]
        rc, err = run(cmd, a.timeout)
        err = err.replace(tmp + "/", "")
        if rc == 0:
            row["class"] = "renders"
        elif rc == "timeout" or rc < 0 or "panicked" in err or rc not in (1, 2):
            row["class"] = "crash"
            row["error"] = f"exit {rc}: {first_error(err)}"
        else:
            e = first_error(err)
            row["error"] = e
            row["class"] = "refused-clear" if re.search(r"\.xml:\d+:\d+: ", e) else "refused-unclear"
            row["feature"] = feature(e)
        if mi is not None:
            try:
                mi.load_file(path, **defs)
                row["mitsuba"] = "loads"
            except Exception as e:  # noqa: BLE001
                row["mitsuba"] = "refuses"
                row["mitsuba_error"] = str(e).split("\n")[0][-160:]
        if mi is not None and a.compare_spp and row["class"] == "renders" and row.get("mitsuba") == "loads":
            try:
                sc = mi.load_file(path, **defs)
                ms = [float(np.mean(np.array(mi.render(sc, spp=a.compare_spp, seed=s))[:, :, :3]))
                      for s in (1, 2)]
                c = [k for k in cmd if k != "--spp" and k != str(a.spp)]
                cs = []
                for s in (1, 2):
                    rc2, _ = run(c + ["--spp", str(a.compare_spp), "--seed", str(s)], a.timeout * 4)
                    if rc2 != 0:
                        break
                    cs.append(float(np.mean(np.array(mi.Bitmap(out))[:, :, :3])))
                if len(cs) == 2:
                    cm = (cs[0] + cs[1]) / 2
                    mm = (ms[0] + ms[1]) / 2
                    se = ((cs[0] - cs[1]) ** 2 + (ms[0] - ms[1]) ** 2) ** 0.5 / 2
                    row["means"] = (cm, mm)
                    row["z"] = (cm - mm) / se if se > 0 else float("inf") * (cm - mm)
                    if abs(cm - mm) > 0.05 * abs(mm) + 4.3 * se + 1e-6:
                        row["class"] = "mean-off"
            except Exception as e:  # noqa: BLE001
                row["compare_error"] = str(e)[:120]
        extra = (f"means {row['means'][0]:.4g} vs {row['means'][1]:.4g} z {row['z']:+.1f}" if "means" in row
                 else row.get("compare_error", ""))
        print(f"{row['class']:16} {row['file']} {row.get('error', '')} {extra}", flush=True)

    counts = collections.Counter(r["class"] for r in rows)
    feats = collections.Counter(r["feature"] for r in rows if "feature" in r)
    lines = [f"{len(rows)} scene files; film {a.width} px wide, {a.spp} spp, timeout {a.timeout:g} s.", "",
             "| class | scenes | of which Mitsuba 3 (scalar_rgb) loads |", "|---|---|---|"]
    for k in ("renders", "mean-off", "refused-clear", "refused-unclear", "crash"):
        n = sum(1 for r in rows if r["class"] == k)
        ml = sum(1 for r in rows if r["class"] == k and r.get("mitsuba") == "loads")
        lines.append(f"| {k} | {n} | {ml if mi else '-'} |")
    lines += ["", "| missing feature (refusals) | scenes | Mitsuba loads them |", "|---|---|---|"]
    for f, n in feats.most_common():
        ml = sum(1 for r in rows if r.get("feature") == f and r.get("mitsuba") == "loads")
        lines.append(f"| {f} | {n} | {ml if mi else '-'} |")
    lines += ["", "| scene | class | caustica's error / means (caustica, Mitsuba) | Mitsuba |",
              "|---|---|---|---|"]
    for r in rows:
        if r["class"] == "renders":
            continue
        detail = r.get("error", "")
        if "means" in r:
            detail = f"means {r['means'][0]:.4g} vs {r['means'][1]:.4g} (z {r['z']:+.1f})"
        lines.append(f"| `{r['file']}` | {r['class']} | {detail.replace('|', '/')} | "
                     f"{r.get('mitsuba', '-')} |")
    if missing:
        lines += ["", "Not in the snapshot (partial clone): " + ", ".join(missing)]
    text = "\n".join(lines) + "\n"
    print(text)
    if a.markdown:
        open(a.markdown, "w").write(text)
    print(dict(counts), file=sys.stderr)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

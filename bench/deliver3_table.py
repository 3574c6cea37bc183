"""Tables for BENCHMARKS.md section "deliver3" from bench/deliver3_study.sh's converge.csv files:
python3 bench/deliver3_table.py OUTDIR [REFNOISE_JSON]; rows in the script's rung order."""
import csv, glob, os, statistics, sys
out = sys.argv[1]
PM = ["auto", "g1", "g2", "g4", "g4 ps0.15", "g4 ps0.3", "g2 ps0.15", "scene file's"]
IC = ["auto", "a0.1 r256", "a0.15 r256", "a0.25 r256", "a0.15 r1008", "a0.25 r128", "a0.2 r512", "auto, inner ps0.15"]
scenes = ["metal-ring", "cognac-glass", "sphereflake"]
for method, names in (("photonmapper", PM), ("irrcache", IC)):
    print(f"\n{method}: relMSE, mean of 2 seeds (mean spp in brackets), best hand row of each run in bold\n")
    runs = {}
    for sc in scenes:
        for d in sorted(glob.glob(f"{out}/run*-{sc}")):
            if not os.path.exists(f"{d}/converge.csv"):
                continue
            r = int(os.path.basename(d)[3:].split("-")[0])
            rows = [x for x in csv.DictReader(open(f"{d}/converge.csv")) if x["method"] == method]
            runs[(sc, r)] = rows
    rs = sorted({r for (_, r) in runs})
    print("| setting | run | " + " | ".join(scenes) + " |")
    print("|---|---|" + "---|" * len(scenes))
    for i, n in enumerate(names):
        for r in rs:
            cells = []
            for sc in scenes:
                rows = runs.get((sc, r))
                if not rows:
                    cells.append("–"); continue
                e = [float(x["relmse"]) for x in rows]
                best = min(e[1:])
                c = f"{e[i]:.2e} ({float(rows[i]['spp']):.0f})"
                cells.append(f"**{c}**" if i > 0 and e[i] == best else c)
            print(f"| {n if r == rs[0] else ''} | {r} | " + " | ".join(cells) + " |")
    cells = []
    for sc in scenes:
        q = []
        for r in rs:
            rows = runs.get((sc, r))
            if rows:
                e = [float(x["relmse"]) for x in rows]
                q.append(e[0] / min(e[1:]))
        cells.append(" / ".join(f"{x:.2f}" for x in q) + (f" (median **{statistics.median(q):.2f}**)" if q else ""))
    print(f"| auto ÷ best hand | | " + " | ".join(cells) + " |")

# The before/after study (bench/deliver3_after.sh): OUTDIR2 as the second argument.
if len(sys.argv) > 2:
    out2 = sys.argv[2]
    print("\nirrcache before (base) and after (new): relMSE, mean of 2 seeds (spp)\n")
    print("| binary | setting | run | " + " | ".join(scenes) + " |")
    print("|---|---|---|" + "---|" * len(scenes))
    data = {}
    for d in glob.glob(f"{out2}/run*"):
        b = os.path.basename(d)
        r = int(b[3:].split("-")[0]); which = b.rsplit("-", 1)[1]; sc = b[len(f"run{r}-"):-len(which) - 1]
        data[(which, sc, r)] = [float(x["relmse"]) for x in csv.DictReader(open(f"{d}/converge.csv"))], \
            [float(x["spp"]) for x in csv.DictReader(open(f"{d}/converge.csv"))]
    rs = sorted({k[2] for k in data})
    for which in ("base", "new"):
        for i, n in enumerate(["auto", "auto, inner ps0.15"]):
            for r in rs:
                cells = [f"{data[(which, sc, r)][0][i]:.2e} ({data[(which, sc, r)][1][i]:.0f})" if (which, sc, r) in data else "–" for sc in scenes]
                print(f"| {which if (i == 0 and r == rs[0]) else ''} | {n if r == rs[0] else ''} | {r} | " + " | ".join(cells) + " |")
    for label, f in (("new auto ÷ base auto", lambda r, sc: data[("new", sc, r)][0][0] / data[("base", sc, r)][0][0]),
                     ("new auto ÷ base's best (auto, ps0.15)", lambda r, sc: data[("new", sc, r)][0][0] / min(data[("base", sc, r)][0])),
                     ("new auto ÷ new ps0.15", lambda r, sc: data[("new", sc, r)][0][0] / data[("new", sc, r)][0][1])):
        cells = []
        for sc in scenes:
            q = [f(r, sc) for r in rs]
            cells.append(" / ".join(f"{x:.2f}" for x in q) + f" (median **{statistics.median(q):.2f}**)")
        print(f"| {label} | | | " + " | ".join(cells) + " |")

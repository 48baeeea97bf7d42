#!/usr/bin/env python3
"""Resolution scaling of a model's build: time per stage and peak memory, as a table and a
log-log plot.

Runs `whorl build MODEL --res N -o OUT.vdb --report R.json` for each N (and `--mesh` with
--mesh), one process per resolution so that each peak memory is its own, and reads the stage
timings and `peak_rss_bytes` from the reports. From --mesh-apart N up (default 2048), where
the build is tiled under its default --max-memory and a tiled build writes only the .vdb,
the mesh is made by `whorl mesh OUT.vdb` in a process of its own: its time is the row's
mesh stage and its peak memory counts in the row's peak.

Usage:
  tools/murex_scaling.py [--model murex] [--res 256,512,1024,2048] [--mesh] [--threads N]
                         [--whorl target/release/whorl] [--md docs/murex-scaling.md]
                         [--png docs/murex-scaling.png] [--keep DIR]
                         [--rows ROWS.json] [--from-rows ROWS.json] [--mesh-apart 2048]

Prints the table (Markdown) with the time ratio per doubling of the resolution; writes it
to --md and the plot to --png (the plot needs matplotlib).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STAGES = ["bounds", "sample", "level_set", "write", "mesh"]


def whorl(args, cmd, report):
    """Runs one whorl command (with --threads if given) and returns its JSON report."""
    cmd = [args.whorl] + cmd + ["--report", report]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    print("+", " ".join(cmd), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True)
    with open(report) as f:
        return json.load(f)


def run(args, res, work):
    stem = os.path.join(work, f"{args.model}-{res}")
    vdb, ply = stem + ".vdb", stem + ".ply"
    apart = args.mesh and res >= args.mesh_apart
    cmd = ["build", args.model, "--res", str(res), "-o", vdb]
    if args.mesh and not apart:
        cmd += ["--mesh", ply]
    r = whorl(args, cmd, stem + ".json")
    row = {"res": res, "active_voxels": r["active_voxels"], "leaves": r["leaf_count"]}
    t = r["timings"]
    for s in STAGES:
        if t.get(s) is not None:
            row[s] = t[s]
    row["total"] = t["total"]
    row["peak_mb"] = (r.get("peak_rss_bytes") or 0) / 2**20
    row["peaks"] = {p["stage"]: (p["bytes"] or 0) / 2**20 for p in r.get("peak_rss_after", [])}
    row["file_mb"] = os.path.getsize(vdb) / 2**20
    row["tiled"] = bool(r.get("memory", {}).get("tiled"))
    if apart:
        m = whorl(args, ["mesh", vdb, "-o", ply], stem + ".mesh.json")
        row["mesh"] = sum(m["timings"].values())
        row["total"] += row["mesh"]
        row["mesh_peak_mb"] = (m.get("peak_rss_bytes") or 0) / 2**20
        row["peak_mb"] = max(row["peak_mb"], row["mesh_peak_mb"])
    if not args.keep:
        for p in os.listdir(work):
            if p.startswith(f"{args.model}-{res}."):
                os.remove(os.path.join(work, p))
    return row


def table(rows):
    stages = [s for s in STAGES if any(s in r for r in rows)]
    head = ["res", "active voxels"] + [f"{s} (s)" for s in stages] + [
        "total (s)", "× per doubling", "peak RSS (MB)", ".vdb (MB)"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    prev = None
    for r in rows:
        ratio = f"{r['total'] / prev['total']:.2f}" if prev else "—"
        cells = [str(r["res"]), f"{r['active_voxels']:,}"]
        cells += [f"{r[s]:.2f}" if s in r else "—" for s in stages]
        cells += [f"{r['total']:.2f}", ratio, f"{r['peak_mb']:.0f}", f"{r['file_mb']:.1f}"]
        out.append("| " + " | ".join(cells) + " |")
        prev = r
    if any(r["peaks"] for r in rows):
        out += ["", "Peak resident memory (MB) at the end of each stage (VmHWM: a stage's own",
                "peak is its value where it exceeds the previous stage's):", ""]
        head = ["res"] + [s for s in STAGES if any(s in r["peaks"] for r in rows)]
        out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in rows:
            cells = [str(r["res"])] + [
                f"{r['peaks'][s]:.0f}" if s in r["peaks"] else "—" for s in head[1:]]
            out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def plot(rows, path, model):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = [r["res"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=100)
    for s in STAGES + ["total"]:
        ys = [r.get(s) for r in rows]
        if all(y is not None and y > 0 for y in ys):
            a.loglog(res, ys, "o-", label=s, base=2)
    ref = [rows[0]["total"] * (x / res[0]) ** 2 for x in res]
    a.loglog(res, ref, "k:", label="∝ res² (surface)", base=2)
    a.set_xlabel("resolution (voxels along the longest side)")
    a.set_ylabel("seconds")
    a.set_title(f"{model}: time per stage")
    a.legend(fontsize=7)
    b.loglog(res, [r["peak_mb"] for r in rows], "o-", label="peak RSS", base=2)
    b.loglog(res, [r["file_mb"] for r in rows], "s-", label=".vdb size", base=2)
    b.set_xlabel("resolution")
    b.set_ylabel("MB")
    b.set_title(f"{model}: memory and file size")
    b.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="murex")
    ap.add_argument("--res", default="256,512,1024,2048")
    ap.add_argument("--mesh", action="store_true")
    ap.add_argument("--mesh-apart", type=int, default=2048, metavar="RES",
                    help="from this resolution up, mesh with `whorl mesh` after the build")
    ap.add_argument("--threads", type=int)
    ap.add_argument("--whorl", default=os.path.join(ROOT, "target", "release", "whorl"))
    ap.add_argument("--md")
    ap.add_argument("--png")
    ap.add_argument("--keep", metavar="DIR")
    ap.add_argument("--rows", metavar="FILE.json",
                    help="also save the measured rows as JSON (to re-plot without re-running)")
    ap.add_argument("--from-rows", metavar="FILE.json",
                    help="table and plot from saved rows instead of running the builds")
    args = ap.parse_args()
    try:
        resolutions = [int(x) for x in args.res.split(",")]
    except ValueError:
        sys.exit(f"--res: expected comma-separated integers, got {args.res!r}")
    if args.from_rows:
        with open(args.from_rows) as f:
            rows = json.load(f)
    else:
        if not os.access(args.whorl, os.X_OK):
            sys.exit(f"{args.whorl}: not an executable (cargo build --release first, or --whorl)")
        work = args.keep or tempfile.mkdtemp(prefix="whorl-scaling-")
        os.makedirs(work, exist_ok=True)
        rows = [run(args, r, work) for r in resolutions]
    if args.rows:
        with open(args.rows, "w") as f:
            json.dump(rows, f, indent=1)
    text = table(rows)
    print(text)
    if args.md:
        with open(args.md, "w") as f:
            f.write(f"Resolution scaling of `whorl build {args.model}` "
                    f"(`tools/murex_scaling.py --res {args.res}`{' --mesh' if args.mesh else ''}).\n\n")
            f.write(text + "\n")
    if args.png:
        plot(rows, args.png, args.model)


if __name__ == "__main__":
    main()

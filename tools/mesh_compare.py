#!/usr/bin/python3
"""Whorl's mesher beside OpenVDB's on the same .vdb file, in one run.

OpenVDB: pyopenvdb's FloatGrid.convertToPolygons(isovalue, adaptivity=0) (tools::volumeToMesh,
TBB-parallel). Whorl: `whorl mesh FILE.vdb -o OUT.ply --repeat R --report R.json` (the report
holds the best extraction time, without reading or writing). Both run with the same CPUs: the
script restricts its own affinity to --threads CPUs before OpenVDB starts its TBB pool, and
passes --threads to Whorl.

Usage:
  tools/mesh_compare.py FILE.vdb [--grid surface] [--repeat 5] [--threads N] [--json OUT]
  tools/mesh_compare.py --build helix-1000 --res 512 [...]   (writes the .vdb with `whorl build`)

Prints, for each mesher: best time of --repeat runs, vertices, faces (OpenVDB gives quads
and triangles, Whorl triangles), triangles counting a quad as two, the enclosed volume and
area of the mesh, then the ratio of times (OpenVDB / Whorl; above 1 means Whorl is faster).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def volume_area(points, tris):
    """Signed volume (divergence theorem) and area of a triangle soup (numpy arrays)."""
    import numpy as np

    if len(tris) == 0:
        return 0.0, 0.0
    p = points.astype(np.float64)
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
    return float(vol), float(area)


def openvdb_mesh(path, grid_name, iso, repeat):
    import numpy as np
    import pyopenvdb as vdb

    # vdb.read loads one grid (readAll would refuse the int32 `part` grid pyopenvdb lacks).
    try:
        grid = vdb.read(path, grid_name)
    except (KeyError, RuntimeError, TypeError) as e:
        sys.exit(f"cannot read the grid {grid_name!r} of {path}: {e}")
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        points, tris, quads = grid.convertToPolygons(isovalue=iso, adaptivity=0.0)
        best = min(best, time.perf_counter() - t)
    soup = np.concatenate(
        [
            tris.reshape(-1, 3),
            quads[:, [0, 1, 2]].reshape(-1, 3),
            quads[:, [0, 2, 3]].reshape(-1, 3),
        ]
    ).astype(np.int64)
    vol, area = volume_area(points, soup)
    return {
        "time": best,
        "vertices": int(len(points)),
        "quads": int(len(quads)),
        "triangles": int(len(tris)),
        "triangle_equivalent": int(len(tris) + 2 * len(quads)),
        "volume": vol,
        "area": area,
        "active_voxels": int(grid.activeVoxelCount()),
        "leaves": int(grid.leafCount()),
    }


def whorl_mesh(whorl, path, grid_name, iso, repeat, threads, extra=()):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "whorl.ply")
        report = os.path.join(d, "report.json")
        cmd = [whorl, "mesh", path, "-o", out, "--grid", grid_name, f"--iso={iso}",
               "--repeat", str(repeat), "--threads", str(threads), "--report", report, *extra]
        subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
        with open(report) as f:
            r = json.load(f)
    c = r["check"]
    return {
        "time": r["timings"]["mesh"],
        "vertices": r["vertices"],
        "quads": 0,
        "triangles": r["triangles"],
        "triangle_equivalent": r["triangles"],
        "volume": c["signed_volume"],
        "area": c["area"],
        "closed_manifold": c["boundary_edges"] == 0 and c["nonmanifold_edges"] == 0
        and c["misoriented_edges"] == 0 and c["nonmanifold_vertices"] == 0,
        "euler": c["euler"],
        "threads": r["threads"],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("vdb", nargs="?", help="the .vdb file (or use --build)")
    ap.add_argument("--build", metavar="MODEL", help="build MODEL with `whorl build` first")
    ap.add_argument("--res", type=int, default=256, help="resolution for --build (default 256)")
    ap.add_argument("--grid", default="surface")
    ap.add_argument("--iso", type=float, default=0.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)))
    ap.add_argument("--whorl", default=os.path.join(ROOT, "target", "release", "whorl"))
    ap.add_argument("--json", help="also write the numbers as JSON")
    a = ap.parse_args()
    if not os.path.exists(a.whorl):
        sys.exit(f"{a.whorl} is missing: run `cargo build --release` first (or pass --whorl)")
    # Same CPUs for both: TBB sizes its pool from the affinity mask when it starts.
    cpus = sorted(os.sched_getaffinity(0))[: a.threads]
    os.sched_setaffinity(0, cpus)
    tmp = None
    path = a.vdb
    if a.build:
        tmp = tempfile.TemporaryDirectory()
        path = os.path.join(tmp.name, f"{a.build}-{a.res}.vdb")
        subprocess.run([a.whorl, "build", a.build, "--res", str(a.res), "-o", path], check=True)
    if not path:
        ap.error("give a .vdb file or --build MODEL")
    ovdb = openvdb_mesh(path, a.grid, a.iso, a.repeat)
    wh = whorl_mesh(a.whorl, path, a.grid, a.iso, a.repeat, len(cpus))
    bare = whorl_mesh(a.whorl, path, a.grid, a.iso, a.repeat, len(cpus), ["--no-attributes"])
    ratio = ovdb["time"] / wh["time"]
    ratio_bare = ovdb["time"] / bare["time"]
    print(f"{path}: grid {a.grid!r}, {ovdb['active_voxels']} active voxels in {ovdb['leaves']} leaves, "
          f"{len(cpus)} thread(s), best of {a.repeat}")
    print(f"{'':10} {'time (ms)':>10} {'vertices':>10} {'quads':>10} {'triangles':>10} "
          f"{'tri-equiv':>10} {'M tri/s':>8} {'volume':>12} {'area':>12}")
    rows = [("OpenVDB", ovdb), ("Whorl", wh), ("Whorl -a", bare)]
    for name, r in rows:
        print(f"{name:10} {r['time'] * 1e3:10.2f} {r['vertices']:10} {r['quads']:10} {r['triangles']:10} "
              f"{r['triangle_equivalent']:10} {r['triangle_equivalent'] / r['time'] / 1e6:8.1f} "
              f"{r['volume']:12.6g} {r['area']:12.6g}")
    print(f"Whorl closed manifold: {wh['closed_manifold']}, Euler characteristic {wh['euler']}")
    print("OpenVDB: positions only; Whorl: positions, normals, colours and part ids when the file has")
    print("them; Whorl -a: positions and normals (--no-attributes)")
    print(f"time ratio OpenVDB / Whorl: {ratio:.2f}, OpenVDB / Whorl -a: {ratio_bare:.2f} "
          f"({'Whorl faster' if min(ratio, ratio_bare) > 1 else 'OpenVDB faster' if max(ratio, ratio_bare) < 1 else 'mixed'})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"file": path, "threads": len(cpus), "openvdb": ovdb, "whorl": wh, "whorl_no_attributes": bare,
                       "ratio": ratio, "ratio_no_attributes": ratio_bare}, f, indent=2)
    if tmp:
        tmp.cleanup()


if __name__ == "__main__":
    main()

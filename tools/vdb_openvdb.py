#!/usr/bin/python3
"""OpenVDB itself (Debian's pyopenvdb) as the oracle for Whorl's .vdb codec.

Run with Debian's /usr/bin/python3 (python3-openvdb, python3-numpy). Subcommands:

  dump FILE OUTDIR GRID...   read each named grid with pyopenvdb and write, per grid k,
                             OUTDIR/k.json (facts), OUTDIR/k.active.bin (active voxels:
                             int32 i j k, then the value as float32 × 1 or 3) and
                             OUTDIR/k.dense.bin (copyToArray over the leaves holding
                             active voxels, float32, x slowest then y then z,
                             components last)
  make OUTDIR                write files made by OpenVDB: sphere.vdb (level set),
                             half.vdb (the sphere as half floats), vec3.vdb (vec3s with
                             tiles, root tiles included), fog.vdb (fog volume, translated
                             transform, tiles), maps.vdb (ScaleTranslateMap, AffineMap)
  mesh FILE GRID OUT.bin     OpenVDB's mesher (convertToPolygons, isovalue 0, adaptivity 0);
                             writes the vertices as float32 x y z and prints a JSON summary
  bench FILE GRID... [--repeat N]
                             times pyopenvdb writing the named grids of FILE (blosc, its
                             default) and prints JSON: seconds (best of N), bytes, active
                             voxels, bytes per active voxel, voxels per second

pyopenvdb has no int32 grid type: it cannot read int32 grids (vdb_print checks those).
"""

import json
import os
import sys
import tempfile
import time

import numpy as np
import pyopenvdb as vdb

# The largest dense copy dumped (voxels).
DENSE_LIMIT = 8_000_000


def is_vec(grid):
    return grid.valueTypeName.startswith("vec3")


def transform_matrix(t):
    """Row-major 4x4 (row vectors, translation in the last row) from indexToWorld."""
    o = np.array(t.indexToWorld((0, 0, 0)), dtype=np.float64)
    rows = [np.array(t.indexToWorld(e), dtype=np.float64) - o
            for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    m = []
    for r in rows:
        m += [float(r[0]), float(r[1]), float(r[2]), 0.0]
    m += [float(o[0]), float(o[1]), float(o[2]), 1.0]
    return m


def meta_json(v):
    if isinstance(v, (bool, int, float, str)):
        return v
    try:
        return [float(x) for x in v]
    except TypeError:
        return str(v)


def dump_grid(grid, out, k):
    vec = is_vec(grid)
    coords, values, tiles = [], [], []
    for item in grid.citerOnValues():
        if item["count"] == 1:
            coords.append(item["min"])
            values.append(item["value"])
        else:
            tiles.append({"min": list(item["min"]), "max": list(item["max"]),
                          "value": meta_json(item["value"]), "depth": item["depth"]})
    c = np.array(coords, dtype=np.int32).reshape(-1, 3)
    v = np.array(values, dtype=np.float32).reshape(len(coords), 3 if vec else 1)
    rec = np.empty((len(coords),), dtype=[("ijk", "<i4", (3,)), ("v", "<f4", (v.shape[1],))])
    rec["ijk"] = c
    rec["v"] = v
    rec.tofile(os.path.join(out, f"{k}.active.bin"))

    # The leaves that hold active voxels (whole leaves, so inactive leaf values are there
    # too); the leaf bounding box if there are none. Root tiles would make it far too big.
    if len(coords):
        lo = tuple(int(v) for v in (c.min(axis=0) // 8) * 8)
        hi = tuple(int(v) for v in (c.max(axis=0) // 8) * 8 + 7)
    else:
        lo, hi = grid.evalLeafBoundingBox()
    dims = [hi[i] - lo[i] + 1 for i in range(3)]
    dense = None
    if all(d > 0 for d in dims) and dims[0] * dims[1] * dims[2] <= DENSE_LIMIT:
        shape = tuple(dims) + ((3,) if vec else ())
        arr = np.zeros(shape, dtype=np.float32)
        grid.copyToArray(arr, ijk=lo)
        arr.astype("<f4").tofile(os.path.join(out, f"{k}.dense.bin"))
        dense = {"min": list(lo), "dims": dims}

    acc = grid.getConstAccessor()
    centre_value, centre_active = acc.probeValue((0, 0, 0))
    abox = grid.evalActiveVoxelBoundingBox()
    facts = {
        "name": grid.name,
        "value_type": grid.valueTypeName,
        "class": str(grid.gridClass),
        "background": meta_json(grid.background),
        "half": bool(grid.saveFloatAsHalf),
        "active_voxel_count": int(grid.activeVoxelCount()),
        "active_leaf_voxel_count": int(grid.activeLeafVoxelCount()),
        "leaf_count": int(grid.leafCount()),
        "active_bbox": [list(abox[0]), list(abox[1])],
        "voxel_size": list(grid.transform.voxelSize()),
        "matrix": transform_matrix(grid.transform),
        "metadata": {key: meta_json(grid[key]) for key in grid.metadata.keys()},
        "centre": {"value": meta_json(centre_value), "active": bool(centre_active)},
        "active_voxels": len(coords),
        "tiles": tiles,
        "dense": dense,
    }
    with open(os.path.join(out, f"{k}.json"), "w") as f:
        json.dump(facts, f, indent=1)


def cmd_dump(args):
    path, out, names = args[0], args[1], args[2:]
    os.makedirs(out, exist_ok=True)
    for k, name in enumerate(names):
        dump_grid(vdb.read(path, name), out, k)
    print(json.dumps({"grids": names}))


def level_set_sphere(name, voxel):
    g = vdb.createLevelSetSphere(radius=1.0, center=(0.0, 0.0, 0.0), voxelSize=voxel, halfWidth=3.0)
    g.name = name
    return g


def cmd_make(args):
    out = args[0]
    os.makedirs(out, exist_ok=True)
    sphere = level_set_sphere("sphere", 0.05)
    vdb.write(os.path.join(out, "sphere.vdb"), grids=[sphere])

    half = level_set_sphere("half", 0.04)
    half.saveFloatAsHalf = True
    vdb.write(os.path.join(out, "half.vdb"), grids=[half])

    vec = vdb.Vec3SGrid((0.0, 0.0, 0.0))
    vec.name = "velocity"
    vec.vectorType = vdb.VectorType.CONTRAVARIANT_RELATIVE
    acc = vec.getAccessor()
    for i in range(-20, 21):
        for j in range(-5, 6, 2):
            acc.setValueOn((i, j, 3 * i), (float(i), 0.5 * j, -1.0 - i))
    vec.fill((100, 100, 100), (163, 131, 131), (1.0, 2.0, 3.0), True)  # internal tiles
    vec.fill((-8192, 0, 0), (-1, 4095, 4095), (0.25, 0.5, 0.75), True)  # two root tiles
    vec.fill((40, -30, 7), (42, -28, 9), (9.0, 8.0, 7.0), False)  # inactive values
    vdb.write(os.path.join(out, "vec3.vdb"), grids=[vec])

    fog = vdb.FloatGrid(0.0)
    fog.name = "density"
    fog.gridClass = vdb.GridClass.FOG_VOLUME
    fog.transform = vdb.createLinearTransform(0.25)
    fog.transform.translate((1.5, -2.0, 0.75))
    fog.fill((-40, -40, -40), (87, 87, 87), 1.0, True)  # tiles and leaves
    facc = fog.getAccessor()
    for i in range(-45, 95, 3):
        facc.setValueOn((i, 90, i // 2), 0.5 + 0.004 * i)
    vdb.write(os.path.join(out, "fog.vdb"), grids=[fog])

    stretched = vdb.FloatGrid(-1.0)
    stretched.name = "stretched"
    stretched.transform = vdb.createLinearTransform(0.1)
    stretched.transform.scale((1.0, 2.0, 3.0))
    stretched.transform.translate((0.5, 0.25, -1.0))
    sacc = stretched.getAccessor()
    for i in range(0, 30):
        sacc.setValueOn((i, -i, 2 * i), 0.1 * i)
    rotated = vdb.FloatGrid(0.0)
    rotated.name = "rotated"
    rotated.transform = vdb.createLinearTransform(0.2)
    rotated.transform.rotate(0.5, vdb.Axis.Z)
    rotated.transform.translate((3.0, 2.0, 1.0))
    racc = rotated.getAccessor()
    for i in range(0, 30):
        racc.setValueOn((i, i % 7, -i), 1.0 + i)
    vdb.write(os.path.join(out, "maps.vdb"), grids=[stretched, rotated])
    maps = {g.name: g.transform.typeName for g in (stretched, rotated)}
    print(json.dumps({"files": ["sphere.vdb", "half.vdb", "vec3.vdb", "fog.vdb", "maps.vdb"],
                      "maps": maps}))


def cmd_mesh(args):
    path, name, out = args
    grid = vdb.read(path, name)
    points, triangles, quads = grid.convertToPolygons(0.0, 0.0)
    np.asarray(points, dtype="<f4").tofile(out)
    print(json.dumps({"vertices": int(len(points)), "triangles": int(len(triangles)),
                      "quads": int(len(quads)), "voxel_size": list(grid.transform.voxelSize())}))


def cmd_bench(args):
    repeat = 5
    if "--repeat" in args:
        i = args.index("--repeat")
        repeat = int(args[i + 1])
        args = args[:i] + args[i + 2:]
    path, names = args[0], args[1:]
    grids = [vdb.read(path, n) for n in names]
    active = sum(int(g.activeVoxelCount()) for g in grids)
    best = None
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "bench.vdb")
        for _ in range(repeat):
            t0 = time.perf_counter()
            vdb.write(out, grids=grids)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        size = os.path.getsize(out)
    print(json.dumps({"writer": "pyopenvdb " + ".".join(map(str, vdb.LIBRARY_VERSION)),
                      "grids": names, "seconds": best, "bytes": size, "active_voxels": active,
                      "bytes_per_active_voxel": size / max(active, 1),
                      "active_voxels_per_second": active / best if best else None}))


def main():
    if len(sys.argv) < 2 or sys.argv[1] not in ("dump", "make", "mesh", "bench"):
        print(__doc__, file=sys.stderr)
        return 2
    {"dump": cmd_dump, "make": cmd_make, "mesh": cmd_mesh, "bench": cmd_bench}[sys.argv[1]](sys.argv[2:])
    return 0


if __name__ == "__main__":
    sys.exit(main())

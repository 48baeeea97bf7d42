#!/usr/bin/env python3
"""Independent oracles for Whorl's thickness tests (tests/thickness_oracles.rs).

  thickness_check.py local OCC.raw NX NY NZ
      Reads a dense occupancy (uint8, C order, shape NX×NY×NZ, 1 = inside) and runs the
      `localthickness` package (Dahl & Dahl, "Fast Local Thickness", CVPR-W 2023) on it.
      That package returns the RADIUS of the largest inscribed ball, in voxels (its distance
      map is the Euclidean distance to the nearest background voxel centre), so the local
      thickness is twice it. Prints JSON: voxels, mean_radius, mean_thickness (voxels).
      Exits non-zero when the package (or numpy/scipy/matplotlib) is missing. Run it with the
      Python of the virtual environment tools/test creates (the tests take it from
      WHORL_PYTHON).

  thickness_check.py openvdb-shell OUT.vdb R2 R1 H
      Writes, with pyopenvdb (OpenVDB's own library), a narrow-band level set (half width 3
      voxels, voxel size H, grid name "surface") of the spherical shell R1 < |p| < R2:
      φ = max(|p| − R2, R1 − |p|) on the band voxels, then OpenVDB's signedFloodFill marks
      the inside. Run it with the Python that has pyopenvdb (/usr/bin/python3 on Debian).
"""

import json
import sys


def local(path, nx, ny, nz):
    import numpy as np
    from localthickness import local_thickness

    occ = np.fromfile(path, dtype=np.uint8)
    if occ.size != nx * ny * nz:
        sys.exit(f"{path}: {occ.size} bytes, expected {nx}*{ny}*{nz}")
    b = occ.reshape((nx, ny, nz)) > 0
    r = local_thickness(b)
    vals = r[b]
    out = {
        "voxels": int(b.sum()),
        "mean_radius": float(vals.mean()),
        "mean_thickness": float(2.0 * vals.mean()),
        "std_thickness": float(2.0 * vals.std()),
    }
    print(json.dumps(out))


def openvdb_shell(out, r2, r1, h):
    import numpy as np
    import pyopenvdb as vdb

    half = 3.0
    bg = half * h
    n = int(np.ceil((r2 + bg) / h)) + 2
    ax = np.arange(-n, n + 1)
    x, y, z = np.meshgrid(ax, ax, ax, indexing="ij")
    rho = np.sqrt(x * x + y * y + z * z) * h
    phi = np.maximum(rho - r2, r1 - rho)
    band = np.abs(phi) < bg
    grid = vdb.FloatGrid(bg)
    acc = grid.getAccessor()
    for i, j, k in zip(*np.nonzero(band)):
        acc.setValueOn((int(i) - n, int(j) - n, int(k) - n), float(phi[i, j, k]))
    grid.signedFloodFill()
    grid.transform = vdb.createLinearTransform(voxelSize=h)
    grid.gridClass = vdb.GridClass.LEVEL_SET
    grid.name = "surface"
    vdb.write(out, grids=[grid])
    print(json.dumps({"active": grid.activeVoxelCount(), "leaves": grid.leafCount()}))


def main():
    a = sys.argv[1:]
    if len(a) == 5 and a[0] == "local":
        local(a[1], int(a[2]), int(a[3]), int(a[4]))
    elif len(a) == 5 and a[0] == "openvdb-shell":
        openvdb_shell(a[1], float(a[2]), float(a[3]), float(a[4]))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()

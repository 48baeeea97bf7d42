"""Blender check of a Whorl .vdb file, for Blender's headless mode:

    blender -b --factory-startup --python tools/vdb_blender.py -- FILE.vdb [GRID] [THRESHOLD]

It imports FILE.vdb as a Volume object, lists its grids (name, data type, channels), adds a
mesh object with a Volume to Mesh modifier on GRID (default `surface`; threshold default 0
for a level set grid, 0.5 otherwise) and prints the vertex and face counts of the evaluated
mesh, then one JSON line:

    VDB_BLENDER {"file": ..., "grids": [...], "grid": "surface", "vertices": N, "faces": M}

It exits with status 1 if the file has no grids, the grid is missing or the mesh is empty.

Written against Blender's Python API (bpy, 3.x/4.x: bpy.data.volumes, Volume.grids,
VolumeGrid.name/data_type/channels, the VOLUME_TO_MESH modifier with object, grid_name,
threshold, resolution_mode); run by tests/vdb_blender.rs with Debian's Blender 3.4 (which
tools/test installs).
"""

import json
import os
import sys

import bpy


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if not argv:
        print("usage: blender -b --python tools/vdb_blender.py -- FILE.vdb [GRID] [THRESHOLD]",
              file=sys.stderr)
        sys.exit(2)
    path = os.path.abspath(argv[0])
    grid = argv[1] if len(argv) > 1 else "surface"
    threshold = float(argv[2]) if len(argv) > 2 else None
    return path, grid, threshold


def fail(message):
    print("VDB_BLENDER_ERROR " + message, file=sys.stderr)
    sys.exit(1)


def main():
    path, grid_name, threshold = parse_args()
    if not os.path.isfile(path):
        fail(f"no such file: {path}")

    # A Volume datablock reading the file (what File > Import > OpenVDB makes).
    volume = bpy.data.volumes.new(os.path.splitext(os.path.basename(path))[0])
    volume.filepath = path
    volume_object = bpy.data.objects.new(volume.name, volume)
    bpy.context.scene.collection.objects.link(volume_object)

    if not volume.grids.load():
        fail(f"Blender cannot load {path}: {volume.grids.error_message}")
    grids = []
    for g in volume.grids:
        grids.append({"name": g.name, "data_type": g.data_type, "channels": g.channels})
        print(f"grid {g.name}: {g.data_type}, {g.channels} channel(s)")
    if not grids:
        fail(f"{path} has no grids")
    if grid_name not in [g["name"] for g in grids]:
        fail(f"{path} has no grid named {grid_name}")
    if threshold is None:
        threshold = 0.0 if grid_name == "surface" else 0.5

    # Volume to Mesh on a new, empty mesh object.
    mesh = bpy.data.meshes.new("vdb_mesh")
    mesh_object = bpy.data.objects.new("vdb_mesh", mesh)
    bpy.context.scene.collection.objects.link(mesh_object)
    modifier = mesh_object.modifiers.new("volume_to_mesh", "VOLUME_TO_MESH")
    modifier.object = volume_object
    modifier.grid_name = grid_name
    modifier.threshold = threshold
    modifier.resolution_mode = "GRID"
    modifier.adaptivity = 0.0

    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    evaluated = mesh_object.evaluated_get(depsgraph)
    result = evaluated.to_mesh()
    vertices, faces = len(result.vertices), len(result.polygons)
    evaluated.to_mesh_clear()
    print(f"Volume to Mesh on {grid_name} (threshold {threshold}): {vertices} vertices, {faces} faces")
    print("VDB_BLENDER " + json.dumps({"file": path, "grids": grids, "grid": grid_name,
                                       "threshold": threshold, "vertices": vertices,
                                       "faces": faces}))
    if vertices == 0:
        fail("Volume to Mesh gave an empty mesh")


main()

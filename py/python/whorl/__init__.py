"""Whorl from Python: BlobTree models to sparse narrow-band level sets, OpenVDB files,
meshes, pictures and wall-thickness measurements.

Model, build, measure and look::

    import whorl
    model = whorl.Model.builtin("murex", seed=7, params={"w_count": 5})
    ls = whorl.build(model, res=128)            # a narrow-band level set in memory
    ls.write_vdb("murex.vdb")                   # the bytes `whorl build` writes
    th = whorl.thickness(ls)                    # wall thickness
    th.report["mean"], th.values                # the report's statistics, per-voxel values
    mesh = ls.mesh()                            # mesh.vertices (V, 3), mesh.faces (F, 3)
    rgb = ls.render(size=(640, 480))            # an (480, 640, 3) uint8 picture

Models from nodes::

    tree = whorl.blend(whorl.point((0, 0, 0), 1.0), whorl.segment((0, 0, 0), (2, 0, 0), 0.4))
    ls = whorl.build(whorl.Model(tree.twist(20.0), name="twisted"), res=96)

Distributed builds in-process: ``plan = whorl.TilePlan.make("murex", 2048)``, then
``plan.build_part(a, b, folder)`` on any worker (a plan pickles as its JSON) and
``plan.assemble([folder], "murex.vdb")`` (see also :mod:`whorl.dask`).

Every call that takes long releases the GIL, so Python threads can build in parallel.
Errors are :class:`WhorlError` subclasses (see :mod:`whorl._errors`).
"""

from __future__ import annotations

from typing import Sequence, Tuple

from ._errors import (
    ArgumentError,
    BuildError,
    SceneError,
    VdbFormatError,
    WhorlError,
    WhorlOSError,
)
from ._whorl import (
    WHORL_VERSION,
    LevelSet,
    Mesh,
    Model,
    Node,
    Support,
    Texture,
    Thickness,
    TilePlan,
    __version__,
    blend,
    build,
    build_vdb,
    builtin_models,
    circle,
    cone,
    contact,
    controlled,
    csg,
    difference,
    disc,
    intersection,
    point,
    read_vdb,
    segment,
    super_blend,
    tapered_segment,
    thickness,
    union,
)

Vec3 = Tuple[float, float, float]


def translate(node: Node, offset: Vec3) -> Node:
    """``node`` moved by ``offset`` (as ``node.translate(offset)``)."""
    return node.translate(offset)


def scale(node: Node, factors: "float | Vec3") -> Node:
    """``node`` scaled about the origin (as ``node.scale(factors)``)."""
    return node.scale(factors)


def rotate(node: Node, degrees: float, axis: Vec3) -> Node:
    """``node`` rotated by ``degrees`` about ``axis`` (as ``node.rotate(degrees, axis)``)."""
    return node.rotate(degrees, axis)


def transform(node: Node, matrix: Sequence[Sequence[float]]) -> Node:
    """``node`` mapped by a 3×4 affine matrix (as ``node.transform(matrix)``)."""
    return node.transform(matrix)


def twist(node: Node, degrees_per_unit: float) -> Node:
    """``node`` twisted about y (as ``node.twist(degrees_per_unit)``)."""
    return node.twist(degrees_per_unit)


def taper(node: Node, x: float, z: "float | None" = None) -> Node:
    """``node`` tapered along +y (as ``node.taper(x, z)``)."""
    return node.taper(x, z)


def bend(node: Node, degrees: float, distance: float) -> Node:
    """``node`` bent about z over ``distance`` along +x (as ``node.bend(degrees, distance)``)."""
    return node.bend(degrees, distance)


def texture_f(node: Node, texture: Texture, **uv) -> Node:
    """A field-interpolated texture over ``node`` (as ``node.texture_f(texture, ...)``)."""
    return node.texture_f(texture, **uv)


def texture_g(node: Node, texture: Texture, support: Support, **uv) -> Node:
    """A gradient-interpolated texture over ``node`` (as ``node.texture_g(...)``)."""
    return node.texture_g(texture, support, **uv)


__all__ = [
    "ArgumentError",
    "BuildError",
    "LevelSet",
    "Mesh",
    "Model",
    "Node",
    "SceneError",
    "Support",
    "Texture",
    "Thickness",
    "TilePlan",
    "VdbFormatError",
    "WHORL_VERSION",
    "WhorlError",
    "WhorlOSError",
    "__version__",
    "bend",
    "blend",
    "build",
    "build_vdb",
    "builtin_models",
    "circle",
    "cone",
    "contact",
    "controlled",
    "csg",
    "difference",
    "disc",
    "intersection",
    "point",
    "read_vdb",
    "rotate",
    "scale",
    "segment",
    "super_blend",
    "taper",
    "tapered_segment",
    "texture_f",
    "texture_g",
    "thickness",
    "transform",
    "translate",
    "twist",
    "union",
]

for _cls in (ArgumentError, BuildError, SceneError, VdbFormatError, WhorlError, WhorlOSError):
    _cls.__module__ = "whorl"
del _cls

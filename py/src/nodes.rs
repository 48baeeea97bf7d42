//! The BlobTree nodes from Python: `whorl.Node` (an immutable tree), the primitive and
//! operator constructors, and the texture nodes' `Texture` and `Support`. Every number goes
//! through the library's `try_` builders or validating types, so a refused one is an
//! `ArgumentError` naming it.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use whorl::blobtree::Scene;
use whorl::blobtree::{
    Color, Falloff, Finite, Invalid, MAX_CHILDREN, Node, Positive, Skeleton, Support, Texture,
};

use crate::errors;

/// A BlobTree node: a primitive, an operator, a transform, a warp or a texture node, with
/// its subtree. Immutable: the builder methods return new nodes.
#[pyclass(frozen, eq, name = "Node", module = "whorl")]
#[derive(Clone, PartialEq)]
pub struct PyNode {
    pub node: Node,
}

fn invalid(e: Invalid) -> PyErr {
    errors::argument(e.0)
}

fn wrap(r: Result<Node, Invalid>) -> PyResult<PyNode> {
    r.map(|node| PyNode { node }).map_err(invalid)
}

/// The fall-off named `name` (`"wyvill"` or `"soft"`).
fn falloff(name: &str) -> PyResult<Falloff> {
    match name.to_ascii_lowercase().as_str() {
        "wyvill" => Ok(Falloff::Wyvill),
        "soft" => Ok(Falloff::Soft),
        _ => Err(errors::argument(format!(
            "unknown fall-off '{name}' (expected 'wyvill' or 'soft')"
        ))),
    }
}

/// A primitive with the optional attributes every primitive constructor takes.
fn primitive(
    r: Result<Node, Invalid>,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    fall: Option<&str>,
) -> PyResult<PyNode> {
    let mut n = r.map_err(invalid)?;
    if let Some(c) = color {
        n = n.try_with_color(c).map_err(invalid)?;
    }
    if let Some(p) = part {
        n = n.with_part(p);
    }
    if let Some(s) = strength {
        n = n.try_with_strength(s).map_err(invalid)?;
    }
    if let Some(f) = fall {
        n = n.with_falloff(falloff(f)?);
    }
    Ok(PyNode { node: n })
}

/// The children of an operator given as `f(a, b, …)` or `f([a, b, …])`.
fn children(args: &Bound<'_, PyTuple>, what: &str) -> PyResult<Vec<Node>> {
    let items: Vec<Bound<'_, PyAny>> =
        if args.len() == 1 && !args.get_item(0)?.is_instance_of::<PyNode>() {
            args.get_item(0)?.try_iter()?.collect::<PyResult<_>>()?
        } else {
            args.iter().collect()
        };
    if items.is_empty() {
        return Err(errors::argument(format!("{what} needs at least one child")));
    }
    if items.len() > MAX_CHILDREN {
        return Err(errors::argument(format!(
            "{what} takes at most {MAX_CHILDREN} children, got {}",
            items.len()
        )));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            it.extract::<PyRef<'_, PyNode>>()
                .map(|n| n.node.clone())
                .map_err(|_| {
                    pyo3::exceptions::PyTypeError::new_err(format!(
                        "{what}: child {i} is a {}, not a whorl.Node",
                        it.get_type()
                            .name()
                            .map(|n| n.to_string())
                            .unwrap_or_else(|_| "?".into())
                    ))
                })
        })
        .collect()
}

/// A point primitive at `center` with visible radius `radius`.
#[pyfunction]
#[pyo3(signature = (center, radius, *, color=None, part=None, strength=None, falloff=None))]
pub fn point(
    center: [f64; 3],
    radius: f64,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    falloff: Option<&str>,
) -> PyResult<PyNode> {
    primitive(
        Node::try_point(center, radius),
        color,
        part,
        strength,
        falloff,
    )
}

/// A segment primitive from `a` to `b` (a capsule of visible radius `radius`).
#[pyfunction]
#[pyo3(signature = (a, b, radius, *, color=None, part=None, strength=None, falloff=None))]
pub fn segment(
    a: [f64; 3],
    b: [f64; 3],
    radius: f64,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    falloff: Option<&str>,
) -> PyResult<PyNode> {
    primitive(
        Node::try_segment(a, b, radius),
        color,
        part,
        strength,
        falloff,
    )
}

/// A tapered segment: visible radius `radius_a` at `a`, `radius_b` at `b`.
#[pyfunction]
#[pyo3(signature = (a, b, radius_a, radius_b, *, color=None, part=None, strength=None, falloff=None))]
#[allow(clippy::too_many_arguments)]
pub fn tapered_segment(
    a: [f64; 3],
    b: [f64; 3],
    radius_a: f64,
    radius_b: f64,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    falloff: Option<&str>,
) -> PyResult<PyNode> {
    primitive(
        Node::try_tapered_segment(a, b, radius_a, radius_b),
        color,
        part,
        strength,
        falloff,
    )
}

/// A solid cone: base disc of radius `base_radius` at `base`, tip at `apex`.
#[pyfunction]
#[pyo3(signature = (base, apex, base_radius, radius, *, color=None, part=None, strength=None, falloff=None))]
#[allow(clippy::too_many_arguments)]
pub fn cone(
    base: [f64; 3],
    apex: [f64; 3],
    base_radius: f64,
    radius: f64,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    falloff: Option<&str>,
) -> PyResult<PyNode> {
    primitive(
        Node::try_cone(base, apex, base_radius, radius),
        color,
        part,
        strength,
        falloff,
    )
}

/// A circle (ring) primitive: its surface is a torus of tube radius `radius`.
#[pyfunction]
#[pyo3(signature = (center, normal, ring_radius, radius, *, color=None, part=None, strength=None, falloff=None))]
#[allow(clippy::too_many_arguments)]
pub fn circle(
    center: [f64; 3],
    normal: [f64; 3],
    ring_radius: f64,
    radius: f64,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    falloff: Option<&str>,
) -> PyResult<PyNode> {
    primitive(
        Node::try_circle(center, normal, ring_radius, radius),
        color,
        part,
        strength,
        falloff,
    )
}

/// A flat disc primitive.
#[pyfunction]
#[pyo3(signature = (center, normal, disc_radius, radius, *, color=None, part=None, strength=None, falloff=None))]
#[allow(clippy::too_many_arguments)]
pub fn disc(
    center: [f64; 3],
    normal: [f64; 3],
    disc_radius: f64,
    radius: f64,
    color: Option<[f64; 3]>,
    part: Option<i32>,
    strength: Option<f64>,
    falloff: Option<&str>,
) -> PyResult<PyNode> {
    primitive(
        Node::try_disc(center, normal, disc_radius, radius),
        color,
        part,
        strength,
        falloff,
    )
}

/// The blend Σ (sum of fields) of the children.
#[pyfunction]
#[pyo3(signature = (*children))]
pub fn blend(children: &Bound<'_, PyTuple>) -> PyResult<PyNode> {
    Ok(PyNode {
        node: Node::blend(self::children(children, "blend")?),
    })
}

/// The union ∪ (max of fields) of the children.
#[pyfunction]
#[pyo3(signature = (*children))]
pub fn union(children: &Bound<'_, PyTuple>) -> PyResult<PyNode> {
    Ok(PyNode {
        node: Node::union(self::children(children, "union")?),
    })
}

/// The intersection ∩ (min of fields) of the children.
#[pyfunction]
#[pyo3(signature = (*children))]
pub fn intersection(children: &Bound<'_, PyTuple>) -> PyResult<PyNode> {
    Ok(PyNode {
        node: Node::intersection(self::children(children, "intersection")?),
    })
}

/// The first child minus all the others.
#[pyfunction]
#[pyo3(signature = (*children))]
pub fn difference(children: &Bound<'_, PyTuple>) -> PyResult<PyNode> {
    Ok(PyNode {
        node: Node::difference(self::children(children, "difference")?),
    })
}

/// The super-elliptic blend ⊕n, n in [1, 64] (1: the sum; large n: near the union).
#[pyfunction]
#[pyo3(signature = (n, *children))]
pub fn super_blend(n: f64, children: &Bound<'_, PyTuple>) -> PyResult<PyNode> {
    wrap(Node::try_super_blend(
        n,
        self::children(children, "super_blend")?,
    ))
}

/// The controlled blend: the union of the sums of the groups (lists of 0-based child
/// indices); a child in no group is a group of its own.
#[pyfunction]
#[pyo3(signature = (groups, *children))]
pub fn controlled(groups: Vec<Vec<usize>>, children: &Bound<'_, PyTuple>) -> PyResult<PyNode> {
    wrap(Node::try_controlled(
        groups,
        self::children(children, "controlled")?,
    ))
}

#[pymethods]
impl PyNode {
    /// The node moved by `offset`.
    fn translate(&self, offset: [f64; 3]) -> PyResult<PyNode> {
        wrap(self.node.clone().try_translate(offset))
    }

    /// The node scaled about the origin by per-axis `factors` (or one factor for all).
    fn scale(&self, factors: &Bound<'_, PyAny>) -> PyResult<PyNode> {
        let f: [f64; 3] = match factors.extract::<f64>() {
            Ok(s) => [s; 3],
            Err(_) => factors.extract()?,
        };
        wrap(self.node.clone().try_scale(f))
    }

    /// The node rotated by `degrees` about `axis` through the origin (right-hand rule).
    fn rotate(&self, degrees: f64, axis: [f64; 3]) -> PyResult<PyNode> {
        wrap(self.node.clone().try_rotate(degrees, axis))
    }

    /// The node mapped by an invertible affine map, 3 rows of 4 (x' = M·x + t).
    fn transform(&self, matrix: [[f64; 4]; 3]) -> PyResult<PyNode> {
        wrap(self.node.clone().try_transform(matrix))
    }

    /// The node twisted about y by `degrees_per_unit` of height.
    fn twist(&self, degrees_per_unit: f64) -> PyResult<PyNode> {
        wrap(self.node.clone().try_twist(degrees_per_unit))
    }

    /// The node tapered along +y by the amounts `x` and `z` (≥ 0).
    #[pyo3(signature = (x, z=None))]
    fn taper(&self, x: f64, z: Option<f64>) -> PyResult<PyNode> {
        wrap(self.node.clone().try_taper(x, z.unwrap_or(x)))
    }

    /// The node bent by `degrees` (within ±180) about z over `distance` along +x.
    fn bend(&self, degrees: f64, distance: f64) -> PyResult<PyNode> {
        wrap(self.node.clone().try_bend(degrees, distance))
    }

    /// A field-interpolated texture over the node: every primitive takes its colour from
    /// `texture` at its own skeleton coordinates (u, v).
    #[pyo3(signature = (texture, *, repeat=(1.0, 1.0), offset=(0.0, 0.0)))]
    fn texture_f(
        &self,
        texture: &PyTexture,
        repeat: (f64, f64),
        offset: (f64, f64),
    ) -> PyResult<PyNode> {
        let n = self.node.clone().texture_f(texture.texture.clone());
        textured(n, repeat, offset)
    }

    /// A gradient-interpolated texture over the node: (u, v) from following the field's
    /// gradient to the `support` surface.
    #[pyo3(signature = (texture, support, *, repeat=(1.0, 1.0), offset=(0.0, 0.0)))]
    fn texture_g(
        &self,
        texture: &PyTexture,
        support: &PySupport,
        repeat: (f64, f64),
        offset: (f64, f64),
    ) -> PyResult<PyNode> {
        let n = self
            .node
            .clone()
            .texture_g(texture.texture.clone(), support.support.clone());
        textured(n, repeat, offset)
    }

    /// The primitive with linear RGB colour `rgb` in [0, 1] (operators are returned as they are).
    fn with_color(&self, rgb: [f64; 3]) -> PyResult<PyNode> {
        wrap(self.node.clone().try_with_color(rgb))
    }

    /// The primitive with part id `part`.
    fn with_part(&self, part: i32) -> PyNode {
        PyNode {
            node: self.node.clone().with_part(part),
        }
    }

    /// The primitive with field strength `strength` (> 0).
    fn with_strength(&self, strength: f64) -> PyResult<PyNode> {
        wrap(self.node.clone().try_with_strength(strength))
    }

    /// The primitive with the fall-off `"wyvill"` or `"soft"`.
    fn with_falloff(&self, name: &str) -> PyResult<PyNode> {
        Ok(PyNode {
            node: self.node.clone().with_falloff(falloff(name)?),
        })
    }

    /// The node's kind as scene files name it (`"Primitive"`, `"Blend"`, …).
    #[getter]
    fn kind(&self) -> &'static str {
        self.node.kind_name()
    }

    /// The children (empty for a primitive).
    #[getter]
    fn children(&self) -> Vec<PyNode> {
        self.node
            .children()
            .iter()
            .map(|c| PyNode { node: c.clone() })
            .collect()
    }

    /// Nodes in the tree, this one included.
    fn count(&self) -> usize {
        self.node.count()
    }

    /// Primitives in the tree.
    fn primitive_count(&self) -> usize {
        self.node.primitive_count()
    }

    /// The tree as the text of a `.ron` scene file.
    fn to_ron(&self) -> String {
        Scene {
            name: String::new(),
            root: self.node.clone(),
        }
        .to_ron()
    }

    fn __repr__(&self) -> String {
        format!(
            "whorl.Node({}, {} nodes, {} primitives)",
            self.node.kind_name(),
            self.node.count(),
            self.node.primitive_count()
        )
    }
}

fn textured(n: Node, repeat: (f64, f64), offset: (f64, f64)) -> PyResult<PyNode> {
    wrap(n.try_with_uv([repeat.0, repeat.1], [offset.0, offset.1]))
}

/// A 2D texture on the unit square (periodic in u and v), for `Node.texture_f` and
/// `Node.texture_g`. Make one with the static constructors.
#[pyclass(frozen, name = "Texture", module = "whorl")]
#[derive(Clone)]
pub struct PyTexture {
    pub texture: Texture,
}

fn color(rgb: [f64; 3], what: &str) -> PyResult<Color> {
    Color::try_from(rgb).map_err(|e| errors::argument(format!("{what}: {}", e.0)))
}

fn positive(v: f64, what: &str) -> PyResult<Positive> {
    Positive::try_from(v).map_err(|e| errors::argument(format!("{what}: {}", e.0)))
}

fn finite(v: f64, what: &str) -> PyResult<Finite> {
    Finite::try_from(v).map_err(|e| errors::argument(format!("{what}: {}", e.0)))
}

fn checked(texture: Texture) -> PyResult<PyTexture> {
    texture.check().map_err(invalid)?;
    Ok(PyTexture { texture })
}

#[pymethods]
impl PyTexture {
    /// One colour.
    #[staticmethod]
    fn solid(rgb: [f64; 3]) -> PyResult<PyTexture> {
        checked(Texture::Solid {
            color: color(rgb, "the colour")?,
        })
    }

    /// `count` stripes across u: the first `width` of each period is `b`, the rest `a`.
    #[staticmethod]
    #[pyo3(signature = (count, a, b, width=0.5))]
    fn stripes(count: f64, a: [f64; 3], b: [f64; 3], width: f64) -> PyResult<PyTexture> {
        checked(Texture::Stripes {
            count: positive(count, "the stripe count")?,
            width: finite(width, "the stripe width")?,
            a: color(a, "colour a")?,
            b: color(b, "colour b")?,
        })
    }

    /// `count` bands across v (along a segment: lines along its length).
    #[staticmethod]
    #[pyo3(signature = (count, a, b, width=0.5))]
    fn bands(count: f64, a: [f64; 3], b: [f64; 3], width: f64) -> PyResult<PyTexture> {
        checked(Texture::Bands {
            count: positive(count, "the band count")?,
            width: finite(width, "the band width")?,
            a: color(a, "colour a")?,
            b: color(b, "colour b")?,
        })
    }

    /// A checkerboard of `u` × `v` cells.
    #[staticmethod]
    fn checker(u: f64, v: f64, a: [f64; 3], b: [f64; 3]) -> PyResult<PyTexture> {
        checked(Texture::Checker {
            u: positive(u, "the cells along u")?,
            v: positive(v, "the cells along v")?,
            a: color(a, "colour a")?,
            b: color(b, "colour b")?,
        })
    }

    /// Round spots of colour `b` on `a`, one per cell of a `u` × `v` grid, jittered by `seed`.
    #[staticmethod]
    #[pyo3(signature = (u, v, radius, a, b, seed=0))]
    fn spots(
        u: f64,
        v: f64,
        radius: f64,
        a: [f64; 3],
        b: [f64; 3],
        seed: u64,
    ) -> PyResult<PyTexture> {
        checked(Texture::Spots {
            u: positive(u, "the cells along u")?,
            v: positive(v, "the cells along v")?,
            radius: positive(radius, "the spot radius")?,
            seed,
            a: color(a, "colour a")?,
            b: color(b, "colour b")?,
        })
    }

    /// Periodic value noise on a `u` × `v` lattice, `octaves` (1 to 8) octaves, mixing `a`
    /// (0) to `b` (1).
    #[staticmethod]
    #[pyo3(signature = (u, v, a, b, octaves=1, seed=0))]
    fn noise(
        u: f64,
        v: f64,
        a: [f64; 3],
        b: [f64; 3],
        octaves: u32,
        seed: u64,
    ) -> PyResult<PyTexture> {
        checked(Texture::Noise {
            u: positive(u, "the cells along u")?,
            v: positive(v, "the cells along v")?,
            octaves,
            seed,
            a: color(a, "colour a")?,
            b: color(b, "colour b")?,
        })
    }

    /// The channel-wise product of two textures.
    #[staticmethod]
    fn product(a: &PyTexture, b: &PyTexture) -> PyTexture {
        PyTexture {
            texture: Texture::Product(Box::new(a.texture.clone()), Box::new(b.texture.clone())),
        }
    }

    /// A PNG or EXR image, read now.
    #[staticmethod]
    fn image(py: Python<'_>, path: std::path::PathBuf) -> PyResult<PyTexture> {
        let t = py
            .detach(|| Texture::image(&path))
            .map_err(|e| errors::argument(format!("cannot read the texture image: {e}")))?;
        Ok(PyTexture { texture: t })
    }

    fn __repr__(&self) -> String {
        let kind = match &self.texture {
            Texture::Solid { .. } => "solid",
            Texture::Stripes { .. } => "stripes",
            Texture::Bands { .. } => "bands",
            Texture::Checker { .. } => "checker",
            Texture::Spots { .. } => "spots",
            Texture::Noise { .. } => "noise",
            Texture::Product(..) => "product",
            Texture::Image { .. } => "image",
        };
        format!("whorl.Texture({kind})")
    }
}

/// The support surface of a gradient-interpolated texture (`Node.texture_g`).
#[pyclass(frozen, name = "Support", module = "whorl")]
#[derive(Clone)]
pub struct PySupport {
    pub support: Support,
}

#[pymethods]
impl PySupport {
    /// The skeleton of a primitive node (point, segment, circle, …), parameterised as the
    /// primitive's own texture coordinates.
    #[staticmethod]
    fn skeleton(primitive: &PyNode) -> PyResult<PySupport> {
        match &primitive.node {
            Node::Primitive { skeleton, .. } => Ok(PySupport {
                support: Support::Skeleton(skeleton_clone(skeleton)),
            }),
            other => Err(errors::argument(format!(
                "a support skeleton comes from a primitive node, got a {}",
                other.kind_name()
            ))),
        }
    }

    /// The helico-spiral of a shell (axis y, apex at the origin): β in (0, 90) degrees, ρ > 1
    /// the growth of the radius per turn, R₀ > 0, θ in [`from_degrees`, `to_degrees`].
    #[staticmethod]
    #[pyo3(signature = (beta, rho, r0, from_degrees=0.0, to_degrees=3600.0))]
    fn helico_spiral(
        beta: f64,
        rho: f64,
        r0: f64,
        from_degrees: f64,
        to_degrees: f64,
    ) -> PyResult<PySupport> {
        let support = Support::HelicoSpiral {
            beta: finite(beta, "beta")?,
            rho: positive(rho, "rho")?,
            r0: positive(r0, "r0")?,
            from: finite(from_degrees, "from_degrees")?,
            to: finite(to_degrees, "to_degrees")?,
        };
        support.check().map_err(invalid)?;
        Ok(PySupport { support })
    }

    fn __repr__(&self) -> String {
        match &self.support {
            Support::Skeleton(_) => "whorl.Support(skeleton)".into(),
            Support::HelicoSpiral { .. } => "whorl.Support(helico_spiral)".into(),
        }
    }
}

fn skeleton_clone(s: &Skeleton) -> Skeleton {
    s.clone()
}

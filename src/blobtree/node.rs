//! The BlobTree as users build it: a tree of [`Node`]s, serialisable as a RON scene.
//!
//! Every number that must satisfy a rule is held in a validating type ([`Radius`],
//! [`Positive`], [`Finite`], [`Vector`], [`Direction`]), so a tree that exists is valid: the
//! scene reader reports a violated rule with the line and column where the number stands.
//! Angles are in degrees, as in the chapter. Colours are linear RGB in [0, 1]. Texture nodes
//! hold a [`Texture`] (of [`super::texture`]).

use serde::{Deserialize, Serialize};

use super::falloff::Falloff;
use super::texture::{Support, Texture, Uv};

/// Why a number or a node was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Invalid(pub String);

fn check_finite(v: f64, what: &str) -> Result<f64, Invalid> {
    if v.is_finite() && v.abs() <= 1e9 {
        Ok(v)
    } else {
        Err(Invalid(format!(
            "{what} must be a finite number of magnitude at most 1e9, got {v}"
        )))
    }
}

macro_rules! validated_scalar {
    ($(#[$doc:meta])* $name:ident, $check:expr) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Serialize, Deserialize)]
        #[serde(try_from = "f64", into = "f64")]
        pub struct $name(f64);

        impl TryFrom<f64> for $name {
            type Error = Invalid;
            fn try_from(v: f64) -> Result<Self, Invalid> {
                let check: fn(f64) -> Result<f64, Invalid> = $check;
                check(v).map($name)
            }
        }

        impl From<$name> for f64 {
            fn from(v: $name) -> f64 {
                v.0
            }
        }

        impl $name {
            /// The value.
            pub fn get(self) -> f64 {
                self.0
            }
        }
    };
}

validated_scalar!(
    /// A finite number.
    Finite,
    |v| check_finite(v, "a number")
);
validated_scalar!(
    /// A finite number > 0 (radii, strengths, distances).
    Positive,
    |v| {
        let v = check_finite(v, "a positive number")?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(Invalid(format!("expected a number > 0, got {v}")))
        }
    }
);
validated_scalar!(
    /// A visible radius: finite, > 0.
    Radius,
    |v| {
        let v = check_finite(v, "a radius")?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(Invalid(format!("a radius must be > 0, got {v}")))
        }
    }
);
validated_scalar!(
    /// A finite number ≥ 0 (taper amounts, disc radii).
    NonNegative,
    |v| {
        let v = check_finite(v, "a non-negative number")?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(Invalid(format!("expected a number >= 0, got {v}")))
        }
    }
);
validated_scalar!(
    /// A super-elliptic blend exponent: finite, ≥ 1 (below 1 the blend has no Lipschitz bound).
    Exponent,
    |v| {
        let v = check_finite(v, "a blend exponent")?;
        if (1.0..=64.0).contains(&v) {
            Ok(v)
        } else {
            Err(Invalid(format!(
                "a super-elliptic blend exponent must be in [1, 64], got {v}"
            )))
        }
    }
);
validated_scalar!(
    /// A bend angle in degrees, in [−180, 180] (the inverse bend is single-valued there).
    BendAngle,
    |v| {
        let v = check_finite(v, "a bend angle")?;
        if v.abs() <= 180.0 {
            Ok(v)
        } else {
            Err(Invalid(format!(
                "a bend angle must be within [-180, 180] degrees, got {v}"
            )))
        }
    }
);

/// A point or vector with finite coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 3]", into = "[f64; 3]")]
pub struct Vector(pub(crate) [f64; 3]);

impl TryFrom<[f64; 3]> for Vector {
    type Error = Invalid;
    fn try_from(v: [f64; 3]) -> Result<Self, Invalid> {
        for c in v {
            check_finite(c, "a coordinate")?;
        }
        Ok(Vector(v))
    }
}

impl From<Vector> for [f64; 3] {
    fn from(v: Vector) -> [f64; 3] {
        v.0
    }
}

impl Vector {
    /// The coordinates.
    pub fn get(self) -> [f64; 3] {
        self.0
    }
    pub(crate) fn dvec(self) -> glam::DVec3 {
        glam::DVec3::from_array(self.0)
    }
}

/// A direction: finite, not zero (it is normalised where used).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 3]", into = "[f64; 3]")]
pub struct Direction(pub(crate) [f64; 3]);

impl TryFrom<[f64; 3]> for Direction {
    type Error = Invalid;
    fn try_from(v: [f64; 3]) -> Result<Self, Invalid> {
        let Vector(v) = Vector::try_from(v)?;
        let l = glam::DVec3::from_array(v).length();
        if l > 1e-12 {
            Ok(Direction(v))
        } else {
            Err(Invalid(format!("a direction must not be zero, got {v:?}")))
        }
    }
}

impl From<Direction> for [f64; 3] {
    fn from(v: Direction) -> [f64; 3] {
        v.0
    }
}

impl Direction {
    /// The unit vector.
    pub fn unit(self) -> glam::DVec3 {
        glam::DVec3::from_array(self.0).normalize()
    }
}

/// Per-axis scale factors: finite, none smaller than 1e-9 in magnitude.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 3]", into = "[f64; 3]")]
pub struct ScaleFactors(pub(crate) [f64; 3]);

impl TryFrom<[f64; 3]> for ScaleFactors {
    type Error = Invalid;
    fn try_from(v: [f64; 3]) -> Result<Self, Invalid> {
        let Vector(v) = Vector::try_from(v)?;
        if v.iter().all(|c| c.abs() >= 1e-9) {
            Ok(ScaleFactors(v))
        } else {
            Err(Invalid(format!(
                "scale factors must not be zero, got {v:?}"
            )))
        }
    }
}

impl From<ScaleFactors> for [f64; 3] {
    fn from(v: ScaleFactors) -> [f64; 3] {
        v.0
    }
}

/// An invertible affine map given as 3 rows of 4 (the last column is the translation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[[f64; 4]; 3]", into = "[[f64; 4]; 3]")]
pub struct Matrix(pub(crate) [[f64; 4]; 3]);

impl TryFrom<[[f64; 4]; 3]> for Matrix {
    type Error = Invalid;
    fn try_from(m: [[f64; 4]; 3]) -> Result<Self, Invalid> {
        for row in m {
            for c in row {
                check_finite(c, "a matrix entry")?;
            }
        }
        let a = Matrix(m).affine();
        let det = a.matrix3.determinant();
        let scale =
            a.matrix3.x_axis.length() * a.matrix3.y_axis.length() * a.matrix3.z_axis.length();
        if det.abs() > 1e-12 * scale.max(1e-300) && det.abs() > 1e-27 {
            Ok(Matrix(m))
        } else {
            Err(Invalid(format!(
                "a transform matrix must be invertible, its determinant is {det}"
            )))
        }
    }
}

impl From<Matrix> for [[f64; 4]; 3] {
    fn from(v: Matrix) -> [[f64; 4]; 3] {
        v.0
    }
}

impl Matrix {
    /// The map as a glam affine transform.
    pub fn affine(&self) -> glam::DAffine3 {
        let m = &self.0;
        glam::DAffine3::from_cols(
            glam::DVec3::new(m[0][0], m[1][0], m[2][0]),
            glam::DVec3::new(m[0][1], m[1][1], m[2][1]),
            glam::DVec3::new(m[0][2], m[1][2], m[2][2]),
            glam::DVec3::new(m[0][3], m[1][3], m[2][3]),
        )
    }
}

/// A linear RGB colour, each channel in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 3]", into = "[f64; 3]")]
pub struct Color(pub(crate) [f64; 3]);

impl TryFrom<[f64; 3]> for Color {
    type Error = Invalid;
    fn try_from(v: [f64; 3]) -> Result<Self, Invalid> {
        if v.iter().all(|c| (0.0..=1.0).contains(c)) {
            Ok(Color(v))
        } else {
            Err(Invalid(format!(
                "colour channels must be in [0, 1] (linear RGB), got {v:?}"
            )))
        }
    }
}

impl From<Color> for [f64; 3] {
    fn from(v: Color) -> [f64; 3] {
        v.0
    }
}

impl Color {
    /// The default material colour, a light grey.
    pub const GREY: Color = Color([0.8, 0.8, 0.8]);
    /// The channels.
    pub fn get(self) -> [f64; 3] {
        self.0
    }
}

impl Default for Color {
    fn default() -> Self {
        Color::GREY
    }
}

/// The skeleton of a primitive, in the primitive's own frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Skeleton {
    /// A point.
    Point {
        /// The point.
        center: Vector,
    },
    /// A line segment from `a` to `b` (a cylinder with hemispherical caps).
    Segment {
        /// Start.
        a: Vector,
        /// End.
        b: Vector,
    },
    /// A tapered line: the visible radius varies linearly from the primitive's `radius` at `a`
    /// to `end_radius` at `b`. Reading 1 of docs/math.md §1.3: the surface is exactly the convex
    /// hull of the two end spheres (a round cone), the field a fall-off of its distance.
    TaperedSegment {
        /// Start (visible radius = the primitive's radius).
        a: Vector,
        /// End.
        b: Vector,
        /// Visible radius at `b`.
        end_radius: Radius,
    },
    /// A solid circular cone (the chapter's B_cone: a disc and a height): base disc of radius
    /// `base_radius` centred at `base`, perpendicular to the axis, tip at `apex`.
    Cone {
        /// Centre of the base disc.
        base: Vector,
        /// The tip.
        apex: Vector,
        /// Radius of the base disc (0 makes the cone a segment).
        base_radius: NonNegative,
    },
    /// A circle (a ring; its surface is a torus).
    Circle {
        /// Centre.
        center: Vector,
        /// Normal of the circle's plane.
        normal: Direction,
        /// Radius of the ring.
        ring_radius: Positive,
    },
    /// A flat disc.
    Disc {
        /// Centre.
        center: Vector,
        /// Normal of the disc's plane.
        normal: Direction,
        /// Radius of the disc.
        disc_radius: Positive,
    },
}

/// Controlled blending f_control(groups)(children): docs/math.md §2.5.
///
/// The rule: f = max_k Σ_{i ∈ G_k} f_i, the union of the group sums; a child listed in no
/// group forms a group of its own. Indices are 0-based (the chapter counts from 1). This is
/// continuous everywhere; each child blends smoothly with the children it shares a group with
/// and only unions with the others.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ControlledRaw")]
pub struct Controlled {
    /// The blend groups, each a set of indices into `children`.
    pub(crate) groups: Vec<Vec<usize>>,
    /// The children.
    pub(crate) children: Vec<Node>,
}

#[derive(Deserialize)]
struct ControlledRaw {
    groups: Vec<Vec<usize>>,
    children: Vec<Node>,
}

impl TryFrom<ControlledRaw> for Controlled {
    type Error = Invalid;
    fn try_from(r: ControlledRaw) -> Result<Self, Invalid> {
        Controlled::new(r.groups, r.children)
    }
}

impl Controlled {
    /// A controlled blend; fails if a group is empty or names a child that does not exist.
    pub fn new(groups: Vec<Vec<usize>>, children: Vec<Node>) -> Result<Controlled, Invalid> {
        if children.is_empty() {
            return Err(Invalid(
                "a controlled blend needs at least one child".into(),
            ));
        }
        for (k, g) in groups.iter().enumerate() {
            if g.is_empty() {
                return Err(Invalid(format!("blend group {k} is empty")));
            }
            if let Some(&i) = g.iter().find(|&&i| i >= children.len()) {
                return Err(Invalid(format!(
                    "blend group {k} names child {i}, but there are only {} children (indices are 0-based)",
                    children.len()
                )));
            }
        }
        Ok(Controlled { groups, children })
    }

    /// The blend groups.
    pub fn groups(&self) -> &[Vec<usize>] {
        &self.groups
    }

    /// The children.
    pub fn children(&self) -> &[Node] {
        &self.children
    }
}

/// The number of children an n-ary operator may have at the most.
pub const MAX_CHILDREN: usize = 1 << 20;

/// A BlobTree node. Leaves are primitives; the rest are operators.
///
/// Fields that are optional in a scene file have the defaults shown. Transforms and warps map
/// the *shape*: `Translate { offset }` moves the child by `offset`; evaluation applies the
/// inverse map to the query point (docs/math.md §2.7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Node {
    /// A skeletal primitive.
    Primitive {
        /// Its skeleton.
        skeleton: Skeleton,
        /// Visible radius r: a lone primitive's surface lies at distance r from the skeleton
        /// (at strength 1). R = r / u_iso is its radius of influence.
        radius: Radius,
        /// Multiplies the field (default 1).
        #[serde(default = "one", skip_serializing_if = "is_one")]
        strength: Positive,
        /// The fall-off filter (default Wyvill).
        #[serde(default, skip_serializing_if = "is_default")]
        falloff: Falloff,
        /// Linear RGB colour (default light grey).
        #[serde(default, skip_serializing_if = "is_default")]
        color: Color,
        /// Part id (default 0): which part of a model the primitive belongs to.
        #[serde(default, skip_serializing_if = "is_default")]
        part: i32,
    },
    /// Union ∪: max of the children.
    Union {
        /// At least one child.
        children: Vec<Node>,
    },
    /// Intersection ∩: min of the children.
    Intersection {
        /// At least one child.
        children: Vec<Node>,
    },
    /// Difference: the first child minus all the others, min(f₀, 1 − max_{j≥1} f_j).
    Difference {
        /// At least one child; the first is the base.
        children: Vec<Node>,
    },
    /// Blend Σ: the sum of the children.
    Blend {
        /// At least one child.
        children: Vec<Node>,
    },
    /// Super-elliptic (Ricci) blend ⊕n: (Σ f_i^n)^(1/n).
    SuperBlend {
        /// The exponent n ≥ 1 (n = 1 is the sum, large n approaches the union).
        n: Exponent,
        /// At least one child.
        children: Vec<Node>,
    },
    /// Controlled blend by groups.
    Controlled(Controlled),
    /// Translation.
    Translate {
        /// The offset.
        offset: Vector,
        /// The child.
        child: Box<Node>,
    },
    /// Non-uniform scale about the origin.
    Scale {
        /// Per-axis factors.
        factors: ScaleFactors,
        /// The child.
        child: Box<Node>,
    },
    /// Rotation by `degrees` about `axis` through the origin (right-hand rule).
    Rotate {
        /// Angle in degrees.
        degrees: Finite,
        /// Axis direction.
        axis: Direction,
        /// The child.
        child: Box<Node>,
    },
    /// A general invertible affine transform.
    Transform {
        /// 3 rows of 4: x' = M·x + t.
        matrix: Matrix,
        /// The child.
        child: Box<Node>,
    },
    /// Twist about the y-axis: the cross-section at height y turns by `degrees_per_unit`·y.
    Twist {
        /// Twist rate, degrees per unit of y.
        degrees_per_unit: Finite,
        /// The child.
        child: Box<Node>,
    },
    /// Taper along +y: the cross-section at height y ≥ 0 is scaled by 1/(1 + x·y) along x and
    /// 1/(1 + z·y) along z, so the shape narrows toward +y (never flares); y < 0 is unchanged.
    /// These are the chapter's taperX / taperZ amounts.
    Taper {
        /// Amount along x (taperX).
        x: NonNegative,
        /// Amount along z (taperZ).
        z: NonNegative,
        /// The child.
        child: Box<Node>,
    },
    /// Field-interpolated texture f_textF(t)(B) (see [`Texture`](super::Texture)): every
    /// primitive of the child takes its colour from `texture` at its own skeleton coordinates
    /// (u, v); the colours blend by the field contributions. Field and gradient are unchanged.
    TextureF {
        /// The texture.
        texture: Texture,
        /// Scale of (u, v) before the lookup (default (1, 1)).
        #[serde(default = "uv_one", skip_serializing_if = "is_uv_one")]
        repeat: Uv,
        /// Offset of (u, v) after the scale (default (0, 0)).
        #[serde(default = "uv_zero", skip_serializing_if = "is_uv_zero")]
        offset: Uv,
        /// The child.
        child: Box<Node>,
    },
    /// Gradient-interpolated texture f_textG(t)(B) (see [`Texture`](super::Texture)): (u, v) from
    /// following the child's gradient to its support surface, parameterised by `support` in
    /// this node's frame. Field and gradient are unchanged.
    TextureG {
        /// The texture.
        texture: Texture,
        /// The parameterised support (a skeleton or the helico-spiral).
        support: Support,
        /// Scale of (u, v) before the lookup (default (1, 1)).
        #[serde(default = "uv_one", skip_serializing_if = "is_uv_one")]
        repeat: Uv,
        /// Offset of (u, v) after the scale (default (0, 0)).
        #[serde(default = "uv_zero", skip_serializing_if = "is_uv_zero")]
        offset: Uv,
        /// The child.
        child: Box<Node>,
    },
    /// Bend by `degrees` about the z-axis over `distance` units along +x (Barr's bend, docs/math.md
    /// §2.7, relabelled): the part x ∈ [0, distance] curls toward +y (for positive angles) about
    /// an axis parallel to z at y = 1/k, k = angle/distance; x < 0 stays, x > distance continues
    /// rigidly along the bent tangent.
    Bend {
        /// Total bend angle in degrees.
        degrees: BendAngle,
        /// Length of the bent region.
        distance: Positive,
        /// The child.
        child: Box<Node>,
    },
}

fn one() -> Positive {
    Positive(1.0)
}
fn is_one(v: &Positive) -> bool {
    v.0 == 1.0
}
fn uv_one() -> Uv {
    Uv::ONE
}
fn is_uv_one(v: &Uv) -> bool {
    *v == Uv::ONE
}
fn uv_zero() -> Uv {
    Uv::ZERO
}
fn is_uv_zero(v: &Uv) -> bool {
    *v == Uv::ZERO
}
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// Builders: the Rust API for models. Each `try_` builder checks its numbers and returns
/// an [`Invalid`] naming the one refused; use them for numbers that come from users
/// (parameters, options). The builders without `try_` call them and panic on an invalid
/// number: for constants in code only (a zero radius literal is a programmer error).
impl Node {
    fn try_prim(skeleton: Skeleton, radius: f64) -> Result<Node, Invalid> {
        Ok(Node::Primitive {
            skeleton,
            radius: checked(Radius::try_from(radius), "the radius")?,
            strength: Positive(1.0),
            falloff: Falloff::Wyvill,
            color: Color::GREY,
            part: 0,
        })
    }

    /// A point primitive at `center` with visible radius `radius`.
    pub fn try_point(center: [f64; 3], radius: f64) -> Result<Node, Invalid> {
        Node::try_prim(
            Skeleton::Point {
                center: try_vector(center, "the centre")?,
            },
            radius,
        )
    }
    /// [`Node::try_point`] for constants; panics on an invalid number.
    pub fn point(center: [f64; 3], radius: f64) -> Node {
        Node::try_point(center, radius).expect("a valid point")
    }

    /// A segment primitive from `a` to `b`.
    pub fn try_segment(a: [f64; 3], b: [f64; 3], radius: f64) -> Result<Node, Invalid> {
        Node::try_prim(
            Skeleton::Segment {
                a: try_vector(a, "the segment start")?,
                b: try_vector(b, "the segment end")?,
            },
            radius,
        )
    }
    /// [`Node::try_segment`] for constants; panics on an invalid number.
    pub fn segment(a: [f64; 3], b: [f64; 3], radius: f64) -> Node {
        Node::try_segment(a, b, radius).expect("a valid segment")
    }

    /// A tapered segment: visible radius `ra` at `a`, `rb` at `b`.
    pub fn try_tapered_segment(
        a: [f64; 3],
        b: [f64; 3],
        ra: f64,
        rb: f64,
    ) -> Result<Node, Invalid> {
        Node::try_prim(
            Skeleton::TaperedSegment {
                a: try_vector(a, "the segment start")?,
                b: try_vector(b, "the segment end")?,
                end_radius: checked(Radius::try_from(rb), "the end radius")?,
            },
            ra,
        )
    }
    /// [`Node::try_tapered_segment`] for constants; panics on an invalid number.
    pub fn tapered_segment(a: [f64; 3], b: [f64; 3], ra: f64, rb: f64) -> Node {
        Node::try_tapered_segment(a, b, ra, rb).expect("a valid tapered segment")
    }

    /// A solid-cone primitive.
    pub fn try_cone(
        base: [f64; 3],
        apex: [f64; 3],
        base_radius: f64,
        radius: f64,
    ) -> Result<Node, Invalid> {
        Node::try_prim(
            Skeleton::Cone {
                base: try_vector(base, "the cone base")?,
                apex: try_vector(apex, "the cone apex")?,
                base_radius: checked(NonNegative::try_from(base_radius), "the base radius")?,
            },
            radius,
        )
    }
    /// [`Node::try_cone`] for constants; panics on an invalid number.
    pub fn cone(base: [f64; 3], apex: [f64; 3], base_radius: f64, radius: f64) -> Node {
        Node::try_cone(base, apex, base_radius, radius).expect("a valid cone")
    }

    /// A circle primitive (torus).
    pub fn try_circle(
        center: [f64; 3],
        normal: [f64; 3],
        ring_radius: f64,
        radius: f64,
    ) -> Result<Node, Invalid> {
        Node::try_prim(
            Skeleton::Circle {
                center: try_vector(center, "the centre")?,
                normal: checked(Direction::try_from(normal), "the normal")?,
                ring_radius: checked(Positive::try_from(ring_radius), "the ring radius")?,
            },
            radius,
        )
    }
    /// [`Node::try_circle`] for constants; panics on an invalid number.
    pub fn circle(center: [f64; 3], normal: [f64; 3], ring_radius: f64, radius: f64) -> Node {
        Node::try_circle(center, normal, ring_radius, radius).expect("a valid circle")
    }

    /// A disc primitive.
    pub fn try_disc(
        center: [f64; 3],
        normal: [f64; 3],
        disc_radius: f64,
        radius: f64,
    ) -> Result<Node, Invalid> {
        Node::try_prim(
            Skeleton::Disc {
                center: try_vector(center, "the centre")?,
                normal: checked(Direction::try_from(normal), "the normal")?,
                disc_radius: checked(Positive::try_from(disc_radius), "the disc radius")?,
            },
            radius,
        )
    }
    /// [`Node::try_disc`] for constants; panics on an invalid number.
    pub fn disc(center: [f64; 3], normal: [f64; 3], disc_radius: f64, radius: f64) -> Node {
        Node::try_disc(center, normal, disc_radius, radius).expect("a valid disc")
    }

    /// Sets a primitive's colour (no effect on operators).
    pub fn try_with_color(mut self, rgb: [f64; 3]) -> Result<Node, Invalid> {
        if let Node::Primitive { color, .. } = &mut self {
            *color = checked(Color::try_from(rgb), "the colour")?;
        }
        Ok(self)
    }
    /// [`Node::try_with_color`] for constants; panics on an invalid colour.
    pub fn with_color(self, rgb: [f64; 3]) -> Node {
        self.try_with_color(rgb).expect("a valid colour")
    }

    /// Sets a primitive's part id.
    pub fn with_part(mut self, id: i32) -> Node {
        if let Node::Primitive { part, .. } = &mut self {
            *part = id;
        }
        self
    }

    /// Sets a primitive's strength.
    pub fn try_with_strength(mut self, s: f64) -> Result<Node, Invalid> {
        if let Node::Primitive { strength, .. } = &mut self {
            *strength = checked(Positive::try_from(s), "the strength")?;
        }
        Ok(self)
    }
    /// [`Node::try_with_strength`] for constants; panics on an invalid strength.
    pub fn with_strength(self, s: f64) -> Node {
        self.try_with_strength(s).expect("a valid strength")
    }

    /// Sets a primitive's fall-off.
    pub fn with_falloff(mut self, f: Falloff) -> Node {
        if let Node::Primitive { falloff, .. } = &mut self {
            *falloff = f;
        }
        self
    }

    /// Σ of the children.
    pub fn blend(children: Vec<Node>) -> Node {
        Node::Blend { children }
    }
    /// ∪ of the children.
    pub fn union(children: Vec<Node>) -> Node {
        Node::Union { children }
    }
    /// ∩ of the children.
    pub fn intersection(children: Vec<Node>) -> Node {
        Node::Intersection { children }
    }
    /// The first child minus the others.
    pub fn difference(children: Vec<Node>) -> Node {
        Node::Difference { children }
    }
    /// ⊕n of the children.
    pub fn try_super_blend(n: f64, children: Vec<Node>) -> Result<Node, Invalid> {
        Ok(Node::SuperBlend {
            n: checked(Exponent::try_from(n), "the blend exponent")?,
            children,
        })
    }
    /// [`Node::try_super_blend`] for constants; panics on an invalid exponent.
    pub fn super_blend(n: f64, children: Vec<Node>) -> Node {
        Node::try_super_blend(n, children).expect("a valid exponent")
    }
    /// Controlled blend; invalid groups are an error.
    pub fn try_controlled(groups: Vec<Vec<usize>>, children: Vec<Node>) -> Result<Node, Invalid> {
        Ok(Node::Controlled(Controlled::new(groups, children)?))
    }
    /// Controlled blend; panics on invalid groups (use [`Node::try_controlled`] to handle them).
    pub fn controlled(groups: Vec<Vec<usize>>, children: Vec<Node>) -> Node {
        Node::try_controlled(groups, children).expect("blend groups")
    }
    /// Translates the node.
    pub fn try_translate(self, offset: [f64; 3]) -> Result<Node, Invalid> {
        Ok(Node::Translate {
            offset: try_vector(offset, "the offset")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_translate`] for constants; panics on an invalid offset.
    pub fn translate(self, offset: [f64; 3]) -> Node {
        self.try_translate(offset).expect("a valid offset")
    }
    /// Scales the node about the origin.
    pub fn try_scale(self, factors: [f64; 3]) -> Result<Node, Invalid> {
        Ok(Node::Scale {
            factors: checked(ScaleFactors::try_from(factors), "the scale factors")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_scale`] for constants; panics on invalid factors.
    pub fn scale(self, factors: [f64; 3]) -> Node {
        self.try_scale(factors).expect("valid scale factors")
    }
    /// Rotates the node by `degrees` about `axis` (right-hand rule).
    pub fn try_rotate(self, degrees: f64, axis: [f64; 3]) -> Result<Node, Invalid> {
        Ok(Node::Rotate {
            degrees: checked(Finite::try_from(degrees), "the angle")?,
            axis: checked(Direction::try_from(axis), "the axis")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_rotate`] for constants; panics on an invalid angle or axis.
    pub fn rotate(self, degrees: f64, axis: [f64; 3]) -> Node {
        self.try_rotate(degrees, axis).expect("a valid rotation")
    }
    /// Applies an affine map (3 rows of 4).
    pub fn try_transform(self, matrix: [[f64; 4]; 3]) -> Result<Node, Invalid> {
        Ok(Node::Transform {
            matrix: checked(Matrix::try_from(matrix), "the matrix")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_transform`] for constants; panics on an invalid matrix.
    pub fn transform(self, matrix: [[f64; 4]; 3]) -> Node {
        self.try_transform(matrix).expect("a valid matrix")
    }
    /// Twists about y.
    pub fn try_twist(self, degrees_per_unit: f64) -> Result<Node, Invalid> {
        Ok(Node::Twist {
            degrees_per_unit: checked(Finite::try_from(degrees_per_unit), "the twist rate")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_twist`] for constants; panics on an invalid rate.
    pub fn twist(self, degrees_per_unit: f64) -> Node {
        self.try_twist(degrees_per_unit)
            .expect("a valid twist rate")
    }
    /// Tapers along +y with separate x and z amounts.
    pub fn try_taper(self, x: f64, z: f64) -> Result<Node, Invalid> {
        Ok(Node::Taper {
            x: checked(NonNegative::try_from(x), "the taper in x")?,
            z: checked(NonNegative::try_from(z), "the taper in z")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_taper`] for constants; panics on an invalid amount.
    pub fn taper(self, x: f64, z: f64) -> Node {
        self.try_taper(x, z).expect("a valid taper")
    }
    /// Bends by `degrees` about z over `distance` along +x.
    pub fn try_bend(self, degrees: f64, distance: f64) -> Result<Node, Invalid> {
        Ok(Node::Bend {
            degrees: checked(BendAngle::try_from(degrees), "the bend angle")?,
            distance: checked(Positive::try_from(distance), "the bend distance")?,
            child: Box::new(self),
        })
    }
    /// [`Node::try_bend`] for constants; panics on an invalid angle or distance.
    pub fn bend(self, degrees: f64, distance: f64) -> Node {
        self.try_bend(degrees, distance).expect("a valid bend")
    }

    /// Field-interpolated texture over this node (see [`Node::TextureF`]).
    pub fn texture_f(self, texture: Texture) -> Node {
        Node::TextureF {
            texture,
            repeat: Uv::ONE,
            offset: Uv::ZERO,
            child: Box::new(self),
        }
    }

    /// Gradient-interpolated texture over this node (see [`Node::TextureG`]).
    pub fn texture_g(self, texture: Texture, support: Support) -> Node {
        Node::TextureG {
            texture,
            support,
            repeat: Uv::ONE,
            offset: Uv::ZERO,
            child: Box::new(self),
        }
    }

    /// Sets the (u, v) scale and offset of a texture node (no effect on other nodes).
    pub fn try_with_uv(
        mut self,
        repeat_uv: [f64; 2],
        offset_uv: [f64; 2],
    ) -> Result<Node, Invalid> {
        if let Node::TextureF { repeat, offset, .. } | Node::TextureG { repeat, offset, .. } =
            &mut self
        {
            *repeat =
                Uv::try_from(repeat_uv).map_err(|e| Invalid(format!("the texture repeat: {e}")))?;
            *offset =
                Uv::try_from(offset_uv).map_err(|e| Invalid(format!("the texture offset: {e}")))?;
        }
        Ok(self)
    }
    /// [`Node::try_with_uv`] for constants; panics on a non-finite number.
    pub fn with_uv(self, repeat_uv: [f64; 2], offset_uv: [f64; 2]) -> Node {
        self.try_with_uv(repeat_uv, offset_uv)
            .expect("finite repeat and offset")
    }

    /// Reads every image texture of the tree that is not loaded yet, resolving relative
    /// paths against `base`.
    pub fn load_images(
        &mut self,
        base: &std::path::Path,
    ) -> Result<(), super::texture::TextureError> {
        match self {
            Node::TextureF { texture, child, .. } | Node::TextureG { texture, child, .. } => {
                texture.load_images(base)?;
                child.load_images(base)
            }
            Node::Primitive { .. } => Ok(()),
            Node::Union { children }
            | Node::Intersection { children }
            | Node::Difference { children }
            | Node::Blend { children }
            | Node::SuperBlend { children, .. } => {
                children.iter_mut().try_for_each(|c| c.load_images(base))
            }
            Node::Controlled(c) => c.children.iter_mut().try_for_each(|c| c.load_images(base)),
            Node::Translate { child, .. }
            | Node::Scale { child, .. }
            | Node::Rotate { child, .. }
            | Node::Transform { child, .. }
            | Node::Twist { child, .. }
            | Node::Taper { child, .. }
            | Node::Bend { child, .. } => child.load_images(base),
        }
    }

    /// The number of nodes in the tree (this one included).
    pub fn count(&self) -> usize {
        1 + self.children().iter().map(|c| c.count()).sum::<usize>()
    }

    /// The number of primitives in the tree.
    pub fn primitive_count(&self) -> usize {
        match self {
            Node::Primitive { .. } => 1,
            _ => self.children().iter().map(|c| c.primitive_count()).sum(),
        }
    }

    /// The children of an operator (empty for a primitive).
    pub fn children(&self) -> &[Node] {
        match self {
            Node::Primitive { .. } => &[],
            Node::Union { children }
            | Node::Intersection { children }
            | Node::Difference { children }
            | Node::Blend { children }
            | Node::SuperBlend { children, .. } => children,
            Node::Controlled(c) => &c.children,
            Node::Translate { child, .. }
            | Node::Scale { child, .. }
            | Node::Rotate { child, .. }
            | Node::Transform { child, .. }
            | Node::Twist { child, .. }
            | Node::Taper { child, .. }
            | Node::Bend { child, .. }
            | Node::TextureF { child, .. }
            | Node::TextureG { child, .. } => std::slice::from_ref(child),
        }
    }

    /// Checks the rules the types cannot hold: operators have children (at most
    /// [`MAX_CHILDREN`]). Returns the first violation with the path to the node.
    pub fn check_structure(&self) -> Result<(), Invalid> {
        self.find_structure_error().map_or(Ok(()), |(_, e)| Err(e))
    }

    /// The first violation of [`Node::check_structure`]'s rules (depth first, children in
    /// order) with the child indices from this node down to the offending one.
    pub fn find_structure_error(&self) -> Option<(Vec<usize>, Invalid)> {
        fn walk(n: &Node, path: &mut Vec<String>, at: &mut Vec<usize>) -> Result<(), Invalid> {
            let kind = n.kind_name();
            let kids = n.children();
            if !matches!(n, Node::Primitive { .. }) && kids.is_empty() {
                return Err(Invalid(format!(
                    "{} at {}: an operator needs at least one child",
                    kind,
                    if path.is_empty() {
                        "the root".to_string()
                    } else {
                        path.join("/")
                    }
                )));
            }
            let texture_rule = match n {
                Node::TextureF { texture, .. } => texture.check(),
                Node::TextureG {
                    texture, support, ..
                } => texture.check().and_then(|()| support.check()),
                _ => Ok(()),
            };
            if let Err(e) = texture_rule {
                return Err(Invalid(format!(
                    "{} at {}: {}",
                    kind,
                    if path.is_empty() {
                        "the root".to_string()
                    } else {
                        path.join("/")
                    },
                    e.0
                )));
            }
            if kids.len() > MAX_CHILDREN {
                return Err(Invalid(format!(
                    "{kind}: more than {MAX_CHILDREN} children"
                )));
            }
            for (i, c) in kids.iter().enumerate() {
                path.push(format!("{kind}[{i}]"));
                at.push(i);
                walk(c, path, at)?;
                at.pop();
                path.pop();
            }
            Ok(())
        }
        let mut at = Vec::new();
        walk(self, &mut Vec::new(), &mut at).err().map(|e| (at, e))
    }

    /// The variant's name, as written in scene files.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Node::Primitive { .. } => "Primitive",
            Node::Union { .. } => "Union",
            Node::Intersection { .. } => "Intersection",
            Node::Difference { .. } => "Difference",
            Node::Blend { .. } => "Blend",
            Node::SuperBlend { .. } => "SuperBlend",
            Node::Controlled(_) => "Controlled",
            Node::Translate { .. } => "Translate",
            Node::Scale { .. } => "Scale",
            Node::Rotate { .. } => "Rotate",
            Node::Transform { .. } => "Transform",
            Node::Twist { .. } => "Twist",
            Node::Taper { .. } => "Taper",
            Node::Bend { .. } => "Bend",
            Node::TextureF { .. } => "TextureF",
            Node::TextureG { .. } => "TextureG",
        }
    }
}

fn try_vector(v: [f64; 3], what: &str) -> Result<Vector, Invalid> {
    checked(Vector::try_from(v), what)
}

/// `r` with the refused number's role named in front of the reason.
fn checked<T>(r: Result<T, Invalid>, what: &str) -> Result<T, Invalid> {
    r.map_err(|e| Invalid(format!("{what}: {}", e.0)))
}

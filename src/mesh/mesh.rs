//! [`Mesh`]: an indexed triangle mesh with per-vertex attributes.

/// An indexed triangle mesh in world coordinates.
///
/// `normals` has one entry per vertex (unit length); `colors` (linear RGB) and `parts` are
/// either empty or have one entry per vertex. Triangles are wound counter-clockwise seen
/// from outside: `(b − a) × (c − a)` points out of the solid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions (world units).
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, pointing out of the solid (towards increasing φ).
    pub normals: Vec<[f32; 3]>,
    /// Linear RGB vertex colours, or empty.
    pub colors: Vec<[f32; 3]>,
    /// Part id per vertex, or empty.
    pub parts: Vec<i32>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Whether the mesh has no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Whether the mesh carries vertex colours.
    pub fn has_colors(&self) -> bool {
        !self.colors.is_empty()
    }

    /// Whether the mesh carries part ids.
    pub fn has_parts(&self) -> bool {
        !self.parts.is_empty()
    }

    /// The axis-aligned bounds of the vertices, `None` for no vertex.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }

    /// Moves every vertex by `offset` (e.g. a grid transform's origin).
    pub fn translate(&mut self, offset: [f64; 3]) {
        if offset == [0.0; 3] {
            return;
        }
        for p in &mut self.positions {
            for a in 0..3 {
                p[a] = (p[a] as f64 + offset[a]) as f32;
            }
        }
    }

    /// Whether the attribute arrays have consistent lengths and every index is in range.
    pub fn is_consistent(&self) -> bool {
        let n = self.positions.len();
        self.normals.len() == n
            && (self.colors.is_empty() || self.colors.len() == n)
            && (self.parts.is_empty() || self.parts.len() == n)
            && self.triangles.iter().flatten().all(|&i| (i as usize) < n)
    }

    /// The signed volume enclosed (positive for an outward-wound closed mesh), by the
    /// divergence theorem, accumulated in f64.
    pub fn signed_volume(&self) -> f64 {
        let p = |i: u32| self.positions[i as usize].map(f64::from);
        self.triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
                let cx = [
                    b[1] * c[2] - b[2] * c[1],
                    b[2] * c[0] - b[0] * c[2],
                    b[0] * c[1] - b[1] * c[0],
                ];
                (a[0] * cx[0] + a[1] * cx[1] + a[2] * cx[2]) / 6.0
            })
            .sum()
    }

    /// The total surface area.
    pub fn area(&self) -> f64 {
        let p = |i: u32| self.positions[i as usize].map(f64::from);
        self.triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let n = [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ];
                0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
            })
            .sum()
    }
}

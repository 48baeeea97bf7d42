//! Topology and geometry checks of a triangle mesh: what "closed, manifold, consistently
//! oriented" means, measured. Used by the tests and by `whorl mesh` to report on its output.

use super::mesh::Mesh;

/// What [`check`] found. A closed, oriented 2-manifold has `boundary_edges`,
/// `nonmanifold_edges`, `misoriented_edges`, `nonmanifold_vertices`, `unused_vertices` and
/// `degenerate_triangles` all zero; then `euler == 2 · (components − genus)`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeshReport {
    /// Vertices.
    pub vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Triangles.
    pub triangles: usize,
    /// Edges in exactly one triangle.
    pub boundary_edges: usize,
    /// Edges in three or more triangles.
    pub nonmanifold_edges: usize,
    /// Edges in two triangles that run it the same way (inconsistent winding).
    pub misoriented_edges: usize,
    /// Vertices whose triangles do not form a single fan (a disk).
    pub nonmanifold_vertices: usize,
    /// Vertices in no triangle.
    pub unused_vertices: usize,
    /// Triangles with a repeated vertex or zero area (in f64 from the f32 positions).
    pub degenerate_triangles: usize,
    /// Connected components (by shared vertices).
    pub components: usize,
    /// V − E + F, counting only used vertices.
    pub euler: i64,
    /// Signed enclosed volume (positive when wound outward).
    pub signed_volume: f64,
    /// Surface area.
    pub area: f64,
}

impl MeshReport {
    /// Whether the mesh is a closed, consistently oriented 2-manifold without degenerate
    /// triangles.
    pub fn is_closed_manifold(&self) -> bool {
        self.boundary_edges == 0
            && self.nonmanifold_edges == 0
            && self.misoriented_edges == 0
            && self.nonmanifold_vertices == 0
            && self.unused_vertices == 0
            && self.degenerate_triangles == 0
    }

    /// The total genus, `components − euler / 2`, for a closed orientable manifold.
    pub fn genus(&self) -> i64 {
        self.components as i64 - self.euler / 2
    }
}

/// Checks `mesh` (see [`MeshReport`]). O(T log T).
pub fn check(mesh: &Mesh) -> MeshReport {
    let nv = mesh.positions.len();
    let tris = &mesh.triangles;
    let mut r = MeshReport {
        vertices: nv,
        triangles: tris.len(),
        signed_volume: mesh.signed_volume(),
        area: mesh.area(),
        ..Default::default()
    };
    // Degenerate triangles.
    let p = |i: u32| mesh.positions[i as usize].map(f64::from);
    for t in tris {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            r.degenerate_triangles += 1;
            continue;
        }
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        if n[0] == 0.0 && n[1] == 0.0 && n[2] == 0.0 {
            r.degenerate_triangles += 1;
        }
    }
    // Edges: (min, max, forward?) sorted.
    let mut half: Vec<(u32, u32, bool)> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            half.push((a.min(b), a.max(b), a < b));
        }
    }
    half.sort_unstable();
    let mut i = 0;
    while i < half.len() {
        let mut j = i;
        while j < half.len() && half[j].0 == half[i].0 && half[j].1 == half[i].1 {
            j += 1;
        }
        r.edges += 1;
        match j - i {
            1 => r.boundary_edges += 1,
            2 => {
                if half[i].2 == half[i + 1].2 {
                    r.misoriented_edges += 1;
                }
            }
            _ => r.nonmanifold_edges += 1,
        }
        i = j;
    }
    // Vertex fans: the link edges (b → c opposite a) of each vertex must form one cycle.
    let mut link: Vec<(u32, u32, u32)> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        for k in 0..3 {
            link.push((t[k], t[(k + 1) % 3], t[(k + 2) % 3]));
        }
    }
    link.sort_unstable();
    let mut used = vec![false; nv];
    let mut i = 0;
    while i < link.len() {
        let v = link[i].0;
        let mut j = i;
        while j < link.len() && link[j].0 == v {
            j += 1;
        }
        used[v as usize] = true;
        if !is_single_cycle(&link[i..j]) {
            r.nonmanifold_vertices += 1;
        }
        i = j;
    }
    r.unused_vertices = used.iter().filter(|&&u| !u).count();
    let used_count = nv - r.unused_vertices;
    r.euler = used_count as i64 - r.edges as i64 + tris.len() as i64;
    // Components by union-find over triangle vertices.
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for t in tris {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    r.components = (0..nv as u32)
        .filter(|&v| used[v as usize] && find(&mut parent, v) == v)
        .count();
    r
}

/// Whether directed link edges `(v, from, to)` (sorted by `from`) form one cycle.
fn is_single_cycle(edges: &[(u32, u32, u32)]) -> bool {
    let n = edges.len();
    if n < 3 {
        return false;
    }
    // Each `from` once (sorted, so adjacent duplicates), then follow.
    if edges.windows(2).any(|w| w[0].1 == w[1].1) {
        return false;
    }
    let next = |x: u32| {
        edges
            .binary_search_by_key(&x, |e| e.1)
            .ok()
            .map(|k| edges[k].2)
    };
    let start = edges[0].1;
    let mut x = start;
    for step in 1..=n {
        match next(x) {
            Some(y) if y == start => return step == n,
            Some(y) => x = y,
            None => return false,
        }
    }
    false
}

//! The cube's geometry and the marching-cubes case table, generated from one rule rather than
//! typed in.
//!
//! # Numbering
//! - Corner `k` (0..8) of a cell with minimum corner `c` is `c + (k & 1, k >> 1 & 1, k >> 2 & 1)`.
//! - Edge `e` (0..12) is `(lower corner, axis)`: 0..4 along x from corners 0, 2, 4, 6; 4..8
//!   along y from 0, 1, 4, 5; 8..12 along z from 0, 1, 2, 3.
//! - Face `f` (0..6) is `2 * axis + side`: the corners with that coordinate equal to `side`.
//!   Its corners are listed in a *canonical* cyclic order, by the two other axes `u < w`:
//!   `(u, w) = (0,0), (1,0), (1,1), (0,1)`. Two cells that share a face list its corners
//!   in the same order, so both take the same decision on it.
//!
//! # The rule
//! A corner is inside when φ < iso. On each face the sign changes give 0, 2 or 4 crossed
//! edges: 2 give one segment; 4 (an *ambiguous* face, inside corners on a diagonal) give two,
//! and which two depends only on the face's four values (the asymptotic decider,
//! [`connects_inside`]). Segments are directed as the boundary of the inside part of the
//! cube's surface (inside on the left seen from outside the cube), so each crossed edge has
//! one segment leaving it and one arriving: they form disjoint cycles, and the segment on a
//! shared face is run one way by each of its two cells.
//!
//! Each cycle becomes a polygon, triangulated so that every mesh edge lies in exactly two
//! triangles. A segment is in one triangle of each of the two cells of its face. A diagonal
//! between two vertices with no common face can belong to this cell only, so it is always
//! allowed. A diagonal joining two vertices of one face could also be a diagonal of the cell
//! across that face, which would give an edge of four triangles; it is allowed only on the
//! cell's *upper* faces (side 1), which the cell across sees as lower faces. Among the allowed
//! triangulations the table holds the one with fewest same-face diagonals, then least area
//! (on edge midpoints), which avoids folds. A few cycles of the most ambiguous cases (9
//! vertices running through three lower ambiguous faces) have no allowed triangulation:
//! those get a vertex of the cell's own at the cycle's centre ([`CENTRE`]), fanned. Every
//! vertex on a cube edge is shared by four cells, each contributing one fan between its two
//! face segments, so its triangles form a single disk: the mesh is a closed 2-manifold for
//! every input.
//!
//! Triangles are wound so that their normal `(b − a) × (c − a)` points to φ > iso.

use std::sync::OnceLock;

/// Corner offsets, `k -> (k & 1, k >> 1 & 1, k >> 2 & 1)`.
pub const CORNERS: [[i32; 3]; 8] = {
    let mut c = [[0; 3]; 8];
    let mut k = 0;
    while k < 8 {
        c[k] = [(k & 1) as i32, ((k >> 1) & 1) as i32, ((k >> 2) & 1) as i32];
        k += 1;
    }
    c
};

/// Edge `e`: its lower corner and its axis (see the module doc).
pub const EDGES: [(u8, u8); 12] = [
    (0, 0),
    (2, 0),
    (4, 0),
    (6, 0),
    (0, 1),
    (1, 1),
    (4, 1),
    (5, 1),
    (0, 2),
    (1, 2),
    (2, 2),
    (3, 2),
];

/// The upper corner of edge `e`.
pub const fn edge_upper(e: usize) -> usize {
    EDGES[e].0 as usize + (1 << EDGES[e].1)
}

/// Per configuration (bit `k` = corner `k` inside), the crossed edges (bit `e` = edge `e`).
pub const CROSSED: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut c = 0;
    while c < 256 {
        let mut e = 0;
        while e < 12 {
            if (c >> EDGES[e].0) & 1 != (c >> edge_upper(e)) & 1 {
                t[c] |= 1 << e;
            }
            e += 1;
        }
        c += 1;
    }
    t
};

/// The edge from corner `a` to corner `b` (adjacent corners), in either order.
pub fn edge_between(a: usize, b: usize) -> usize {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    let axis = (hi - lo).trailing_zeros() as u8;
    EDGES
        .iter()
        .position(|&(c, ax)| c as usize == lo && ax == axis)
        .expect("adjacent corners")
}

/// The corners of face `f` in canonical cyclic order (see the module doc).
pub const FACE_CORNERS: [[u8; 4]; 6] = {
    let mut out = [[0u8; 4]; 6];
    let mut f = 0;
    while f < 6 {
        let axis = f / 2;
        let side = f % 2;
        let (u, w) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let uw = [(0, 0), (1, 0), (1, 1), (0, 1)];
        let mut i = 0;
        while i < 4 {
            out[f][i] = ((side << axis) | (uw[i].0 << u) | (uw[i].1 << w)) as u8;
            i += 1;
        }
        f += 1;
    }
    out
};

/// In a triangle of the table, `CENTRE + j` (instead of a cube edge) stands for a vertex of
/// the cell's own at the centre of the `j`-th cycle that has no allowed triangulation.
pub const CENTRE: u8 = 12;

/// The asymptotic decider on one face, given its values in canonical order and which corners
/// are inside: whether the two inside corners of an ambiguous face are joined on the face
/// (the bilinear interpolant's saddle is inside). Symmetric in the diagonals and free of
/// division, so both cells sharing the face compute the same bit.
#[inline]
pub fn connects_inside(v: [f32; 4], iso: f32, inside_02: bool) -> bool {
    let (a, b, c, d) = (v[0] - iso, v[1] - iso, v[2] - iso, v[3] - iso);
    let (p_in, p_out) = if inside_02 {
        (a * c, b * d)
    } else {
        (b * d, a * c)
    };
    p_in > p_out
}

/// The case table: for every sign configuration (bit `k` = corner `k` inside) and every
/// choice on its ambiguous faces, triangles as triples of cube edges.
pub struct Table {
    /// Per configuration: the first entry and the ambiguous faces (ascending, `u8::MAX` ends).
    configs: [(u32, [u8; 6]); 256],
    /// Per entry: range of `tris`.
    entries: Vec<(u32, u32)>,
    /// Triangles, as cube edges.
    tris: Vec<[u8; 3]>,
}

impl Table {
    /// The ambiguous faces of configuration `config`, ascending.
    #[inline]
    pub fn ambiguous_faces(&self, config: u8) -> impl Iterator<Item = usize> + '_ {
        self.configs[config as usize]
            .1
            .iter()
            .take_while(|&&f| f != u8::MAX)
            .map(|&f| f as usize)
    }

    /// Whether configuration `config` has an ambiguous face.
    #[inline]
    pub fn has_ambiguous(&self, config: u8) -> bool {
        self.configs[config as usize].1[0] != u8::MAX
    }

    /// The triangles of `config` when bit `i` of `choice` says whether the `i`-th ambiguous
    /// face joins its inside corners.
    #[inline]
    pub fn triangles(&self, config: u8, choice: usize) -> &[[u8; 3]] {
        let (start, _) = self.configs[config as usize];
        let (a, b) = self.entries[start as usize + choice];
        &self.tris[a as usize..b as usize]
    }

    /// Number of entries (configurations × choices).
    #[cfg(test)]
    pub fn entry_count(&self) -> usize {
        self.entries.len()
    }

    /// Whether these triangles (an entry of the table) use a centre vertex ([`CENTRE`]).
    #[inline]
    pub fn uses_centre(&self, tris: &[[u8; 3]]) -> bool {
        tris.iter().any(|t| t[0] >= CENTRE)
    }

    /// Number of entries with a centre vertex.
    #[cfg(test)]
    pub fn centre_entries(&self) -> usize {
        self.entries
            .iter()
            .filter(|&&(a, b)| self.uses_centre(&self.tris[a as usize..b as usize]))
            .count()
    }

    /// The largest number of triangles of any entry.
    #[cfg(test)]
    pub fn max_triangles(&self) -> usize {
        self.entries
            .iter()
            .map(|&(a, b)| (b - a) as usize)
            .max()
            .unwrap_or(0)
    }
}

/// The table, built on first use (under a millisecond).
pub fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(build_table)
}

/// The faces (two) that hold edge `e`.
fn edge_faces(e: usize) -> [usize; 2] {
    let (c, axis) = EDGES[e];
    let c = CORNERS[c as usize];
    let mut out = [0; 2];
    let mut n = 0;
    for (a, &ca) in c.iter().enumerate() {
        if a != axis as usize {
            out[n] = 2 * a + ca as usize;
            n += 1;
        }
    }
    out
}

fn midpoint(e: usize) -> [f64; 3] {
    let (c, axis) = EDGES[e];
    let mut p = CORNERS[c as usize].map(f64::from);
    p[axis as usize] += 0.5;
    p
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn tri_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let n = cross(sub(b, a), sub(c, a));
    0.5 * dot(n, n).sqrt()
}

/// Directed segments on face `f` of configuration `config` (`connect`: the decision on an
/// ambiguous face), as `(from edge, to edge)`.
fn face_segments(config: u8, f: usize, connect: bool) -> Vec<(usize, usize)> {
    let fc = FACE_CORNERS[f].map(|c| c as usize);
    let inside = |k: usize| config >> k & 1 == 1;
    let ins = fc.map(inside);
    // Face edge i joins fc[i] and fc[i+1].
    let crossed: Vec<usize> = (0..4).filter(|&i| ins[i] != ins[(i + 1) % 4]).collect();
    // Pairs of face edges (by face-edge index) forming segments, with the corner they cut off
    // when adjacent.
    let pairs: Vec<(usize, usize)> = match crossed.len() {
        0 => vec![],
        2 => vec![(crossed[0], crossed[1])],
        4 => {
            // Cut off corner j: face edges j-1 and j. Cut off the inside corners (separate) or
            // the outside ones (connect).
            let cut: Vec<usize> = (0..4).filter(|&j| ins[j] != connect).collect();
            cut.iter().map(|&j| ((j + 3) % 4, j)).collect()
        }
        _ => unreachable!("a face has an even number of sign changes"),
    };
    let axis = f / 2;
    let mut normal = [0.0; 3];
    normal[axis] = if f % 2 == 1 { 1.0 } else { -1.0 };
    let corner_p = |j: usize| CORNERS[fc[j]].map(f64::from);
    pairs
        .into_iter()
        .map(|(i, j)| {
            let ei = edge_between(fc[i], fc[(i + 1) % 4]);
            let ej = edge_between(fc[j], fc[(j + 1) % 4]);
            let (p, q) = (midpoint(ei), midpoint(ej));
            let mid = [
                (p[0] + q[0]) / 2.0,
                (p[1] + q[1]) / 2.0,
                (p[2] + q[2]) / 2.0,
            ];
            // A direction from the segment into the inside part of the face.
            let m = if (i + 1) % 4 == j || (j + 1) % 4 == i {
                // Adjacent face edges: they cut off their shared corner.
                let shared = if (i + 1) % 4 == j { j } else { i };
                let c = corner_p(shared);
                if ins[shared] {
                    sub(c, mid)
                } else {
                    sub(mid, c)
                }
            } else {
                let k = (0..4)
                    .find(|&k| ins[k])
                    .expect("a crossed face has an inside corner");
                sub(corner_p(k), mid)
            };
            if dot(cross(sub(q, p), m), normal) > 0.0 {
                (ei, ej)
            } else {
                (ej, ei)
            }
        })
        .collect()
}

/// Triangles for one configuration and choice of its ambiguous faces.
fn case_triangles(config: u8, connect: [bool; 6]) -> Vec<[u8; 3]> {
    let mut next = [usize::MAX; 12];
    let mut prev = [usize::MAX; 12];
    for (f, &join) in connect.iter().enumerate() {
        for (a, b) in face_segments(config, f, join) {
            assert!(
                next[a] == usize::MAX && prev[b] == usize::MAX,
                "segments form cycles"
            );
            next[a] = b;
            prev[b] = a;
        }
    }
    let mut seen = [false; 12];
    let mut tris = Vec::new();
    let mut centres = 0u8;
    for start in 0..12 {
        if next[start] == usize::MAX || seen[start] {
            continue;
        }
        let mut cycle = Vec::new();
        let mut e = start;
        while !seen[e] {
            seen[e] = true;
            cycle.push(e);
            e = next[e];
        }
        assert_eq!(e, start, "a cycle closes");
        // The cut surface's boundary runs against the cycle (see the module doc).
        cycle.reverse();
        match triangulate(&cycle) {
            Some(t) => tris.extend(t),
            None => {
                // A vertex of the cell's own at the centre of the cycle, fanned.
                let centre = CENTRE + centres;
                centres += 1;
                for i in 0..cycle.len() {
                    let (a, b) = (cycle[i], cycle[(i + 1) % cycle.len()]);
                    tris.push([centre, a as u8, b as u8]);
                }
            }
        }
    }
    tris
}

/// Triangulation of a cycle of cube edges in which a diagonal joining two edges of one face
/// is allowed only on the cell's upper faces (side 1): the cell across such a face sees it
/// as a lower face and never uses the pair, so the diagonal stays in this cell's two
/// triangles. Fewest such diagonals first, then least area.
fn triangulate(cycle: &[usize]) -> Option<Vec<[u8; 3]>> {
    let k = cycle.len();
    let pos: Vec<[f64; 3]> = cycle.iter().map(|&e| midpoint(e)).collect();
    // Cost of chord (a, b): None if forbidden, 1 for an upper-face diagonal, 0 otherwise.
    let chord = |a: usize, b: usize| -> Option<f64> {
        if b == a + 1 || (a == 0 && b == k - 1) {
            return Some(0.0);
        }
        let (fa, fb) = (edge_faces(cycle[a]), edge_faces(cycle[b]));
        match fa.iter().find(|f| fb.contains(f)) {
            None => Some(0.0),
            Some(f) if f % 2 == 1 => Some(1.0),
            Some(_) => None,
        }
    };
    // best[a][b]: least cost of the polygon a..=b closed by chord (a, b); None if impossible.
    let mut best = vec![vec![None::<(f64, usize)>; k]; k];
    for a in 0..k - 1 {
        best[a][a + 1] = Some((0.0, usize::MAX));
    }
    for len in 2..k {
        for a in 0..k - len {
            let b = a + len;
            let Some(own) = chord(a, b) else { continue };
            let mut pick: Option<(f64, usize)> = None;
            for m in a + 1..b {
                if let (Some((x, _)), Some((y, _))) = (best[a][m], best[m][b]) {
                    let c = x + y + own * 1.0e3 + tri_area(pos[a], pos[m], pos[b]);
                    if pick.is_none_or(|(p, _)| c < p - 1e-12) {
                        pick = Some((c, m));
                    }
                }
            }
            best[a][b] = pick;
        }
    }
    best[0][k - 1]?;
    let mut out = Vec::new();
    let mut stack = vec![(0, k - 1)];
    while let Some((a, b)) = stack.pop() {
        if b == a + 1 {
            continue;
        }
        let (_, m) = best[a][b].expect("feasible");
        out.push([cycle[a] as u8, cycle[m] as u8, cycle[b] as u8]);
        stack.push((a, m));
        stack.push((m, b));
    }
    Some(out)
}

fn build_table() -> Table {
    let mut configs = [(0u32, [u8::MAX; 6]); 256];
    let mut entries = Vec::new();
    let mut tris = Vec::new();
    for config in 0..=255u8 {
        let inside = |k: u8| config >> k & 1 == 1;
        let amb: Vec<usize> = (0..6)
            .filter(|&f| {
                let c = FACE_CORNERS[f];
                inside(c[0]) == inside(c[2])
                    && inside(c[1]) == inside(c[3])
                    && inside(c[0]) != inside(c[1])
            })
            .collect();
        let mut faces = [u8::MAX; 6];
        for (i, &f) in amb.iter().enumerate() {
            faces[i] = f as u8;
        }
        configs[config as usize] = (entries.len() as u32, faces);
        for choice in 0..1usize << amb.len() {
            let mut connect = [false; 6];
            for (i, &f) in amb.iter().enumerate() {
                connect[f] = choice >> i & 1 == 1;
            }
            let t = case_triangles(config, connect);
            let a = tris.len() as u32;
            tris.extend(t);
            entries.push((a, tris.len() as u32));
        }
    }
    Table {
        configs,
        entries,
        tris,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_complete_and_complementary() {
        let t = table();
        assert_eq!(t.triangles(0, 0).len(), 0);
        assert_eq!(t.triangles(255, 0).len(), 0);
        assert_eq!(t.triangles(1, 0).len(), 1);
        // The checkerboard has six ambiguous faces.
        assert_eq!(t.ambiguous_faces(0b1001_0110).count(), 6);
        assert!(t.max_triangles() <= 12, "{}", t.max_triangles());
        eprintln!(
            "table: {} entries, {} with a centre vertex",
            t.entry_count(),
            t.centre_entries()
        );
        // Every crossed edge is used, and only those.
        for config in 0..=255u8 {
            let n = t.ambiguous_faces(config).count();
            for choice in 0..1 << n {
                let mut used = [false; 12];
                for tri in t.triangles(config, choice) {
                    for &e in tri.iter().filter(|&&e| e < CENTRE) {
                        used[e as usize] = true;
                    }
                }
                for (e, &u) in used.iter().enumerate() {
                    let crossed = (config >> EDGES[e].0 & 1) != (config >> edge_upper(e) & 1);
                    assert_eq!(u, crossed, "config {config:#010b} choice {choice} edge {e}");
                    assert_eq!(crossed, CROSSED[config as usize] >> e & 1 == 1);
                }
            }
        }
    }

    #[test]
    fn corner_one_is_wound_outward() {
        // Corner 0 inside: the triangle's normal points away from corner 0, to (1, 1, 1).
        let t = table().triangles(1, 0)[0];
        let p = t.map(|e| midpoint(e as usize));
        let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        assert!(dot(n, [1.0, 1.0, 1.0]) > 0.0);
    }
}

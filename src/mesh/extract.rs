//! Marching cubes over the sparse grid, parallel over leaves, deterministic.
//!
//! # Cells, edges and who owns them
//! A *cell* is the cube whose 8 corners are voxels `c + {0,1}³`; an *edge* joins voxel `v` to
//! `v + e_axis`. Let Λ be the voxels that lie in leaves. A cell is meshed when one of its
//! corners is in Λ and its corners change sign; it is meshed once, by the leaf holding its
//! first corner (in corner order) that is in Λ — almost always its minimum corner. An edge's
//! vertex is made once, by the leaf holding its lower end, or when that voxel is in no leaf,
//! by the leaf holding its upper end. So each leaf owns the cells and edges of its own voxels
//! plus, where a lower neighbour leaf is missing, a one-voxel shell below it.
//!
//! # Passes
//! 1. Per leaf: the 512-bit *inside* mask (φ < iso) and the 27 leaves around it (or the value
//!    of the tile or background there).
//! 2. Per leaf: the crossed edges it owns, as three 512-bit masks (one per axis) and three
//!    64-bit masks for the shell, with popcount prefixes; a prefix sum over the leaves in file
//!    order gives every leaf its first vertex id, so the id of any crossed edge is a popcount
//!    away: the vertices need no hash map, and ids do not depend on the thread count.
//! 3. Per leaf, in parallel and in file order: gather the φ values of the 12³ voxels around
//!    the leaf (one copy from each of the 27 neighbours), place the vertices of its edges
//!    (linear interpolation of φ, normal from the central-difference gradient interpolated the
//!    same way, colour and part from the attribute grids), then triangulate its cells from
//!    the case table ([`super::tables`]) with the asymptotic decider on ambiguous faces,
//!    looking up vertex ids in the owning leaves. Triangles are concatenated in file order.
//!
//! # Cost
//! Time ∝ leaves (three passes of bit operations over 512 voxels, one 12³ gather per leaf
//! with a crossing) + crossed edges (one vertex each) + crossed cells (a table lookup and a
//! few popcounts each). Memory: 72 B of masks, 216 B of neighbours and 200 B of edge masks
//! per leaf, besides the mesh.

use glam::IVec3;
use rayon::prelude::*;

use super::MeshOptions;
use super::mesh::Mesh;
use super::tables::{self, CENTRE, CORNERS, EDGES, FACE_CORNERS, Table};
use crate::grid::{Accessor, Grid, GridValue, LEAF_DIM, Leaf};

/// No leaf.
const NONE: u32 = u32::MAX;
/// Edge parameters are kept within [T_EPS, 1 − T_EPS] so that no two vertices of a cell
/// coincide, even when φ is exactly the iso-value at a voxel.
const T_EPS: f32 = 1.0e-3;
/// Tag of a leaf's own (centre) vertex in its triangles before ids are final.
const EXTRA: u32 = 1 << 31;
/// Edge of the gathered block: voxels −2..10 around a leaf.
const B: usize = 12;

/// Slot of a leaf-relative offset in −1..=1 per axis, in the 3×3×3 neighbourhood.
#[inline]
const fn slot(dx: i32, dy: i32, dz: i32) -> usize {
    (((dx + 1) * 3 + (dy + 1)) * 3 + (dz + 1)) as usize
}

/// Slot of a leaf-relative voxel coordinate in −8..16 per axis.
#[inline]
fn slot_of(u: IVec3) -> usize {
    slot(u.x >> 3, u.y >> 3, u.z >> 3)
}

/// Index in the gathered block of a leaf-relative voxel coordinate in −2..10.
#[inline]
fn bidx(x: i32, y: i32, z: i32) -> usize {
    ((x + 2) as usize * B + (y + 2) as usize) * B + (z + 2) as usize
}

/// The leaves around one leaf.
#[derive(Clone, Copy)]
struct Neighbors {
    /// Leaf index per slot, [`NONE`] where there is no leaf.
    leaf: [u32; 27],
    /// Where there is no leaf: the value there (a tile's or the background).
    value: [f32; 27],
}

/// The crossed edges a leaf owns.
#[derive(Clone, Copy)]
struct LeafEdges {
    /// Per axis: bit `offset` set when the edge from that voxel along the axis is crossed.
    axis: [[u64; 8]; 3],
    /// Per axis: edges from the missing leaf below into the leaf's first layer, bit by the
    /// face position (the two other coordinates, lower axis first, 8 × 8).
    shell: [u64; 3],
    /// Vertices before each of the 27 words (24 axis words, then 3 shell words).
    prefix: [u32; 27],
    /// Vertices of the leaf.
    count: u32,
    /// Id of the leaf's first vertex.
    base: u32,
}

impl LeafEdges {
    #[inline]
    fn word(&self, w: usize) -> u64 {
        if w < 24 {
            self.axis[w / 8][w % 8]
        } else {
            self.shell[w - 24]
        }
    }

    /// Vertex id of crossed edge `bit` of word `w`.
    #[inline]
    fn id(&self, w: usize, bit: u32) -> u32 {
        let word = self.word(w);
        debug_assert!(word >> bit & 1 == 1, "the edge is crossed");
        self.base + self.prefix[w] + (word & ((1u64 << bit) - 1)).count_ones()
    }
}

/// Position of a face voxel in a shell word: the two coordinates other than `axis`.
#[inline]
fn shell_bit(axis: usize, l: IVec3) -> u32 {
    match axis {
        0 => (l.y * 8 + l.z) as u32,
        1 => (l.x * 8 + l.z) as u32,
        _ => (l.x * 8 + l.y) as u32,
    }
}

/// The attribute grids to sample at the vertices.
#[derive(Clone, Copy)]
pub(super) struct Attributes<'a> {
    pub color: Option<&'a Grid<[f32; 3]>>,
    pub part: Option<&'a Grid<i32>>,
}

/// Per-leaf output slices of the vertex arrays.
struct VertexOut<'a> {
    pos: &'a mut [[f32; 3]],
    nrm: &'a mut [[f32; 3]],
    col: &'a mut [[f32; 3]],
    part: &'a mut [i32],
}

/// One vertex.
#[derive(Clone, Copy, Debug, Default)]
struct Vertex {
    pos: [f32; 3],
    nrm: [f32; 3],
    col: [f32; 3],
    part: i32,
}

/// What pass 3 gives for one leaf: triangles (centre vertices tagged [`EXTRA`]) and the
/// leaf's centre vertices.
struct LeafOut {
    tris: Vec<[u32; 3]>,
    extra: Vec<Vertex>,
}

/// Shared read-only state of pass 3.
struct Ctx<'a> {
    grid: &'a Grid<f32>,
    iso: f32,
    h: f64,
    inside: &'a [[u64; 8]],
    neighbors: &'a [Neighbors],
    edges: &'a [LeafEdges],
    table: &'a Table,
    /// Whether the colour and part grids have the surface's leaves at the same indices.
    color_direct: bool,
    part_direct: bool,
}

const EMPTY: [u64; 8] = [0; 8];
const FULL: [u64; 8] = [u64::MAX; 8];

/// Marching cubes on `grid` (see the module doc). Positions are `voxel · h`.
pub(super) fn marching_cubes(
    grid: &Grid<f32>,
    h: f64,
    opts: &MeshOptions,
    attrs: Attributes<'_>,
    progress: &dyn crate::progress::Progress,
) -> Mesh {
    let iso = opts.iso;
    let n = grid.leaf_count();
    let order: Vec<usize> = grid.leaf_indices().collect();
    if n == 0 {
        return Mesh::default();
    }
    // Pass 1: inside masks and neighbourhoods, by leaf index.
    let inside: Vec<[u64; 8]> = (0..n)
        .into_par_iter()
        .map(|li| {
            let v = grid.leaf(li).values();
            let mut m = [0u64; 8];
            for (w, word) in m.iter_mut().enumerate() {
                let chunk = &v[w * 64..w * 64 + 64];
                let mut bits = 0u64;
                for (b, &x) in chunk.iter().enumerate() {
                    bits |= ((x < iso) as u64) << b;
                }
                *word = bits;
            }
            m
        })
        .collect();
    // Leaf indices come from the nodes alone (`leaf_index` does not touch the leaves, whose
    // memory an accessor would pull into the cache 26 times per leaf).
    let neighbors: Vec<Neighbors> = (0..n)
        .into_par_iter()
        .map(|li| {
            let o = grid.leaf(li).origin();
            let mut nb = Neighbors {
                leaf: [NONE; 27],
                value: [0.0; 27],
            };
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let s = slot(dx, dy, dz);
                        if s == slot(0, 0, 0) {
                            nb.leaf[s] = li as u32;
                            continue;
                        }
                        let p = IVec3::new(
                            o.x.wrapping_add(dx * LEAF_DIM),
                            o.y.wrapping_add(dy * LEAF_DIM),
                            o.z.wrapping_add(dz * LEAF_DIM),
                        );
                        match grid.leaf_index(p) {
                            Some(j) => nb.leaf[s] = j as u32,
                            None => nb.value[s] = grid.get(p),
                        }
                    }
                }
            }
            nb
        })
        .collect();
    // Pass 2: crossed edges per leaf, then first vertex ids in file order.
    let mut edges: Vec<LeafEdges> = (0..n)
        .into_par_iter()
        .map(|li| leaf_edges(li, iso, &inside, &neighbors[li]))
        .collect();
    let mut total: u64 = 0;
    for &li in &order {
        edges[li].base = total as u32;
        total += edges[li].count as u64;
    }
    assert!(total < EXTRA as u64, "more than 2³¹ vertices");
    let total = total as usize;
    // Pass 3: vertices into per-leaf slices, triangles per leaf.
    let mut positions = vec![[0.0f32; 3]; total];
    let mut normals = vec![[0.0f32; 3]; total];
    let mut colors = vec![[0.0f32; 3]; if attrs.color.is_some() { total } else { 0 }];
    let mut parts = vec![0i32; if attrs.part.is_some() { total } else { 0 }];
    let mut outs = Vec::with_capacity(n);
    {
        let (mut p, mut q) = (&mut positions[..], &mut normals[..]);
        let (mut c, mut r) = (&mut colors[..], &mut parts[..]);
        for &li in &order {
            let k = edges[li].count as usize;
            let (p0, p1) = std::mem::take(&mut p).split_at_mut(k);
            let (q0, q1) = std::mem::take(&mut q).split_at_mut(k);
            let kc = if c.is_empty() { 0 } else { k };
            let kr = if r.is_empty() { 0 } else { k };
            let (c0, c1) = std::mem::take(&mut c).split_at_mut(kc);
            let (r0, r1) = std::mem::take(&mut r).split_at_mut(kr);
            outs.push((
                li,
                VertexOut {
                    pos: p0,
                    nrm: q0,
                    col: c0,
                    part: r0,
                },
            ));
            (p, q, c, r) = (p1, q1, c1, r1);
        }
    }
    let ctx = Ctx {
        grid,
        iso,
        h,
        inside: &inside,
        neighbors: &neighbors,
        edges: &edges,
        table: tables::table(),
        color_direct: attrs.color.is_some_and(|c| grid.same_leaf_layout(c)),
        part_direct: attrs.part.is_some_and(|p| grid.same_leaf_layout(p)),
    };
    progress.start("mesh", n as u64);
    let per_leaf: Vec<LeafOut> = outs
        .into_par_iter()
        .map_init(
            || {
                (
                    attrs.color.map(Grid::accessor),
                    attrs.part.map(Grid::accessor),
                    // The gathered block is reused, not zeroed per leaf: `gather` writes it all.
                    Box::new([0.0f32; B * B * B]),
                )
            },
            |(ca, pa, block), (li, out)| {
                let l = mesh_leaf(&ctx, li, out, block, ca.as_mut(), pa.as_mut());
                progress.inc(1);
                l
            },
        )
        .collect();
    progress.finish();
    // Centre vertices (rare) go after the edge vertices, in file order.
    let mut extra_base = Vec::with_capacity(per_leaf.len());
    let mut next = total;
    for l in &per_leaf {
        extra_base.push(next as u32);
        next += l.extra.len();
    }
    assert!(next < EXTRA as usize, "more than 2³¹ vertices");
    let count: usize = per_leaf.iter().map(|l| l.tris.len()).sum();
    let mut triangles = vec![[0u32; 3]; count];
    {
        let mut rest = &mut triangles[..];
        let mut jobs = Vec::with_capacity(per_leaf.len());
        for (l, &base) in per_leaf.iter().zip(&extra_base) {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(l.tris.len());
            jobs.push((head, l, base));
            rest = tail;
        }
        jobs.into_par_iter().for_each(|(out, l, base)| {
            if l.extra.is_empty() {
                out.copy_from_slice(&l.tris);
            } else {
                let fix = |i: u32| {
                    if i & EXTRA != 0 {
                        base + (i & !EXTRA)
                    } else {
                        i
                    }
                };
                for (o, t) in out.iter_mut().zip(&l.tris) {
                    *o = t.map(fix);
                }
            }
        });
    }
    for l in &per_leaf {
        for v in &l.extra {
            positions.push(v.pos);
            normals.push(v.nrm);
            if attrs.color.is_some() {
                colors.push(v.col);
            }
            if attrs.part.is_some() {
                parts.push(v.part);
            }
        }
    }
    Mesh {
        positions,
        normals,
        colors,
        parts,
        triangles,
    }
}

/// The inside mask of slot `s` around a leaf: its leaf's, or uniform from the tile value.
#[inline]
fn slot_mask<'a>(inside: &'a [[u64; 8]], nb: &Neighbors, s: usize, iso: f32) -> &'a [u64; 8] {
    match nb.leaf[s] {
        NONE if nb.value[s] < iso => &FULL,
        NONE => &EMPTY,
        j => &inside[j as usize],
    }
}

/// Pass 2 for one leaf.
fn leaf_edges(li: usize, iso: f32, inside: &[[u64; 8]], nb: &Neighbors) -> LeafEdges {
    let s = &inside[li];
    let sx = slot_mask(inside, nb, slot(1, 0, 0), iso);
    let sy = slot_mask(inside, nb, slot(0, 1, 0), iso);
    let sz = slot_mask(inside, nb, slot(0, 0, 1), iso);
    const Z_LOW: u64 = 0x0101_0101_0101_0101;
    let mut axis = [[0u64; 8]; 3];
    for w in 0..8 {
        let next_x = if w < 7 { s[w + 1] } else { sx[0] };
        axis[0][w] = s[w] ^ next_x;
        axis[1][w] = s[w] ^ ((s[w] >> 8) | (sy[w] << 56));
        axis[2][w] = s[w] ^ (((s[w] >> 1) & !(Z_LOW << 7)) | ((sz[w] & Z_LOW) << 7));
    }
    let mut shell = [0u64; 3];
    for (a, sh) in shell.iter_mut().enumerate() {
        let mut d = [0; 3];
        d[a] = -1;
        let below = slot(d[0], d[1], d[2]);
        if nb.leaf[below] != NONE {
            continue;
        }
        let fill = if nb.value[below] < iso { u64::MAX } else { 0 };
        // The leaf's first layer along `a`, packed by `shell_bit`.
        let layer = match a {
            0 => s[0],
            1 => (0..8).fold(0u64, |m, x| m | ((s[x] & 0xff) << (8 * x))),
            _ => (0..8).fold(0u64, |m, x| {
                (0..8).fold(m, |m, y| m | (((s[x] >> (8 * y)) & 1) << (8 * x + y)))
            }),
        };
        *sh = layer ^ fill;
    }
    let mut e = LeafEdges {
        axis,
        shell,
        prefix: [0; 27],
        count: 0,
        base: 0,
    };
    let mut c = 0u32;
    for w in 0..27 {
        e.prefix[w] = c;
        c += e.word(w).count_ones();
    }
    e.count = c;
    e
}

/// Pass 3 for one leaf: its vertices into `out`, its triangles returned.
// The cell loops index several row arrays at x, x + 1, y, y + 1.
#[allow(clippy::needless_range_loop)]
fn mesh_leaf<'g>(
    ctx: &Ctx<'_>,
    li: usize,
    out: VertexOut<'_>,
    block: &mut [f32; B * B * B],
    color_acc: Option<&mut Accessor<'g, [f32; 3]>>,
    part_acc: Option<&mut Accessor<'g, i32>>,
) -> LeafOut {
    let nb = &ctx.neighbors[li];
    let iso = ctx.iso;
    // Inside bits of voxels −1..=8 per axis: rows[x + 1][y + 1] bit z + 1.
    let mut masks = [&EMPTY; 27];
    for (s, m) in masks.iter_mut().enumerate() {
        *m = slot_mask(ctx.inside, nb, s, iso);
    }
    let mut rows = [[0u16; 10]; 10];
    for (xi, row_x) in rows.iter_mut().enumerate() {
        let x = xi as i32 - 1;
        let (sx, lx) = (x >> 3, (x & 7) as usize);
        for (yi, row) in row_x.iter_mut().enumerate() {
            let y = yi as i32 - 1;
            let (sy, ly) = (y >> 3, (y & 7) as u32);
            let byte = |sz: i32| (masks[slot(sx, sy, sz)][lx] >> (8 * ly)) & 0xff;
            *row = ((byte(-1) >> 7) | (byte(0) << 1) | ((byte(1) & 1) << 9)) as u16;
        }
    }
    let own = &ctx.edges[li];
    // Cells with a sign change, by row; owned shell cells are checked below.
    let mut active = [[0u16; 9]; 9];
    let mut any_cell = false;
    for x in 0..9 {
        for y in 0..9 {
            let (r00, r10, r01, r11) = (
                rows[x][y],
                rows[x + 1][y],
                rows[x][y + 1],
                rows[x + 1][y + 1],
            );
            let any = r00 | r10 | r01 | r11;
            let all = r00 & r10 & r01 & r11;
            let a = (any | (any >> 1)) & !(all & (all >> 1)) & 0x1ff;
            active[x][y] = a;
            any_cell |= a != 0;
        }
    }
    let mut res = LeafOut {
        tris: Vec::new(),
        extra: Vec::new(),
    };
    if own.count == 0 && !any_cell {
        return res;
    }
    res.tris.reserve(2 * own.count as usize + 16);
    // φ around the leaf, voxels −2..10 per axis.
    gather(ctx.grid, nb, block);
    let block = &*block;
    let origin = ctx.grid.leaf(li).origin();
    let mut vs = VertexSampler {
        iso,
        h: ctx.h,
        origin,
        block,
        color: color_acc.map(|acc| Attr::new(acc, ctx.color_direct, nb)),
        part: part_acc.map(|acc| Attr::new(acc, ctx.part_direct, nb)),
    };
    place_vertices(&mut vs, own, out);

    let exists = |u: IVec3| nb.leaf[slot_of(u)] != NONE;
    for x in 0..9 {
        for y in 0..9 {
            let mut a = active[x][y];
            while a != 0 {
                let b = a.trailing_zeros();
                a &= a - 1;
                let c = IVec3::new(x as i32 - 1, y as i32 - 1, b as i32 - 1);
                if c.min_element() < 0 {
                    // A shell cell: ours if its first corner in a leaf is in this leaf.
                    let first = CORNERS
                        .iter()
                        .map(|d| c + IVec3::from_array(*d))
                        .find(|&u| exists(u));
                    if first.is_none_or(|u| slot_of(u) != slot(0, 0, 0)) {
                        continue;
                    }
                }
                let bit = |xx: usize, yy: usize, zz: u32| (rows[xx][yy] >> zz & 1) as u8;
                let (xx, yy) = (x, y);
                let config = bit(xx, yy, b)
                    | bit(xx + 1, yy, b) << 1
                    | bit(xx, yy + 1, b) << 2
                    | bit(xx + 1, yy + 1, b) << 3
                    | bit(xx, yy, b + 1) << 4
                    | bit(xx + 1, yy, b + 1) << 5
                    | bit(xx, yy + 1, b + 1) << 6
                    | bit(xx + 1, yy + 1, b + 1) << 7;
                let mut choice = 0usize;
                if ctx.table.has_ambiguous(config) {
                    for (i, f) in ctx.table.ambiguous_faces(config).enumerate() {
                        let fc = FACE_CORNERS[f];
                        let v = fc.map(|k| {
                            let d = CORNERS[k as usize];
                            block[bidx(c.x + d[0], c.y + d[1], c.z + d[2])]
                        });
                        let inside_02 = config >> fc[0] & 1 == 1;
                        if tables::connects_inside(v, iso, inside_02) {
                            choice |= 1 << i;
                        }
                    }
                }
                let tris = ctx.table.triangles(config, choice);
                // Vertex ids of the crossed edges (and centres), looked up once per cell.
                let mut ids = [NONE; 16];
                let interior = c.min_element() >= 0 && c.max_element() <= 6;
                let mut crossed = tables::CROSSED[config as usize];
                while crossed != 0 {
                    let e = crossed.trailing_zeros() as usize;
                    crossed &= crossed - 1;
                    ids[e] = if interior {
                        let (k, axis) = EDGES[e];
                        let u = c + IVec3::from_array(CORNERS[k as usize]);
                        let offset = ((u.x << 6) | (u.y << 3) | u.z) as u32;
                        own.id(axis as usize * 8 + (offset >> 6) as usize, offset & 63)
                    } else {
                        vertex_id(ctx, nb, c, e as u8).unwrap_or(NONE)
                    };
                }
                if ctx.table.uses_centre(tris) {
                    let first = res.extra.len() as u32;
                    centres(&mut vs, c, tris, &mut res.extra);
                    for j in 0..res.extra.len() as u32 - first {
                        ids[CENTRE as usize + j as usize] = EXTRA | (first + j);
                    }
                }
                for t in tris {
                    let tri = t.map(|e| ids[e as usize]);
                    // An edge owned by no leaf exists only where two voxels outside every
                    // leaf differ in sign (not a narrow band); such triangles are dropped.
                    if !tri.contains(&NONE) {
                        res.tris.push(tri);
                    }
                }
            }
        }
    }
    res
}

/// The vertex id of cube edge `e` of cell `c` (leaf-relative), from the owning leaf.
#[inline]
fn vertex_id(ctx: &Ctx<'_>, nb: &Neighbors, c: IVec3, e: u8) -> Option<u32> {
    let (k, axis) = EDGES[e as usize];
    let axis = axis as usize;
    let u = c + IVec3::from_array(CORNERS[k as usize]);
    let j = nb.leaf[slot_of(u)];
    if j != NONE {
        let l = u & 7;
        let offset = ((l.x << 6) | (l.y << 3) | l.z) as u32;
        return Some(ctx.edges[j as usize].id(axis * 8 + (offset >> 6) as usize, offset & 63));
    }
    let mut up = u;
    up[axis] += 1;
    let j = nb.leaf[slot_of(up)];
    (j != NONE).then(|| ctx.edges[j as usize].id(24 + axis, shell_bit(axis, up & 7)))
}

/// Copies φ of voxels −2..10 around the leaf from the 27 neighbours.
fn gather(grid: &Grid<f32>, nb: &Neighbors, block: &mut [f32; B * B * B]) {
    // Per slot coordinate: (first local voxel, first block index, count).
    const RANGES: [(usize, usize, usize); 3] = [(6, 0, 2), (0, 2, 8), (0, 10, 2)];
    for (sx, &(lx0, bx0, nx)) in RANGES.iter().enumerate() {
        for (sy, &(ly0, by0, ny)) in RANGES.iter().enumerate() {
            for (sz, &(lz0, bz0, nz)) in RANGES.iter().enumerate() {
                let s = (sx * 3 + sy) * 3 + sz;
                match nb.leaf[s] {
                    NONE => {
                        let v = nb.value[s];
                        for i in 0..nx {
                            for j in 0..ny {
                                let b = ((bx0 + i) * B + by0 + j) * B + bz0;
                                block[b..b + nz].fill(v);
                            }
                        }
                    }
                    li => {
                        let vals = grid.leaf(li as usize).values();
                        for i in 0..nx {
                            for j in 0..ny {
                                let b = ((bx0 + i) * B + by0 + j) * B + bz0;
                                let o = ((lx0 + i) << 6) | ((ly0 + j) << 3) | lz0;
                                block[b..b + nz].copy_from_slice(&vals[o..o + nz]);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Central-difference gradient of φ at block voxel (x, y, z) (leaf-relative, −1..=8).
#[inline]
fn gradient(block: &[f32; B * B * B], x: i32, y: i32, z: i32) -> [f32; 3] {
    [
        block[bidx(x + 1, y, z)] - block[bidx(x - 1, y, z)],
        block[bidx(x, y + 1, z)] - block[bidx(x, y - 1, z)],
        block[bidx(x, y, z + 1)] - block[bidx(x, y, z - 1)],
    ]
}

/// Computes vertices from the gathered block and the attribute grids.
struct VertexSampler<'a, 'b> {
    iso: f32,
    h: f64,
    origin: IVec3,
    block: &'a [f32; B * B * B],
    color: Option<Attr<'a, 'b, [f32; 3]>>,
    part: Option<Attr<'a, 'b, i32>>,
}

/// An attribute grid: read from the leaves at the surface's leaf indices when the layouts
/// agree (no lookup), else through an accessor.
struct Attr<'a, 'b, T: GridValue> {
    /// Per slot around the leaf, the attribute leaf (when the layouts agree).
    leaves: [Option<&'b Leaf<T>>; 27],
    acc: &'a mut Accessor<'b, T>,
}

impl<'a, 'b, T: GridValue> Attr<'a, 'b, T> {
    fn new(acc: &'a mut Accessor<'b, T>, direct: bool, nb: &Neighbors) -> Self {
        let mut leaves = [None; 27];
        if direct {
            let g = acc.grid();
            for (l, &j) in leaves.iter_mut().zip(&nb.leaf) {
                if j != NONE {
                    *l = Some(g.leaf(j as usize));
                }
            }
        }
        Attr { leaves, acc }
    }

    /// Value and active state at leaf-relative voxel `u` of the leaf at `origin`.
    #[inline]
    fn get(&mut self, origin: IVec3, u: IVec3) -> (T, bool) {
        if let Some(l) = self.leaves[slot_of(u)] {
            let u = u & 7;
            let o = ((u.x << 6) | (u.y << 3) | u.z) as usize;
            return (l.get(o), l.is_active(o));
        }
        let p = self.acc.probe(origin + u);
        (p.value(), p.is_active())
    }
}

impl VertexSampler<'_, '_> {
    /// The vertex on the edge from leaf-relative voxel `v` along `axis`.
    fn edge(&mut self, v: IVec3, axis: usize) -> Vertex {
        let block = self.block;
        let mut d = IVec3::ZERO;
        d[axis] = 1;
        let w = v + d;
        let (f0, f1) = (block[bidx(v.x, v.y, v.z)], block[bidx(w.x, w.y, w.z)]);
        let t = (self.iso - f0) / (f1 - f0);
        let t = if t.is_finite() {
            t.clamp(T_EPS, 1.0 - T_EPS)
        } else {
            0.5
        };
        let gv = self.origin + v;
        let mut pos = [0.0f32; 3];
        for (a, p) in pos.iter_mut().enumerate() {
            let x = gv[a] as f64 + if a == axis { t as f64 } else { 0.0 };
            *p = (x * self.h) as f32;
        }
        let (g0, g1) = (
            gradient(block, v.x, v.y, v.z),
            gradient(block, w.x, w.y, w.z),
        );
        let g = [0, 1, 2].map(|a| g0[a] + t * (g1[a] - g0[a]));
        let nrm = normalize(g).unwrap_or_else(|| {
            let mut n = [0.0; 3];
            n[axis] = if f1 > f0 { 1.0 } else { -1.0 };
            n
        });
        let mut out = Vertex {
            pos,
            nrm,
            ..Vertex::default()
        };
        if let Some(attr) = self.color.as_mut() {
            let ((ca, aa), (cb, ab)) = (attr.get(self.origin, v), attr.get(self.origin, w));
            out.col = match (aa, ab) {
                (true, false) => ca,
                (false, true) => cb,
                _ => [0, 1, 2].map(|i| ca[i] + t * (cb[i] - ca[i])),
            };
        }
        if let Some(attr) = self.part.as_mut() {
            let ((pa, aa), (pb, ab)) = (attr.get(self.origin, v), attr.get(self.origin, w));
            out.part = match (aa, ab) {
                (true, false) => pa,
                (false, true) => pb,
                _ if t < 0.5 => pa,
                _ => pb,
            };
        }
        out
    }
}

/// Unit vector along `g`, if it has a finite non-zero length.
#[inline]
fn normalize(g: [f32; 3]) -> Option<[f32; 3]> {
    let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    (len > 0.0 && len.is_finite()).then(|| g.map(|x| x / len))
}

/// The centre vertices of a cell's table entry: the mean of each centre's cycle vertices.
fn centres(vs: &mut VertexSampler<'_, '_>, c: IVec3, tris: &[[u8; 3]], extra: &mut Vec<Vertex>) {
    let count = tris
        .iter()
        .map(|t| t[0])
        .filter(|&e| e >= CENTRE)
        .max()
        .map_or(0, |m| m - CENTRE + 1);
    for j in 0..count {
        let mut cycle = 0u16;
        for t in tris.iter().filter(|t| t[0] == CENTRE + j) {
            cycle |= 1 << t[1] | 1 << t[2];
        }
        let n = cycle.count_ones() as f64;
        let (mut pos, mut nrm, mut col) = ([0.0f64; 3], [0.0f32; 3], [0.0f64; 3]);
        let mut part = None;
        for (e, &(k, axis)) in EDGES.iter().enumerate() {
            if cycle >> e & 1 == 0 {
                continue;
            }
            let v = vs.edge(c + IVec3::from_array(CORNERS[k as usize]), axis as usize);
            for a in 0..3 {
                pos[a] += v.pos[a] as f64 / n;
                nrm[a] += v.nrm[a];
                col[a] += v.col[a] as f64 / n;
            }
            part.get_or_insert(v.part);
        }
        extra.push(Vertex {
            pos: pos.map(|x| x as f32),
            nrm: normalize(nrm).unwrap_or([0.0, 0.0, 1.0]),
            col: col.map(|x| x as f32),
            part: part.unwrap_or(0),
        });
    }
}

/// Places the vertices of the edges a leaf owns, in id order.
fn place_vertices(vs: &mut VertexSampler<'_, '_>, own: &LeafEdges, out: VertexOut<'_>) {
    let mut k = 0usize;
    let mut emit = |v: IVec3, axis: usize| {
        let x = vs.edge(v, axis);
        out.pos[k] = x.pos;
        out.nrm[k] = x.nrm;
        if let Some(c) = out.col.get_mut(k) {
            *c = x.col;
        }
        if let Some(p) = out.part.get_mut(k) {
            *p = x.part;
        }
        k += 1;
    };
    for axis in 0..3 {
        for w in 0..8 {
            let mut bits = own.axis[axis][w];
            while bits != 0 {
                let b = bits.trailing_zeros() as i32;
                bits &= bits - 1;
                let o = ((w as i32) << 6) | b;
                emit(IVec3::new(o >> 6, (o >> 3) & 7, o & 7), axis);
            }
        }
    }
    for axis in 0..3 {
        let mut bits = own.shell[axis];
        while bits != 0 {
            let b = bits.trailing_zeros() as i32;
            bits &= bits - 1;
            let (p, q) = (b >> 3, b & 7);
            let v = match axis {
                0 => IVec3::new(-1, p, q),
                1 => IVec3::new(p, -1, q),
                _ => IVec3::new(p, q, -1),
            };
            emit(v, axis);
        }
    }
    debug_assert_eq!(k, own.count as usize);
}

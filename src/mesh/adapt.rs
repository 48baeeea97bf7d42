//! Adaptivity: fewer triangles where the surface is flat, by edge collapses that keep the
//! mesh a closed, consistently oriented manifold of the same genus.
//!
//! An edge `(u, v)` collapses to the point (u, v or their midpoint) of least quadric error
//! (the sum of squared distances to the planes of the *original* triangles around both ends,
//! Garland–Heckbert), cheapest edge first, when
//! 1. the *link condition* holds: the only vertices adjacent to both ends are the two
//!    opposite the edge (so no edge gets a third triangle and no handle closes),
//! 2. no plane of that quadric is farther than `adaptivity / 4` voxel from the new point
//!    (the quadric error is below `(adaptivity · h / 4)²`),
//! 3. no moved triangle turns by more than `adaptivity · 30°`, flips, or becomes a sliver
//!    worse than the worst it replaces (shape factor below 0.2).
//!
//! The mesh keeps at least 4 vertices (a closed manifold needs them). Serial and
//! deterministic: ties are broken by vertex ids, so the result depends only on the input.
//! Cost: O(E log E) for the E edges of the input.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::mesh::Mesh;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A symmetric 4×4 quadric: xx xy xz xw yy yz yw zz zw ww.
type Quadric = [f64; 10];

fn plane_quadric(n: V3, d: f64) -> Quadric {
    let [a, b, c] = n;
    [
        a * a,
        a * b,
        a * c,
        a * d,
        b * b,
        b * c,
        b * d,
        c * c,
        c * d,
        d * d,
    ]
}

fn add(q: &mut Quadric, r: &Quadric) {
    for (x, y) in q.iter_mut().zip(r) {
        *x += y;
    }
}

fn eval(q: &Quadric, p: V3) -> f64 {
    let [x, y, z] = p;
    q[0] * x * x
        + 2.0 * q[1] * x * y
        + 2.0 * q[2] * x * z
        + 2.0 * q[3] * x
        + q[4] * y * y
        + 2.0 * q[5] * y * z
        + 2.0 * q[6] * y
        + q[7] * z * z
        + 2.0 * q[8] * z
        + q[9]
}

/// Shape factor of a triangle: 4√3·area / Σ edge², 1 for equilateral, 0 for degenerate.
fn shape(a: V3, b: V3, c: V3) -> f64 {
    let n = cross(sub(b, a), sub(c, a));
    let area2 = dot(n, n).sqrt();
    let e = dot(sub(b, a), sub(b, a)) + dot(sub(c, b), sub(c, b)) + dot(sub(a, c), sub(a, c));
    if e > 0.0 {
        2.0 * 3f64.sqrt() * area2 / e
    } else {
        0.0
    }
}

struct State {
    pos: Vec<V3>,
    tris: Vec<[u32; 3]>,
    alive: Vec<bool>,
    /// Triangles around each vertex (alive ones; dead ones are removed on collapse).
    around: Vec<Vec<u32>>,
    quadric: Vec<Quadric>,
    stamp: Vec<u32>,
    /// Which end's attributes a vertex carries now (itself unless merged), and blend weight.
    normal: Vec<[f32; 3]>,
    color: Vec<[f32; 3]>,
    part: Vec<i32>,
}

/// The collapse target of edge (u, v): (quadric error, point, weight of v).
fn target(s: &State, u: u32, v: u32) -> (f64, V3, f64) {
    let mut q = s.quadric[u as usize];
    add(&mut q, &s.quadric[v as usize]);
    let (pu, pv) = (s.pos[u as usize], s.pos[v as usize]);
    let mid = [
        (pu[0] + pv[0]) / 2.0,
        (pu[1] + pv[1]) / 2.0,
        (pu[2] + pv[2]) / 2.0,
    ];
    [(pu, 0.0), (mid, 0.5), (pv, 1.0)]
        .into_iter()
        .map(|(p, w)| (eval(&q, p).max(0.0), p, w))
        .fold(None::<(f64, V3, f64)>, |best, c| match best {
            Some(b) if b.0 <= c.0 => Some(b),
            _ => Some(c),
        })
        .expect("three candidates")
}

fn neighbors(s: &State, v: u32, out: &mut Vec<u32>) {
    out.clear();
    for &t in &s.around[v as usize] {
        for &w in &s.tris[t as usize] {
            if w != v && !out.contains(&w) {
                out.push(w);
            }
        }
    }
}

/// Simplifies `mesh` (a closed manifold) with tolerance `adaptivity` (see the module doc).
pub fn simplify(mesh: &Mesh, voxel_size: f64, adaptivity: f32) -> Mesh {
    let adaptivity = adaptivity.clamp(0.0, 1.0) as f64;
    let n = mesh.positions.len();
    if adaptivity <= 0.0 || n <= 4 {
        return mesh.clone();
    }
    let tol = adaptivity * voxel_size / 4.0;
    let tol2 = tol * tol;
    let cos_max = (adaptivity * 30.0f64).to_radians().cos();
    let mut s = State {
        pos: mesh.positions.iter().map(|p| p.map(f64::from)).collect(),
        tris: mesh.triangles.clone(),
        alive: vec![true; mesh.triangles.len()],
        around: vec![Vec::new(); n],
        quadric: vec![[0.0; 10]; n],
        stamp: vec![0; n],
        normal: mesh.normals.clone(),
        color: mesh.colors.clone(),
        part: mesh.parts.clone(),
    };
    for (i, t) in s.tris.iter().enumerate() {
        let (a, b, c) = (
            s.pos[t[0] as usize],
            s.pos[t[1] as usize],
            s.pos[t[2] as usize],
        );
        let nrm = cross(sub(b, a), sub(c, a));
        let len = dot(nrm, nrm).sqrt();
        if len > 0.0 {
            let nn = nrm.map(|x| x / len);
            let q = plane_quadric(nn, -dot(nn, a));
            for &v in t {
                add(&mut s.quadric[v as usize], &q);
            }
        }
        for &v in t {
            s.around[v as usize].push(i as u32);
        }
    }
    // Candidate edges, cheapest first (ties by ids).
    let mut heap = BinaryHeap::new();
    let push = |s: &State, heap: &mut BinaryHeap<_>, u: u32, v: u32| {
        let (u, v) = (u.min(v), u.max(v));
        let (cost, _, _) = target(s, u, v);
        if cost <= tol2 {
            heap.push(Reverse((
                cost.to_bits(),
                u,
                v,
                s.stamp[u as usize],
                s.stamp[v as usize],
            )));
        }
    };
    for t in &s.tris {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            if u < v {
                push(&s, &mut heap, u, v);
            }
        }
    }
    let mut live_vertices = n;
    let (mut nu, mut nv) = (Vec::new(), Vec::new());
    while let Some(Reverse((_, u, v, su, sv))) = heap.pop() {
        if live_vertices <= 4 {
            break;
        }
        if s.stamp[u as usize] != su || s.stamp[v as usize] != sv {
            continue;
        }
        // The edge's two triangles and the link condition.
        let shared: Vec<u32> = s.around[u as usize]
            .iter()
            .copied()
            .filter(|&t| s.tris[t as usize].contains(&v))
            .collect();
        if shared.len() != 2 {
            continue;
        }
        neighbors(&s, u, &mut nu);
        neighbors(&s, v, &mut nv);
        let common = nu.iter().filter(|w| nv.contains(w)).count();
        if common != 2 {
            continue;
        }
        let (cost, p, w) = target(&s, u, v);
        if cost > tol2 {
            continue;
        }
        // Moved triangles: turn, flip and shape.
        let mut ok = true;
        let mut worst_old = f64::INFINITY;
        let mut worst_new = f64::INFINITY;
        for &x in [u, v].iter() {
            for &t in &s.around[x as usize] {
                if shared.contains(&t) {
                    continue;
                }
                let tri = s.tris[t as usize];
                let old = tri.map(|i| s.pos[i as usize]);
                let new = tri.map(|i| {
                    if i == u || i == v {
                        p
                    } else {
                        s.pos[i as usize]
                    }
                });
                let n0 = cross(sub(old[1], old[0]), sub(old[2], old[0]));
                let n1 = cross(sub(new[1], new[0]), sub(new[2], new[0]));
                let (l0, l1) = (dot(n0, n0).sqrt(), dot(n1, n1).sqrt());
                if l1 <= 1e-12 * voxel_size * voxel_size || dot(n0, n1) <= cos_max * l0 * l1 {
                    ok = false;
                    break;
                }
                worst_old = worst_old.min(shape(old[0], old[1], old[2]));
                worst_new = worst_new.min(shape(new[0], new[1], new[2]));
            }
            if !ok {
                break;
            }
        }
        if !ok || worst_new < worst_old.min(0.2) {
            continue;
        }
        // Collapse v into u.
        for &t in &shared {
            s.alive[t as usize] = false;
        }
        let moved: Vec<u32> = s.around[v as usize]
            .iter()
            .copied()
            .filter(|t| !shared.contains(t))
            .collect();
        for &t in &moved {
            for i in s.tris[t as usize].iter_mut() {
                if *i == v {
                    *i = u;
                }
            }
        }
        s.around[u as usize].retain(|t| !shared.contains(t));
        s.around[u as usize].extend(&moved);
        s.around[v as usize].clear();
        for &t in &shared {
            for &x in &s.tris[t as usize] {
                if x != u && x != v {
                    s.around[x as usize].retain(|&y| y != t);
                }
            }
        }
        let q = s.quadric[v as usize];
        add(&mut s.quadric[u as usize], &q);
        s.pos[u as usize] = p;
        let (uu, vv) = (u as usize, v as usize);
        let wf = w as f32;
        let nrm = [0, 1, 2].map(|a| s.normal[uu][a] * (1.0 - wf) + s.normal[vv][a] * wf);
        let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        if len > 0.0 {
            s.normal[uu] = nrm.map(|x| x / len);
        }
        if !s.color.is_empty() {
            s.color[uu] = [0, 1, 2].map(|a| s.color[uu][a] * (1.0 - wf) + s.color[vv][a] * wf);
        }
        if !s.part.is_empty() && w > 0.5 {
            s.part[uu] = s.part[vv];
        }
        s.stamp[uu] += 1;
        s.stamp[vv] = u32::MAX;
        live_vertices -= 1;
        neighbors(&s, u, &mut nu);
        for &x in &nu {
            push(&s, &mut heap, u, x);
        }
    }
    // Compact, keeping the order of the survivors.
    let mut remap = vec![u32::MAX; n];
    let mut out = Mesh::default();
    for (t, tri) in s.tris.iter().enumerate() {
        if !s.alive[t] {
            continue;
        }
        let mut ids = [0u32; 3];
        for (k, &i) in tri.iter().enumerate() {
            if remap[i as usize] == u32::MAX {
                remap[i as usize] = out.positions.len() as u32;
                out.positions.push(s.pos[i as usize].map(|x| x as f32));
                out.normals.push(s.normal[i as usize]);
                if !s.color.is_empty() {
                    out.colors.push(s.color[i as usize]);
                }
                if !s.part.is_empty() {
                    out.parts.push(s.part[i as usize]);
                }
            }
            ids[k] = remap[i as usize];
        }
        out.triangles.push(ids);
    }
    out
}

//! The mesh stage against independent facts: analytic surfaces (sphere, torus, capsule), the
//! topology of a closed oriented manifold (every edge in two triangles with opposite
//! directions, single vertex fans, Euler characteristic by genus), random grids that stress
//! every ambiguous case, and the files read back by small parsers written here.

use std::collections::HashMap;
use std::path::Path;

use glam::{DVec3, IVec3};
use whorl::blobtree::Node;
use whorl::grid::{Grid, LEAF_SIZE, Leaf, LeafMask, TileLevel};
use whorl::level_set::LevelSet;
use whorl::mesh::{self, Mesh, MeshOptions, MeshReport};
use whorl::pipeline::{BuildOptions, ModelSpec, build};

fn level_set_of(root: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", root.clone());
    build(&spec, &BuildOptions::at_resolution(res))
        .unwrap()
        .into_level_set()
}

fn level_set(name: &str, res: u32) -> LevelSet {
    level_set_of(&whorl::models::builtin(name).unwrap(), res)
}

/// Asserts a closed, consistently oriented manifold without degenerate triangles.
fn assert_closed(name: &str, r: &MeshReport) {
    assert!(r.triangles > 0, "{name}: no triangles");
    assert!(
        r.is_closed_manifold(),
        "{name}: not a closed oriented manifold: {r:?}"
    );
    assert_eq!(
        r.edges * 2,
        r.triangles * 3,
        "{name}: every edge in exactly two triangles"
    );
    assert!(r.signed_volume > 0.0, "{name}: wound inward: {r:?}");
}

/// RMS and max of the analytic distance of the vertices, in voxels.
fn vertex_error(m: &Mesh, sd: fn(DVec3) -> f64, h: f64) -> (f64, f64) {
    let e: Vec<f64> = m
        .positions
        .iter()
        .map(|p| sd(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)) / h)
        .collect();
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    (rms, e.iter().fold(0.0f64, |a, x| a.max(x.abs())))
}

#[test]
fn sphere_is_closed_genus_zero_accurate_and_of_the_right_volume() {
    let ls = level_set("sphere", 64);
    let m = mesh::extract_level_set(&ls, &MeshOptions::default());
    assert!(m.is_consistent());
    let r = mesh::check(&m);
    assert_closed("sphere", &r);
    assert_eq!((r.euler, r.components, r.genus()), (2, 1, 0), "{r:?}");
    let exact = 4.0 / 3.0 * std::f64::consts::PI;
    let rel = (r.signed_volume - exact) / exact;
    assert!(
        rel.abs() < 0.01,
        "sphere volume {} vs {exact}: {:.3} %",
        r.signed_volume,
        rel * 100.0
    );
    let (rms, max) = vertex_error(
        &m,
        whorl::models::analytic_distance("sphere").unwrap(),
        ls.voxel_size(),
    );
    assert!(
        rms < 0.05 && max < 0.2,
        "sphere vertices: rms {rms:.4} max {max:.4} voxels"
    );
    eprintln!(
        "sphere res 64: {r:?}; volume error {:.4} %, vertex rms {rms:.4} max {max:.4} voxels",
        rel * 100.0
    );
    // Normals: unit, outward, close to the analytic ones.
    let mut worst = 1.0f64;
    for (p, n) in m.positions.iter().zip(&m.normals) {
        let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64).normalize();
        let n = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
        assert!((n.length() - 1.0).abs() < 1e-4);
        worst = worst.min(n.dot(p));
    }
    assert!(
        worst > 0.99,
        "normals within 8° of the analytic ones (worst cos {worst})"
    );
}

#[test]
fn torus_is_closed_genus_one_and_accurate() {
    let ls = level_set("torus", 128);
    let m = mesh::extract(ls.surface(), ls.voxel_size(), &MeshOptions::default());
    let r = mesh::check(&m);
    assert_closed("torus", &r);
    assert_eq!((r.euler, r.components, r.genus()), (0, 1, 1), "{r:?}");
    let exact = 2.0 * std::f64::consts::PI.powi(2) * 1.0 * 0.25f64.powi(2);
    let rel = (r.signed_volume - exact) / exact;
    assert!(
        rel.abs() < 0.01,
        "torus volume {} vs {exact}",
        r.signed_volume
    );
    let (rms, max) = vertex_error(
        &m,
        whorl::models::analytic_distance("torus").unwrap(),
        ls.voxel_size(),
    );
    assert!(
        rms < 0.05 && max < 0.2,
        "torus vertices: rms {rms:.4} max {max:.4} voxels"
    );
    eprintln!(
        "torus res 128: {r:?}; volume error {:.4} %, vertex rms {rms:.4} max {max:.4} voxels",
        rel * 100.0
    );
}

#[test]
fn capsule_is_closed_and_accurate() {
    let ls = level_set("capsule", 64);
    let m = mesh::extract(ls.surface(), ls.voxel_size(), &MeshOptions::default());
    let r = mesh::check(&m);
    assert_closed("capsule", &r);
    assert_eq!(r.euler, 2);
    let (rms, max) = vertex_error(
        &m,
        whorl::models::analytic_distance("capsule").unwrap(),
        ls.voxel_size(),
    );
    assert!(
        rms < 0.05 && max < 0.2,
        "capsule vertices: rms {rms:.4} max {max:.4} voxels"
    );
}

#[test]
fn helix_100_and_blend_pair_are_closed_spheres() {
    for (name, res) in [("helix-100", 128), ("blend-pair", 64)] {
        let ls = level_set(name, res);
        let m = mesh::extract_level_set(&ls, &MeshOptions::default());
        let r = mesh::check(&m);
        assert_closed(name, &r);
        assert_eq!((r.euler, r.components), (2, 1), "{name}: {r:?}");
        eprintln!("{name} res {res}: {r:?}");
    }
}

#[test]
fn colours_and_parts_come_from_the_attribute_grids() {
    let root = Node::blend(vec![
        Node::point([-0.6, 0.0, 0.0], 0.5)
            .with_color([1.0, 0.0, 0.0])
            .with_part(1),
        Node::point([0.6, 0.0, 0.0], 0.5)
            .with_color([0.0, 0.0, 1.0])
            .with_part(2),
    ]);
    let ls = level_set_of(&root, 64);
    let m = mesh::extract_level_set(&ls, &MeshOptions::default());
    assert_eq!(m.colors.len(), m.vertex_count());
    assert_eq!(m.parts.len(), m.vertex_count());
    let mut seen = [0usize; 3];
    for ((p, c), &part) in m.positions.iter().zip(&m.colors).zip(&m.parts) {
        assert!((1..=2).contains(&part), "part {part}");
        seen[part as usize] += 1;
        if p[0] < -0.4 {
            assert_eq!(part, 1);
            assert!(c[0] > 0.9 && c[2] < 0.1, "red on the left: {c:?}");
        }
        if p[0] > 0.4 {
            assert_eq!(part, 2);
            assert!(c[2] > 0.9 && c[0] < 0.1, "blue on the right: {c:?}");
        }
    }
    assert!(seen[1] > 1000 && seen[2] > 1000, "{seen:?}");
}

#[test]
fn output_is_the_same_at_every_thread_count() {
    let ls = level_set("helix-100", 96);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mesh::extract_level_set(&ls, &MeshOptions::default()))
    };
    let one = run(1);
    assert!(
        one == run(2) && one == run(3),
        "same vertices and triangles in the same order"
    );
}

/// A small xorshift generator (the test needs no statistics, only variety).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Random leaves in a 4×4×4-leaf region (some missing, so cells straddle leaves, tiles and
/// the background), random values with exact zeros and many ambiguous faces, and an inside
/// tile surrounded by leaves.
fn random_grid(seed: u64) -> Grid<f32> {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut g = Grid::new(1.0f32);
    let tile = IVec3::new(8, 8, 8);
    for x in -1..3 {
        for y in -1..3 {
            for z in -1..3 {
                let o = IVec3::new(x, y, z) * 8;
                if o == tile {
                    continue;
                }
                let near_tile = (o - tile).abs().max_element() <= 8;
                if !near_tile && rng.next() % 4 == 0 {
                    continue;
                }
                let mut v = [0.0f32; LEAF_SIZE];
                for x in v.iter_mut() {
                    *x = match rng.next() % 8 {
                        0 => 0.0,
                        1 => -1.0,
                        2 => 1.0,
                        _ => rng.unit() * 2.0 - 1.0,
                    };
                }
                let mut mask = LeafMask::default();
                mask.set_all(true);
                g.insert_leaf(Box::new(Leaf::from_parts(o, v, mask)));
            }
        }
    }
    g.set_tile(TileLevel::Tile8, tile, -1.0, false);
    g
}

#[test]
fn random_grids_give_closed_manifolds() {
    let (mut total, mut centres) = (0, 0);
    for seed in 0..6 {
        let g = random_grid(seed);
        for iso in [0.0f32, 0.3] {
            let m = mesh::extract(
                &g,
                0.5,
                &MeshOptions {
                    iso,
                    adaptivity: 0.0,
                },
            );
            let r = mesh::check(&m);
            assert_closed(&format!("random grid {seed} iso {iso}"), &r);
            total += r.triangles;
            // Edge vertices have two integer index coordinates; cell-centre vertices (the
            // most ambiguous cases) do not.
            centres += m
                .positions
                .iter()
                .filter(|p| p.iter().filter(|&&x| (x * 2.0).fract() != 0.0).count() > 1)
                .count();
        }
    }
    assert!(total > 50_000, "{total}");
    assert!(
        centres > 0,
        "the random grids exercise the centre-vertex cases"
    );
    eprintln!("random grids: {total} triangles, {centres} centre vertices");
}

#[test]
fn empty_and_uniform_grids_give_empty_meshes() {
    assert!(mesh::extract(&Grid::new(1.0f32), 1.0, &MeshOptions::default()).is_empty());
    let mut g = Grid::new(1.0f32);
    g.set_tile(TileLevel::Tile8, IVec3::ZERO, -1.0, false);
    g.insert_leaf(Box::new(Leaf::new(IVec3::new(64, 0, 0), 0.5, true)));
    let m = mesh::extract(&g, 1.0, &MeshOptions::default());
    assert!(m.is_empty() && m.vertex_count() == 0);
}

#[test]
fn adaptivity_keeps_the_mesh_closed_with_fewer_triangles() {
    for (name, res, genus) in [("sphere", 64, 0), ("torus", 128, 1), ("helix-100", 128, 0)] {
        let ls = level_set(name, res);
        let full = mesh::extract_level_set(&ls, &MeshOptions::default());
        for adaptivity in [0.25f32, 1.0] {
            let m = mesh::extract_level_set(
                &ls,
                &MeshOptions {
                    iso: 0.0,
                    adaptivity,
                },
            );
            assert!(m.is_consistent());
            let r = mesh::check(&m);
            assert_closed(&format!("{name} adaptivity {adaptivity}"), &r);
            assert_eq!(r.genus(), genus, "{name}: {r:?}");
            assert!(
                m.triangle_count() < full.triangle_count(),
                "{name}: fewer triangles"
            );
            let rel = (r.signed_volume - mesh::check(&full).signed_volume) / r.signed_volume;
            assert!(
                rel.abs() < 0.01,
                "{name} adaptivity {adaptivity}: volume changes by {rel}"
            );
            if let Some(sd) = whorl::models::analytic_distance(name) {
                let (rms, max) = vertex_error(&m, sd, ls.voxel_size());
                assert!(
                    rms < 0.1 && max < 0.5,
                    "{name} {adaptivity}: rms {rms} max {max}"
                );
            }
            eprintln!(
                "{name} adaptivity {adaptivity}: {} -> {} triangles",
                full.triangle_count(),
                m.triangle_count()
            );
        }
    }
}

// ----- writers, read back by independent parsers ---------------------------------------------

/// A parsed PLY: vertex properties by name (as f64) and faces.
struct Ply {
    props: Vec<(String, String)>,
    vertices: Vec<Vec<f64>>,
    faces: Vec<Vec<u32>>,
}

fn read_ply(bytes: &[u8]) -> Ply {
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("end_header")
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let mut lines = header.lines();
    assert_eq!(lines.next(), Some("ply"));
    assert_eq!(lines.next(), Some("format binary_little_endian 1.0"));
    let (mut nv, mut nf) = (0usize, 0usize);
    let mut props = Vec::new();
    let mut element = "";
    for l in lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w.as_slice() {
            ["element", "vertex", n] => {
                nv = n.parse().unwrap();
                element = "vertex";
            }
            ["element", "face", n] => {
                nf = n.parse().unwrap();
                element = "face";
            }
            ["property", "list", "uchar", "uint", "vertex_indices"] => assert_eq!(element, "face"),
            ["property", ty, name] => {
                assert_eq!(element, "vertex");
                props.push((ty.to_string(), name.to_string()));
            }
            _ => {}
        }
    }
    let mut at = end;
    let mut take = |n: usize| {
        let s = &bytes[at..at + n];
        at += n;
        s
    };
    let mut vertices = Vec::with_capacity(nv);
    for _ in 0..nv {
        let v = props
            .iter()
            .map(|(ty, _)| match ty.as_str() {
                "float" => f32::from_le_bytes(take(4).try_into().unwrap()) as f64,
                "uchar" => take(1)[0] as f64,
                "int" => i32::from_le_bytes(take(4).try_into().unwrap()) as f64,
                t => panic!("type {t}"),
            })
            .collect();
        vertices.push(v);
    }
    let mut faces = Vec::with_capacity(nf);
    for _ in 0..nf {
        let k = take(1)[0] as usize;
        faces.push(
            (0..k)
                .map(|_| u32::from_le_bytes(take(4).try_into().unwrap()))
                .collect(),
        );
    }
    assert_eq!(at, bytes.len(), "no trailing bytes");
    Ply {
        props,
        vertices,
        faces,
    }
}

fn srgb8(c: f32) -> f64 {
    let c = c.clamp(0.0, 1.0) as f64;
    let s = if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round()
}

fn coloured_mesh() -> Mesh {
    let root = Node::blend(vec![
        Node::point([-0.6, 0.0, 0.0], 0.5)
            .with_color([0.8, 0.2, 0.1])
            .with_part(3),
        Node::point([0.6, 0.0, 0.0], 0.5)
            .with_color([0.1, 0.3, 0.9])
            .with_part(7),
    ]);
    mesh::extract_level_set(&level_set_of(&root, 32), &MeshOptions::default())
}

#[test]
fn ply_reads_back() {
    let m = coloured_mesh();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.ply");
    mesh::write(&m, &p).unwrap();
    let ply = read_ply(&std::fs::read(&p).unwrap());
    let names: Vec<&str> = ply.props.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "x", "y", "z", "nx", "ny", "nz", "red", "green", "blue", "part"
        ]
    );
    assert_eq!(ply.vertices.len(), m.vertex_count());
    assert_eq!(ply.faces.len(), m.triangle_count());
    for (i, v) in ply.vertices.iter().enumerate() {
        for a in 0..3 {
            assert_eq!(v[a], m.positions[i][a] as f64);
            assert_eq!(v[3 + a], m.normals[i][a] as f64);
            assert_eq!(v[6 + a], srgb8(m.colors[i][a]), "sRGB-encoded colour");
        }
        assert_eq!(v[9], m.parts[i] as f64);
    }
    for (f, t) in ply.faces.iter().zip(&m.triangles) {
        assert_eq!(f.as_slice(), t.as_slice());
    }
    // Without attributes: no colour or part properties.
    let plain = Mesh {
        colors: vec![],
        parts: vec![],
        ..m
    };
    mesh::write(&plain, &p).unwrap();
    assert_eq!(read_ply(&std::fs::read(&p).unwrap()).props.len(), 6);
}

#[test]
fn obj_reads_back() {
    let m = coloured_mesh();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.obj");
    mesh::write(&m, &p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let (mut v, mut vn, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for l in text.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w.first() {
            Some(&"v") => v.push(
                w[1..]
                    .iter()
                    .map(|x| x.parse::<f32>().unwrap())
                    .collect::<Vec<_>>(),
            ),
            Some(&"vn") => vn.push(
                w[1..]
                    .iter()
                    .map(|x| x.parse::<f32>().unwrap())
                    .collect::<Vec<_>>(),
            ),
            Some(&"f") => f.push(
                w[1..]
                    .iter()
                    .map(|c| {
                        let (a, b) = c.split_once("//").unwrap();
                        assert_eq!(a, b, "position and normal share the index");
                        a.parse::<u32>().unwrap() - 1
                    })
                    .collect::<Vec<_>>(),
            ),
            _ => {}
        }
    }
    assert_eq!(
        (v.len(), vn.len(), f.len()),
        (m.vertex_count(), m.vertex_count(), m.triangle_count())
    );
    for i in 0..v.len() {
        assert_eq!(
            &v[i][..3],
            &m.positions[i][..],
            "positions round-trip exactly"
        );
        assert_eq!(&vn[i][..], &m.normals[i][..]);
        for a in 0..3 {
            assert!((v[i][3 + a] as f64 * 255.0 - srgb8(m.colors[i][a])).abs() < 1e-3);
        }
    }
    for (a, b) in f.iter().zip(&m.triangles) {
        assert_eq!(a.as_slice(), b.as_slice());
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

#[test]
fn glb_is_valid_and_reads_back() {
    let m = coloured_mesh();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.glb");
    mesh::write(&m, &p).unwrap();
    let b = std::fs::read(&p).unwrap();
    // Header.
    assert_eq!(&b[0..4], b"glTF");
    assert_eq!(u32_at(&b, 4), 2);
    assert_eq!(u32_at(&b, 8) as usize, b.len());
    // JSON chunk, then BIN chunk; lengths multiples of 4 and adding up.
    let jl = u32_at(&b, 12) as usize;
    assert_eq!(&b[16..20], b"JSON");
    assert_eq!(jl % 4, 0);
    let json: serde_json::Value = serde_json::from_slice(&b[20..20 + jl]).unwrap();
    let bl = u32_at(&b, 20 + jl) as usize;
    assert_eq!(&b[24 + jl..28 + jl], b"BIN\0");
    assert_eq!(bl % 4, 0);
    assert_eq!(28 + jl + bl, b.len());
    let bin = &b[28 + jl..];
    assert_eq!(json["asset"]["version"], "2.0");
    assert_eq!(
        json["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
        bl
    );
    let prim = &json["meshes"][0]["primitives"][0];
    assert_eq!(prim["mode"], 4);
    let accessor = |i: &serde_json::Value| &json["accessors"][i.as_u64().unwrap() as usize];
    let data = |a: &serde_json::Value| {
        let v = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let (o, l) = (
            v["byteOffset"].as_u64().unwrap() as usize,
            v["byteLength"].as_u64().unwrap() as usize,
        );
        assert!(o % 4 == 0 && o + l <= bl);
        &bin[o..o + l]
    };
    let floats = |d: &[u8]| {
        d.chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect::<Vec<_>>()
    };
    let n = m.vertex_count();
    for (attr, ty) in [
        ("POSITION", "VEC3"),
        ("NORMAL", "VEC3"),
        ("COLOR_0", "VEC3"),
        ("_PART", "SCALAR"),
    ] {
        let a = accessor(&prim["attributes"][attr]);
        assert_eq!(a["count"].as_u64().unwrap() as usize, n, "{attr}");
        assert_eq!(a["type"], ty);
        assert_eq!(a["componentType"], 5126);
    }
    let pos = accessor(&prim["attributes"]["POSITION"]);
    let values = floats(data(pos));
    assert_eq!(values.as_slice(), m.positions.as_flattened());
    let (lo, hi) = m.bounds().unwrap();
    for k in 0..3 {
        assert_eq!(
            pos["min"][k].as_f64().unwrap() as f32,
            lo[k],
            "POSITION min"
        );
        assert_eq!(
            pos["max"][k].as_f64().unwrap() as f32,
            hi[k],
            "POSITION max"
        );
    }
    let colors = floats(data(accessor(&prim["attributes"]["COLOR_0"])));
    assert_eq!(colors.as_slice(), m.colors.as_flattened(), "linear colours");
    let parts = floats(data(accessor(&prim["attributes"]["_PART"])));
    assert!(parts.iter().zip(&m.parts).all(|(&a, &b)| a == b as f32));
    let idx = accessor(&prim["indices"]);
    assert_eq!(idx["componentType"], 5125);
    assert_eq!(
        idx["count"].as_u64().unwrap() as usize,
        3 * m.triangle_count()
    );
    let ids: Vec<u32> = data(idx)
        .chunks(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(ids.as_slice(), m.triangles.as_flattened());
}

#[test]
fn writers_refuse_unknown_formats_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.stl");
    assert!(matches!(
        mesh::write(&Mesh::default(), &p),
        Err(mesh::MeshError::UnknownFormat(_))
    ));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // An empty mesh is a valid (empty) file in every format.
    for ext in ["ply", "obj", "glb"] {
        mesh::write(&Mesh::default(), &dir.path().join(format!("e.{ext}"))).unwrap();
    }
}

// ----- command line ------------------------------------------------------------------------

fn whorl(args: &[&str]) -> std::process::Output {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "whorl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn cli_build_writes_meshes_and_mesh_reads_a_vdb() {
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("s.ply");
    let vdb = dir.path().join("s.vdb");
    let report = dir.path().join("r.json");
    whorl(&[
        "build",
        "sphere",
        "--res",
        "48",
        "-o",
        path_str(&vdb),
        "--mesh",
        path_str(&ply),
        "--report",
        path_str(&report),
    ]);
    let built = read_ply(&std::fs::read(&ply).unwrap());
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let outputs: Vec<&str> = r["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(outputs.contains(&path_str(&ply)), "{outputs:?}");
    // The same surface from the file, in every format.
    let mut counts = HashMap::new();
    for ext in ["ply", "obj", "glb"] {
        let out = dir.path().join(format!("m.{ext}"));
        let o = whorl(&["mesh", path_str(&vdb), "-o", path_str(&out)]);
        assert!(String::from_utf8_lossy(&o.stderr).contains("triangles"));
        counts.insert(ext, std::fs::metadata(&out).unwrap().len());
    }
    let again = read_ply(&std::fs::read(dir.path().join("m.ply")).unwrap());
    assert_eq!(
        again.faces, built.faces,
        "the .vdb round trip meshes to the same triangles"
    );
    assert_eq!(
        again.vertices, built.vertices,
        "and the same vertices, colours and parts"
    );
    let coarse = dir.path().join("a.ply");
    whorl(&[
        "mesh",
        path_str(&vdb),
        "-o",
        path_str(&coarse),
        "--adaptivity",
        "0.5",
    ]);
    assert!(read_ply(&std::fs::read(&coarse).unwrap()).faces.len() < built.faces.len());
}

//! OpenVDB itself as the oracle for the `.vdb` codec: `vdb_print` and Debian's `pyopenvdb`
//! (through `tools/vdb_openvdb.py`, run with `/usr/bin/python3`) read Whorl's files, and
//! Whorl reads files that pyopenvdb writes. Expected values come from OpenVDB or from the
//! analytic surfaces (unit sphere; torus of radii 1 and 0.25), never from the code under test.
//!
//! Compiled with the feature `oracles` only. These tests fail, never skip, when OpenVDB is
//! missing: `tools/test` installs it (`libopenvdb-tools`, `python3-openvdb`).

mod vdb_util;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::IVec3;
use half::f16;
use serde_json::Value;
use vdb_util::{Bits, level_set};
use whorl::grid::{Grid, TileLevel};
use whorl::io::vdb::{self, Compression, GridData, VdbTransform, WriteOptions};
use whorl::level_set::LevelSet;

const PYTHON: &str = "/usr/bin/python3";

fn tool() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/vdb_openvdb.py")
}

/// Runs a command and returns its standard output; panics with its error output otherwise.
fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| {
        panic!("cannot run {cmd:?}: {e} (OpenVDB's tools are needed: run tools/test, which installs libopenvdb-tools and python3-openvdb)")
    });
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn python(args: &[&str]) -> String {
    run(Command::new(PYTHON).arg(tool()).args(args))
}

// ----- vdb_print ----------------------------------------------------------------------------

/// Per grid name: the fields of `vdb_print -l` (`Type`, `Number of active voxels`, …).
fn vdb_print(path: &Path) -> HashMap<String, HashMap<String, String>> {
    let text = run(Command::new("vdb_print").arg("-l").arg(path));
    let mut grids: HashMap<String, HashMap<String, String>> = HashMap::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("Name: ") {
            current = Some(name.trim().to_string());
            grids.entry(name.trim().to_string()).or_default();
        } else if let (Some(c), Some((k, v))) = (&current, line.split_once(':')) {
            grids
                .get_mut(c)
                .unwrap()
                .insert(k.trim().to_string(), v.trim().to_string());
        }
    }
    grids
}

fn count(s: &str) -> u64 {
    s.replace(',', "")
        .parse()
        .unwrap_or_else(|_| panic!("not a count: {s}"))
}

// ----- dumps of pyopenvdb -------------------------------------------------------------------

/// One grid as pyopenvdb read it.
struct Dump {
    facts: Value,
    /// Active leaf voxels: coordinate and value components.
    active: Vec<(IVec3, Vec<f32>)>,
    /// The dense copy of the leaf bounding box: origin, dimensions, values.
    dense: Option<(IVec3, [usize; 3], Vec<f32>)>,
}

fn f32s(b: &[u8]) -> impl Iterator<Item = f32> + '_ {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

fn ivec(v: &Value) -> IVec3 {
    let a: Vec<i32> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as i32)
        .collect();
    IVec3::new(a[0], a[1], a[2])
}

/// Dumps the named grids of `file` with pyopenvdb.
fn dump(file: &Path, names: &[&str], dir: &Path) -> Vec<Dump> {
    let mut args = vec!["dump", file.to_str().unwrap(), dir.to_str().unwrap()];
    args.extend_from_slice(names);
    python(&args);
    (0..names.len())
        .map(|k| {
            let facts: Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join(format!("{k}.json"))).unwrap(),
            )
            .unwrap();
            let comps = if facts["value_type"].as_str().unwrap().starts_with("vec3") {
                3
            } else {
                1
            };
            let raw = std::fs::read(dir.join(format!("{k}.active.bin"))).unwrap();
            let rec = 12 + 4 * comps;
            assert_eq!(raw.len() % rec, 0);
            let active = raw
                .chunks_exact(rec)
                .map(|r| {
                    let c = |i: usize| i32::from_le_bytes([r[i], r[i + 1], r[i + 2], r[i + 3]]);
                    (IVec3::new(c(0), c(4), c(8)), f32s(&r[12..]).collect())
                })
                .collect();
            let dense = facts["dense"].as_object().map(|d| {
                let dims: Vec<usize> = d["dims"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_u64().unwrap() as usize)
                    .collect();
                let values: Vec<f32> =
                    f32s(&std::fs::read(dir.join(format!("{k}.dense.bin"))).unwrap()).collect();
                assert_eq!(values.len(), dims[0] * dims[1] * dims[2] * comps);
                (ivec(&d["min"]), [dims[0], dims[1], dims[2]], values)
            });
            Dump {
                facts,
                active,
                dense,
            }
        })
        .collect()
}

/// A grid's values as f32 components.
trait Comps: Bits {
    fn comps(self) -> Vec<f32>;
}
impl Comps for f32 {
    fn comps(self) -> Vec<f32> {
        vec![self]
    }
}
impl Comps for [f32; 3] {
    fn comps(self) -> Vec<f32> {
        self.to_vec()
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Asserts that pyopenvdb's view of a grid is `grid`, voxel for voxel and bit for bit.
fn assert_dump_is<T: Comps>(d: &Dump, grid: &Grid<T>, what: &str) {
    let f = &d.facts;
    assert_eq!(
        f["active_voxel_count"].as_u64().unwrap(),
        grid.active_voxel_count(),
        "{what}: active voxels (tiles included)"
    );
    assert_eq!(
        f["leaf_count"].as_u64().unwrap() as usize,
        grid.leaf_count(),
        "{what}: leaves"
    );
    // Every active leaf voxel, in OpenVDB's order, with its exact value.
    let ours: Vec<(IVec3, T)> = grid.active_voxels().collect();
    assert_eq!(d.active.len(), ours.len(), "{what}: active leaf voxels");
    for ((ijk, v), (ours_ijk, ours_v)) in d.active.iter().zip(&ours) {
        assert_eq!(ijk, ours_ijk, "{what}: voxel order");
        assert_eq!(bits(v), bits(&ours_v.comps()), "{what}: value at {ijk}");
    }
    // Every active tile: the same value, active, in Whorl's grid.
    let tiles = f["tiles"].as_array().unwrap();
    let ours_tiles: u64 = TileLevel::ALL
        .iter()
        .map(|&l| grid.tiles(l).filter(|t| t.tile.active).count() as u64)
        .sum();
    assert_eq!(tiles.len() as u64, ours_tiles, "{what}: active tiles");
    for t in tiles {
        let lo = ivec(&t["min"]);
        let p = grid.probe(lo);
        assert!(p.is_active(), "{what}: tile at {lo}");
        let want: Vec<f32> = match &t["value"] {
            Value::Array(a) => a.iter().map(|x| x.as_f64().unwrap() as f32).collect(),
            v => vec![v.as_f64().unwrap() as f32],
        };
        assert_eq!(
            bits(&want),
            bits(&p.value().comps()),
            "{what}: tile value at {lo}"
        );
    }
    // Every value of the leaf bounding box (inactive voxels, tiles and background included).
    let (lo, dims, values) = d.dense.as_ref().expect("a dense copy");
    let comps = values.len() / (dims[0] * dims[1] * dims[2]);
    let mut k = 0;
    for x in 0..dims[0] as i32 {
        for y in 0..dims[1] as i32 {
            for z in 0..dims[2] as i32 {
                let ijk = *lo + IVec3::new(x, y, z);
                assert_eq!(
                    bits(&values[k..k + comps]),
                    bits(&grid.get(ijk).comps()),
                    "{what}: value at {ijk}"
                );
                k += comps;
            }
        }
    }
}

fn json_f32s(v: &Value) -> Vec<f32> {
    match v {
        Value::Array(a) => a.iter().map(|x| x.as_f64().unwrap() as f32).collect(),
        v => vec![v.as_f64().unwrap() as f32],
    }
}

// ----- Whorl's files, read by OpenVDB -------------------------------------------------------

fn quantized(ls: &LevelSet, half: bool) -> (Grid<f32>, Grid<[f32; 3]>, Grid<f32>) {
    let q = |x: f32| if half { f16::from_f32(x).to_f32() } else { x };
    let density = vdb::density_from_level_set(ls.surface());
    (
        ls.surface().map_values(q),
        ls.color().map_values(|c| c.map(q)),
        density.map_values(q),
    )
}

fn check_whorl_file(model: &str, res: u32, compression: Compression, half: bool, mesh: bool) {
    let ls = level_set(model, res);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("{model}{res}.vdb"));
    let opts = WriteOptions {
        compression,
        half,
        ..Default::default()
    };
    let opts = vdb::VdbOptions {
        fog: true,
        write: opts,
    };
    vdb::write_level_set(&path, &ls, &opts).unwrap();
    let what = format!("{model} res {res} {compression:?} half {half}");
    let h = ls.voxel_size();
    let bg = ls.background();

    // vdb_print lists the four grids with their types and active voxel counts.
    let printed = vdb_print(&path);
    let density = vdb::density_from_level_set(ls.surface());
    let suffix = if half { "_HalfFloat" } else { "" };
    for (name, ty, active) in [
        (
            "surface",
            "Tree_float_5_4_3",
            ls.surface().active_voxel_count(),
        ),
        ("color", "Tree_vec3s_5_4_3", ls.color().active_voxel_count()),
        ("part", "Tree_int32_5_4_3", ls.part().active_voxel_count()),
        ("density", "Tree_float_5_4_3", density.active_voxel_count()),
    ] {
        let g = printed
            .get(name)
            .unwrap_or_else(|| panic!("{what}: vdb_print lists no {name}"));
        // vdb_print shows the type without the half suffix.
        assert_eq!(
            g["Type"].trim_end_matches(suffix),
            ty,
            "{what}: {name} type"
        );
        assert_eq!(
            count(&g["Number of active voxels"]),
            active,
            "{what}: {name} active voxels"
        );
    }
    assert_eq!(printed.len(), 4);
    // The int32 grid, which pyopenvdb cannot load: OpenVDB's range of its active values.
    let parts: Vec<i32> = ls.part().active_voxels().map(|(_, v)| v).collect();
    let p = &printed["part"];
    assert_eq!(
        p["Min value"].parse::<i32>().unwrap(),
        *parts.iter().min().unwrap(),
        "{what}"
    );
    assert_eq!(
        p["Max value"].parse::<i32>().unwrap(),
        *parts.iter().max().unwrap(),
        "{what}"
    );

    // pyopenvdb reads every float and vec3 grid with exactly Whorl's voxels.
    let dumps = dump(
        &path,
        &["surface", "color", "density"],
        &dir.path().join("dump"),
    );
    let (surface, color, density) = quantized(&ls, half);
    assert_dump_is(&dumps[0], &surface, &format!("{what} surface"));
    assert_dump_is(&dumps[1], &color, &format!("{what} color"));
    assert_dump_is(&dumps[2], &density, &format!("{what} density"));
    for (d, class) in dumps.iter().zip(["level set", "unknown", "fog volume"]) {
        assert_eq!(d.facts["class"], class, "{what}");
        assert_eq!(d.facts["half"], half, "{what}");
        for (i, m) in json_f32s(&d.facts["matrix"]).iter().enumerate() {
            let want = if i == 15 {
                1.0
            } else if i % 5 == 0 {
                h as f32
            } else {
                0.0
            };
            assert_eq!(*m, want, "{what}: matrix element {i}");
        }
        assert_eq!(d.facts["metadata"]["creator"], vdb::CREATOR, "{what}");
    }
    let sb = json_f32s(&dumps[0].facts["background"])[0];
    assert_eq!(
        sb,
        if half { f16::from_f32(bg).to_f32() } else { bg },
        "{what}: background"
    );
    assert_eq!(json_f32s(&dumps[2].facts["background"])[0], 0.0);
    if model == "sphere" {
        // The centre of the sphere is inside: −background, inactive; the fog is 1 there.
        let c = &dumps[0].facts["centre"];
        assert_eq!(c["value"].as_f64().unwrap() as f32, -sb, "{what}: centre");
        assert_eq!(c["active"], false);
        assert_eq!(dumps[2].facts["centre"]["value"].as_f64().unwrap(), 1.0);
    }

    if mesh {
        // OpenVDB's mesher on Whorl's level set: vertices on the analytic surface.
        let out = dir.path().join("mesh.bin");
        let summary: Value = serde_json::from_str(&python(&[
            "mesh",
            path.to_str().unwrap(),
            "surface",
            out.to_str().unwrap(),
        ]))
        .unwrap();
        let v: Vec<f32> = f32s(&std::fs::read(&out).unwrap()).collect();
        assert!(v.len() >= 3 * 100, "{what}: {summary}");
        let dist = |p: &[f32]| -> f64 {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            match model {
                "sphere" => (x * x + y * y + z * z).sqrt() - 1.0,
                // The torus: circle of radius 1 in the plane y = 0, tube radius 0.25.
                _ => (((x * x + z * z).sqrt() - 1.0).powi(2) + y * y).sqrt() - 0.25,
            }
        };
        let errs: Vec<f64> = v.chunks_exact(3).map(|p| dist(p).abs() / h).collect();
        let max = errs.iter().cloned().fold(0.0, f64::max);
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        eprintln!(
            "{what}: OpenVDB's mesher gives {} vertices, distance to the analytic surface max {max:.4} mean {mean:.4} voxels",
            errs.len()
        );
        assert!(
            max < 0.1,
            "{what}: a vertex {max} voxels off the analytic surface"
        );
    }
}

#[test]
fn openvdb_reads_whorl_sphere_and_torus() {
    for model in ["sphere", "torus"] {
        for res in [32, 64] {
            check_whorl_file(model, res, Compression::Zip, false, true);
        }
    }
}

#[test]
fn openvdb_reads_every_compression_and_half() {
    for compression in Compression::ALL {
        for half in [false, true] {
            check_whorl_file("sphere", 24, compression, half, false);
        }
    }
}

// ----- OpenVDB's files, read by Whorl -------------------------------------------------------

fn as_comps(d: &GridData) -> Option<&Grid<f32>> {
    match d {
        GridData::Float(g) => Some(g),
        _ => None,
    }
}

#[test]
fn whorl_reads_files_openvdb_writes() {
    let dir = tempfile::tempdir().unwrap();
    let made: Value =
        serde_json::from_str(&python(&["make", dir.path().to_str().unwrap()])).unwrap();
    let files = [
        ("sphere.vdb", vec!["sphere"]),
        ("half.vdb", vec!["half"]),
        ("vec3.vdb", vec!["velocity"]),
        ("fog.vdb", vec!["density"]),
        ("maps.vdb", vec!["stretched", "rotated"]),
    ];
    for (file, names) in files {
        let path = dir.path().join(file);
        let ours = vdb::read(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(ours.skipped.is_empty());
        let dumps = dump(&path, &names, &dir.path().join(format!("dump-{file}")));
        for (name, d) in names.iter().zip(&dumps) {
            let what = format!("{file}/{name}");
            let g = ours
                .grid(name)
                .unwrap_or_else(|| panic!("{what}: not read"));
            let k = ours.grids.iter().position(|x| x.name == *name).unwrap();
            let storage = &ours.storage[k];
            // OpenVDB writes blosc + active mask by default.
            assert_eq!(
                storage.compression,
                vdb::COMPRESS_BLOSC | vdb::COMPRESS_ACTIVE_MASK,
                "{what}"
            );
            assert_eq!(storage.half, d.facts["half"].as_bool().unwrap(), "{what}");
            assert_eq!(
                g.class.as_str(),
                d.facts["class"].as_str().unwrap(),
                "{what}"
            );
            match &g.data {
                GridData::Float(grid) => {
                    assert_eq!(
                        grid.background(),
                        json_f32s(&d.facts["background"])[0],
                        "{what}"
                    );
                    assert_dump_is(d, grid, &what);
                }
                GridData::Vec3(grid) => {
                    assert_eq!(
                        bits(&grid.background()),
                        bits(&json_f32s(&d.facts["background"])),
                        "{what}"
                    );
                    assert_dump_is(d, grid, &what);
                }
                GridData::Int(_) => panic!("{what}: no int grids are made"),
            }
            // The transform: OpenVDB's index-to-world matrix, to rounding.
            let m = g.transform.matrix();
            for (i, want) in json_f32s(&d.facts["matrix"]).iter().enumerate() {
                assert!(
                    (m[i] as f32 - want).abs() <= 1e-6 * (1.0 + want.abs()),
                    "{what}: matrix {i}: {} vs {want}",
                    m[i]
                );
            }
            if let Some(map) = made["maps"].get(*name) {
                assert_eq!(g.transform.map_type(), map.as_str().unwrap(), "{what}");
            }
        }
    }
    // Spot checks that do not depend on the dumps.
    let sphere = vdb::read(&dir.path().join("sphere.vdb")).unwrap();
    let s = as_comps(&sphere.grids[0].data).unwrap();
    assert_eq!(s.get(IVec3::ZERO), -s.background());
    // pyopenvdb takes the voxel size as a C++ float.
    assert_eq!(
        sphere.grids[0].transform,
        VdbTransform::uniform(0.05f32 as f64)
    );
    let fog = vdb::read(&dir.path().join("fog.vdb")).unwrap();
    assert_eq!(
        fog.grids[0].transform.map_type(),
        "UniformScaleTranslateMap"
    );
    let f = as_comps(&fog.grids[0].data).unwrap();
    assert!(
        f.tiles(TileLevel::Tile8).any(|t| t.tile.active),
        "fill made tiles"
    );
    let vec = vdb::read(&dir.path().join("vec3.vdb")).unwrap();
    let GridData::Vec3(v) = &vec.grids[0].data else {
        panic!()
    };
    assert_eq!(v.tiles(TileLevel::Tile4096).count(), 2, "two root tiles");
    assert_eq!(v.get(IVec3::new(-5000, 10, 10)), [0.25, 0.5, 0.75]);
    assert_eq!(
        vec.grids[0].meta("vector_type").and_then(|m| m.as_str()),
        Some("contravariant relative")
    );
}

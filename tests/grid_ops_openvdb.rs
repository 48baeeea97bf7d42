//! Level sets written by OpenVDB itself (pyopenvdb's `createLevelSetSphere`, one of them
//! with a translated transform) as inputs of `whorl csg` and `whorl contact`: the CSG volumes
//! against the lens formula, the contact keeps A's volume and leaves no voxel inside both, and
//! OpenVDB reads the contact output back. Needs Debian's `/usr/bin/python3` with pyopenvdb
//! (feature `oracles`; `tools/test` installs it); fails, never skips, without it.

mod ball_util;
use ball_util::{Ball, ball_volume, lens_volume};

use glam::{DVec3, IVec3};
use whorl::grid::{Accessor, Transform};

const A: Ball = Ball {
    c: DVec3::new(0.0, 0.0, 0.0),
    r: 1.0,
};
const B: Ball = Ball {
    c: DVec3::new(0.8, 0.13, -0.07),
    r: 0.75,
};
const CA: Ball = Ball {
    c: DVec3::new(-0.8, 0.0, 0.0),
    r: 1.0,
};
const CB: Ball = Ball {
    c: DVec3::new(0.75, 0.04, 0.0),
    r: 0.8,
};

/// Writes spheres with pyopenvdb (Debian's `/usr/bin/python3`); panics, naming what is
/// missing, when it cannot.
fn openvdb_spheres(dir: &std::path::Path, h: f64, spheres: &[(&str, Ball, IVec3)]) {
    let mut script = String::from("import pyopenvdb as vdb\n");
    for (name, ball, shift) in spheres {
        // A sphere whose transform is translated by `shift` voxels, centred at `ball.c` in
        // the world (so its index-space centre moves by -shift).
        let s = shift.as_dvec3() * h;
        let c = ball.c - s;
        script += &format!(
            "g = vdb.createLevelSetSphere({r}, ({cx}, {cy}, {cz}), {h}, 3.0)\n\
             t = vdb.createLinearTransform(voxelSize={h})\n\
             t.translate(({sx}, {sy}, {sz}))\n\
             g.transform = t\n\
             g.name = 'surface'\n\
             vdb.write('{path}', g)\n",
            r = ball.r,
            cx = c.x,
            cy = c.y,
            cz = c.z,
            sx = s.x,
            sy = s.y,
            sz = s.z,
            path = dir.join(name).display()
        );
    }
    let out = std::process::Command::new("/usr/bin/python3")
        .arg("-c")
        .arg(&script)
        .output()
        .expect("/usr/bin/python3 runs (tools/test installs python3-openvdb)");
    assert!(
        out.status.success(),
        "pyopenvdb failed (tools/test installs python3-openvdb): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn whorl(args: &[&str]) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "whorl {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprint!("{}", String::from_utf8_lossy(&out.stderr));
}

fn read_float(path: &std::path::Path, name: &str) -> (whorl::grid::Grid<f32>, Transform) {
    let f = whorl::io::vdb::read(path).unwrap();
    let g = f
        .grid(name)
        .unwrap_or_else(|| panic!("{name} in {}", path.display()));
    let whorl::io::vdb::GridData::Float(grid) = &g.data else {
        panic!("{name} is not a float grid")
    };
    (grid.clone(), g.transform.as_uniform().unwrap())
}

#[test]
fn openvdb_spheres_work_as_inputs() {
    let h = 1.0 / 32.0;
    let dir = tempfile::tempdir().unwrap();
    let shift = IVec3::new(5, -3, 2);
    let spheres = [
        ("a.vdb", A, IVec3::ZERO),
        ("b.vdb", B, shift),
        ("ca.vdb", CA, IVec3::ZERO),
        ("cb.vdb", CB, IVec3::ZERO),
    ];
    openvdb_spheres(dir.path(), h, &spheres);
    let p = |n: &str| dir.path().join(n).display().to_string();
    let lens = lens_volume(A, B);
    for (op, expected) in [
        ("union", ball_volume(A) + ball_volume(B) - lens),
        ("intersection", lens),
        ("difference", ball_volume(A) - lens),
    ] {
        let out = p(&format!("{op}.vdb"));
        whorl(&["csg", op, &p("a.vdb"), &p("b.vdb"), "-o", &out]);
        let (g, t) = read_float(std::path::Path::new(&out), "surface");
        assert_eq!(
            t,
            Transform::new(h, DVec3::ZERO),
            "the result has A's transform"
        );
        let v = whorl::ops::grid_volume(&g, h);
        let rel = (v - expected) / expected;
        eprintln!(
            "OpenVDB inputs, {op}: volume {v:.5} vs {expected:.5} ({:+.3} %)",
            100.0 * rel
        );
        assert!(rel.abs() < 0.01, "{op}: {rel}");
    }
    let out = p("contact.vdb");
    whorl(&[
        "contact",
        &p("ca.vdb"),
        &p("cb.vdb"),
        "-o",
        &out,
        "--width",
        "0.5",
        "--preserve-volume",
    ]);
    let path = std::path::Path::new(&out);
    let (sa, _) = read_float(path, "surface_a");
    let (sb, _) = read_float(path, "surface_b");
    let (a0, _) = read_float(std::path::Path::new(&p("ca.vdb")), "surface");
    let (va0, va1) = (
        whorl::ops::grid_volume(&a0, h),
        whorl::ops::grid_volume(&sa, h),
    );
    let rel = (va1 - va0) / va0;
    eprintln!(
        "OpenVDB inputs, contact: A volume {va0:.5} -> {va1:.5} ({:+.3} %)",
        100.0 * rel
    );
    assert!(rel.abs() < 0.01, "{rel}");
    let (mut aa, mut ab) = (Accessor::new(&sa), Accessor::new(&sb));
    let mut depth = f64::NEG_INFINITY;
    for (ijk, _) in sa.active_voxels().chain(sb.active_voxels()) {
        depth = depth.max(-(aa.get(ijk).max(ab.get(ijk)) as f64) / h);
    }
    eprintln!("OpenVDB inputs, contact: deepest voxel inside both {depth:.3} voxel");
    assert!(depth < 0.5, "{depth}");
    // OpenVDB reads what Whorl wrote.
    let check = std::process::Command::new("/usr/bin/python3")
        .arg("-c")
        .arg(format!(
            "import pyopenvdb as vdb\n\
             for n in ['surface', 'surface_a', 'surface_b']:\n\
             \x20   g = vdb.read('{out}', n)\n\
             \x20   print(n, g.gridClass, g.activeVoxelCount())"
        ))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&check.stdout);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    // (This pyopenvdb has no int32 grids, so `part` is checked by Whorl's reader only.)
    let expect = format!("surface_a level set {}", sa.active_voxel_count());
    assert!(text.contains(&expect), "{text}");
    let f = whorl::io::vdb::read(path).unwrap();
    assert!(matches!(
        f.grid("part").unwrap().data,
        whorl::io::vdb::GridData::Int(_)
    ));
}

//! Cost on small scenes that used to run away: each scene is built by a child
//! `whorl build` under a watchdog (a wall-clock timeout and an address-space limit, set in
//! `sh -c` with `ulimit -v` and coreutils' `timeout`), so a regression fails the test instead
//! of the machine. The assertions are on the `--report` counters, never on time: a scene's work
//! must follow (voxels near the surface) × (primitives that support them).
//!
//! The expected bounds come from the scene's own structure, not from earlier runs: N copies of
//! one point all have the same support, so a voxel's pruned program can hold at most the N
//! copies, and the octree visits the same cells as for one copy up to the surface moving
//! outward (the level-N surface of the sum lies where one copy's field is 0.5/N), measured here
//! by the same scene with one copy.

use std::process::Command;

use serde_json::Value;

/// Wall-clock limit of one child build, in seconds (generous: the machine may be loaded).
const TIMEOUT_S: u32 = 300;
/// Address-space limit of one child build, in KiB (4 GiB).
const ADDRESS_SPACE_KIB: u64 = 4 << 20;

/// Builds the scene text `ron` at `--res res` in a child under the watchdog; the report.
fn build(name: &str, ron: &str, res: u32) -> Value {
    build_args(name, ron, &["--res", &res.to_string()])
}

/// Builds the scene text `ron` with the lattice arguments `lattice` (e.g. `--res 32`) in a
/// child under the watchdog; the report.
fn build_args(name: &str, ron: &str, lattice: &[&str]) -> Value {
    let dir = tempfile::tempdir().expect("temporary folder");
    let scene = dir.path().join(format!("{name}.ron"));
    std::fs::write(&scene, ron).expect("scene written");
    let out = dir.path().join("out.vdb");
    let report = dir.path().join("report.json");
    let script = format!(
        "ulimit -v {ADDRESS_SPACE_KIB} && exec timeout {TIMEOUT_S} \"$0\" build \"$1\" {} -o \"$2\" --report \"$3\"",
        lattice.join(" ")
    );
    let o = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_whorl"))
        .arg(&scene)
        .arg(&out)
        .arg(&report)
        .output()
        .expect("sh runs");
    assert!(
        o.status.success(),
        "{name} ({lattice:?}) failed or exceeded the watchdog ({TIMEOUT_S} s, {ADDRESS_SPACE_KIB} KiB): {:?}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&report).expect("report written");
    serde_json::from_str(&text).expect("report is JSON")
}

fn count(r: &Value, key: &str) -> f64 {
    r[key]
        .as_f64()
        .unwrap_or_else(|| panic!("report has no number {key}: {r}"))
}

fn interval_evaluations(r: &Value) -> f64 {
    r["counters"]["interval_evaluations"]
        .as_f64()
        .expect("counters.interval_evaluations")
}

/// `op` of `n` copies of one point primitive of radius 0.5 at the origin.
fn copies(op: &str, n: usize) -> String {
    let kid = "Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 0.5)";
    let kids = vec![kid; n].join(",\n    ");
    format!("Scene(name: \"copies\", root: {op}(children: [\n    {kids}\n]))\n")
}

/// The counters of `op` over `n` copies are those of one copy, with at most `n` primitives per
/// field evaluation (the copies all support the same voxels).
fn check_copies(op: &str, n: usize) {
    let one = build("one", &copies(op, 1), 32);
    let many = build("many", &copies(op, n), 32);
    let (f1, fnn) = (
        count(&one, "field_evaluations"),
        count(&many, "field_evaluations"),
    );
    let active = count(&many, "active_voxels");
    assert!(active > 0.0, "{op} of {n}: no surface");
    // The surface of the sum of n copies lies further out than one copy's (the box and so the
    // voxel size scale with it at a fixed --res): the same number of voxels within a factor.
    assert!(
        fnn <= 2.0 * f1 && fnn <= 4.0 * active,
        "{op} of {n}: {fnn} field evaluations for {active} active voxels (one copy: {f1})"
    );
    let prims = count(&many, "primitive_evaluations");
    assert!(
        prims <= n as f64 * fnn,
        "{op} of {n}: {prims} primitive evaluations for {fnn} field evaluations"
    );
    // Octree cells: those of one copy, not growing with n.
    let (i1, inn) = (interval_evaluations(&one), interval_evaluations(&many));
    assert!(
        inn <= 2.0 * i1,
        "{op} of {n}: {inn} interval evaluations (one copy: {i1})"
    );
}

#[test]
fn blend_of_a_thousand_copies_costs_a_thousand_per_voxel() {
    check_copies("Blend", 1000);
}

#[test]
fn union_of_a_thousand_copies_costs_a_thousand_per_voxel() {
    // A union of equal children: none is dominated, so all are kept (O(n) per cell to find
    // that, not O(n²)).
    check_copies("Union", 1000);
}

#[test]
fn controlled_blend_of_many_groups() {
    // 1000 groups of two neighbouring points along x, 0.01 apart. A leaf's program can only
    // hold the points whose support (radius R) meets the leaf's box (8 voxels grown by the
    // band of 3 on each side: 13 voxel steps between the outer voxel centres); along the chain
    // that is at most (13·h + 2R)/0.01 + 2 points, whatever the chain's length. R comes from
    // the Wyvill fall-off (1 − q)³: a lone point's surface (field 0.5) at the visible radius r
    // has q = r²/R² = 1 − 0.5^(1/3).
    let (n, spacing, r) = (1000, 0.01, 0.5);
    let kids: Vec<String> = (0..=n)
        .map(|i| {
            format!(
                "Primitive(skeleton: Point(center: ({}, 0.0, 0.0)), radius: {r})",
                i as f64 * spacing
            )
        })
        .collect();
    let groups: Vec<String> = (0..n).map(|i| format!("[{i}, {}]", i + 1)).collect();
    let ron = format!(
        "Scene(name: \"groups\", root: Controlled(groups: [{}], children: [\n    {}\n]))\n",
        groups.join(", "),
        kids.join(",\n    ")
    );
    let rep = build("groups", &ron, 32);
    let f = count(&rep, "field_evaluations");
    let active = count(&rep, "active_voxels");
    assert!(
        active > 0.0 && f <= 4.0 * active,
        "{f} evaluations, {active} active"
    );
    let h = count(&rep, "voxel_size");
    let support = r / (1.0 - 0.5f64.powf(1.0 / 3.0)).sqrt();
    let reach = (13.0 * h + 2.0 * support) / spacing + 2.0;
    let per = count(&rep, "primitive_evaluations") / f;
    let supporting = count(&rep, "supporting_primitives_per_evaluation");
    assert!(
        per <= reach && supporting <= per,
        "{per} primitives per evaluation ({supporting} supporting), at most {reach} reach a leaf"
    );
}

#[test]
fn a_model_flat_along_one_axis_and_huge_along_another_builds_in_bounded_work() {
    // A ball scaled by (1e9, 1e-9, 1): the surface-box search used to cut the thin axes
    // along with the wide one, 45 million cells (the unit test of `sample::extent` counts
    // them); the samples are a few per active voxel.
    let ron = "Scene(name: \"flat\", root: Scale(factors: (1e9, 1e-9, 1.0), child: Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)))\n";
    let rep = build("flat", ron, 512);
    let f = count(&rep, "field_evaluations");
    let active = count(&rep, "active_voxels");
    assert!(
        active > 0.0 && f <= 8.0 * active,
        "{f} field evaluations, {active} active voxels"
    );
}

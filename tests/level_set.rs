//! Acceptance tests of the narrow-band level sets: the test shapes `sphere`, `torus`
//! and `capsule` at resolutions 64, 128 and 256, sampled and redistanced with the default
//! options (band 3, second order), against the exact signed distance to their analytic
//! surfaces. The distances are written out here from the shapes' definitions (a unit sphere; a
//! torus R = 1, r = 0.25 about y; a capsule from (0,−1,0) to (0,1,0) of radius 0.5), not taken
//! from the code under test.
//!
//! Checked per shape and resolution:
//! * accuracy over the active voxels: RMS |φ − exact| ≤ 0.05 voxel, max ≤ 0.2 voxel;
//! * completeness: every voxel with |exact| < (band − 0.1)·h is active;
//! * validity, at every voxel of the shape's box grown by band + 3 voxels: active voxels have
//!   |φ| < band·h; every other voxel (inactive leaf voxels, tiles, background) reads exactly
//!   ±band·h with the sign of the exact distance; nothing is active outside that box;
//! * tiles: every tile of the level set is an inactive −band·h tile whose voxels all lie deeper
//!   than (band − 0.1)·h inside, and every tile of the sampler's φ₀ is an inactive −∞ tile
//!   wholly inside (checked by recursive subdivision with the distance's Lipschitz bound 1).

use glam::{DVec3, IVec3};
use whorl::blobtree::Model;
use whorl::grid::{Accessor, Grid, LevelSetError, LevelSetParts, TileLevel, Transform};
use whorl::level_set::{LevelSet, narrow_band};
use whorl::models::{analytic_distance, builtin};
use whorl::sample::{SampleOptions, sample};

const BAND: f64 = 3.0;
const RESOLUTIONS: [u32; 3] = [64, 128, 256];

/// A test shape: its exact signed distance and the box of its surface.
struct Shape {
    name: &'static str,
    exact: fn(DVec3) -> f64,
    lo: DVec3,
    hi: DVec3,
}

fn sphere(p: DVec3) -> f64 {
    p.length() - 1.0
}

fn torus(p: DVec3) -> f64 {
    let ring = (p.x * p.x + p.z * p.z).sqrt() - 1.0;
    (ring * ring + p.y * p.y).sqrt() - 0.25
}

fn capsule(p: DVec3) -> f64 {
    let y = p.y.clamp(-1.0, 1.0);
    (p - DVec3::new(0.0, y, 0.0)).length() - 0.5
}

fn shape(name: &str) -> Shape {
    match name {
        "sphere" => Shape {
            name: "sphere",
            exact: sphere,
            lo: DVec3::splat(-1.0),
            hi: DVec3::splat(1.0),
        },
        "torus" => Shape {
            name: "torus",
            exact: torus,
            lo: DVec3::new(-1.25, -0.25, -1.25),
            hi: DVec3::new(1.25, 0.25, 1.25),
        },
        "capsule" => Shape {
            name: "capsule",
            exact: capsule,
            lo: DVec3::new(-0.5, -1.5, -0.5),
            hi: DVec3::new(0.5, 1.5, 0.5),
        },
        _ => unreachable!(),
    }
}

fn position(ijk: IVec3, h: f64) -> DVec3 {
    ijk.as_dvec3() * h
}

/// Whether every voxel centre of the cube `[lo, lo + n − 1]³` has exact distance `< thr`
/// (recursive subdivision; the distance is 1-Lipschitz).
fn all_below(exact: fn(DVec3) -> f64, lo: IVec3, n: i32, h: f64, thr: f64) -> bool {
    let c = (lo.as_dvec3() + DVec3::splat((n - 1) as f64 / 2.0)) * h;
    let r = (n - 1) as f64 * h * 3f64.sqrt() / 2.0;
    let d = exact(c);
    if d + r < thr {
        return true;
    }
    if n == 1 || d - r >= thr {
        return n == 1 && d < thr;
    }
    let m = n / 2;
    (0..8).all(|k| {
        let o = lo + IVec3::new(k >> 2 & 1, k >> 1 & 1, k & 1) * m;
        all_below(exact, o, m, h, thr)
    })
}

/// Every tile of a grid: (level, origin, value, active).
fn tiles(g: &Grid<f32>) -> Vec<(TileLevel, IVec3, f32, bool)> {
    TileLevel::ALL
        .into_iter()
        .flat_map(|l| {
            g.tiles(l)
                .map(|t| (t.level, t.origin, t.tile.value, t.tile.active))
        })
        .collect()
}

struct Outcome {
    rms: f64,
    max: f64,
    active: u64,
    secs: f64,
}

/// Builds the level set of a shape at `res` and runs every check; returns the accuracy.
fn check(name: &str, res: u32) -> Outcome {
    let t0 = std::time::Instant::now();
    let sh = shape(name);
    let model = Model::compile(&builtin(name).unwrap()).unwrap();
    let opts = SampleOptions::for_resolution(&model, res, BAND).unwrap();
    let h = opts.voxel_size;
    let s = sample(&model, &opts).unwrap();

    // The sampler's inside tiles: inactive −∞, wholly inside (every voxel within the band of
    // them is inside too, so their voxels are at least band·h deep; allow 0.1 voxel).
    for (level, origin, value, active) in tiles(&s.phi) {
        assert!(
            value == f32::NEG_INFINITY && !active,
            "{name} {res}: φ₀ tile {level:?} {origin} = {value} {active}"
        );
        assert!(
            all_below(sh.exact, origin, level.dim(), h, -(BAND - 0.1) * h),
            "{name} {res}: φ₀ inside tile {level:?} at {origin} is not wholly inside the band"
        );
    }

    let ls: LevelSet = narrow_band(s, &Default::default());
    assert_eq!(ls.voxel_size(), h);
    // `narrow_band` stores band = (band·h as f32)/h, within f32 rounding of the band asked.
    assert!(
        (ls.band() - BAND).abs() < 1e-6,
        "{name} {res}: band {}",
        ls.band()
    );
    let bg = ls.background();
    assert_eq!(bg, (BAND * h) as f32);
    assert_eq!(ls.surface().background(), bg);
    assert!(ls.surface().same_leaf_layout(ls.color()) && ls.surface().same_leaf_layout(ls.part()));

    // Accuracy over the active voxels.
    let (mut sum2, mut max, mut n) = (0.0f64, 0.0f64, 0u64);
    let mut worst = IVec3::ZERO;
    for (ijk, phi) in ls.surface().active_voxels() {
        assert!(
            (phi as f64).abs() < bg as f64,
            "{name} {res}: active {ijk} holds {phi}, band {bg}"
        );
        let e = (phi as f64 - (sh.exact)(position(ijk, h))).abs() / h;
        sum2 += e * e;
        n += 1;
        if e > max {
            max = e;
            worst = ijk;
        }
    }
    assert!(n > 0);
    let rms = (sum2 / n as f64).sqrt();

    // Tiles of the level set.
    for (level, origin, value, active) in tiles(ls.surface()) {
        assert!(
            value == -bg && !active,
            "{name} {res}: tile {level:?} {origin} = {value} {active}"
        );
        assert!(
            all_below(sh.exact, origin, level.dim(), h, -(BAND - 0.1) * h),
            "{name} {res}: inside tile {level:?} at {origin} reaches the band"
        );
    }

    // Completeness and validity at every voxel of the shape's box grown by band + 3 voxels.
    let margin = BAND.ceil() as i32 + 3;
    let imin = (sh.lo / h).floor().as_ivec3() - IVec3::splat(margin);
    let imax = (sh.hi / h).ceil().as_ivec3() + IVec3::splat(margin);
    let (bb_lo, bb_hi) = ls.surface().active_bbox().unwrap();
    assert!(
        bb_lo.cmpge(imin).all() && bb_hi.cmple(imax).all(),
        "{name} {res}: active voxels {bb_lo}..{bb_hi} outside {imin}..{imax}"
    );
    let mut acc = Accessor::new(ls.surface());
    let mut missing = 0u64;
    let mut bad = 0u64;
    let mut first: Option<String> = None;
    let thr = (BAND - 0.1) * h;
    for x in imin.x..=imax.x {
        for y in imin.y..=imax.y {
            for z in imin.z..=imax.z {
                let ijk = IVec3::new(x, y, z);
                let d = (sh.exact)(position(ijk, h));
                let probe = acc.probe(ijk);
                let (v, active) = (probe.value(), probe.is_active());
                if active {
                    // |φ| < band·h was checked above for every active voxel.
                    continue;
                }
                if d.abs() < thr {
                    missing += 1;
                    first.get_or_insert_with(|| {
                        format!("inactive {ijk} at distance {:.3} voxel, value {v}", d / h)
                    });
                } else if !((v == bg && d > 0.0) || (v == -bg && d < 0.0)) {
                    bad += 1;
                    first.get_or_insert_with(|| {
                        format!("{ijk} at distance {:.3} voxel holds {v}", d / h)
                    });
                }
            }
        }
    }
    assert!(
        missing == 0 && bad == 0,
        "{name} {res}: {missing} voxels within (band − 0.1)·h inactive, {bad} wrong inactive values; first: {}",
        first.unwrap_or_default()
    );
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "{name:8} res {res:4}: h = {h:.6}, {n:8} active voxels, RMS {rms:.4} voxel, max {max:.4} voxel (at {worst}), {secs:.2} s"
    );
    Outcome {
        rms,
        max,
        active: n,
        secs,
    }
}

fn shape_at_all_resolutions(name: &str) {
    let mut fails = Vec::new();
    for res in RESOLUTIONS {
        let o = check(name, res);
        assert!(o.active > 1000);
        let _ = o.secs;
        if !(o.rms <= 0.05 && o.max <= 0.2) {
            fails.push(format!(
                "res {res}: RMS {:.4} voxel, max {:.4} voxel",
                o.rms, o.max
            ));
        }
    }
    assert!(
        fails.is_empty(),
        "{name}: accuracy bound (RMS ≤ 0.05, max ≤ 0.2 voxel) broken: {fails:?}"
    );
}

#[test]
fn sphere_is_accurate_complete_and_valid() {
    shape_at_all_resolutions("sphere");
}

#[test]
fn torus_is_accurate_complete_and_valid() {
    shape_at_all_resolutions("torus");
}

#[test]
fn capsule_is_accurate_complete_and_valid() {
    shape_at_all_resolutions("capsule");
}

/// The distances written here agree with the library's `analytic_distance` (which the
/// benchmarks and other tests use), and the shapes' boxes are the ones the sampler finds.
#[test]
fn exact_distances_match_the_shape_definitions() {
    let pts = [
        DVec3::new(0.3, -0.7, 0.2),
        DVec3::new(1.1, 0.05, -0.4),
        DVec3::new(0.0, 1.4, 0.0),
        DVec3::new(-0.9, 0.0, 0.9),
        DVec3::ZERO,
    ];
    for name in ["sphere", "torus", "capsule"] {
        let sh = shape(name);
        let lib = analytic_distance(name).unwrap();
        for p in pts {
            assert!(((sh.exact)(p) - lib(p)).abs() < 1e-12, "{name} at {p}");
        }
        let model = Model::compile(&builtin(name).unwrap()).unwrap();
        let b = whorl::sample::model_box(&model, 1e-3).unwrap();
        for a in 0..3 {
            assert!(
                (b.min[a] as f64 - sh.lo[a]).abs() < 2e-3,
                "{} box {b:?}",
                sh.name
            );
            assert!(
                (b.max[a] as f64 - sh.hi[a]).abs() < 2e-3,
                "{} box {b:?}",
                sh.name
            );
        }
    }
}

/// The narrow band of a built-in shape at resolution `res`.
fn band_of(name: &str, res: u32) -> LevelSet {
    let opts = whorl::BuildOptions::at_resolution(res).band(BAND);
    whorl::build(&whorl::ModelSpec::builtin(name), &opts)
        .unwrap()
        .into_level_set()
}

#[test]
fn the_checking_constructor_takes_a_narrow_band_and_keeps_its_transform() {
    let ls = band_of("sphere", 32);
    // What the algorithm builds meets the invariant the type doc states.
    ls.check().unwrap();
    assert_eq!(ls.transform().origin, DVec3::ZERO);
    let h = ls.voxel_size();
    let moved = Transform::new(h, DVec3::new(0.25, -1.0, 3.0));
    let mut parts = ls.clone().into_parts();
    parts.transform = moved;
    let placed = LevelSet::new(parts).unwrap();
    assert_eq!(placed.transform(), moved);
    assert_eq!(placed.voxel_size(), h);
    assert_eq!(placed.band(), ls.band());
    // φ is in world units: moving keeps the voxel size, changing it is refused.
    let err = ls
        .clone()
        .with_transform(Transform::new(2.0 * h, DVec3::ZERO))
        .unwrap_err();
    assert!(matches!(err, LevelSetError::VoxelSize { .. }), "{err}");
    assert_eq!(ls.with_transform(moved).unwrap().transform(), moved);
}

#[test]
fn the_checking_constructor_refuses_what_is_not_a_narrow_band() {
    let ls = band_of("sphere", 32);
    let bg = ls.background();
    let h = ls.voxel_size();
    let with = |f: &dyn Fn(&mut LevelSetParts)| {
        let mut p = ls.clone().into_parts();
        f(&mut p);
        LevelSet::new(p).unwrap_err()
    };
    let e = with(&|p| p.band = 0.0);
    assert!(matches!(e, LevelSetError::Band(_)), "{e}");
    let e = with(&|p| p.band = f64::NAN);
    assert!(matches!(e, LevelSetError::Band(_)), "{e}");
    let e = with(&|p| p.transform = Transform::new(-h, DVec3::ZERO));
    assert!(matches!(e, LevelSetError::Transform { .. }), "{e}");
    let e = with(&|p| p.transform = Transform::new(h, DVec3::splat(f64::INFINITY)));
    assert!(matches!(e, LevelSetError::Transform { .. }), "{e}");
    let e = with(&|p| p.color = Grid::new([0.0; 3]));
    assert!(matches!(e, LevelSetError::Topology(_)), "{e}");
    let e = with(&|p| p.part = p.surface.map_values(|_| 0).tap_remove_first_leaf());
    assert!(matches!(e, LevelSetError::Topology(_)), "{e}");
    // An active voxel (on the surface of the unit sphere) with a value beyond the band.
    let on = IVec3::new((1.0 / h).round() as i32, 0, 0);
    assert!(ls.surface().is_active(on));
    let e = with(&|p| p.surface.set_value_only(on, 2.0 * bg));
    assert!(matches!(e, LevelSetError::NotNarrowBand { .. }), "{e}");
    assert!(
        e.to_string().contains(&format!("{:?}", on.to_array())),
        "{e}"
    );
    // An inactive leaf voxel that is not ±background.
    let off = ls
        .surface()
        .leaves()
        .find_map(|l| (0..512).find(|&k| !l.is_active(k)).map(|k| l.coord_of(k)))
        .unwrap();
    let e = with(&|p| p.surface.set_value_only(off, 0.0));
    assert!(matches!(e, LevelSetError::NotNarrowBand { .. }), "{e}");
    // A NaN.
    let e = with(&|p| p.surface.set_value_only(on, f32::NAN));
    assert!(matches!(e, LevelSetError::NotNarrowBand { .. }), "{e}");
    // A band that does not match the stored values (half the width).
    let e = with(&|p| p.band *= 0.5);
    assert!(matches!(e, LevelSetError::NotNarrowBand { .. }), "{e}");
    // A surface alone gets zero attributes on its topology.
    let s = LevelSet::from_surface(ls.surface().clone(), ls.transform(), ls.band()).unwrap();
    assert!(s.surface().same_leaf_layout(s.color()));
    assert!(s.surface().same_leaf_layout(s.part()));
}

/// A grid without its first leaf (in leaf index order): another topology.
trait RemoveFirstLeaf {
    fn tap_remove_first_leaf(self) -> Self;
}

impl RemoveFirstLeaf for Grid<i32> {
    fn tap_remove_first_leaf(mut self) -> Self {
        let o = self.leaf(0).origin();
        self.set_tile(TileLevel::Tile8, o, 0, false);
        self
    }
}

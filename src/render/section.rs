//! Cross-sections: a level set cut by half-spaces, so that the renderer shows the
//! cut face.
//!
//! A [`Plane`] keeps the side opposite its normal: the cut solid is {φ < 0} ∩ {n·(x − p) < 0},
//! whose signed distance is approximated (exactly away from the edge where the surface meets
//! the plane) by max(φ, n·(x − p)). [`section`] evaluates it on every voxel of the kept part of
//! the level set's inside box (grown by the band), so the deep inside tiles of a solid body
//! become a cut face too. The colour and part grids are kept as they are: on a thin wall
//! (thinner than twice the band) they cover the whole cut face, so the face shows the part
//! colours; deeper inside, where they hold nothing, the renderer's default albedo shows. A
//! thickness grid, which covers the whole interior, colours the cut face on the thickness
//! scale.

use glam::{DVec3, IVec3};
use rayon::prelude::*;

use super::RenderGrids;
use crate::grid::{Accessor, Grid, LEAF_DIM};

/// A cutting plane through `point` (world units); the side its `normal` points to is removed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: DVec3,
    /// The normal (any length > 0): the removed side.
    pub normal: DVec3,
}

/// A `--section` value before the model's centre is known: an axis through the centre, or a
/// plane given in full.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SectionSpec {
    /// The plane through the centre of the surface's box, normal to this axis (0 x, 1 y, 2 z),
    /// removing the + side.
    Axis(usize),
    /// A point and a normal.
    Plane(Plane),
}

/// Why a section value does not parse (each names the value).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SectionSpecError {
    /// Not an axis and not a list of numbers.
    #[error("bad section '{0}': expected x, y, z or six numbers px,py,pz,nx,ny,nz")]
    NotNumbers(String),
    /// Numbers, but not six finite ones.
    #[error("bad section '{0}': expected x, y, z or six finite numbers px,py,pz,nx,ny,nz")]
    NotSixFinite(String),
    /// The normal is zero.
    #[error("bad section '{0}': the normal (nx, ny, nz) is zero")]
    ZeroNormal(String),
}

impl SectionSpec {
    /// Parses `x`, `y`, `z` or `px,py,pz,nx,ny,nz` (six finite numbers, the normal not zero).
    pub fn parse(s: &str) -> Result<SectionSpec, SectionSpecError> {
        match s.trim() {
            "x" => return Ok(SectionSpec::Axis(0)),
            "y" => return Ok(SectionSpec::Axis(1)),
            "z" => return Ok(SectionSpec::Axis(2)),
            _ => {}
        }
        let v: Vec<f64> = s
            .split(',')
            .map(|t| t.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| SectionSpecError::NotNumbers(s.to_string()))?;
        if v.len() != 6 || v.iter().any(|x| !x.is_finite()) {
            return Err(SectionSpecError::NotSixFinite(s.to_string()));
        }
        let normal = DVec3::new(v[3], v[4], v[5]);
        if normal.length() < 1e-12 {
            return Err(SectionSpecError::ZeroNormal(s.to_string()));
        }
        Ok(SectionSpec::Plane(Plane {
            point: DVec3::new(v[0], v[1], v[2]),
            normal,
        }))
    }

    /// The plane, an axis one through `centre`.
    pub fn plane(self, centre: DVec3) -> Plane {
        match self {
            SectionSpec::Plane(p) => p,
            SectionSpec::Axis(a) => {
                let mut n = DVec3::ZERO;
                n[a] = 1.0;
                Plane {
                    point: centre,
                    normal: n,
                }
            }
        }
    }
}

/// The world centre of the inside voxels' box (the leaves and tiles with φ ≤ 0); `None`
/// for an empty surface.
pub fn centre(grids: &RenderGrids<'_>) -> Option<DVec3> {
    let (lo, hi) = grids.inside_box()?;
    Some(grids.transform.index_to_world_f((lo + hi).as_dvec3() * 0.5))
}

/// The level set `grids.surface` cut by the planes (the intersection of the half-spaces each
/// keeps), on the same lattice and with the same background. Deterministic: every voxel's
/// value depends on that voxel only.
pub fn section(grids: &RenderGrids<'_>, planes: &[Plane]) -> Grid<f32> {
    let surface = grids.surface;
    let transform = grids.transform;
    let bg = surface.background();
    let units: Vec<(DVec3, DVec3)> = planes
        .iter()
        .map(|p| (p.point, p.normal.normalize()))
        .collect();
    let plane_d = |ijk: IVec3| -> f32 {
        let x = transform.index_to_world(ijk);
        units
            .iter()
            .map(|(p, n)| n.dot(x - *p))
            .fold(f64::NEG_INFINITY, f64::max) as f32
    };
    let mut out = Grid::new(bg);
    let Some((lo, hi)) = grids.inside_box() else {
        return out;
    };
    let band_voxels = (bg as f64 / transform.voxel_size).ceil() as i32;
    let grow = IVec3::splat(band_voxels + 2);
    let (lo, hi) = (lo - grow, hi + grow);
    let l = LEAF_DIM;
    let leaf_lo = lo.div_euclid(IVec3::splat(l)) * l;
    let leaf_hi = hi.div_euclid(IVec3::splat(l)) * l;
    let mut origins = Vec::new();
    for z in (leaf_lo.z..=leaf_hi.z).step_by(l as usize) {
        for y in (leaf_lo.y..=leaf_hi.y).step_by(l as usize) {
            for x in (leaf_lo.x..=leaf_hi.x).step_by(l as usize) {
                origins.push(IVec3::new(x, y, z));
            }
        }
    }
    // Per leaf: the cut values and states (leaves wholly outside are left out).
    let leaves: Vec<(IVec3, Vec<(f32, bool)>)> = origins
        .par_chunks(64)
        .flat_map_iter(|chunk| {
            let mut acc = Accessor::new(surface);
            chunk
                .iter()
                .filter_map(|&o| {
                    let mut vals = Vec::with_capacity((l * l * l) as usize);
                    let mut any = false;
                    for i in 0..l {
                        for j in 0..l {
                            for k in 0..l {
                                let ijk = o + IVec3::new(i, j, k);
                                let v = acc.get(ijk).max(plane_d(ijk));
                                any |= v < bg;
                                vals.push((v.clamp(-bg, bg), v.abs() < bg));
                            }
                        }
                    }
                    any.then_some((o, vals))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    for (o, vals) in leaves {
        let mut it = vals.into_iter();
        for i in 0..l {
            for j in 0..l {
                for k in 0..l {
                    let (v, active) = it.next().expect("a value per voxel");
                    if active || v < 0.0 {
                        out.set_active(o + IVec3::new(i, j, k), v, active);
                    }
                }
            }
        }
    }
    out.prune();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_axes_and_planes() {
        assert_eq!(SectionSpec::parse("y"), Ok(SectionSpec::Axis(1)));
        let p = SectionSpec::parse("0,1,2, 0,0,-1").unwrap();
        assert_eq!(
            p.plane(DVec3::ZERO),
            Plane {
                point: DVec3::new(0.0, 1.0, 2.0),
                normal: DVec3::new(0.0, 0.0, -1.0)
            }
        );
        let bad = |s: &str| SectionSpec::parse(s).unwrap_err();
        assert_eq!(bad("w"), SectionSpecError::NotNumbers("w".into()));
        assert!(matches!(
            bad("0,0,0,0,0,0"),
            SectionSpecError::ZeroNormal(_)
        ));
        assert!(matches!(bad("1,2,3"), SectionSpecError::NotSixFinite(_)));
        assert!(matches!(
            bad("0,0,nan,1,0,0"),
            SectionSpecError::NotSixFinite(_)
        ));
    }
}

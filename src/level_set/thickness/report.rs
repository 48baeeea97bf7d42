//! The thickness report (docs/math.md §7.4): statistics over the measured interior voxels (min,
//! mean, standard deviation, max, percentiles, a histogram), the saturated voxels counted
//! apart, the surface map's area-weighted summary, and the thin regions: 26-connected
//! components of surface points thinner than a minimum, with their size and place.
//!
//! Everything is in world units. Percentiles come from a 4096-bin histogram between min and
//! max (error ≤ (max − min)/4096), so memory does not grow with the voxel count.

use std::collections::{BTreeMap, HashMap};

use rayon::prelude::*;
use serde::Serialize;

use super::{Thickness, ThicknessStats};

/// Options of [`report`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReportOptions {
    /// The minimum acceptable thickness (world units): surface points below it form the
    /// thin regions. `None`: no thin-region analysis.
    pub min_thickness: Option<f64>,
    /// About how many histogram bins (the width is rounded up to 1, 2, 2.5 or 5 × 10ⁿ). Default 40.
    pub bins: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            min_thickness: None,
            bins: 40,
        }
    }
}

/// One histogram bin: thickness in `[lo, hi)`, world units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bin {
    /// Lower edge.
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Measured interior voxels in the bin.
    pub count: u64,
}

/// Saturated voxels: thicker than the limit, counted apart and never as values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Saturation {
    /// The limit (`max_thickness`), world units; `None` when the march was unlimited.
    pub at_least: Option<f64>,
    /// Saturated interior voxels.
    pub voxels: u64,
    /// Their fraction of the interior voxels.
    pub fraction: f64,
    /// Saturated surface area, world units².
    pub surface_area: f64,
}

/// The area-weighted summary of the surface map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SurfaceSummary {
    /// Surface points (interior voxels with an exterior axis neighbour).
    pub points: usize,
    /// Total surface area estimate, world units².
    pub area: f64,
    /// Least thickness at a (measured) surface point.
    pub min: Option<f64>,
    /// Area-weighted mean thickness over the measured surface.
    pub mean: Option<f64>,
    /// Greatest measured thickness at a surface point.
    pub max: Option<f64>,
}

/// A connected thin region of the surface.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThinRegion {
    /// Surface points in the region.
    pub voxels: usize,
    /// Its area, world units².
    pub area: f64,
    /// Area-weighted centroid, world.
    pub centroid: [f64; 3],
    /// Bounding box of its voxel centres, world.
    pub bbox_min: [f64; 3],
    /// Bounding box of its voxel centres, world.
    pub bbox_max: [f64; 3],
    /// Least thickness in the region, world units.
    pub min_thickness: f64,
    /// Where that least thickness is, world.
    pub min_at: [f64; 3],
}

/// The JSON report of `whorl thickness`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Always "world": every length is in the level set's world units.
    pub units: &'static str,
    /// Voxel size h.
    pub voxel_size: f64,
    /// Least measured thickness over the interior voxels.
    pub min: Option<f64>,
    /// Mean over the measured interior voxels.
    pub mean: Option<f64>,
    /// Standard deviation over the measured interior voxels.
    pub std: Option<f64>,
    /// Greatest measured thickness.
    pub max: Option<f64>,
    /// Percentiles "5", "25", "50", "75", "95" of the measured interior voxels.
    pub percentiles: BTreeMap<String, f64>,
    /// Histogram of the measured interior voxels.
    pub histogram: Vec<Bin>,
    /// Width of the histogram bins.
    pub bin_width: f64,
    /// Interior voxels.
    pub interior_voxels: u64,
    /// Measured interior voxels.
    pub measured_voxels: u64,
    /// Saturated voxels.
    pub saturated: Saturation,
    /// The surface map.
    pub surface: SurfaceSummary,
    /// The minimum thickness asked for (`--min`), if any.
    pub min_thickness: Option<f64>,
    /// Surface area with a measured thickness below the minimum, world units².
    pub area_below_min: Option<f64>,
    /// The thin regions, largest area first.
    pub thin_regions: Vec<ThinRegion>,
    /// Counts and timings of the measurement.
    pub stats: ThicknessStats,
}

/// Rounds `x > 0` up to 1, 2, 2.5 or 5 × 10ⁿ.
pub fn nice_step(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let k = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|&k| m <= k * (1.0 + 1e-9))
        .unwrap_or(10.0);
    k * p
}

/// Builds the report of a measurement.
pub fn report(t: &Thickness, opts: &ReportOptions) -> Report {
    let h = t.voxel_size;
    // Pass 1: count, min, max, sums.
    let (n, lo, hi, s1, s2) = t
        .grid
        .par_leaves()
        .map(|l| {
            let mut r = (0u64, f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
            for o in l.value_mask().iter_ones() {
                let v = l.get(o) as f64;
                r.0 += 1;
                r.1 = r.1.min(v);
                r.2 = r.2.max(v);
                r.3 += v;
                r.4 += v * v;
            }
            r
        })
        .reduce(
            || (0, f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0),
            |a, b| (a.0 + b.0, a.1.min(b.1), a.2.max(b.2), a.3 + b.3, a.4 + b.4),
        );
    let have = n > 0;
    let mean = have.then(|| s1 / n as f64);
    let std = mean.map(|m| (s2 / n as f64 - m * m).max(0.0).sqrt());

    // Pass 2: a fine histogram for the percentiles and the report's bins.
    let bins = opts.bins.clamp(1, 10_000);
    let width = if have {
        nice_step(hi / bins as f64)
    } else {
        1.0
    };
    let nbins = if have {
        ((hi / width).floor() as usize + 1).max(1)
    } else {
        0
    };
    const FINE: usize = 4096;
    let span = (hi - lo).max(1e-12);
    let (fine, coarse) = t
        .grid
        .par_leaves()
        .fold(
            || (vec![0u64; FINE], vec![0u64; nbins]),
            |(mut f, mut c), l| {
                for o in l.value_mask().iter_ones() {
                    let v = l.get(o) as f64;
                    let i = (((v - lo) / span) * FINE as f64) as usize;
                    f[i.min(FINE - 1)] += 1;
                    let j = (v / width) as usize;
                    c[j.min(nbins - 1)] += 1;
                }
                (f, c)
            },
        )
        .reduce(
            || (vec![0u64; FINE], vec![0u64; nbins]),
            |(mut a, mut b), (x, y)| {
                a.iter_mut().zip(&x).for_each(|(p, q)| *p += q);
                b.iter_mut().zip(&y).for_each(|(p, q)| *p += q);
                (a, b)
            },
        );
    let mut percentiles = BTreeMap::new();
    if have {
        for p in [5u32, 25, 50, 75, 95] {
            let target = p as f64 / 100.0 * n as f64;
            let mut cum = 0.0f64;
            let mut value = hi;
            for (i, &c) in fine.iter().enumerate() {
                if c > 0 && cum + c as f64 >= target {
                    let frac = ((target - cum) / c as f64).clamp(0.0, 1.0);
                    value = lo + span * (i as f64 + frac) / FINE as f64;
                    break;
                }
                cum += c as f64;
            }
            percentiles.insert(p.to_string(), value.clamp(lo, hi));
        }
    }
    let histogram = coarse
        .iter()
        .enumerate()
        .map(|(i, &count)| Bin {
            lo: i as f64 * width,
            hi: (i + 1) as f64 * width,
            count,
        })
        .collect();

    // The surface map.
    let measured_pts = t.surface.iter().filter(|p| !p.saturated);
    let area: f64 = t.surface.iter().map(|p| p.area as f64).sum();
    let m_area: f64 = measured_pts.clone().map(|p| p.area as f64).sum();
    let m_sum: f64 = measured_pts
        .clone()
        .map(|p| p.area as f64 * p.thickness as f64)
        .sum();
    let s_min = measured_pts
        .clone()
        .map(|p| p.thickness as f64)
        .reduce(f64::min);
    let s_max = measured_pts.map(|p| p.thickness as f64).reduce(f64::max);
    let sat_area: f64 = t
        .surface
        .iter()
        .filter(|p| p.saturated)
        .map(|p| p.area as f64)
        .sum();
    let surface = SurfaceSummary {
        points: t.surface.len(),
        area,
        min: s_min,
        mean: (m_area > 0.0).then(|| m_sum / m_area),
        max: s_max,
    };

    // Thin regions.
    let (area_below_min, thin_regions) = match opts.min_thickness {
        Some(min) => {
            let regions = thin_regions(t, min);
            (Some(regions.iter().map(|r| r.area).sum()), regions)
        }
        None => (None, Vec::new()),
    };
    let st = &t.stats;
    Report {
        units: "world",
        voxel_size: h,
        min: have.then_some(lo),
        mean,
        std,
        max: have.then_some(hi),
        percentiles,
        histogram,
        bin_width: width,
        interior_voxels: st.interior_voxels,
        measured_voxels: st.measured_voxels,
        saturated: Saturation {
            at_least: t.saturation.map(|s| s as f64),
            voxels: st.saturated_voxels,
            fraction: if st.interior_voxels > 0 {
                st.saturated_voxels as f64 / st.interior_voxels as f64
            } else {
                0.0
            },
            surface_area: sat_area,
        },
        surface,
        min_thickness: opts.min_thickness,
        area_below_min,
        thin_regions,
        stats: *st,
    }
}

/// 26-connected components of the measured surface points thinner than `min`; places in
/// world units (placed by the measured level set's transform).
pub fn thin_regions(t: &Thickness, min: f64) -> Vec<ThinRegion> {
    let h = t.voxel_size;
    let origin = t.transform.origin.to_array();
    let thin: Vec<usize> = (0..t.surface.len())
        .filter(|&i| !t.surface[i].saturated && (t.surface[i].thickness as f64) < min)
        .collect();
    let index: HashMap<[i32; 3], usize> = thin.iter().map(|&i| (t.surface[i].ijk, i)).collect();
    let mut seen = vec![false; t.surface.len()];
    let mut regions = Vec::new();
    for &start in &thin {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let mut members = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(i);
            let p = t.surface[i].ijk;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let q = [p[0] + dx, p[1] + dy, p[2] + dz];
                        if let Some(&j) = index.get(&q)
                            && !seen[j]
                        {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        members.sort_unstable();
        let mut area = 0.0f64;
        let mut c = [0.0f64; 3];
        let mut plain = [0.0f64; 3];
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut best = (f64::INFINITY, [0.0f64; 3]);
        for &i in &members {
            let sp = &t.surface[i];
            let w = [0, 1, 2].map(|k| origin[k] + sp.ijk[k] as f64 * h);
            let a = sp.area as f64;
            area += a;
            for k in 0..3 {
                c[k] += a * w[k];
                plain[k] += w[k];
                lo[k] = lo[k].min(w[k]);
                hi[k] = hi[k].max(w[k]);
            }
            if (sp.thickness as f64) < best.0 {
                best = (sp.thickness as f64, w);
            }
        }
        let centroid = if area > 0.0 {
            c.map(|v| v / area)
        } else {
            plain.map(|v| v / members.len() as f64)
        };
        regions.push(ThinRegion {
            voxels: members.len(),
            area,
            centroid,
            bbox_min: lo,
            bbox_max: hi,
            min_thickness: best.0,
            min_at: best.1,
        });
    }
    regions.sort_by(|a, b| {
        b.area
            .total_cmp(&a.area)
            .then(a.bbox_min[0].total_cmp(&b.bbox_min[0]))
            .then(a.bbox_min[1].total_cmp(&b.bbox_min[1]))
            .then(a.bbox_min[2].total_cmp(&b.bbox_min[2]))
    });
    regions
}

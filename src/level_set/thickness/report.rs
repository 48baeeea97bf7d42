//! The thickness report (docs/math.md §7.4): statistics over the measured interior voxels (min,
//! mean, standard deviation, max, percentiles, a histogram), the saturated voxels counted
//! apart, the surface map's area-weighted summary, and the thin regions: 26-connected
//! components of surface points thinner than a minimum, with their size and place.
//!
//! Two breakdowns are over the *surface points* (the interior voxels on the surface, each the
//! wall's thickness where it meets the surface): [`part_stats`] per part id of the level set
//! (the part is known exactly there, in the band) and [`profile`] along an angle given per
//! point (for a shell, the helico-spiral angle θ of growth).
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
    /// Statistics per part (empty unless filled by [`part_stats`]: a level set with part ids).
    pub parts: Vec<PartStats>,
    /// The thickness profile along an angle of growth (empty unless filled by [`profile`]).
    pub profile: Vec<ProfileRow>,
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
    // Pass 1: count, min, max, sums. The sums are taken over fixed runs of leaves and then
    // added in order, so that they are the same bits at any thread count.
    const RUN: usize = 1024;
    let nl = t.grid.leaf_count();
    let partial: Vec<(u64, f64, f64, f64, f64)> = (0..nl.div_ceil(RUN))
        .into_par_iter()
        .map(|run| {
            let mut r = (0u64, f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
            for li in run * RUN..((run + 1) * RUN).min(nl) {
                let l = t.grid.leaf(li);
                for o in l.value_mask().iter_ones() {
                    let v = l.get(o) as f64;
                    r.0 += 1;
                    r.1 = r.1.min(v);
                    r.2 = r.2.max(v);
                    r.3 += v;
                    r.4 += v * v;
                }
            }
            r
        })
        .collect();
    let (n, lo, hi, s1, s2) = partial
        .into_iter()
        .fold((0, f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0), |a, b| {
            (a.0 + b.0, a.1.min(b.1), a.2.max(b.2), a.3 + b.3, a.4 + b.4)
        });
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
        parts: Vec::new(),
        profile: Vec::new(),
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

/// Statistics of a set of thickness values (world units): the same figures as the report's
/// over the interior voxels, here over surface points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Values.
    pub count: u64,
    /// Least value.
    pub min: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
    /// Standard deviation.
    pub std: Option<f64>,
    /// Greatest value.
    pub max: Option<f64>,
    /// Percentiles "5", "25", "50", "75", "95" (linear between the sorted values).
    pub percentiles: BTreeMap<String, f64>,
    /// Counts in the bins of the report's histogram (its `bin_width`), up to the last
    /// non-empty one.
    pub histogram: Vec<Bin>,
}

/// The percentile `p` (0..=100) of sorted values, linear between neighbours.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let x = p / 100.0 * (sorted.len() - 1) as f64;
    let i = x.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (sorted[j] - sorted[i]) * (x - i as f64)
}

impl Stats {
    /// The statistics of `values` (sorted here), binned by `bin_width`.
    pub fn of(values: &mut [f64], bin_width: f64) -> Stats {
        values.sort_unstable_by(f64::total_cmp);
        let n = values.len();
        if n == 0 {
            return Stats {
                count: 0,
                min: None,
                mean: None,
                std: None,
                max: None,
                percentiles: BTreeMap::new(),
                histogram: Vec::new(),
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
        let width = if bin_width.is_finite() && bin_width > 0.0 {
            bin_width
        } else {
            1.0
        };
        let nbins = (values[n - 1] / width).floor().max(0.0) as usize + 1;
        let mut counts = vec![0u64; nbins.min(100_000)];
        for &v in values.iter() {
            let j = ((v / width).max(0.0) as usize).min(counts.len() - 1);
            counts[j] += 1;
        }
        Stats {
            count: n as u64,
            min: Some(values[0]),
            mean: Some(mean),
            std: Some(var.sqrt()),
            max: Some(values[n - 1]),
            percentiles: [5u32, 25, 50, 75, 95]
                .into_iter()
                .map(|p| (p.to_string(), percentile(values, p as f64)))
                .collect(),
            histogram: counts
                .iter()
                .enumerate()
                .map(|(i, &count)| Bin {
                    lo: i as f64 * width,
                    hi: (i + 1) as f64 * width,
                    count,
                })
                .collect(),
        }
    }
}

/// The statistics of one part's surface points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PartStats {
    /// The part id (the level set's `part` grid).
    pub part: i32,
    /// Its name, if the model names its parts.
    pub name: Option<String>,
    /// Surface points of the part (measured and saturated).
    pub surface_points: usize,
    /// Saturated surface points of the part.
    pub saturated_points: usize,
    /// Their surface area, world units².
    pub area: f64,
    /// Area-weighted mean thickness over the measured points.
    pub area_mean: Option<f64>,
    /// The statistics of the measured points' thickness.
    #[serde(flatten)]
    pub stats: Stats,
}

/// Statistics of the surface points per part id: the part of a point is the `part` grid's
/// value at its voxel (a band voxel, where the level set holds the part exactly); parts in
/// id order, `names` giving their names. The histograms use `bin_width` (the report's).
pub fn part_stats(
    t: &Thickness,
    part: &crate::grid::Grid<i32>,
    names: &[(i32, &str)],
    bin_width: f64,
) -> Vec<PartStats> {
    let mut acc = part.accessor();
    /// Per part: measured values, points, saturated points, area, measured area, Σ area·τ.
    #[derive(Default)]
    struct Acc {
        values: Vec<f64>,
        points: usize,
        sat: usize,
        area: f64,
        m_area: f64,
        m_sum: f64,
    }
    let mut by: BTreeMap<i32, Acc> = BTreeMap::new();
    for sp in &t.surface {
        let id = acc.get(glam::IVec3::from_array(sp.ijk));
        let e = by.entry(id).or_default();
        e.points += 1;
        e.area += sp.area as f64;
        if sp.saturated {
            e.sat += 1;
        } else {
            e.values.push(sp.thickness as f64);
            e.m_area += sp.area as f64;
            e.m_sum += sp.area as f64 * sp.thickness as f64;
        }
    }
    by.into_iter()
        .map(|(id, mut a)| PartStats {
            part: id,
            name: names
                .iter()
                .find(|(k, _)| *k == id)
                .map(|(_, n)| n.to_string()),
            surface_points: a.points,
            saturated_points: a.sat,
            area: a.area,
            area_mean: (a.m_area > 0.0).then(|| a.m_sum / a.m_area),
            stats: Stats::of(&mut a.values, bin_width),
        })
        .collect()
}

/// One row of a thickness profile: the measured surface points whose angle is in
/// `[lo, hi)` degrees.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileRow {
    /// Least angle of the row, degrees.
    pub lo: f64,
    /// Greatest angle (excluded), degrees.
    pub hi: f64,
    /// Measured surface points.
    pub points: usize,
    /// Their area, world units².
    pub area: f64,
    /// Area-weighted mean thickness.
    pub mean: f64,
    /// Least thickness.
    pub min: f64,
    /// 25th percentile.
    pub p25: f64,
    /// Median.
    pub median: f64,
    /// 75th percentile.
    pub p75: f64,
    /// Greatest thickness.
    pub max: f64,
}

/// The thickness profile of the measured surface points against an angle (degrees) that
/// `angle` gives for a point's world position (`None`: the point is left out), in rows of
/// `step` degrees from the least angle's multiple of `step`; rows with no point are left out.
pub fn profile(
    t: &Thickness,
    step: f64,
    angle: impl Fn(glam::DVec3) -> Option<f64> + Sync,
) -> Vec<ProfileRow> {
    if !(step.is_finite() && step > 0.0) {
        return Vec::new();
    }
    let h = t.voxel_size;
    let o = t.transform.origin;
    let tagged: Vec<(i64, f64, f64)> = t
        .surface
        .par_iter()
        .filter(|sp| !sp.saturated)
        .filter_map(|sp| {
            let w = o + glam::IVec3::from_array(sp.ijk).as_dvec3() * h;
            let a = angle(w)?;
            a.is_finite().then(|| {
                (
                    (a / step).floor() as i64,
                    sp.thickness as f64,
                    sp.area as f64,
                )
            })
        })
        .collect();
    let mut rows: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
    for (k, v, a) in tagged {
        rows.entry(k).or_default().push((v, a));
    }
    rows.into_iter()
        .map(|(k, mut pts)| {
            pts.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let vals: Vec<f64> = pts.iter().map(|p| p.0).collect();
            let area: f64 = pts.iter().map(|p| p.1).sum();
            let wsum: f64 = pts.iter().map(|p| p.0 * p.1).sum();
            let mean = if area > 0.0 {
                wsum / area
            } else {
                vals.iter().sum::<f64>() / vals.len() as f64
            };
            ProfileRow {
                lo: k as f64 * step,
                hi: (k + 1) as f64 * step,
                points: vals.len(),
                area,
                mean,
                min: vals[0],
                p25: percentile(&vals, 25.0),
                median: percentile(&vals, 50.0),
                p75: percentile(&vals, 75.0),
                max: vals[vals.len() - 1],
            }
        })
        .collect()
}

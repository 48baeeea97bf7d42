//! Signed distance → fog volume, as OpenVDB's `sdfToFogVolume`.

use crate::grid::{Grid, TileLevel};

/// The fog density of a level set: 1 where φ ≤ −b, 0 where φ ≥ b and the smoothstep
/// 3t² − 2t³ of t = (b − φ)/(2b) in between (b = the background, band·h), so 0.5 on the
/// surface.
///
/// The grid has the surface's leaves; a voxel is active where its density is above 0
/// (inactive voxels hold the background 0). The inside is filled as OpenVDB's
/// `sdfToFogVolume` does: inside tiles become active tiles of value 1, and inside leaf
/// voxels active voxels of value 1.
pub fn density_from_level_set(surface: &Grid<f32>) -> Grid<f32> {
    let b = surface.background().abs();
    let density = |phi: f32| -> f32 {
        if b.is_nan() || b <= 0.0 {
            return if phi < 0.0 { 1.0 } else { 0.0 };
        }
        let t = ((b - phi) / (2.0 * b)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let mut fog = surface.map_values(density);
    fog.set_background(0.0);
    for mut leaf in fog.leaves_mut() {
        let (values, mask) = leaf.parts_mut();
        for (o, v) in values.iter_mut().enumerate() {
            if *v > 0.0 {
                mask.set_on(o);
            } else {
                *v = 0.0;
                mask.set_off(o);
            }
        }
    }
    let inside: Vec<_> = TileLevel::ALL
        .into_iter()
        .flat_map(|level| surface.tiles(level).collect::<Vec<_>>())
        .filter(|t| t.tile.value < 0.0)
        .collect();
    for t in inside {
        fog.set_tile(t.level, t.origin, 1.0, true);
    }
    fog
}

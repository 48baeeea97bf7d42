//! Pictures: the render options from Python keywords, RGB arrays and the small preview PNG
//! that Jupyter shows for a `Model` or a `LevelSet`.

use whorl::render::{RenderGrids, RenderOptions};

use crate::errors;

/// Resolution of a `Model`'s preview build.
pub const PREVIEW_RES: u32 = 80;
/// Size of the preview picture.
pub const PREVIEW_SIZE: (u32, u32) = (320, 240);

/// The options of `LevelSet.render`.
pub fn options(
    size: (u32, u32),
    azimuth: f64,
    elevation: f64,
    fov: f64,
    samples: u32,
    ao_samples: u32,
    shadows: bool,
) -> pyo3::PyResult<RenderOptions> {
    let o = RenderOptions {
        width: size.0,
        height: size.1,
        azimuth,
        elevation,
        fov_y: fov,
        samples,
        ao_samples,
        shadows,
        ..RenderOptions::default()
    };
    o.validate().map_err(|e| errors::argument(e.to_string()))?;
    Ok(o)
}

/// The preview picture of `grids` as PNG bytes.
pub fn preview_png(grids: &RenderGrids<'_>) -> Result<Vec<u8>, String> {
    let opts = RenderOptions {
        samples: 1,
        ao_samples: 4,
        ..RenderOptions::new(PREVIEW_SIZE.0, PREVIEW_SIZE.1)
    };
    let img = whorl::render::render_grids(grids, &opts).map_err(|e| e.to_string())?;
    let mut png = Vec::new();
    whorl::render::encode_srgb8_png(&mut png, img.width, img.height, &img.to_srgb8())
        .map_err(|e| e.to_string())?;
    Ok(png)
}

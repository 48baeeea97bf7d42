//! Read a level set from a `.vdb` file, measure its local wall thickness, and write the
//! histogram and a picture (the renderer's EXR has the thickness as a layer).
//!
//! `cargo run --release --example thickness_picture FILE.vdb [OUT_DIR]`; without a file, a
//! hollow sphere (outer radius 1, inner 0.7: wall 0.3) is built and written first.

use std::path::PathBuf;

use whorl::blobtree::Node;
use whorl::io::vdb::{Select, read_level_set};
use whorl::level_set::thickness::{ReportOptions, report, thickness};
use whorl::pipeline::{self, BuildOptions, ModelSpec, VdbOptions};
use whorl::render::chart::{HistogramStyle, write_histogram_png};
use whorl::render::{RenderGrids, RenderOptions, render_grids};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let input = args.next().map(PathBuf::from);
    let dir = args.next().map_or_else(std::env::temp_dir, PathBuf::from);
    let path = match input {
        Some(p) => p,
        None => {
            let shell =
                Node::difference(vec![Node::point([0.0; 3], 1.0), Node::point([0.0; 3], 0.7)]);
            let p = dir.join("shell.vdb");
            let spec = ModelSpec::node("shell", shell);
            pipeline::build_vdb(
                &spec,
                &BuildOptions::at_resolution(96),
                &p,
                &VdbOptions::default(),
            )?;
            p
        }
    };

    // The one reader: the surface grid and its attributes, with the file's transform.
    let file = read_level_set(&path, &Select::default())?;
    let th = thickness(&file.level_set, &Default::default())?;
    let rep = report(&th, &ReportOptions::default());
    println!(
        "{}: thickness min {:?} mean {:?} max {:?} over {} voxels",
        path.display(),
        rep.min,
        rep.mean,
        rep.max,
        rep.measured_voxels
    );
    let hist = dir.join("thickness-histogram.png");
    write_histogram_png(&hist, &rep, &HistogramStyle::default())?;

    let grids = RenderGrids {
        color: file.has_color.then_some(file.level_set.color()),
        part: file.has_part.then_some(file.level_set.part()),
        thickness: Some(&th.grid),
        ..RenderGrids::level_set(&file.level_set)
    };
    let img = render_grids(&grids, &RenderOptions::new(480, 360))?;
    let png = dir.join("thickness-picture.png");
    let exr = dir.join("thickness-picture.exr");
    img.write_png(&png)?;
    img.write_exr(&exr)?;
    println!(
        "-> {}, {}, {}",
        hist.display(),
        png.display(),
        exr.display()
    );
    Ok(())
}

//! The preview renderer against independent answers: depth against the analytic ray–sphere
//! intersection, misses against the background, EXR layers read back through the `exr`
//! crate, the same bytes at any thread count, and the command line.

use std::path::Path;
use std::process::Command;

use glam::DVec3;
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::pipeline::{BuildOptions, ModelSpec, build};
use whorl::render::{
    Image, MISS_PART, RenderGrids, RenderOptions, background, render, render_grids,
};

fn level_set_of(root: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", root.clone());
    build(&spec, &BuildOptions::at_resolution(res))
        .expect("builds")
        .into_level_set()
}

fn builtin(name: &str, res: u32) -> LevelSet {
    level_set_of(&whorl::models::builtin(name).expect("built-in"), res)
}

/// Options for a quick render: one ray per pixel, no shadows or occlusion.
fn quick(w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        samples: 1,
        ao_samples: 0,
        shadows: false,
        ..RenderOptions::new(w, h)
    }
}

/// Distance along the unit ray `o + t d` to the unit sphere at the origin, if it meets it,
/// and the ray's closest approach to the centre.
fn ray_sphere(o: DVec3, d: DVec3) -> (Option<f64>, f64) {
    let b = o.dot(d);
    let closest = (o - d * b).length();
    let disc = b * b - (o.length_squared() - 1.0);
    let t = (disc >= 0.0).then(|| -b - disc.sqrt());
    (t, closest)
}

#[test]
fn sphere_depth_matches_the_analytic_intersection() {
    let ls = builtin("sphere", 64);
    let h = ls.voxel_size();
    let (w, hgt) = (128, 128);
    let img = render(&ls, &quick(w, hgt)).expect("renders");
    let cam = img.camera;
    let err_at = |x: u32, y: u32| {
        let (o, d) = cam.pixel_ray(x, y);
        let (t, _) = ray_sphere(o, d);
        let t = t.unwrap_or_else(|| panic!("the ray of pixel ({x}, {y}) meets the sphere"));
        let depth = img.depth[img.index(x, y)] as f64;
        (depth - t).abs() / h
    };
    // The centre pixel.
    let centre = err_at(w / 2, hgt / 2);
    assert!(centre < 0.5, "centre pixel depth off by {centre:.3} voxels");
    // Rings at 30 % and 80 % of the sphere's projected radius, 48 pixels each.
    let (cx, cy) = cam.project(DVec3::ZERO).expect("in front");
    let (ex, _) = cam.project(cam.right * 1.0).expect("in front");
    let r_px = (ex - cx).abs() * 0.95;
    let mut worst: f64 = 0.0;
    for frac in [0.3, 0.8] {
        for k in 0..48 {
            let a = std::f64::consts::TAU * k as f64 / 48.0;
            let x = (cx + frac * r_px * a.cos()).floor() as u32;
            let y = (cy + frac * r_px * a.sin()).floor() as u32;
            worst = worst.max(err_at(x, y));
        }
    }
    assert!(worst < 0.5, "ring depth off by up to {worst:.3} voxels");
    eprintln!(
        "sphere res 64: depth error {centre:.4} voxels at the centre, up to {worst:.4} on the rings"
    );
    // Every pixel: a ray that misses the sphere by more than 2 voxels is background, one
    // that passes 2 voxels inside its rim hits and sees a unit normal pointing back at it.
    let (mut hits, mut misses) = (0, 0);
    for y in 0..hgt {
        for x in 0..w {
            let (o, d) = cam.pixel_ray(x, y);
            let (_, closest) = ray_sphere(o, d);
            let i = img.index(x, y);
            if closest > 1.0 + 2.0 * h {
                misses += 1;
                assert!(!img.is_hit(x, y), "pixel ({x}, {y}) misses the sphere");
                assert_eq!(img.depth[i], f32::INFINITY);
                assert_eq!(img.part[i], MISS_PART);
                assert_eq!(img.normal[i], [0.0; 3]);
                let bg = background(x as f64 + 0.5, y as f64 + 0.5, w, hgt);
                assert_eq!(img.beauty[i], bg, "pixel ({x}, {y}) is background");
            } else if closest < 1.0 - 2.0 * h {
                hits += 1;
                assert!(img.is_hit(x, y), "pixel ({x}, {y}) hits the sphere");
                let n = DVec3::from(img.normal[i].map(f64::from));
                let p = o + d * img.depth[i] as f64;
                assert!((n.length() - 1.0).abs() < 1e-4);
                assert!(n.dot(p.normalize()) > 0.99, "normal {n} at {p}");
            }
        }
    }
    assert!(hits > 2000 && misses > 2000, "{hits} hits, {misses} misses");
}

#[test]
fn supersampled_misses_are_exactly_background() {
    // Odd and even supersampling; the pixels next to the silhouette are supersampled, and
    // those whose whole square misses the sphere must still be exactly the background.
    let ls = builtin("sphere", 32);
    let h = ls.voxel_size();
    for samples in [2, 3] {
        let opts = RenderOptions {
            samples,
            ..RenderOptions::new(64, 48)
        };
        let img = render(&ls, &opts).expect("renders");
        let cam = img.camera;
        let footprint = 2.0 * cam.tan_half_fov_y / 48.0 * cam.eye.length();
        let mut near = 0;
        for y in 0..48 {
            for x in 0..64 {
                let (o, d) = cam.pixel_ray(x, y);
                let (_, closest) = ray_sphere(o, d);
                if closest > 1.0 + 2.0 * h + footprint {
                    let bg = background(x as f64 + 0.5, y as f64 + 0.5, 64, 48);
                    assert_eq!(img.beauty[img.index(x, y)], bg, "pixel ({x}, {y})");
                    near += usize::from(closest < 1.0 + 4.0 * footprint);
                }
            }
        }
        assert!(near > 20, "pixels close to the silhouette were checked");
        assert!(img.is_hit(32, 24));
    }
}

/// Reads every channel of an EXR: (name, f32 samples), in the file's (sorted) order.
fn read_exr(path: &Path) -> (usize, usize, Vec<(String, Vec<f32>)>) {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .expect("the EXR reads back");
    assert_eq!(image.layer_data.len(), 1, "one part");
    let layer = &image.layer_data[0];
    let size = layer.size;
    let channels = layer
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    (size.0, size.1, channels)
}

fn channel<'a>(channels: &'a [(String, Vec<f32>)], name: &str) -> &'a [f32] {
    &channels
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("channel {name}"))
        .1
}

#[test]
fn exr_layers_read_back() {
    // Two parts: a ball of part 1 on the left, of part 2 on the right, with colours.
    let root = Node::union(vec![
        Node::point([-0.7, 0.0, 0.0], 0.5)
            .with_part(1)
            .with_color([0.9, 0.2, 0.1]),
        Node::point([0.7, 0.0, 0.0], 0.5)
            .with_part(2)
            .with_color([0.1, 0.3, 0.9]),
    ]);
    let ls = level_set_of(&root, 48);
    let thickness = ls.surface().map_values(|_| 0.25f32);
    let grids = RenderGrids::level_set(&ls).with_thickness(&thickness);
    let opts = RenderOptions {
        azimuth: 0.0,
        elevation: 0.0,
        ..RenderOptions::new(80, 40)
    };
    let img = render_grids(&grids, &opts).expect("renders");
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("layers.exr");
    img.write_exr(&path).expect("writes");
    let (w, h, ch) = read_exr(&path);
    assert_eq!((w, h), (80, 40));
    let mut names: Vec<&str> = ch.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    assert_eq!(
        names,
        [
            "B",
            "G",
            "R",
            "depth.Z",
            "normal.X",
            "normal.Y",
            "normal.Z",
            "part.id",
            "thickness.T"
        ]
    );
    for (name, values) in &ch {
        assert_eq!(values.len(), 80 * 40, "{name}");
    }
    let (r, g, b) = (channel(&ch, "R"), channel(&ch, "G"), channel(&ch, "B"));
    let (depth, part, thick) = (
        channel(&ch, "depth.Z"),
        channel(&ch, "part.id"),
        channel(&ch, "thickness.T"),
    );
    let normal = [
        channel(&ch, "normal.X"),
        channel(&ch, "normal.Y"),
        channel(&ch, "normal.Z"),
    ];
    for i in 0..80 * 40 {
        assert_eq!([r[i], g[i], b[i]], img.beauty[i]);
        assert_eq!(depth[i].to_bits(), img.depth[i].to_bits());
        assert_eq!(part[i], img.part[i] as f32);
        assert_eq!([normal[0][i], normal[1][i], normal[2][i]], img.normal[i]);
        assert_eq!(thick[i], img.thickness.as_ref().expect("thickness")[i]);
    }
    // What the layers hold: the left ball is part 1 and red, the right one part 2 and blue;
    // misses have infinite depth and part −1.
    let left = img.index(80 / 2 - 12, 20);
    let right = img.index(80 / 2 + 12, 20);
    assert_eq!((part[left], part[right]), (1.0, 2.0));
    assert!(
        r[left] > b[left] && b[right] > r[right],
        "colour from the colour grid"
    );
    assert!((thick[left] - 0.25).abs() < 1e-6);
    assert_eq!((depth[0], part[0], thick[0]), (f32::INFINITY, -1.0, 0.0));
    // Without a thickness grid there is no thickness layer.
    let img = render(&ls, &quick(16, 8)).expect("renders");
    img.write_exr(&path).expect("writes");
    let (_, _, ch) = read_exr(&path);
    assert_eq!(ch.len(), 8);
}

fn render_with_threads(ls: &LevelSet, opts: &RenderOptions, threads: usize) -> Image {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a pool")
        .install(|| render(ls, opts).expect("renders"))
}

#[test]
fn the_same_image_at_any_thread_count() {
    let ls = builtin("torus", 48);
    // Default shading (supersamples, shadows, occlusion) and a size that is not a whole
    // number of tiles.
    let opts = RenderOptions {
        elevation: 35.0,
        ..RenderOptions::new(100, 70)
    };
    let one = render_with_threads(&ls, &opts, 1);
    let two = render_with_threads(&ls, &opts, 2);
    let three = render_with_threads(&ls, &opts, 3);
    for other in [&two, &three] {
        let bits = |img: &Image| {
            let mut v: Vec<u32> = img.beauty.iter().flatten().map(|x| x.to_bits()).collect();
            v.extend(img.depth.iter().map(|x| x.to_bits()));
            v.extend(img.normal.iter().flatten().map(|x| x.to_bits()));
            v
        };
        assert!(bits(&one) == bits(other), "same floats");
        assert_eq!(one.part, other.part);
        assert_eq!(one.stats, other.stats);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        one.encode_png(&mut a).expect("encodes");
        other.encode_png(&mut b).expect("encodes");
        assert!(a == b, "same PNG bytes");
    }
    assert!(one.hit_count() > 1000);
}

#[test]
fn png_reads_back() {
    let ls = builtin("capsule", 32);
    let img = render(&ls, &quick(48, 64)).expect("renders");
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("a.png");
    img.write_png(&path).expect("writes");
    let decoder = png::Decoder::new(std::fs::File::open(&path).expect("opens"));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    assert_eq!((info.width, info.height), (48, 64));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(&buf[..info.buffer_size()], &img.to_srgb8()[..]);
}

#[test]
fn turntable_keeps_the_distance() {
    let ls = builtin("capsule", 32);
    let grids = RenderGrids::level_set(&ls);
    let views = whorl::render::turntable_views(&grids, &quick(32, 32), 4);
    assert_eq!(views.len(), 4);
    let d = views[0].distance.expect("fixed");
    for (i, v) in views.iter().enumerate() {
        assert_eq!(v.distance, Some(d));
        assert!((v.azimuth - (30.0 + 90.0 * i as f64)).abs() < 1e-9);
    }
}

fn whorl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
}

#[test]
fn command_line_render_and_preview() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let d = dir.path();
    let out = whorl()
        .args([
            "render",
            "sphere",
            "--res",
            "24",
            "--size",
            "40x30",
            "--samples",
            "1",
            "--ao",
            "2",
        ])
        .arg("-o")
        .arg(d.join("s.png"))
        .arg("--exr")
        .arg(d.join("s.exr"))
        .args(["--turntable", "2", "--azimuth", "-45"])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["s_000.png", "s_001.png", "s_000.exr", "s_001.exr"] {
        assert!(d.join(f).is_file(), "{f}");
    }
    let (w, h, _) = read_exr(&d.join("s_001.exr"));
    assert_eq!((w, h), (40, 30));
    // `whorl build --preview` renders after the level set and reports the picture.
    let out = whorl()
        .args(["build", "capsule", "--res", "24", "--preview"])
        .arg(d.join("p.png"))
        .arg("--report")
        .arg(d.join("r.json"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(d.join("p.png").is_file());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).expect("a report"))
            .expect("JSON");
    let outputs: Vec<&str> = report["outputs"]
        .as_array()
        .expect("outputs")
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert!(outputs.iter().any(|o| o.ends_with("p.png")), "{outputs:?}");
    // A bad size is refused with a message.
    let out = whorl()
        .args(["render", "sphere", "--size", "0x10", "-o"])
        .arg(d.join("x.png"))
        .output()
        .expect("runs");
    assert!(!out.status.success());
    assert!(!d.join("x.png").exists());
}

#[test]
fn renders_a_vdb_file() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let d = dir.path();
    let vdb = d.join("t.vdb");
    let out = whorl()
        .args(["build", "torus", "--res", "32", "-o"])
        .arg(&vdb)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = whorl()
        .arg("render")
        .arg(&vdb)
        .args(["--size", "48x32", "--samples", "1", "-o"])
        .arg(d.join("t.png"))
        .arg("--exr")
        .arg(d.join("t.exr"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The file's grids render as the level set they were written from.
    let ls = builtin("torus", 32);
    let direct = render(
        &ls,
        &RenderOptions {
            samples: 1,
            ..RenderOptions::new(48, 32)
        },
    )
    .expect("renders");
    let (_, _, ch) = read_exr(&d.join("t.exr"));
    let depth = channel(&ch, "depth.Z");
    let h = ls.voxel_size() as f32;
    for (i, (&a, &b)) in depth.iter().zip(&direct.depth).enumerate() {
        assert!(a == b || (a - b).abs() < 1e-3 * h, "pixel {i}: {a} vs {b}");
    }
}

//! Tests pinning the set-ups of the chapter's figures with numbers. The expected
//! values come from the chapter's geometry (eq 10.1–10.4 and the §10.3 description: "a
//! smallish, oval aperture", "a long slender canal … narrowly open"), never from earlier
//! output:
//! * the canal, measured on the sampled level set of the shell (without its axial spines):
//!   from one body-whorl radius R + D under the body whorl's bottom down to its tip it stays
//!   narrower than a fifth of the body whorl's diameter 2(R + D) at θ_end, and it is about as long as spire and body
//!   whorl together (between 0.6 and 1.5 times H(θ_end) + D(θ_end));
//! * the aperture, measured on level sets in the plane of the lip: the opening (inside the
//!   uncut body, outside the finished shell) is taller (along the axis) than wide by 1.3×,
//!   "smallish" (narrower than 1.6 D, the tube being 2 D across), and the inside wall
//!   narrows it by more than a tenth;
//! * the apex is closed: on the axis just below the tip the shell is solid;
//! * `whorl figures` writes 10.1, 10.2, 10.4–10.13b (with 10.12), each panel of a multi-panel
//!   figure differs from its neighbour in more than 2% of its pixels, and the 10.12 swatches
//!   show the four textures (each swatch's mean colour is its texture's mean colour over
//!   the same (u, v) region, within 8-bit rounding and the display shoulder).

use glam::{DQuat, DVec3};
use whorl::blobtree::{Node, shell_textures};
use whorl::grid::LevelSet;
use whorl::models::murex::{self, MurexParams};
use whorl::{BuildOptions, ModelSpec};

/// Samples `tree` at `res` voxels along its longest side.
fn level_set(tree: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", tree.clone());
    whorl::build(&spec, &BuildOptions::at_resolution(res).band(3.0))
        .unwrap()
        .into_level_set()
}

/// Whether world point `p` is inside the level set (nearest voxel's φ < 0).
fn inside(ls: &LevelSet, p: DVec3) -> bool {
    let ijk = (p / ls.voxel_size()).round().as_ivec3();
    ls.surface().get(ijk) < 0.0
}

/// Upright world position of section-frame point `local` (units of D) at angle θ: the
/// chapter's placement (eq 10.6) followed by `murex::upright` (180° about x, then about y by
/// θ_end mod 360°), written out here.
fn upright_point(p: &MurexParams, theta: f64, local: DVec3) -> DVec3 {
    let s = p.spiral();
    let c = DQuat::from_rotation_y(theta.to_radians())
        * (DVec3::new(s.radius(theta), s.height(theta), 0.0) + local * s.size(theta));
    let flip = DQuat::from_rotation_x(std::f64::consts::PI);
    DQuat::from_rotation_y(murex::end_angle(p).rem_euclid(360.0).to_radians()) * (flip * c)
}

fn no_spines() -> MurexParams {
    MurexParams {
        axial_counts: vec![0],
        textures: false,
        ..MurexParams::default()
    }
}

#[test]
fn the_canal_is_long_and_slender() {
    let p = no_spines();
    let ls = level_set(&murex::murex(&p, 1).unwrap(), 160);
    let h = ls.voxel_size();
    let s = p.spiral();
    let te = murex::end_angle(&p);
    let (r, height, d) = (s.radius(te), s.height(te), s.size(te));
    let body_diameter = 2.0 * (r + d);
    // Inside voxels by slice (upright: y = −height below the apex), horizontal extents.
    let (lo, hi) = {
        let mut lo = glam::IVec3::splat(i32::MAX);
        let mut hi = glam::IVec3::splat(i32::MIN);
        for (ijk, v) in ls.surface().active_voxels() {
            if v < 0.0 {
                lo = lo.min(ijk);
                hi = hi.max(ijk);
            }
        }
        (lo, hi)
    };
    let tip_y = lo.y as f64 * h;
    // The body whorl's lowest point: the last instance's circle, H + D below the apex.
    let body_bottom = -(height + d);
    let canal_length = body_bottom - tip_y;
    let spire_and_body = height + d;
    assert!(
        canal_length > 0.6 * spire_and_body && canal_length < 1.5 * spire_and_body,
        "canal {canal_length:.3} vs spire + body whorl {spire_and_body:.3}"
    );
    // Width of each slice from one body-whorl radius (R + D) under the body's bottom (where
    // the base of the body whorl has tapered into the canal) down to the tip.
    let top = ((body_bottom - (r + d)) / h).floor() as i32;
    let mut widest = 0.0f64;
    for y in lo.y..=top {
        let (mut a, mut b) = (glam::IVec2::splat(i32::MAX), glam::IVec2::splat(i32::MIN));
        for x in lo.x..=hi.x {
            for z in lo.z..=hi.z {
                let v = ls.surface().get(glam::IVec3::new(x, y, z));
                if v < 0.0 {
                    a = a.min(glam::IVec2::new(x, z));
                    b = b.max(glam::IVec2::new(x, z));
                }
            }
        }
        if a.x <= b.x {
            let w = ((b - a).max_element() + 1) as f64 * h;
            widest = widest.max(w);
        }
    }
    assert!(
        widest < 0.2 * body_diameter,
        "the canal is {widest:.3} wide; the body whorl {body_diameter:.3}"
    );
}

/// The opening in the plane of the lip (θ_end − θ_g/2, inside the last instance): its
/// extent (radial width, axial height) in units of D, as seen in the section frame.
fn opening_extent(uncut: &LevelSet, shell: &LevelSet, p: &MurexParams) -> (f64, f64) {
    let theta = murex::end_angle(p) - 0.5 * p.theta_g();
    let step = 0.02;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in -100..=100 {
        for j in -100..=100 {
            let (x, y) = (i as f64 * step, j as f64 * step);
            let w = upright_point(p, theta, DVec3::new(x, y, 0.0));
            if inside(uncut, w) && !inside(shell, w) {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    assert!(x1 > x0, "no opening in the lip plane");
    (x1 - x0, y1 - y0)
}

#[test]
fn the_aperture_is_an_oval_taller_than_wide() {
    let p = no_spines();
    // The last whorl's sections (as in Fig 10.11), uncut, cut, cut + inside wall.
    let w = p.w_count - 1;
    let sections = || -> Node {
        murex::body_from_sections(
            (1..=p.v_count)
                .map(|v| murex::vb_whorl(&p, 1, w, v).unwrap())
                .collect(),
        )
        .unwrap()
    };
    let up = |n: Node| murex::upright(n, murex::end_angle(&p)).unwrap();
    let res = 160;
    let uncut = level_set(&up(sections()), res);
    let opened = level_set(&up(murex::body_with_opening(&p, sections()).unwrap()), res);
    let walled = level_set(&up(murex::body_with_aperture(&p, sections()).unwrap()), res);
    let (w0, h0) = opening_extent(&uncut, &opened, &p);
    let (w1, h1) = opening_extent(&uncut, &walled, &p);
    assert!(
        h1 > 1.3 * w1,
        "opening {w1:.2} wide, {h1:.2} tall (units of D)"
    );
    assert!(
        w1 < 0.9 * w0,
        "the inside wall narrows it: {w0:.2} -> {w1:.2}"
    );
    // Smallish: narrower than the tube (diameter 2 D).
    assert!(w1 < 1.6, "{w1:.2}");
    let _ = h0;
}

#[test]
fn the_apex_is_closed() {
    let p = no_spines();
    let s = p.spiral();
    // Upright, the axis is the y axis; the first instance sits at height H(θ_g).
    let ls = level_set(&murex::murex(&p, 1).unwrap(), 160);
    let y = -s.height(p.theta_g() + 0.5 * p.theta_varix);
    assert!(
        inside(&ls, DVec3::new(0.0, y, 0.0)),
        "the axis is open at y = {y:.3}"
    );
}

fn whorl_cmd() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
}

/// A decoded 8-bit RGB PNG: (width, height, bytes).
fn read_png(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn figures_show_their_steps() {
    // (id, panels, aspect)
    let want: [(&str, u32, f64); 13] = [
        ("10.1", 1, 0.75),
        ("10.2", 1, 1.5),
        ("10.4", 3, 1.0),
        ("10.5", 2, 1.0),
        ("10.6", 2, 1.0),
        ("10.7", 3, 1.0),
        ("10.8", 3, 1.0),
        ("10.9", 2, 1.5),
        ("10.10", 3, 1.0),
        ("10.11", 2, 1.0),
        ("10.12", 4, 1.0),
        ("10.13b", 1, 1.25),
        ("10.13b", 1, 1.25),
    ];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let sheet = dir.path().join("sheet.png");
    let pw = 96u32;
    let st = whorl_cmd()
        .args(["figures", "--out"])
        .arg(&out)
        .args([
            "--panel-width",
            "96",
            "--res",
            "64",
            "--ao",
            "4",
            "--samples",
            "1",
            "--contact-sheet",
        ])
        .arg(&sheet)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (sw, sh, _) = read_png(&sheet);
    assert!(sw == 1200 && sh > 100, "{sw}x{sh}");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expect: Vec<String> = want[..12]
        .iter()
        .map(|(id, ..)| format!("fig-{id}.png"))
        .collect();
    expect.sort();
    assert_eq!(names, expect);
    for &(id, n, aspect) in &want[..12] {
        let (w, h, rgb) = read_png(&out.join(format!("fig-{id}.png")));
        let scale = if id == "10.13b" { 2 } else { 1 };
        let ppw = pw * scale;
        let ph = (ppw as f64 * aspect).round() as u32;
        assert_eq!(w, ppw * n, "figure {id}");
        assert!(h > ph, "figure {id}: a caption strip under the panels");
        // The caption strip holds drawn text: some pixels much lighter than the strip.
        let strip_lit = (ph..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb[((y * w + x) * 3) as usize] > 200)
            .count();
        assert!(strip_lit > 50, "figure {id}: caption text ({strip_lit} px)");
        // Neighbouring panels differ in more than 2% of their pixels (by > 12 levels).
        for k in 1..n {
            let mut differ = 0usize;
            for y in 0..ph {
                for x in 0..ppw {
                    let a = ((y * w + (k - 1) * ppw + x) * 3) as usize;
                    let b = ((y * w + k * ppw + x) * 3) as usize;
                    let d = (0..3)
                        .map(|c| (rgb[a + c] as i32 - rgb[b + c] as i32).abs())
                        .max()
                        .unwrap();
                    if d > 12 {
                        differ += 1;
                    }
                }
            }
            let share = differ as f64 / (ppw * ph) as f64;
            assert!(
                share > 0.02,
                "figure {id}: panels {k} and {} differ in {:.2}% of pixels",
                k + 1,
                share * 100.0
            );
        }
    }
    // 10.12: each swatch's mean (below its label) is its texture's mean colour.
    let (w, _, rgb) = read_png(&out.join("fig-10.12.png"));
    let t = shell_textures();
    let textures = [t.body, t.varix_spines, t.canal_spines, t.bumps];
    for (k, tex) in textures.iter().enumerate() {
        // The texture's own mean colour over the same (u, v) region.
        let mut mean = glam::Vec3A::ZERO;
        for y in pw / 4..pw {
            for x in 0..pw {
                let uv =
                    glam::Vec2::new((x as f32 + 0.5) / pw as f32, (y as f32 + 0.5) / pw as f32);
                mean += tex.color(uv);
            }
        }
        mean /= (pw * (pw - pw / 4)) as f32;
        let mut sum = [0f64; 3];
        let mut count = 0f64;
        for y in pw / 4..pw {
            for x in 0..pw {
                let i = ((y * w + k as u32 * pw + x) * 3) as usize;
                for c in 0..3 {
                    let s = rgb[i + c] as f64 / 255.0;
                    // sRGB decoding, written out.
                    sum[c] += if s <= 0.04045 {
                        s / 12.92
                    } else {
                        ((s + 0.055) / 1.055).powf(2.4)
                    };
                }
                count += 1.0;
            }
        }
        for (c, (&total, &m)) in sum.iter().zip(&mean.to_array()).enumerate() {
            let got = total / count;
            let expect = m as f64;
            assert!(
                (got - expect).abs() < 0.06,
                "swatch ({}) channel {c}: {got:.3} vs the texture's mean {expect:.3}",
                (b'a' + k as u8) as char
            );
        }
    }
}

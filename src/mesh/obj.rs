//! Wavefront OBJ: `v x y z [r g b]` (the colour extension most tools read; sRGB-encoded
//! values in [0, 1], as displayed), `vn nx ny nz`, and faces `f a//a b//b c//c` (1-based).
//! OBJ has no per-vertex integer property: part ids are not written (use PLY or glTF).

use std::fmt::Write as _;
use std::io::{self, Write};

use rayon::prelude::*;

use super::mesh::Mesh;
use crate::color::linear_to_srgb8;

const CHUNK: usize = 1 << 15;

/// Writes `mesh` as OBJ (text chunks formatted in parallel, written in order).
pub fn write_obj(mesh: &Mesh, w: &mut impl Write) -> io::Result<()> {
    writeln!(
        w,
        "# written by Whorl: {} vertices, {} triangles",
        mesh.positions.len(),
        mesh.triangles.len()
    )?;
    let n = mesh.positions.len();
    let chunks: Vec<String> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut s = String::with_capacity(CHUNK * 80);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let p = mesh.positions[i];
                let _ = write!(s, "v {} {} {}", p[0], p[1], p[2]);
                if mesh.has_colors() {
                    let c = mesh.colors[i].map(|x| linear_to_srgb8(x) as f32 / 255.0);
                    let _ = write!(s, " {} {} {}", c[0], c[1], c[2]);
                }
                s.push('\n');
            }
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let q = mesh.normals[i];
                let _ = writeln!(s, "vn {} {} {}", q[0], q[1], q[2]);
            }
            s
        })
        .collect();
    for s in chunks {
        w.write_all(s.as_bytes())?;
    }
    let nt = mesh.triangles.len();
    let chunks: Vec<String> = (0..nt.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut s = String::with_capacity(CHUNK * 40);
            for t in &mesh.triangles[c * CHUNK..((c + 1) * CHUNK).min(nt)] {
                let (a, b, d) = (t[0] as u64 + 1, t[1] as u64 + 1, t[2] as u64 + 1);
                let _ = writeln!(s, "f {a}//{a} {b}//{b} {d}//{d}");
            }
            s
        })
        .collect();
    for s in chunks {
        w.write_all(s.as_bytes())?;
    }
    Ok(())
}

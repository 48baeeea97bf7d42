//! Binary little-endian PLY: `x y z nx ny nz` (float), `red green blue` (uchar, sRGB-encoded
//! from the linear colours, as viewers expect), `part` (int), then the faces as
//! `list uchar uint vertex_indices`. Colour and part properties appear only when the mesh
//! has them.

use std::io::{self, Write};

use rayon::prelude::*;

use super::mesh::Mesh;
use crate::color::linear_to_srgb8;

/// The PLY header for `mesh`.
pub fn header(mesh: &Mesh) -> String {
    let mut h = String::from("ply\nformat binary_little_endian 1.0\ncomment written by Whorl\n");
    h += &format!("element vertex {}\n", mesh.positions.len());
    for p in ["x", "y", "z", "nx", "ny", "nz"] {
        h += &format!("property float {p}\n");
    }
    if mesh.has_colors() {
        h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    if mesh.has_parts() {
        h += "property int part\n";
    }
    h += &format!("element face {}\n", mesh.triangles.len());
    h += "property list uchar uint vertex_indices\nend_header\n";
    h
}

/// Bytes per vertex record.
fn vertex_size(mesh: &Mesh) -> usize {
    24 + if mesh.has_colors() { 3 } else { 0 } + if mesh.has_parts() { 4 } else { 0 }
}

/// Writes `mesh` as binary PLY.
pub fn write_ply(mesh: &Mesh, w: &mut impl Write) -> io::Result<()> {
    w.write_all(header(mesh).as_bytes())?;
    const CHUNK: usize = 1 << 16;
    let vs = vertex_size(mesh);
    let n = mesh.positions.len();
    let mut buf = vec![0u8; n * vs];
    buf.par_chunks_mut(CHUNK * vs)
        .enumerate()
        .for_each(|(c, out)| {
            let mut k = 0;
            for i in c * CHUNK..(c * CHUNK + out.len() / vs) {
                for x in mesh.positions[i].iter().chain(&mesh.normals[i]) {
                    out[k..k + 4].copy_from_slice(&x.to_le_bytes());
                    k += 4;
                }
                if mesh.has_colors() {
                    for &x in &mesh.colors[i] {
                        out[k] = linear_to_srgb8(x);
                        k += 1;
                    }
                }
                if mesh.has_parts() {
                    out[k..k + 4].copy_from_slice(&mesh.parts[i].to_le_bytes());
                    k += 4;
                }
            }
        });
    w.write_all(&buf)?;
    let mut buf = vec![0u8; mesh.triangles.len() * 13];
    buf.par_chunks_mut(CHUNK * 13)
        .enumerate()
        .for_each(|(c, out)| {
            for (k, t) in mesh.triangles[c * CHUNK..c * CHUNK + out.len() / 13]
                .iter()
                .enumerate()
            {
                let o = &mut out[k * 13..k * 13 + 13];
                o[0] = 3;
                for j in 0..3 {
                    o[1 + 4 * j..5 + 4 * j].copy_from_slice(&t[j].to_le_bytes());
                }
            }
        });
    w.write_all(&buf)
}

//! Binary glTF 2.0 (`.glb`), written by hand: a 12-byte header, a JSON chunk (padded with
//! spaces) and a BIN chunk (padded with zeros). One mesh, one triangle primitive with
//! `POSITION` (with `min`/`max`, as the specification requires), `NORMAL`, `COLOR_0` (linear
//! RGB, float VEC3) and `_PART` (the part id as a float scalar, an application-specific
//! attribute), indices as `u32`.

use serde_json::{Value, json};

use super::mesh::Mesh;

/// `glTF` in little-endian.
pub const MAGIC: u32 = 0x4654_6C67;
/// Chunk type of the JSON chunk.
pub const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type of the binary chunk.
pub const CHUNK_BIN: u32 = 0x004E_4942;

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// Why a mesh cannot be encoded as binary glTF.
#[derive(Debug, thiserror::Error)]
pub enum GlbError {
    /// The file would not fit glTF's 32-bit lengths.
    #[error("the glTF file would be {0} bytes, over 4 GiB")]
    TooLarge(usize),
    /// The JSON chunk could not be encoded.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// The `.glb` bytes of `mesh`; an error if it does not fit glTF's 32-bit lengths.
pub fn encode_glb(mesh: &Mesh) -> Result<Vec<u8>, GlbError> {
    let n = mesh.positions.len();
    let mut bin: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut attributes = serde_json::Map::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}),
        );
        views.len() - 1
    };
    let has_mesh = !mesh.triangles.is_empty() && n > 0;
    if has_mesh {
        let (lo, hi) = mesh.bounds().expect("vertices");
        let v = push_view(
            &mut bin,
            &le_bytes(mesh.positions.as_flattened()),
            ARRAY_BUFFER,
        );
        accessors.push(
            json!({"bufferView": v, "componentType": FLOAT, "count": n, "type": "VEC3",
            "min": lo, "max": hi}),
        );
        attributes.insert("POSITION".into(), json!(accessors.len() - 1));
        let v = push_view(
            &mut bin,
            &le_bytes(mesh.normals.as_flattened()),
            ARRAY_BUFFER,
        );
        accessors
            .push(json!({"bufferView": v, "componentType": FLOAT, "count": n, "type": "VEC3"}));
        attributes.insert("NORMAL".into(), json!(accessors.len() - 1));
        if mesh.has_colors() {
            let c: Vec<f32> = mesh
                .colors
                .as_flattened()
                .iter()
                .map(|x| x.clamp(0.0, 1.0))
                .collect();
            let v = push_view(&mut bin, &le_bytes(&c), ARRAY_BUFFER);
            accessors
                .push(json!({"bufferView": v, "componentType": FLOAT, "count": n, "type": "VEC3"}));
            attributes.insert("COLOR_0".into(), json!(accessors.len() - 1));
        }
        if mesh.has_parts() {
            let p: Vec<f32> = mesh.parts.iter().map(|&x| x as f32).collect();
            let v = push_view(&mut bin, &le_bytes(&p), ARRAY_BUFFER);
            accessors.push(
                json!({"bufferView": v, "componentType": FLOAT, "count": n, "type": "SCALAR"}),
            );
            attributes.insert("_PART".into(), json!(accessors.len() - 1));
        }
        let idx: Vec<u8> = mesh
            .triangles
            .as_flattened()
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let v = push_view(&mut bin, &idx, ELEMENT_ARRAY_BUFFER);
        accessors.push(json!({"bufferView": v, "componentType": UNSIGNED_INT,
            "count": mesh.triangles.len() * 3, "type": "SCALAR"}));
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "Whorl"},
        "scene": 0,
        "scenes": [{"nodes": if has_mesh { json!([0]) } else { json!([]) }}],
    });
    if has_mesh {
        doc["nodes"] = json!([{"mesh": 0, "name": "whorl"}]);
        doc["meshes"] = json!([{"primitives": [{"attributes": attributes,
            "indices": accessors.len() - 1, "mode": 4}]}]);
        doc["buffers"] = json!([{"byteLength": bin.len()}]);
        doc["bufferViews"] = Value::Array(views);
        doc["accessors"] = Value::Array(accessors);
    }
    let mut text = serde_json::to_vec(&doc)?;
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + if has_mesh { 8 + bin.len() } else { 0 };
    let total32 = u32::try_from(total).map_err(|_| GlbError::TooLarge(total))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&text);
    if has_mesh {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

/// The little-endian bytes of f32s.
fn le_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

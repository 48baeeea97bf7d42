//! Metadata maps: a `u32` count, then per entry a name, a type name, a `u32` byte size and
//! the value's bytes. Unknown types are kept as bytes, so that nothing is lost.

use std::fmt;
use std::io::{self, Write};

use super::VdbError;
use super::cursor::Cursor;

/// A metadata value.
#[derive(Clone, Debug, PartialEq)]
pub enum MetaValue {
    /// `string`.
    String(String),
    /// `bool` (one byte).
    Bool(bool),
    /// `int32`.
    Int32(i32),
    /// `int64`.
    Int64(i64),
    /// `float`.
    Float(f32),
    /// `double`.
    Double(f64),
    /// `vec3i`.
    Vec3i([i32; 3]),
    /// `vec3s`.
    Vec3s([f32; 3]),
    /// `vec3d`.
    Vec3d([f64; 3]),
    /// `mat4s`, row-major.
    Mat4s([f32; 16]),
    /// `mat4d`, row-major.
    Mat4d([f64; 16]),
    /// Any other type, kept as its type name and raw bytes (e.g. OpenVDB's
    /// `__delayedloadmeta`).
    Other {
        /// The type name as in the file.
        type_name: String,
        /// The value's bytes.
        bytes: Vec<u8>,
    },
}

impl MetaValue {
    /// The OpenVDB type name.
    pub fn type_name(&self) -> &str {
        match self {
            MetaValue::String(_) => "string",
            MetaValue::Bool(_) => "bool",
            MetaValue::Int32(_) => "int32",
            MetaValue::Int64(_) => "int64",
            MetaValue::Float(_) => "float",
            MetaValue::Double(_) => "double",
            MetaValue::Vec3i(_) => "vec3i",
            MetaValue::Vec3s(_) => "vec3s",
            MetaValue::Vec3d(_) => "vec3d",
            MetaValue::Mat4s(_) => "mat4s",
            MetaValue::Mat4d(_) => "mat4d",
            MetaValue::Other { type_name, .. } => type_name,
        }
    }

    /// The string, if this is a `string`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            MetaValue::String(s) => Some(s),
            _ => None,
        }
    }

    /// The value as a boolean, as OpenVDB's `asBool` (non-zero numbers are true).
    pub fn as_bool(&self) -> Option<bool> {
        match *self {
            MetaValue::Bool(b) => Some(b),
            MetaValue::Int32(i) => Some(i != 0),
            MetaValue::Int64(i) => Some(i != 0),
            MetaValue::Float(f) => Some(f != 0.0),
            MetaValue::Double(f) => Some(f != 0.0),
            _ => None,
        }
    }

    /// The value as an integer, for integer types.
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            MetaValue::Int32(i) => Some(i.into()),
            MetaValue::Int64(i) => Some(i),
            _ => None,
        }
    }

    /// The encoded bytes of the value.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        match self {
            MetaValue::String(s) => b.extend_from_slice(s.as_bytes()),
            MetaValue::Bool(v) => b.push(u8::from(*v)),
            MetaValue::Int32(v) => b.extend_from_slice(&v.to_le_bytes()),
            MetaValue::Int64(v) => b.extend_from_slice(&v.to_le_bytes()),
            MetaValue::Float(v) => b.extend_from_slice(&v.to_le_bytes()),
            MetaValue::Double(v) => b.extend_from_slice(&v.to_le_bytes()),
            MetaValue::Vec3i(v) => v.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes())),
            MetaValue::Vec3s(v) => v.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes())),
            MetaValue::Vec3d(v) => v.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes())),
            MetaValue::Mat4s(v) => v.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes())),
            MetaValue::Mat4d(v) => v.iter().for_each(|c| b.extend_from_slice(&c.to_le_bytes())),
            MetaValue::Other { bytes, .. } => b.extend_from_slice(bytes),
        }
        b
    }

    /// Decodes a value of type `type_name` from exactly `bytes`; `Err` says why not.
    pub fn from_bytes(type_name: &str, bytes: &[u8]) -> Result<MetaValue, MetaSizeError> {
        let size_error = |expected: usize| MetaSizeError {
            type_name: type_name.to_string(),
            expected,
            got: bytes.len(),
        };
        fn fixed<const N: usize>(
            bytes: &[u8],
            size_error: impl Fn(usize) -> MetaSizeError,
        ) -> Result<[u8; N], MetaSizeError> {
            bytes.try_into().map_err(|_| size_error(N))
        }
        fn words<const N: usize, const K: usize, T>(
            bytes: &[u8],
            size_error: impl Fn(usize) -> MetaSizeError,
            f: impl Fn([u8; K]) -> T,
        ) -> Result<[T; N], MetaSizeError> {
            if bytes.len() != N * K {
                return Err(size_error(N * K));
            }
            Ok(std::array::from_fn(|i| {
                let mut a = [0u8; K];
                a.copy_from_slice(&bytes[i * K..(i + 1) * K]);
                f(a)
            }))
        }
        Ok(match type_name {
            "string" => MetaValue::String(String::from_utf8_lossy(bytes).into_owned()),
            "bool" => MetaValue::Bool(fixed::<1>(bytes, size_error)?[0] != 0),
            "int32" => MetaValue::Int32(i32::from_le_bytes(fixed(bytes, size_error)?)),
            "int64" => MetaValue::Int64(i64::from_le_bytes(fixed(bytes, size_error)?)),
            "float" => MetaValue::Float(f32::from_le_bytes(fixed(bytes, size_error)?)),
            "double" => MetaValue::Double(f64::from_le_bytes(fixed(bytes, size_error)?)),
            "vec3i" => MetaValue::Vec3i(words::<3, 4, _>(bytes, size_error, i32::from_le_bytes)?),
            "vec3s" => MetaValue::Vec3s(words::<3, 4, _>(bytes, size_error, f32::from_le_bytes)?),
            "vec3d" => MetaValue::Vec3d(words::<3, 8, _>(bytes, size_error, f64::from_le_bytes)?),
            "mat4s" => MetaValue::Mat4s(words::<16, 4, _>(bytes, size_error, f32::from_le_bytes)?),
            "mat4d" => MetaValue::Mat4d(words::<16, 8, _>(bytes, size_error, f64::from_le_bytes)?),
            _ => MetaValue::Other {
                type_name: type_name.to_string(),
                bytes: bytes.to_vec(),
            },
        })
    }
}

/// A metadata value of a fixed-size type whose byte count is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("a {type_name} value has {expected} bytes, this one {got}")]
pub struct MetaSizeError {
    /// The value's type name (`int32`, `vec3d`, …).
    pub type_name: String,
    /// The bytes a value of that type has.
    pub expected: usize,
    /// The bytes this one has.
    pub got: usize,
}

impl fmt::Display for MetaValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MetaValue::String(s) => f.write_str(s),
            MetaValue::Bool(v) => write!(f, "{v}"),
            MetaValue::Int32(v) => write!(f, "{v}"),
            MetaValue::Int64(v) => write!(f, "{v}"),
            MetaValue::Float(v) => write!(f, "{v}"),
            MetaValue::Double(v) => write!(f, "{v}"),
            MetaValue::Vec3i(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
            MetaValue::Vec3s(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
            MetaValue::Vec3d(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
            MetaValue::Mat4s(v) => write!(f, "{v:?}"),
            MetaValue::Mat4d(v) => write!(f, "{v:?}"),
            MetaValue::Other { type_name, bytes } => {
                write!(f, "<{} bytes of {}>", bytes.len(), type_name)
            }
        }
    }
}

/// Writes an OpenVDB string (u32 length, bytes).
pub(crate) fn write_string<W: Write>(w: &mut W, s: &[u8]) -> io::Result<()> {
    let n = u32::try_from(s.len())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a string longer than 4 GiB"))?;
    w.write_all(&n.to_le_bytes())?;
    w.write_all(s)
}

/// Writes a metadata map in the given order.
pub(crate) fn write_meta_map<W: Write>(
    w: &mut W,
    entries: &[(&str, &MetaValue)],
) -> io::Result<()> {
    let n = u32::try_from(entries.len())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "too many metadata entries"))?;
    w.write_all(&n.to_le_bytes())?;
    for (name, value) in entries {
        write_string(w, name.as_bytes())?;
        write_string(w, value.type_name().as_bytes())?;
        write_string(w, &value.to_bytes())?;
    }
    Ok(())
}

/// Reads a metadata map.
pub(crate) fn read_meta_map(c: &mut Cursor<'_>) -> Result<Vec<(String, MetaValue)>, VdbError> {
    // Each entry holds at least three u32 lengths.
    let n = c.count(12, "the number of metadata entries")?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let name = c.string("a metadata name")?;
        let type_name = c.string("a metadata type name")?;
        let at = c.pos();
        let bytes = c.sized_bytes("a metadata value")?;
        let value = MetaValue::from_bytes(&type_name, bytes).map_err(|e| {
            c.malformed_at(at, format!("metadata \"{}\": {e}", name.escape_debug()))
        })?;
        out.push((name, value));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_round_trips() {
        let values = [
            MetaValue::String("level set".into()),
            MetaValue::Bool(true),
            MetaValue::Int32(-3),
            MetaValue::Int64(1 << 40),
            MetaValue::Float(0.5),
            MetaValue::Double(-0.25),
            MetaValue::Vec3i([1, -2, 3]),
            MetaValue::Vec3s([1.0, 2.0, 3.0]),
            MetaValue::Vec3d([1.0, 2.0, -3.0]),
            MetaValue::Mat4s(std::array::from_fn(|i| i as f32)),
            MetaValue::Mat4d(std::array::from_fn(|i| i as f64)),
            MetaValue::Other {
                type_name: "__delayedloadmeta".into(),
                bytes: vec![1, 2, 3],
            },
        ];
        for v in &values {
            let back = MetaValue::from_bytes(v.type_name(), &v.to_bytes()).unwrap();
            assert_eq!(&back, v);
        }
        let names: Vec<String> = (0..values.len()).map(|i| format!("k{i}")).collect();
        let entries: Vec<(&str, &MetaValue)> = names
            .iter()
            .map(String::as_str)
            .zip(values.iter())
            .collect();
        let mut buf = Vec::new();
        write_meta_map(&mut buf, &entries).unwrap();
        let back = read_meta_map(&mut Cursor::new(&buf)).unwrap();
        assert_eq!(back.len(), values.len());
        assert!(MetaValue::from_bytes("int32", &[1, 2]).is_err());
    }
}

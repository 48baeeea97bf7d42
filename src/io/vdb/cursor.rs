//! A bounds-checked little-endian reader over the bytes of a file: every read says what it
//! was reading, and failures become [`VdbError`]s with the byte offset.

use super::VdbError;

/// Reads fields from `data`, starting at `pos`.
#[derive(Clone, Debug)]
pub(crate) struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `data`.
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Cursor { data, pos: 0 }
    }

    /// Current byte offset.
    #[inline]
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    /// Total length of the data.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.data.len()
    }

    /// Bytes left after the current offset.
    #[inline]
    pub(crate) fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// Moves to `pos`, which must lie within the data.
    pub(crate) fn seek(&mut self, pos: u64, what: &'static str) -> Result<(), VdbError> {
        if pos > self.data.len() as u64 {
            return Err(self.malformed_at(
                self.pos,
                format!(
                    "{what} points to byte {pos}, past the end of the file ({} bytes)",
                    self.data.len()
                ),
            ));
        }
        self.pos = pos as usize;
        Ok(())
    }

    /// A [`VdbError::Malformed`] at `offset`.
    pub(crate) fn malformed_at(&self, offset: usize, what: String) -> VdbError {
        VdbError::Malformed {
            offset: offset as u64,
            what,
            grid: None,
        }
    }

    /// A [`VdbError::Unsupported`] at `offset`.
    pub(crate) fn unsupported_at(&self, offset: usize, what: String) -> VdbError {
        VdbError::Unsupported {
            offset: offset as u64,
            what,
            grid: None,
        }
    }

    /// The truncation error for a field of `needed` bytes at the current offset.
    pub(crate) fn truncated(&self, needed: u64, what: &'static str) -> VdbError {
        self.truncated_at(self.pos, needed, what)
    }

    /// The truncation error for a field of `needed` bytes announced at `offset`.
    pub(crate) fn truncated_at(&self, offset: usize, needed: u64, what: &'static str) -> VdbError {
        VdbError::Truncated {
            offset: offset as u64,
            needed,
            available_end: self.data.len() as u64,
            what,
            grid: None,
        }
    }

    /// The next `n` bytes.
    #[inline]
    pub(crate) fn bytes(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], VdbError> {
        if n > self.remaining() {
            return Err(self.truncated(n as u64, what));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// The next `N` bytes as an array.
    #[inline]
    pub(crate) fn array<const N: usize>(
        &mut self,
        what: &'static str,
    ) -> Result<[u8; N], VdbError> {
        let b = self.bytes(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(b);
        Ok(a)
    }

    /// A byte.
    #[inline]
    pub(crate) fn u8(&mut self, what: &'static str) -> Result<u8, VdbError> {
        Ok(self.array::<1>(what)?[0])
    }

    /// A little-endian `u32`.
    #[inline]
    pub(crate) fn u32(&mut self, what: &'static str) -> Result<u32, VdbError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `i32`.
    #[inline]
    pub(crate) fn i32(&mut self, what: &'static str) -> Result<i32, VdbError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `i64`.
    #[inline]
    pub(crate) fn i64(&mut self, what: &'static str) -> Result<i64, VdbError> {
        Ok(i64::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `f64`.
    #[inline]
    pub(crate) fn f64(&mut self, what: &'static str) -> Result<f64, VdbError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// Three `i32` (a `Coord`).
    pub(crate) fn coord(&mut self, what: &'static str) -> Result<[i32; 3], VdbError> {
        let b: [u8; 12] = self.array(what)?;
        let c = |i: usize| i32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        Ok([c(0), c(4), c(8)])
    }

    /// Three `f64` (a `Vec3d`).
    pub(crate) fn vec3d(&mut self, what: &'static str) -> Result<[f64; 3], VdbError> {
        Ok([self.f64(what)?, self.f64(what)?, self.f64(what)?])
    }

    /// A `u32` length, checked against the bytes left, then that many bytes.
    pub(crate) fn sized_bytes(&mut self, what: &'static str) -> Result<&'a [u8], VdbError> {
        let start = self.pos;
        let n = self.u32(what)? as usize;
        if n > self.remaining() {
            // Reported at the length field, which is what is wrong.
            self.pos = start;
            return Err(self.truncated(n as u64, what));
        }
        self.bytes(n, what)
    }

    /// An OpenVDB string: a `u32` length and that many bytes (not necessarily UTF-8; invalid
    /// sequences become U+FFFD).
    pub(crate) fn string(&mut self, what: &'static str) -> Result<String, VdbError> {
        Ok(String::from_utf8_lossy(self.sized_bytes(what)?).into_owned())
    }

    /// A count of items of at least `min_item_bytes` each, checked against the bytes left.
    pub(crate) fn count(
        &mut self,
        min_item_bytes: usize,
        what: &'static str,
    ) -> Result<usize, VdbError> {
        let at = self.pos;
        let n = self.u32(what)? as usize;
        let most = self.remaining() / min_item_bytes.max(1);
        if n > most {
            return Err(self.malformed_at(
                at,
                format!(
                    "{what} is {n}, but the {} bytes left hold at most {most}",
                    self.remaining()
                ),
            ));
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_are_bounded() {
        let data = [5u8, 0, 0, 0, b'a', b'b'];
        let mut c = Cursor::new(&data);
        let e = c.string("a name").unwrap_err();
        assert!(
            matches!(
                e,
                VdbError::Truncated {
                    offset: 0,
                    needed: 5,
                    ..
                }
            ),
            "{e}"
        );
        let mut c = Cursor::new(&data);
        assert!(c.count(1, "a count").is_err());
        let mut c = Cursor::new(&data);
        assert_eq!(c.u32("x").unwrap(), 5);
        assert_eq!(c.bytes(2, "y").unwrap(), b"ab");
        assert!(c.u8("z").is_err());
        assert!(c.seek(7, "an offset").is_err());
    }
}

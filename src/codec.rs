//! Little-endian byte encoding for the files caustica writes besides
//! images (saved preprocessing: photon maps, irradiance caches). Readers
//! check every length against the bytes left before allocating, so a
//! damaged or hostile file is an error, never a huge allocation or a panic.

use glam::Vec3;

/// Appends little-endian values to a byte vector.
#[derive(Default)]
pub struct Writer {
    /// The encoded bytes so far.
    pub bytes: Vec<u8>,
}

impl Writer {
    /// One byte.
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    /// A u32, 4 bytes little-endian.
    pub fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// A u64, 8 bytes little-endian.
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// An f32 by its bit pattern (NaN payloads kept).
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    /// An f64 by its bit pattern.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Three f32s, x, y, z.
    pub fn vec3(&mut self, v: Vec3) {
        self.f32(v.x);
        self.f32(v.y);
        self.f32(v.z);
    }
    /// A byte, 0 or 1.
    pub fn bool(&mut self, v: bool) {
        self.u8(v as u8);
    }
    /// A length-prefixed byte string.
    pub fn blob(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.bytes.extend_from_slice(b);
    }
    /// A UTF-8 string as a [`Writer::blob`].
    pub fn str(&mut self, s: &str) {
        self.blob(s.as_bytes());
    }
}

/// Reads what [`Writer`] wrote; every read is checked against the end.
pub struct Reader<'a> {
    bytes: &'a [u8],
    /// What is being read, for messages.
    what: &'static str,
}

impl<'a> Reader<'a> {
    /// A reader of `bytes`; `what` names the file or section in messages.
    pub fn new(bytes: &'a [u8], what: &'static str) -> Reader<'a> {
        Reader { bytes, what }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len()
    }

    /// The next `n` bytes, or an error if fewer are left.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if n > self.bytes.len() {
            return Err(format!(
                "{}: truncated (needs {n} more bytes, {} left)",
                self.what,
                self.bytes.len()
            ));
        }
        let (a, b) = self.bytes.split_at(n);
        self.bytes = b;
        Ok(a)
    }
    /// See [`Writer::u8`].
    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    /// See [`Writer::u32`].
    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    /// See [`Writer::u64`].
    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    /// See [`Writer::f32`].
    pub fn f32(&mut self) -> Result<f32, String> {
        Ok(f32::from_bits(self.u32()?))
    }
    /// See [`Writer::f64`].
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// See [`Writer::vec3`].
    pub fn vec3(&mut self) -> Result<Vec3, String> {
        Ok(Vec3::new(self.f32()?, self.f32()?, self.f32()?))
    }
    /// See [`Writer::bool`]; any byte but 0 or 1 is an error.
    pub fn bool(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!("{}: expected a boolean byte, found {b}", self.what)),
        }
    }
    /// A count of items of `item_bytes` each, checked against the bytes
    /// left so that no allocation exceeds the file.
    pub fn count(&mut self, item_bytes: usize) -> Result<usize, String> {
        let n = self.u64()?;
        if item_bytes > 0 && n > (self.bytes.len() / item_bytes) as u64 {
            return Err(format!(
                "{}: damaged: a count of {n} items of {item_bytes} bytes exceeds the {} bytes left",
                self.what,
                self.bytes.len()
            ));
        }
        Ok(n as usize)
    }
    /// See [`Writer::blob`]; the length is checked against the bytes left.
    pub fn blob(&mut self) -> Result<&'a [u8], String> {
        let n = self.count(1)?;
        self.take(n)
    }
    /// See [`Writer::str`]; invalid UTF-8 is an error.
    pub fn str(&mut self) -> Result<String, String> {
        String::from_utf8(self.blob()?.to_vec())
            .map_err(|_| format!("{}: damaged: a name is not UTF-8", self.what))
    }
    /// Fails unless every byte was read.
    pub fn finish(&self) -> Result<(), String> {
        if self.bytes.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "{}: damaged: {} bytes after the end",
                self.what,
                self.bytes.len()
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let mut w = Writer::default();
        w.u32(7);
        w.f64(-0.1);
        w.vec3(Vec3::new(1.0, f32::MIN_POSITIVE, -3.5));
        w.str("caustica");
        w.bool(true);
        let mut r = Reader::new(&w.bytes, "test");
        assert_eq!(r.u32().unwrap(), 7);
        assert_eq!(r.f64().unwrap(), -0.1);
        assert_eq!(r.vec3().unwrap(), Vec3::new(1.0, f32::MIN_POSITIVE, -3.5));
        assert_eq!(r.str().unwrap(), "caustica");
        assert!(r.bool().unwrap());
        r.finish().unwrap();
        // Every truncation is an error, not a panic.
        for n in 0..w.bytes.len() {
            let mut r = Reader::new(&w.bytes[..n], "test");
            let ok = (|| -> Result<(), String> {
                r.u32()?;
                r.f64()?;
                r.vec3()?;
                r.str()?;
                r.bool()?;
                Ok(())
            })();
            assert!(ok.is_err(), "{n}");
        }
        // A count larger than the bytes left is refused before allocating.
        let mut w = Writer::default();
        w.u64(u64::MAX);
        assert!(Reader::new(&w.bytes, "t")
            .count(20)
            .unwrap_err()
            .contains("exceeds"));
    }
}

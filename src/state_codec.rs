//! The byte form of an FMU state: values only, little-endian, so that a state
//! serialized in one process restores in another. Reading checks every length.

use crate::model::ModelError;

/// Appends values to a byte buffer.
#[derive(Default)]
pub struct Writer {
    pub bytes: Vec<u8>,
}

impl Writer {
    pub fn f64(&mut self, x: f64) {
        self.bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    }
    pub fn f64s(&mut self, xs: &[f64]) {
        for &x in xs {
            self.f64(x);
        }
    }
    pub fn u32(&mut self, x: u32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    pub fn i32(&mut self, x: i32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    pub fn u64(&mut self, x: u64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    pub fn bool(&mut self, x: bool) {
        self.bytes.push(u8::from(x));
    }
    pub fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.bytes.extend_from_slice(s.as_bytes());
    }
}

/// Reads values back, refusing truncated or malformed input.
pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

fn truncated() -> ModelError {
    ModelError("serialized FMU state is truncated".into())
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
    fn take<const N: usize>(&mut self) -> Result<[u8; N], ModelError> {
        let end = self.pos.checked_add(N).filter(|&e| e <= self.bytes.len()).ok_or_else(truncated)?;
        let mut a = [0u8; N];
        a.copy_from_slice(&self.bytes[self.pos..end]);
        self.pos = end;
        Ok(a)
    }
    pub fn f64(&mut self) -> Result<f64, ModelError> {
        Ok(f64::from_bits(u64::from_le_bytes(self.take()?)))
    }
    pub fn f64s(&mut self, xs: &mut [f64]) -> Result<(), ModelError> {
        for x in xs {
            *x = self.f64()?;
        }
        Ok(())
    }
    pub fn u32(&mut self) -> Result<u32, ModelError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    pub fn i32(&mut self) -> Result<i32, ModelError> {
        Ok(i32::from_le_bytes(self.take()?))
    }
    pub fn u64(&mut self) -> Result<u64, ModelError> {
        Ok(u64::from_le_bytes(self.take()?))
    }
    pub fn bool(&mut self) -> Result<bool, ModelError> {
        match self.take::<1>()?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(ModelError(format!("serialized FMU state is corrupt: boolean byte {b}"))),
        }
    }
    pub fn string(&mut self) -> Result<String, ModelError> {
        let n = self.u32()? as usize;
        if n > self.remaining() {
            return Err(truncated());
        }
        let s = std::str::from_utf8(&self.bytes[self.pos..self.pos + n])
            .map_err(|_| ModelError("serialized FMU state is corrupt: string is not UTF-8".into()))?
            .to_owned();
        self.pos += n;
        Ok(s)
    }
    pub fn finish(&self) -> Result<(), ModelError> {
        if self.remaining() == 0 {
            Ok(())
        } else {
            Err(ModelError(format!("serialized FMU state is corrupt: {} unexpected trailing bytes", self.remaining())))
        }
    }
}

/// FNV-1a 64-bit, to detect corrupted blobs (not a cryptographic check).
pub fn checksum(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: what was written is read back exactly; one byte short is refused.
    #[test]
    fn round_trip_and_truncation() {
        let mut w = Writer::default();
        w.f64(-0.0);
        w.f64(f64::MIN_POSITIVE);
        w.str("naca0012.csv");
        w.bool(true);
        let mut r = Reader::new(&w.bytes);
        assert_eq!(r.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.f64().unwrap(), f64::MIN_POSITIVE);
        assert_eq!(r.string().unwrap(), "naca0012.csv");
        assert!(r.bool().unwrap());
        r.finish().unwrap();
        let short = &w.bytes[..w.bytes.len() - 1];
        let mut r = Reader::new(short);
        r.f64().unwrap();
        r.f64().unwrap();
        r.string().unwrap();
        assert!(r.bool().is_err());
    }
}

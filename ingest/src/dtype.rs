//! Stored sample types of the MCAP contract.

use serde::Serialize;

/// The stored sample type of an acquisition group (`dtype` metadata).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Dtype {
    /// IEEE 754 binary64, little-endian (`f64le`).
    #[serde(rename = "f64le")]
    F64,
    /// IEEE 754 binary32, little-endian (`f32le`).
    #[serde(rename = "f32le")]
    F32,
    /// Two's-complement 32-bit integer, little-endian (`i32le`).
    #[serde(rename = "i32le")]
    I32,
    /// Two's-complement 16-bit integer, little-endian (`i16le`).
    #[serde(rename = "i16le")]
    I16,
}

impl Dtype {
    /// Every dtype.
    pub const ALL: [Dtype; 4] = [Dtype::F64, Dtype::F32, Dtype::I32, Dtype::I16];

    /// The metadata string (`f64le`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Dtype::F64 => "f64le",
            Dtype::F32 => "f32le",
            Dtype::I32 => "i32le",
            Dtype::I16 => "i16le",
        }
    }

    /// Parses the metadata string.
    pub fn from_name(s: &str) -> Option<Dtype> {
        Dtype::ALL.into_iter().find(|d| d.as_str() == s)
    }

    /// Bytes per value.
    pub fn size(self) -> usize {
        match self {
            Dtype::F64 => 8,
            Dtype::F32 | Dtype::I32 => 4,
            Dtype::I16 => 2,
        }
    }

    /// Whether the type is an integer (ADC counts) with a full scale.
    pub fn is_integer(self) -> bool {
        matches!(self, Dtype::I32 | Dtype::I16)
    }

    /// `(min, max)` stored values of an integer type; `None` for floats.
    pub fn full_scale(self) -> Option<(f64, f64)> {
        match self {
            Dtype::I32 => Some((i32::MIN as f64, i32::MAX as f64)),
            Dtype::I16 => Some((i16::MIN as f64, i16::MAX as f64)),
            _ => None,
        }
    }

    /// Decodes the value at the start of `b` (at least [`Dtype::size`] bytes).
    #[inline]
    pub(crate) fn decode(self, b: &[u8]) -> f64 {
        match self {
            Dtype::F64 => f64::from_le_bytes(b[..8].try_into().expect("8 bytes")),
            Dtype::F32 => f32::from_le_bytes(b[..4].try_into().expect("4 bytes")) as f64,
            Dtype::I32 => i32::from_le_bytes(b[..4].try_into().expect("4 bytes")) as f64,
            Dtype::I16 => i16::from_le_bytes(b[..2].try_into().expect("2 bytes")) as f64,
        }
    }

    /// Appends `x` in this type: floats are cast, integers rounded to nearest and saturated.
    #[inline]
    pub(crate) fn encode(self, x: f64, out: &mut Vec<u8>) {
        match self {
            Dtype::F64 => out.extend_from_slice(&x.to_le_bytes()),
            Dtype::F32 => out.extend_from_slice(&(x as f32).to_le_bytes()),
            Dtype::I32 => out.extend_from_slice(&(x.round() as i32).to_le_bytes()),
            Dtype::I16 => out.extend_from_slice(&(x.round() as i16).to_le_bytes()),
        }
    }
}

impl std::fmt::Display for Dtype {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_decode_round_trip_and_saturation() {
        for d in Dtype::ALL {
            assert_eq!(Dtype::from_name(d.as_str()), Some(d));
            let mut buf = Vec::new();
            d.encode(-123.0, &mut buf);
            assert_eq!(buf.len(), d.size());
            assert_eq!(d.decode(&buf), -123.0);
        }
        let mut buf = Vec::new();
        Dtype::I16.encode(1e9, &mut buf);
        assert_eq!(Dtype::I16.decode(&buf), 32767.0);
        assert_eq!(Dtype::from_name("u8"), None);
    }
}

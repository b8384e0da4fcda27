//! The Parquet footer checked before polars reads it: every length and count in the file
//! metadata must fit in the bytes that hold it.
//!
//! A Parquet file ends with its metadata (a Thrift compact-protocol struct), the metadata's
//! length (`u32`, little-endian) and the magic `PAR1`. Polars' metadata decoder sizes its
//! vectors by the list counts it reads there, so one corrupted count asks for gigabytes, and an
//! allocation that fails aborts the process. This walk reads the struct without building it:
//! every list, set or map count must be at most the bytes that remain (each element takes at
//! least one byte), every binary length too, every type code must be one the protocol defines,
//! and nesting is bounded. What passes cannot make the decoder allocate more than the footer
//! holds.

/// The footer's magic.
const MAGIC: &[u8; 4] = b"PAR1";

/// Nesting deeper than this is refused (Parquet's metadata nests a few levels; a corrupted
/// file could nest without end).
const MAX_DEPTH: usize = 64;

/// The longest metadata accepted, bytes (a footer is kilobytes to a few megabytes).
pub(super) const MAX_METADATA_BYTES: usize = 256 << 20;

/// The metadata's length stated at the end of a file of `file_len` bytes whose last 8 bytes
/// are `tail`, when it fits in the file.
pub(super) fn metadata_len(tail: &[u8; 8], file_len: u64) -> Result<usize, String> {
    if &tail[4..] != MAGIC {
        return Err("no PAR1 magic at the end: not a Parquet file, or a truncated one".into());
    }
    let len = u32::from_le_bytes(tail[..4].try_into().expect("4 bytes"));
    let room = file_len.saturating_sub(12);
    if u64::from(len) > room || len as usize > MAX_METADATA_BYTES {
        return Err(format!(
            "the footer states {len} bytes of metadata; the file holds {room} before it"
        ));
    }
    Ok(len as usize)
}

/// Checks the file metadata `bytes` (the footer's struct) as the module docs say.
pub(super) fn check_metadata(bytes: &[u8]) -> Result<(), String> {
    let mut w = Walk { bytes, at: 0 };
    w.value(STRUCT, 0)?;
    Ok(())
}

const BOOL_TRUE: u8 = 1;
const BOOL_FALSE: u8 = 2;
const BYTE: u8 = 3;
const I16: u8 = 4;
const I32: u8 = 5;
const I64: u8 = 6;
const DOUBLE: u8 = 7;
const BINARY: u8 = 8;
const LIST: u8 = 9;
const SET: u8 = 10;
const MAP: u8 = 11;
const STRUCT: u8 = 12;
const UUID: u8 = 13;

struct Walk<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Walk<'_> {
    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn byte(&mut self) -> Result<u8, String> {
        let b = *self
            .bytes
            .get(self.at)
            .ok_or("the metadata ends inside a value")?;
        self.at += 1;
        Ok(b)
    }

    fn skip(&mut self, n: usize) -> Result<(), String> {
        if n > self.left() {
            return Err(format!(
                "a value of {n} bytes at metadata byte {} with {} left",
                self.at,
                self.left()
            ));
        }
        self.at += n;
        Ok(())
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..70).step_by(7) {
            let b = self.byte()?;
            if shift < 64 {
                v |= u64::from(b & 0x7f) << shift;
            }
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(format!("an over-long varint at metadata byte {}", self.at))
    }

    /// A count of elements of at least `min_bytes` bytes each, checked against what remains.
    fn count(&mut self, n: u64, min_bytes: usize, what: &str) -> Result<usize, String> {
        let room = (self.left() / min_bytes) as u64;
        if n > room {
            return Err(format!(
                "a {what} of {n} elements at metadata byte {} with {} bytes left",
                self.at,
                self.left()
            ));
        }
        Ok(n as usize)
    }

    fn value(&mut self, kind: u8, depth: usize) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("the metadata nests deeper than {MAX_DEPTH} levels"));
        }
        match kind {
            // A boolean field carries its value in its type code; a boolean list element is
            // one byte.
            BOOL_TRUE | BOOL_FALSE | BYTE => self.skip(usize::from(kind == BYTE)),
            I16 | I32 | I64 => self.varint().map(|_| ()),
            DOUBLE => self.skip(8),
            UUID => self.skip(16),
            BINARY => {
                let n = self.varint()?;
                let n = self.count(n, 1, "binary")?;
                self.skip(n)
            }
            LIST | SET => {
                let head = self.byte()?;
                let (short, elem) = (head >> 4, head & 0x0f);
                let n = if short == 15 {
                    self.varint()?
                } else {
                    u64::from(short)
                };
                let n = self.count(n, 1, "list")?;
                // In a list, booleans are one byte each, whichever of the two codes is used.
                let elem = if elem == BOOL_FALSE { BOOL_TRUE } else { elem };
                for _ in 0..n {
                    match elem {
                        BOOL_TRUE => self.skip(1)?,
                        _ => self.value(elem, depth + 1)?,
                    }
                }
                Ok(())
            }
            MAP => {
                let n = self.varint()?;
                let n = self.count(n, 2, "map")?;
                if n > 0 {
                    let types = self.byte()?;
                    for _ in 0..n {
                        self.value(types >> 4, depth + 1)?;
                        self.value(types & 0x0f, depth + 1)?;
                    }
                }
                Ok(())
            }
            STRUCT => loop {
                let head = self.byte()?;
                if head == 0 {
                    return Ok(());
                }
                if head >> 4 == 0 {
                    // A long-form field id (zigzag i16 varint) follows.
                    self.varint()?;
                }
                self.value(head & 0x0f, depth + 1)?;
            },
            other => Err(format!(
                "type code {other} at metadata byte {} is not a Thrift type",
                self.at
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_footer_length_must_fit_in_the_file() {
        let tail = |len: u32| {
            let mut t = [0u8; 8];
            t[..4].copy_from_slice(&len.to_le_bytes());
            t[4..].copy_from_slice(MAGIC);
            t
        };
        assert_eq!(metadata_len(&tail(100), 112), Ok(100));
        assert!(
            metadata_len(&tail(101), 112)
                .unwrap_err()
                .contains("101 bytes")
        );
        let mut bad = tail(10);
        bad[7] = b'2';
        assert!(metadata_len(&bad, 112).unwrap_err().contains("PAR1"));
    }

    #[test]
    fn counts_longer_than_the_bytes_left_are_refused() {
        // struct { 1: list<i32> [1, 2, 3], 2: binary "ab", 3: true } then stop.
        let good = [0x19, 0x35, 2, 4, 6, 0x18, 2, b'a', b'b', 0x11, 0];
        assert_eq!(check_metadata(&good), Ok(()));
        // The list claims 2^40 elements (long form) in a few bytes.
        let huge = [0x19, 0xf5, 0x80, 0x80, 0x80, 0x80, 0x80, 0x20, 2, 0];
        assert!(
            check_metadata(&huge)
                .unwrap_err()
                .contains("list of 1099511627776")
        );
        // The binary claims 100 bytes.
        let long = [0x18, 100, b'a', 0];
        assert!(check_metadata(&long).unwrap_err().contains("binary of 100"));
        // A map of 3 entries needs at least 6 bytes.
        let map = [0x1b, 3, 0x55, 0];
        assert!(check_metadata(&map).unwrap_err().contains("map of 3"));
        // An unknown type code, a missing stop, and endless nesting.
        assert!(
            check_metadata(&[0x1f, 0])
                .unwrap_err()
                .contains("type code 15")
        );
        assert!(check_metadata(&[0x15, 2]).unwrap_err().contains("ends"));
        let deep: Vec<u8> = std::iter::repeat_n(0x1c, 200).collect();
        assert!(check_metadata(&deep).unwrap_err().contains("deeper"));
    }
}

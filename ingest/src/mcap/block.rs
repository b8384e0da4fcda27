//! The sample block message: a header (`u64 first_sample_index, u32 n_samples,
//! u32 n_channels`, little-endian) and the samples, interleaved (sample-major) in the group's
//! dtype.

use crate::dtype::Dtype;

/// Bytes of a block header: `u64 first_sample_index, u32 n_samples, u32 n_channels`.
pub const BLOCK_HEADER_BYTES: usize = 16;

/// The header of a sample block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct BlockHeader {
    /// The sample index of the block's first sample.
    pub(super) first_index: u64,
    /// Samples per channel.
    pub(super) n_samples: u32,
    /// Channels per sample.
    pub(super) n_channels: u32,
}

impl BlockHeader {
    /// The header at the start of a message; `None` if the message is shorter than a header.
    pub(super) fn decode(data: &[u8]) -> Option<BlockHeader> {
        if data.len() < BLOCK_HEADER_BYTES {
            return None;
        }
        Some(BlockHeader {
            first_index: u64::from_le_bytes(data[0..8].try_into().expect("8 bytes")),
            n_samples: u32::from_le_bytes(data[8..12].try_into().expect("4 bytes")),
            n_channels: u32::from_le_bytes(data[12..16].try_into().expect("4 bytes")),
        })
    }

    /// Appends the header's bytes.
    pub(super) fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.first_index.to_le_bytes());
        out.extend_from_slice(&self.n_samples.to_le_bytes());
        out.extend_from_slice(&self.n_channels.to_le_bytes());
    }
}

/// How a group's blocks are decoded: the sample type and, per channel, the factor
/// (scale ÷ sensitivity) that turns a recorded value into the physical one.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    pub(super) dtype: Dtype,
    pub(super) factor: Vec<f64>,
}

/// A block message decoded without knowing where it stands in the stream: what is wrong with
/// it by itself, or its samples. The reader checks the order (gaps, overlaps) and turns each
/// case into its error, in the order a serial decoder would meet them.
#[derive(Debug)]
pub(super) enum Decoded {
    /// Shorter than a header.
    Short { len: usize },
    /// A channel count other than the group's.
    Channels { header: BlockHeader },
    /// A body length other than the header's samples × channels × dtype size.
    Length {
        header: BlockHeader,
        expected: usize,
        got: usize,
    },
    /// The samples, channel-major and calibrated; the first non-finite value (channel, sample
    /// within the block, the recorded value) if there is one, in which case `channels` is empty.
    Samples {
        header: BlockHeader,
        channels: Vec<Vec<f64>>,
        non_finite: Option<(usize, usize, f64)>,
    },
}

/// Decodes one block message of a group laid out as `layout`, its channel vectors with room
/// for `extra` samples more than the block's (for blocks appended by [`append_block`]; the
/// caller holds the bytes of that many samples, so the room is bounded by the file).
pub(super) fn decode_block(layout: &Layout, data: &[u8], extra: usize) -> Decoded {
    let Some(header) = BlockHeader::decode(data) else {
        return Decoded::Short { len: data.len() };
    };
    let n_ch = layout.factor.len();
    if header.n_channels as usize != n_ch {
        return Decoded::Channels { header };
    }
    let size = layout.dtype.size();
    let expected = (header.n_samples as usize)
        .checked_mul(n_ch * size)
        .and_then(|n| n.checked_add(BLOCK_HEADER_BYTES));
    if expected != Some(data.len()) {
        return Decoded::Length {
            header,
            expected: expected.unwrap_or(usize::MAX),
            got: data.len(),
        };
    }
    let body = &data[BLOCK_HEADER_BYTES..];
    // The body's length was checked against the header, so this allocation is bounded by the
    // message the file holds.
    let room = (header.n_samples as usize).saturating_add(extra);
    let mut channels: Vec<Vec<f64>> = (0..n_ch).map(|_| Vec::with_capacity(room)).collect();
    decode_interleaved(layout.dtype, body, &layout.factor, &mut channels);
    let mut non_finite = None;
    if !layout.dtype.is_integer() {
        for (ci, c) in channels.iter().enumerate() {
            if let Some(i) = c.iter().position(|x| !x.is_finite()) {
                non_finite = Some((ci, i, layout.dtype.decode(&body[(i * n_ch + ci) * size..])));
                break;
            }
        }
    }
    if non_finite.is_some() {
        channels.clear();
    }
    Decoded::Samples {
        header,
        channels,
        non_finite,
    }
}

/// Appends the samples of block message `data` to `channels`, the samples of the block
/// `header` describes, when the message is a well-formed block of finite samples that starts
/// where `header`'s block ends (and the two together hold at most `u32::MAX` samples);
/// `header` then describes both. Otherwise nothing changes and the message is left to
/// [`decode_block`], which says what is wrong with it.
pub(super) fn append_block(
    layout: &Layout,
    data: &[u8],
    header: &mut BlockHeader,
    channels: &mut [Vec<f64>],
) -> bool {
    let Some(next) = BlockHeader::decode(data) else {
        return false;
    };
    let n_ch = layout.factor.len();
    let size = layout.dtype.size();
    let contiguous =
        header.first_index.checked_add(u64::from(header.n_samples)) == Some(next.first_index);
    let total = header.n_samples.checked_add(next.n_samples);
    let expected = (next.n_samples as usize)
        .checked_mul(n_ch * size)
        .and_then(|n| n.checked_add(BLOCK_HEADER_BYTES));
    if !contiguous
        || next.n_samples == 0
        || total.is_none()
        || next.n_channels as usize != n_ch
        || expected != Some(data.len())
    {
        return false;
    }
    let start = channels.first().map_or(0, Vec::len);
    decode_interleaved(
        layout.dtype,
        &data[BLOCK_HEADER_BYTES..],
        &layout.factor,
        channels,
    );
    if !layout.dtype.is_integer()
        && channels
            .iter()
            .any(|c| c[start..].iter().any(|x| !x.is_finite()))
    {
        for c in channels.iter_mut() {
            c.truncate(start);
        }
        return false;
    }
    header.n_samples = total.expect("checked");
    true
}

/// Splits sample-major `body` into channel-major `out`, multiplying by `factor`.
pub(super) fn decode_interleaved(dtype: Dtype, body: &[u8], factor: &[f64], out: &mut [Vec<f64>]) {
    // One pass per channel: `extend` from an exact-size iterator writes without a capacity
    // check per sample, which a push per sample and channel cannot.
    // The samples of channel k are the `$n`-byte words k, k + n_ch, k + 2·n_ch, …: words of a
    // fixed size, so their conversion needs no bounds check.
    macro_rules! run {
        ($t:ty, $n:expr) => {{
            let n_ch = factor.len();
            let words = &body[..body.len() / ($n * n_ch) * ($n * n_ch)];
            for (k, (c, &f)) in out.iter_mut().zip(factor).enumerate() {
                let samples = words
                    .chunks_exact($n)
                    .skip(k)
                    .step_by(n_ch)
                    .map(|w| <$t>::from_le_bytes(w.try_into().expect("sized")) as f64);
                if f == 1.0 {
                    // x·1 is x: the same values without the multiplication.
                    c.extend(samples);
                } else {
                    c.extend(samples.map(|x| x * f));
                }
            }
        }};
    }
    match dtype {
        Dtype::F64 => run!(f64, 8),
        Dtype::F32 => run!(f32, 4),
        Dtype::I32 => run!(i32, 4),
        Dtype::I16 => run!(i16, 2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_bytes_are_little_endian_fields() {
        let h = BlockHeader {
            first_index: 0x0102_0304_0506_0708,
            n_samples: 0x1112_1314,
            n_channels: 3,
        };
        let mut bytes = Vec::new();
        h.encode(&mut bytes);
        assert_eq!(bytes.len(), BLOCK_HEADER_BYTES);
        assert_eq!(
            bytes,
            [8, 7, 6, 5, 4, 3, 2, 1, 0x14, 0x13, 0x12, 0x11, 3, 0, 0, 0]
        );
        assert_eq!(BlockHeader::decode(&bytes), Some(h));
        assert_eq!(BlockHeader::decode(&bytes[..15]), None);
    }
}

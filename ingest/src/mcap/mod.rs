//! MCAP recordings: the streaming reader and the atomic writer.
//!
//! The groups are found from the summary section (or, when it is absent or unreadable, from a
//! linear scan of the whole file, which also validates it). Each group is then read by its own
//! linear reader over its own buffered file handle, so memory stays bounded by one chunk per
//! group whatever the order of the groups' messages in the file. Chunk CRCs, the data
//! section CRC and the summary CRC are validated; the end magic is required. The chunks are
//! decompressed and decoded on the rayon pool a few chunks ahead of the caller, and handed
//! back in file order.
//!
//! - `reader.rs`: [`McapSource`], the block source over all groups.
//! - `stream.rs`: one group's decoded blocks in file order, the chunks decoded ahead on the pool.
//! - `channels.rs`: the channel records, from the summary section or a linear scan.
//! - `group.rs`: a channel's metadata as an acquisition group ([`SAMPLES_ENCODING`]).
//! - `block.rs`: the sample block message, its [`BLOCK_HEADER_BYTES`]-byte header and body.
//! - `validate.rs`: the CRC and end-magic checks; the MCAP library's errors as this crate's.
//! - `write.rs`: [`McapWriter`].

mod block;
mod channels;
mod group;
mod reader;
mod stream;
mod validate;
mod write;

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

pub use block::BLOCK_HEADER_BYTES;
pub use group::SAMPLES_ENCODING;
pub use reader::McapSource;
pub use write::{GroupId, GroupSpec, McapWriter, WriterOptions, write_recording};

const READ_BUFFER_BYTES: usize = 1 << 18;

fn open_file(path: &Path) -> Result<File> {
    File::open(path).map_err(|source| Error::Io {
        file: path.to_path_buf(),
        source,
    })
}

fn read_retrying(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match r.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            other => return other,
        }
    }
}

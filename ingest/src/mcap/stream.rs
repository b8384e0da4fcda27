//! [`BlockStream`]: one group's block messages in file order, with the chunks decompressed,
//! checked and decoded on the rayon pool ahead of the caller.
//!
//! The file's top-level records are read by the MCAP library's linear reader, which checks the
//! record lengths, the data-section CRC, the summary CRC and the end magic. Each chunk record
//! it yields is handed, whole and still compressed, to a task on the rayon pool that
//! decompresses it, checks its CRC and decodes the group's block messages in it; up to
//! [`CHUNKS_AHEAD`] chunks are in flight. The caller receives the chunks' contents in file
//! order and checks the schema and channel records as the library's message reader does, so
//! the blocks, the errors and where they occur are those of a serial reader: a damaged chunk is
//! reported after every block before it.
//!
//! When the caller needs a chunk that no task has started (the pool busy with other work), it
//! decodes that chunk itself instead of waiting, so a stream read from inside the pool cannot
//! wait on work queued behind it.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::fs::File;
use std::io::Read;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::path::Path;
use std::sync::mpsc::{Receiver, sync_channel};
use std::sync::{Arc, Mutex, PoisonError};

use mcap::read::ChannelAccumulator;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader};
use mcap::{McapError, McapResult};

use super::block::{Decoded, Layout, append_block, decode_block};
use super::validate::{RECORD_LENGTH_LIMIT, reader_options};
use super::{READ_BUFFER_BYTES, open_file, read_retrying};
use crate::error::{Error, Result};

/// Chunks decompressed and decoded ahead of the caller, per group. Memory is bounded by this
/// many chunks, each held compressed, decompressed and decoded (chunks are 1–4 MiB).
pub(super) const CHUNKS_AHEAD: usize = 2;

/// One group's blocks, in file order.
pub(super) struct BlockStream {
    file: File,
    /// Bytes of the file not yet read: no read request asks for more.
    remaining: u64,
    reader: LinearReader,
    layout: Arc<Layout>,
    channel_id: u16,
    /// Records read from the file and not yet handed out, in file order.
    queue: VecDeque<Pending>,
    /// The contents of the chunk (or record) being handed out.
    current: VecDeque<Event>,
    channels: ChannelAccumulator<'static>,
    /// The data end record has been read: what follows is the summary, not checked again.
    past_data_end: bool,
    /// The linear reader has ended (at the end magic or with an error, which is queued).
    read_done: bool,
    /// Everything has been handed out, or an error has.
    done: bool,
}

/// A record read from the file, waiting to be handed out.
enum Pending {
    /// A chunk on the pool (or not yet started by it).
    Chunk(ChunkJob),
    /// The events of a record outside a chunk.
    Events(Vec<Event>),
    /// The linear reader's error, where it occurred.
    Failed(McapError),
}

/// A chunk handed to the pool: whoever takes `record` first decodes it.
struct ChunkJob {
    record: Arc<Mutex<Option<Vec<u8>>>>,
    layout: Arc<Layout>,
    channel_id: u16,
    done: Receiver<std::thread::Result<McapResult<Vec<Event>>>>,
}

/// What a record (or a chunk's record) means to the reader.
#[derive(Debug)]
enum Event {
    Schema(mcap::records::SchemaHeader, Vec<u8>),
    Channel(mcap::records::Channel),
    /// A message of another channel: only whether its channel was declared matters.
    Other {
        channel_id: u16,
        sequence: u32,
    },
    /// A message of this group.
    Block {
        sequence: u32,
        decoded: Decoded,
    },
}

impl BlockStream {
    /// Opens `path` for the group whose messages are on `channel_id`.
    pub(super) fn open(path: &Path, channel_id: u16, layout: Layout) -> Result<BlockStream> {
        let file = open_file(path)?;
        let remaining = file
            .metadata()
            .map_err(|source| Error::Io {
                file: path.to_path_buf(),
                source,
            })?
            .len();
        Ok(BlockStream {
            file,
            remaining,
            reader: LinearReader::new_with_options(reader_options().with_emit_chunks(true)),
            layout: Arc::new(layout),
            channel_id,
            queue: VecDeque::new(),
            current: VecDeque::new(),
            channels: ChannelAccumulator::default(),
            past_data_end: false,
            read_done: false,
            done: false,
        })
    }

    /// The next block message of the group, decoded; `None` at the end of the file. After an
    /// error, `None`.
    pub(super) fn next_block(&mut self) -> Option<McapResult<Decoded>> {
        if self.done {
            return None;
        }
        let next = self.next_inner();
        if !matches!(next, Some(Ok(_))) {
            self.done = true;
        }
        next
    }

    fn next_inner(&mut self) -> Option<McapResult<Decoded>> {
        loop {
            while let Some(event) = self.current.pop_front() {
                match event {
                    Event::Schema(header, data) => {
                        if let Err(e) = self.channels.add_schema(header, data.into()) {
                            return Some(Err(e));
                        }
                    }
                    Event::Channel(channel) => {
                        if let Err(e) = self.channels.add_channel(channel) {
                            return Some(Err(e));
                        }
                    }
                    Event::Other {
                        channel_id,
                        sequence,
                    } => {
                        if self.channels.get(channel_id).is_none() {
                            return Some(Err(McapError::UnknownChannel(sequence, channel_id)));
                        }
                    }
                    Event::Block { sequence, decoded } => {
                        if self.channels.get(self.channel_id).is_none() {
                            return Some(Err(McapError::UnknownChannel(sequence, self.channel_id)));
                        }
                        return Some(Ok(decoded));
                    }
                }
            }
            self.read_ahead();
            match self.queue.pop_front()? {
                Pending::Events(events) => self.current = events.into(),
                Pending::Failed(e) => return Some(Err(e)),
                Pending::Chunk(job) => match job.take() {
                    Ok(Ok(events)) => self.current = events.into(),
                    Ok(Err(e)) => return Some(Err(e)),
                    Err(panic) => resume_unwind(panic),
                },
            }
        }
    }

    /// Reads records until [`CHUNKS_AHEAD`] chunks are queued, something other than a chunk
    /// is, or the file has ended.
    fn read_ahead(&mut self) {
        let chunks =
            |q: &VecDeque<Pending>| q.iter().filter(|p| matches!(p, Pending::Chunk(_))).count();
        while !self.read_done && chunks(&self.queue) < CHUNKS_AHEAD {
            let queued = self.queue.len();
            self.read_record();
            // Records that mean nothing to the reader (indexes, metadata) add nothing; read on
            // until one does, so that a chunk is never waited for behind them.
            if self.queue.len() > queued && !matches!(self.queue.back(), Some(Pending::Chunk(_))) {
                break;
            }
        }
    }

    /// Reads the next top-level record and queues what it means, if anything.
    fn read_record(&mut self) {
        loop {
            let Some(event) = self.reader.next_event() else {
                self.read_done = true;
                return;
            };
            let event = match event {
                Ok(event) => event,
                Err(e) => {
                    self.fail(e);
                    return;
                }
            };
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    // The request is a length read from the file: ask for no more than the file
                    // still holds (at least one byte, so that the end is seen); read ahead in
                    // large pieces rather than record by record.
                    let left = usize::try_from(self.remaining).unwrap_or(usize::MAX);
                    let n = n.max(READ_BUFFER_BYTES).min(left).max(1);
                    match read_retrying(&mut self.file, self.reader.insert(n)) {
                        Ok(got) => {
                            self.remaining = self.remaining.saturating_sub(got as u64);
                            self.reader.notify_read(got);
                        }
                        Err(e) => {
                            self.fail(e.into());
                            return;
                        }
                    }
                }
                LinearReadEvent::Record { opcode, .. } if opcode == op::DATA_END => {
                    self.past_data_end = true;
                }
                LinearReadEvent::Record { .. } if self.past_data_end => {}
                LinearReadEvent::Record { opcode, data } if opcode == op::CHUNK => {
                    let job = ChunkJob::spawn(data.to_vec(), &self.layout, self.channel_id);
                    self.queue.push_back(Pending::Chunk(job));
                    return;
                }
                LinearReadEvent::Record { opcode, data } => {
                    let mut events = Vec::new();
                    let parsed = record_event(opcode, data, &self.layout, self.channel_id, 0);
                    match parsed {
                        Ok(Some(event)) => events.push(event),
                        Ok(None) => {}
                        Err(e) => {
                            self.fail(e);
                            return;
                        }
                    }
                    if !events.is_empty() {
                        self.queue.push_back(Pending::Events(events));
                        return;
                    }
                }
            }
        }
    }

    fn fail(&mut self, e: McapError) {
        self.queue.push_back(Pending::Failed(e));
        self.read_done = true;
    }
}

impl ChunkJob {
    /// Queues the decoding of a chunk record's body on the rayon pool.
    fn spawn(record: Vec<u8>, layout: &Arc<Layout>, channel_id: u16) -> ChunkJob {
        let record = Arc::new(Mutex::new(Some(record)));
        let (tx, done) = sync_channel(1);
        let (task_record, task_layout) = (Arc::clone(&record), Arc::clone(layout));
        rayon::spawn(move || {
            let taken = task_record
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .take();
            if let Some(record) = taken {
                let decoded = catch_unwind(AssertUnwindSafe(|| {
                    decode_chunk(&record, &task_layout, channel_id)
                }));
                // The stream may be gone (dropped after an error): nobody is waiting.
                let _ = tx.send(decoded);
            }
        });
        ChunkJob {
            record,
            layout: Arc::clone(layout),
            channel_id,
            done,
        }
    }

    /// The chunk's events: decoded here if no task has started on it, else the task's result.
    fn take(self) -> std::thread::Result<McapResult<Vec<Event>>> {
        let taken = self
            .record
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        match taken {
            // The task, when it runs, finds nothing to do.
            Some(record) => Ok(decode_chunk(&record, &self.layout, self.channel_id)),
            None => self
                .done
                .recv()
                .unwrap_or_else(|_| Err(Box::new("a chunk task ended without a result"))),
        }
    }
}

/// Decompresses a chunk record's body, checks its CRC and decodes its records.
fn decode_chunk(record: &[u8], layout: &Layout, channel_id: u16) -> McapResult<Vec<Event>> {
    let Record::Chunk { header, data } = mcap::parse_record(op::CHUNK, record)? else {
        unreachable!("a chunk opcode parses as a chunk");
    };
    let size = usize::try_from(header.uncompressed_size)
        .ok()
        .filter(|&n| n <= RECORD_LENGTH_LIMIT)
        .ok_or(McapError::ChunkTooLarge(header.uncompressed_size))?;
    match header.compression.as_str() {
        "" => {
            if data.len() != size {
                return Err(McapError::BadChunkLength {
                    header: header.uncompressed_size,
                    available: data.len() as u64,
                });
            }
            decode_content(&data, header.uncompressed_crc, layout, channel_id)
        }
        "zstd" => ZSTD_SCRATCH.with_borrow_mut(|(buffer, context)| {
            decompress_zstd(&data, size, buffer, context)?;
            decode_content(buffer, header.uncompressed_crc, layout, channel_id)
        }),
        other => Err(McapError::UnsupportedCompression(other.to_string())),
    }
}

thread_local! {
    /// Each thread's decompression buffer and zstd context, reused from chunk to chunk: a
    /// fresh 1–4 MiB buffer per chunk has its pages cleared by the kernel every time.
    static ZSTD_SCRATCH: RefCell<(Vec<u8>, Option<zstd::bulk::Decompressor<'static>>)> =
        const { RefCell::new((Vec::new(), None)) };
}

/// Checks a chunk's uncompressed `content` against its CRC (0: none stated) and decodes its
/// records.
fn decode_content(
    content: &[u8],
    crc: u32,
    layout: &Layout,
    channel_id: u16,
) -> McapResult<Vec<Event>> {
    if crc != 0 {
        let calculated = crc32fast::hash(content);
        if calculated != crc {
            return Err(McapError::BadChunkCrc {
                saved: crc,
                calculated,
            });
        }
    }
    let mut events = Vec::new();
    let mut rest = content;
    while !rest.is_empty() {
        if rest.len() < 9 {
            return Err(McapError::UnexpectedEoc);
        }
        let opcode = rest[0];
        let len = u64::from_le_bytes(rest[1..9].try_into().expect("8 bytes"));
        let len = usize::try_from(len)
            .ok()
            .filter(|&n| n <= rest.len() - 9)
            .ok_or(McapError::UnexpectedEoc)?;
        let body = &rest[9..9 + len];
        rest = &rest[9 + len..];
        // A chunk may not hold a data end record; one inside is skipped like any stray record.
        if opcode == op::DATA_END {
            continue;
        }
        // Consecutive messages of the group that continue one another are decoded into one
        // block, so that the chunk's samples reach the reader in one piece, not copied again
        // to be joined; the first is given room for as many more samples as the chunk's
        // remaining bytes could hold.
        if opcode == op::MESSAGE
            && let Some(Event::Block {
                decoded:
                    Decoded::Samples {
                        header,
                        channels,
                        non_finite: None,
                    },
                ..
            }) = events.last_mut()
            && let Ok(Record::Message { header: m, data }) = mcap::parse_record(opcode, body)
            && m.channel_id == channel_id
            && append_block(layout, &data, header, channels)
        {
            continue;
        }
        let extra = rest.len() / (layout.factor.len() * layout.dtype.size()).max(1);
        if let Some(event) = record_event(opcode, body, layout, channel_id, extra)? {
            events.push(event);
        }
    }
    Ok(events)
}

/// What one record outside the summary means to the reader, if anything (a block message's
/// channel vectors with room for `extra` more samples, see [`decode_block`]).
fn record_event(
    opcode: u8,
    body: &[u8],
    layout: &Layout,
    channel_id: u16,
    extra: usize,
) -> McapResult<Option<Event>> {
    if !matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
        return Ok(None);
    }
    Ok(match mcap::parse_record(opcode, body)? {
        Record::Schema { header, data } => Some(Event::Schema(header, data.into_owned())),
        Record::Channel(channel) => Some(Event::Channel(channel)),
        Record::Message { header, data } if header.channel_id == channel_id => Some(Event::Block {
            sequence: header.sequence,
            decoded: decode_block(layout, &data, extra),
        }),
        Record::Message { header, .. } => Some(Event::Other {
            channel_id: header.channel_id,
            sequence: header.sequence,
        }),
        _ => None,
    })
}

/// The largest expansion of a zstd chunk for which the stated uncompressed size is allocated
/// at once; a chunk that states more is decompressed into a buffer that grows with what the
/// frame really holds, so a corrupted size cannot make the reader allocate it.
const ZSTD_PREALLOCATED_RATIO: usize = 64;

/// Decompresses a zstd chunk that states `size` bytes into `out` (its capacity reused), with
/// the zstd context `context` (made on first use); a frame that holds more or fewer bytes than
/// stated is an error.
fn decompress_zstd(
    data: &[u8],
    size: usize,
    out: &mut Vec<u8>,
    context: &mut Option<zstd::bulk::Decompressor<'static>>,
) -> McapResult<()> {
    let zstd_error = |e: std::io::Error| McapError::DecompressionError(e.to_string());
    out.clear();
    if size <= data.len().saturating_mul(ZSTD_PREALLOCATED_RATIO) + (64 << 10) {
        // One call into the spare capacity, which is not initialised first.
        out.reserve_exact(size);
        let decompressor = match context {
            Some(d) => d,
            None => context.insert(zstd::bulk::Decompressor::new().map_err(zstd_error)?),
        };
        decompressor
            .decompress_to_buffer(data, out)
            .map_err(zstd_error)?;
    } else {
        out.reserve(data.len().saturating_mul(ZSTD_PREALLOCATED_RATIO));
        zstd::stream::read::Decoder::with_buffer(data)
            .map_err(zstd_error)?
            .take(size as u64 + 1)
            .read_to_end(out)
            .map_err(zstd_error)?;
    }
    if out.len() < size {
        return Err(McapError::DecompressionError(format!(
            "the chunk holds {} bytes, not the {size} it states",
            out.len()
        )));
    }
    if out.len() > size {
        return Err(McapError::DecompressionError(format!(
            "the chunk holds more than the {size} bytes it states"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dtype::Dtype;
    use crate::recording::{ReadOptions, read_all};
    use crate::{GroupSpec, WriterOptions, write_recording};

    /// 20 000 samples of two f64 channels in chunks of about 4 KiB: about 80 chunks.
    fn many_chunks(path: &Path, compress: bool) -> Vec<Vec<f64>> {
        let n = 20_000;
        let data = vec![
            (0..n).map(|i| (i as f64 * 0.01).sin()).collect::<Vec<_>>(),
            (0..n).map(|i| i as f64 - 7.5).collect::<Vec<_>>(),
        ];
        let spec = GroupSpec {
            topic: "/daq".into(),
            channels: vec!["a".into(), "b".into()],
            dtype: Dtype::F64,
            scale: None,
        };
        let opts = WriterOptions {
            block_samples: 100,
            chunk_bytes: 4096,
            compress,
            ..WriterOptions::default()
        };
        write_recording(path, 100.0, &[(spec, data.clone())], &opts).unwrap();
        data
    }

    /// The offset of the first chunk record's `uncompressed_size` field: after the magic and
    /// the header record come the chunks (opcode, u64 length, two u64 times, then the size).
    fn first_chunk_size_field(bytes: &[u8]) -> usize {
        let header_len = u64::from_le_bytes(bytes[9..17].try_into().unwrap()) as usize;
        let chunk = 17 + header_len;
        assert_eq!(bytes[chunk], op::CHUNK, "a chunk follows the header");
        chunk + 9 + 16
    }

    #[test]
    fn a_chunks_consecutive_messages_arrive_as_one_block() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("merged.mcap");
        let data = many_chunks(&path, true);
        // Blocks of up to 400 samples: a chunk's two or three 100-sample messages come as
        // one piece of at least half a block only if they were decoded into one.
        let opts = ReadOptions {
            block_samples: 400,
            ..ReadOptions::default()
        };
        let mut source = super::super::McapSource::open(&path, &opts).unwrap();
        let mut lengths = Vec::new();
        let mut got: Vec<Vec<f64>> = vec![Vec::new(); 2];
        while let Some(block) = crate::BlockSource::next_block(&mut source).unwrap() {
            lengths.push(block.len());
            for (g, c) in got.iter_mut().zip(block.channels) {
                g.extend(c);
            }
        }
        assert_eq!(got, data);
        let (last, rest) = lengths.split_last().unwrap();
        assert!(*last <= 400);
        assert!(
            rest.iter()
                .all(|&n| n % 100 == 0 && (200..400).contains(&n)),
            "{lengths:?}"
        );
    }

    #[test]
    fn a_stream_read_on_a_one_thread_pool_decodes_what_the_pool_cannot() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pool.mcap");
        let data = many_chunks(&path, true);
        // The pool's only thread is the reader: the tasks it queues cannot start before it
        // returns, so it must decode every chunk itself rather than wait for them.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let rec = pool
            .install(|| read_all(&path, &ReadOptions::default()))
            .unwrap();
        assert_eq!(rec.channels, data);
    }

    #[test]
    fn a_damaged_chunk_is_reported_after_every_sample_before_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("damaged.mcap");
        let data = many_chunks(&path, false);
        let mut bytes = std::fs::read(&path).unwrap();
        // The data section's chunks, and the messages (of 100 samples) in each.
        let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        let mut chunks = Vec::new();
        let mut at = 8;
        while bytes[at] != op::DATA_END {
            let len = u64_at(&bytes, at + 1) as usize;
            if bytes[at] == op::CHUNK {
                // Uncompressed: two times, the size, the CRC, an empty compression name and
                // the stored size (40 bytes), then the records.
                let (mut inner, end) = (at + 9 + 40, at + 9 + len);
                let mut messages = 0;
                while inner < end {
                    messages += usize::from(bytes[inner] == op::MESSAGE);
                    inner += 9 + u64_at(&bytes, inner + 1) as usize;
                }
                chunks.push((at, end, messages));
            }
            at += 9 + len;
        }
        assert!(chunks.len() > 20, "{} chunks", chunks.len());
        // A byte of the last record of the middle chunk: that chunk fails its CRC.
        let damaged = chunks.len() / 2;
        bytes[chunks[damaged].1 - 3] ^= 0x40;
        std::fs::write(&path, &bytes).unwrap();
        let before: usize = chunks[..damaged].iter().map(|c| c.2 * 100).sum();
        let opts = ReadOptions {
            block_samples: 64,
            ..ReadOptions::default()
        };
        let mut source = super::super::McapSource::open(&path, &opts).unwrap();
        let mut got: Vec<Vec<f64>> = vec![Vec::new(); 2];
        let err = loop {
            match crate::BlockSource::next_block(&mut source) {
                Ok(Some(block)) => {
                    for (g, c) in got.iter_mut().zip(block.channels) {
                        g.extend(c);
                    }
                }
                Ok(None) => panic!("the damaged file was read to its end"),
                Err(e) => break e,
            }
        };
        assert!(
            matches!(
                err,
                Error::CrcMismatch {
                    section: crate::CrcSection::Chunk,
                    ..
                }
            ),
            "{err}"
        );
        // Every sample of the chunks before the damaged one arrived, intact, and none after.
        assert_eq!(got[0].len(), before);
        for (g, d) in got.iter().zip(&data) {
            assert_eq!(g[..], d[..before]);
        }
    }

    #[test]
    fn a_chunk_that_misstates_its_size_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("size.mcap");
        for (compress, stated, expected) in [
            // Uncompressed: the stated size must be the stored one.
            (false, 1u64, "BadChunkLength"),
            // Compressed, one byte more than the frame holds.
            (true, 0, "holds"),
            // Compressed, 200 MB stated for a few KiB: refused without a buffer of that size.
            (true, 200_000_000, "holds"),
        ] {
            many_chunks(&path, compress);
            let mut bytes = std::fs::read(&path).unwrap();
            let field = first_chunk_size_field(&bytes);
            let size = u64::from_le_bytes(bytes[field..field + 8].try_into().unwrap());
            let new = if stated == 0 { size + 1 } else { stated };
            bytes[field..field + 8].copy_from_slice(&new.to_le_bytes());
            std::fs::write(&path, &bytes).unwrap();
            let e = read_all(&path, &ReadOptions::default()).unwrap_err();
            let text = format!("{e} {e:?}");
            assert!(
                matches!(e, Error::Mcap { .. }) && text.contains(expected),
                "compress {compress}, stated {new}: {text}"
            );
        }
    }

    #[test]
    fn decompression_states_what_the_frame_holds() {
        let content: Vec<u8> = (0..10_000u32)
            .flat_map(|i| (i % 251).to_le_bytes())
            .collect();
        let frame = zstd::bulk::compress(&content, 3).unwrap();
        // One buffer and context for every call, as a thread reuses them from chunk to chunk.
        let (mut out, mut context) = (vec![7u8; 3], None);
        let mut unzip = |size: usize| decompress_zstd(&frame, size, &mut out, &mut context);
        unzip(content.len()).unwrap();
        let e = unzip(content.len() + 1).unwrap_err();
        assert!(e.to_string().contains("40000 bytes, not the 40001"), "{e}");
        let e = unzip(content.len() - 1).unwrap_err();
        assert!(matches!(e, McapError::DecompressionError(_)), "{e}");
        // Stated far beyond what the compressed length could expand to: decoded by the
        // streaming path, which sizes its buffer by what the frame holds.
        let huge = frame.len() * ZSTD_PREALLOCATED_RATIO + (1 << 20);
        let e = unzip(huge).unwrap_err();
        assert!(e.to_string().contains("40000 bytes"), "{e}");
        // After errors, the reused buffer holds exactly the content again.
        unzip(content.len()).unwrap();
        assert_eq!(out, content);
    }
}

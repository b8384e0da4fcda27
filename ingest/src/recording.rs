//! The format-independent recording interface: blocks, descriptions and options.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::dtype::Dtype;
use crate::error::{Error, Result};
use crate::stats::{ChannelStats, StatsAccumulator};
use crate::warning::Warning;

/// Default maximum samples per block yielded by the readers.
pub const DEFAULT_BLOCK_SAMPLES: usize = 65_536;

/// Options for opening a recording.
#[derive(Debug, Clone)]
pub struct ReadOptions {
    /// Channels that must be present (the manifest's); empty means no requirement. All channels
    /// of the file are read either way.
    pub channels: Vec<String>,
    /// Sensitivity per channel (recorded value per SI unit); absent channels use 1.
    pub sensitivities: BTreeMap<String, f64>,
    /// Accept gaps in the sample index (blocks then jump; see [`SampleBlock::first_index`]).
    /// Overlaps are always errors.
    pub allow_gaps: bool,
    /// The largest block yielded, in samples (>= 1).
    pub block_samples: usize,
    /// Sample rate for CSV/Parquet files without a `time_s` column.
    pub sample_rate_hz: Option<f64>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            channels: Vec::new(),
            sensitivities: BTreeMap::new(),
            allow_gaps: false,
            block_samples: DEFAULT_BLOCK_SAMPLES,
            sample_rate_hz: None,
        }
    }
}

impl ReadOptions {
    pub(crate) fn sensitivity(&self, channel: &str) -> f64 {
        self.sensitivities.get(channel).copied().unwrap_or(1.0)
    }

    /// Checks that every required channel is in `present`.
    pub(crate) fn check_required(&self, file: &Path, present: &[String]) -> Result<()> {
        for c in &self.channels {
            if !present.contains(c) {
                return Err(Error::MissingChannel {
                    file: file.to_path_buf(),
                    channel: c.clone(),
                    present: present.to_vec(),
                });
            }
        }
        Ok(())
    }
}

/// The file format of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// MCAP with `x-ident-samples` channels.
    Mcap,
    /// Comma-separated values with a header row.
    Csv,
    /// Apache Parquet.
    Parquet,
}

/// One acquisition group: an MCAP channel, or the whole table of a CSV/Parquet file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupInfo {
    /// MCAP topic (the file name for tables).
    pub topic: String,
    /// Channel names in storage order.
    pub channels: Vec<String>,
    /// Stored type.
    pub dtype: Dtype,
    /// Per-channel multipliers from stored value to recorded unit.
    pub scale: Vec<f64>,
}

/// What a recording holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingInfo {
    /// The file.
    pub file: PathBuf,
    /// Its format.
    pub format: Format,
    /// The groups in file order (MCAP channel id order).
    pub groups: Vec<GroupInfo>,
    /// All channel names in block order: groups in file order, storage order within a group.
    pub channels: Vec<String>,
    /// The stored type of each channel (same order as `channels`).
    pub dtypes: Vec<Dtype>,
    /// The integer full scale of each channel in calibrated units, `(lo, hi)`; `None` for
    /// floating-point channels.
    pub full_scale: Vec<Option<(f64, f64)>>,
    /// Sample rate in Hz.
    pub sample_rate_hz: f64,
    /// The sample index of the first sample (MCAP: from the first block; tables: 0).
    pub start_index: u64,
    /// The number of samples, when known before reading (tables); `None` for MCAP streams.
    pub n_samples: Option<u64>,
}

impl RecordingInfo {
    /// The block position of a channel.
    pub fn channel_index(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c == name)
    }
}

/// A run of consecutive samples of every channel, calibrated to SI units
/// (stored value × scale ÷ sensitivity).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleBlock {
    /// The sample index of the first sample.
    pub first_index: u64,
    /// One vector per channel, in [`RecordingInfo::channels`] order, all the same length.
    pub channels: Vec<Vec<f64>>,
}

impl SampleBlock {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// Whether the block holds no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A source of sample blocks. Memory use is bounded by the block size, not the file size.
///
/// `next_block` returns `Ok(None)` only after the whole file was read and validated; any
/// problem found later in the file (truncation, CRC, gap) is an `Err`, even after earlier
/// blocks were returned.
pub trait BlockSource {
    /// What the recording holds.
    fn info(&self) -> &RecordingInfo;
    /// The next block, or `None` at a valid end of file.
    fn next_block(&mut self) -> Result<Option<SampleBlock>>;
}

/// [`BlockSource::next_block`] of a source that reads its blocks with `step`: after an
/// error or the end (`done` set), every further call yields `Ok(None)`.
pub(crate) fn step_until_stopped<S>(
    source: &mut S,
    done: fn(&mut S) -> &mut bool,
    step: fn(&mut S) -> Result<Option<SampleBlock>>,
) -> Result<Option<SampleBlock>> {
    if *done(source) {
        return Ok(None);
    }
    let r = step(source);
    if !matches!(r, Ok(Some(_))) {
        *done(source) = true;
    }
    r
}

/// Opens a recording, choosing the reader by extension (`.mcap`, `.csv`, `.parquet`).
pub fn open_recording(path: &Path, opts: &ReadOptions) -> Result<Box<dyn BlockSource>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("mcap") => Ok(Box::new(crate::mcap::McapSource::open(path, opts)?)),
        Some("csv") => Ok(Box::new(crate::table::TableSource::open(
            path,
            Format::Csv,
            opts,
        )?)),
        Some("parquet") => Ok(Box::new(crate::table::TableSource::open(
            path,
            Format::Parquet,
            opts,
        )?)),
        _ => Err(Error::UnsupportedFormat {
            file: path.to_path_buf(),
        }),
    }
}

/// A whole recording in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// What it holds (`n_samples` filled in).
    pub info: RecordingInfo,
    /// Sample index of the first sample.
    pub first_index: u64,
    /// One vector per channel, in `info.channels` order.
    pub channels: Vec<Vec<f64>>,
    /// `(sample index, position)` of each contiguous segment's start; one entry unless gaps
    /// were allowed and found.
    pub segments: Vec<(u64, usize)>,
    /// Per-channel statistics.
    pub stats: Vec<ChannelStats>,
    /// Quality warnings (clipping).
    pub warnings: Vec<Warning>,
}

impl Recording {
    /// Samples per channel.
    pub fn n_samples(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// A channel's samples by name.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.info
            .channel_index(name)
            .map(|i| self.channels[i].as_slice())
    }
}

/// Reads a whole (small) recording into memory, with statistics and warnings.
pub fn read_all(path: &Path, opts: &ReadOptions) -> Result<Recording> {
    let mut src = open_recording(path, opts)?;
    collect(src.as_mut())
}

/// Drains a block source into a [`Recording`].
pub fn collect(src: &mut dyn BlockSource) -> Result<Recording> {
    let mut info = src.info().clone();
    let n = info.channels.len();
    let mut channels: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut segments = Vec::new();
    let mut stats = StatsAccumulator::new(&info);
    let mut first_index = None;
    let mut next = None;
    while let Some(block) = src.next_block()? {
        stats.push(&block);
        if next != Some(block.first_index) {
            segments.push((block.first_index, channels[0].len()));
        }
        first_index.get_or_insert(block.first_index);
        next = Some(block.first_index + block.len() as u64);
        for (dst, src) in channels.iter_mut().zip(block.channels) {
            dst.extend(src);
        }
    }
    let (stats, warnings) = stats.finish();
    info.n_samples = Some(channels.first().map_or(0, |c| c.len() as u64));
    Ok(Recording {
        first_index: first_index.unwrap_or(info.start_index),
        info,
        channels,
        segments,
        stats,
        warnings,
    })
}

/// Streams a source through a [`StatsAccumulator`] without keeping the samples.
pub fn scan_stats(src: &mut dyn BlockSource) -> Result<(Vec<ChannelStats>, Vec<Warning>)> {
    let mut acc = StatsAccumulator::new(src.info());
    while let Some(block) = src.next_block()? {
        acc.push(&block);
    }
    Ok(acc.finish())
}

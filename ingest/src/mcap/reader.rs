//! [`McapSource`]: one linear reader per acquisition group, merged into blocks of all
//! channels, checking index continuity, start indices, rates and finiteness.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::block::{BLOCK_HEADER_BYTES, Decoded, Layout};
use super::channels::{ChannelRecord, channels_from_scan, channels_from_summary};
use super::group::{SAMPLES_ENCODING, parse_group};
use super::stream::BlockStream;
use super::validate::map_mcap_error;
use super::{open_file, read_retrying};
use crate::error::{Error, Result};
use crate::recording::{
    BlockSource, Format, GroupInfo, ReadOptions, RecordingInfo, SampleBlock, step_until_stopped,
};

/// One acquisition group being streamed.
struct GroupReader {
    info: GroupInfo,
    stream: BlockStream,
    /// The index the next block must start at.
    expected: Option<u64>,
    /// Current block, channel-major.
    cur: Vec<Vec<f64>>,
    cur_start: u64,
    pos: usize,
    eof: bool,
}

impl GroupReader {
    fn remaining(&self) -> usize {
        self.cur.first().map_or(0, |c| c.len() - self.pos)
    }

    fn index(&self) -> u64 {
        self.cur_start + self.pos as u64
    }

    /// Loads the next non-empty block of this group, or marks EOF.
    fn fill(&mut self, file: &Path, allow_gaps: bool) -> Result<()> {
        loop {
            match self.stream.next_block() {
                None => {
                    self.eof = true;
                    for c in &mut self.cur {
                        c.clear();
                    }
                    self.pos = 0;
                    return Ok(());
                }
                Some(Err(e)) => {
                    return Err(map_mcap_error(
                        file,
                        e,
                        self.expected.map(|e| e.saturating_sub(1)),
                    ));
                }
                Some(Ok(decoded)) => {
                    if self.accept(file, decoded, allow_gaps)? {
                        return Ok(());
                    }
                }
            }
        }
    }

    /// Checks a decoded block against the group and its place in the stream and makes it the
    /// current block; false if it holds no samples.
    fn accept(&mut self, file: &Path, decoded: Decoded, allow_gaps: bool) -> Result<bool> {
        let topic = || self.info.topic.clone();
        let (header, channels, non_finite) = match decoded {
            Decoded::Short { len } => {
                return Err(Error::BlockLength {
                    file: file.to_path_buf(),
                    topic: topic(),
                    sample_index: self.expected.unwrap_or(0),
                    expected: BLOCK_HEADER_BYTES,
                    got: len,
                });
            }
            Decoded::Channels { header } => {
                return Err(Error::BlockChannels {
                    file: file.to_path_buf(),
                    topic: topic(),
                    sample_index: header.first_index,
                    expected: self.info.channels.len() as u32,
                    got: header.n_channels,
                });
            }
            Decoded::Length {
                header,
                expected,
                got,
            } => {
                return Err(Error::BlockLength {
                    file: file.to_path_buf(),
                    topic: topic(),
                    sample_index: header.first_index,
                    expected,
                    got,
                });
            }
            Decoded::Samples {
                header,
                channels,
                non_finite,
            } => (header, channels, non_finite),
        };
        let first = header.first_index;
        if let Some(exp) = self.expected {
            if first < exp {
                return Err(Error::SampleOverlap {
                    file: file.to_path_buf(),
                    topic: topic(),
                    expected: exp,
                    found: first,
                });
            }
            if first > exp && !allow_gaps {
                return Err(Error::SampleGap {
                    file: file.to_path_buf(),
                    topic: topic(),
                    expected: exp,
                    found: first,
                });
            }
        }
        if header.n_samples == 0 {
            return Ok(false);
        }
        self.expected = Some(first + u64::from(header.n_samples));
        if let Some((ci, i, value)) = non_finite {
            return Err(Error::NonFinite {
                file: file.to_path_buf(),
                channel: self.info.channels[ci].clone(),
                sample_index: first + i as u64,
                value,
            });
        }
        self.cur = channels;
        self.cur_start = first;
        self.pos = 0;
        Ok(true)
    }

    /// Moves the next `n` samples of every channel into `out` (taking the block's vectors when
    /// they are wanted whole).
    fn take(&mut self, n: usize, out: &mut [Vec<f64>]) {
        if self.pos == 0 && n == self.remaining() {
            for (o, c) in out.iter_mut().zip(&mut self.cur) {
                *o = std::mem::take(c);
            }
            self.cur_start += n as u64;
        } else {
            for (o, c) in out.iter_mut().zip(&self.cur) {
                *o = c[self.pos..self.pos + n].to_vec();
            }
            self.pos += n;
        }
    }
}

/// A streaming MCAP recording.
pub struct McapSource {
    info: RecordingInfo,
    groups: Vec<GroupReader>,
    /// Block position of each group's first channel.
    offsets: Vec<usize>,
    allow_gaps: bool,
    block_samples: usize,
    produced: u64,
    /// A block read while joining that does not follow on (after a gap).
    held: Option<SampleBlock>,
    /// An error found while joining, returned after the samples before it.
    deferred: Option<Error>,
    done: bool,
}

impl McapSource {
    /// Opens and validates the header of an MCAP recording, reading the first block of each
    /// group (to check the start indices).
    pub fn open(path: &Path, opts: &ReadOptions) -> Result<McapSource> {
        let mut f = open_file(path)?;
        let mut magic = [0u8; 8];
        let mut got = 0;
        while got < magic.len() {
            let n = read_retrying(&mut f, &mut magic[got..]).map_err(|source| Error::Io {
                file: path.to_path_buf(),
                source,
            })?;
            if n == 0 {
                break;
            }
            got += n;
        }
        if got < magic.len() {
            return Err(if got == 0 || magic[..got] == mcap::MAGIC[..got] {
                Error::Truncated {
                    file: path.to_path_buf(),
                    after: None,
                }
            } else {
                Error::BadMagic {
                    file: path.to_path_buf(),
                }
            });
        }
        if magic != mcap::MAGIC {
            return Err(Error::BadMagic {
                file: path.to_path_buf(),
            });
        }
        drop(f);
        let mut records = match channels_from_summary(path) {
            Some(c) => c,
            None => channels_from_scan(path)?,
        };
        records.sort_by_key(|c| c.id);
        let sample_records: Vec<&ChannelRecord> = records
            .iter()
            .filter(|c| c.encoding == SAMPLES_ENCODING && c.schema_id == 0)
            .collect();
        if sample_records.is_empty() {
            return Err(Error::NoSampleChannels {
                file: path.to_path_buf(),
                found: records
                    .iter()
                    .map(|c| (c.topic.clone(), c.encoding.clone()))
                    .collect(),
            });
        }
        let mut groups = Vec::new();
        let mut channels: Vec<String> = Vec::new();
        let mut owner: BTreeMap<String, String> = BTreeMap::new();
        let mut dtypes = Vec::new();
        let mut full_scale = Vec::new();
        let mut offsets = Vec::new();
        let mut rate0: Option<(String, f64)> = None;
        for rec in sample_records {
            let (info, rate) = parse_group(path, rec)?;
            match &rate0 {
                None => rate0 = Some((info.topic.clone(), rate)),
                Some((t0, r0)) if *r0 != rate => {
                    return Err(Error::MismatchedRates {
                        file: path.to_path_buf(),
                        first_topic: t0.clone(),
                        expected: *r0,
                        topic: info.topic.clone(),
                        got: rate,
                    });
                }
                _ => {}
            }
            offsets.push(channels.len());
            let mut factor = Vec::new();
            for (name, &scale) in info.channels.iter().zip(&info.scale) {
                if let Some(first) = owner.get(name) {
                    return Err(Error::DuplicateChannel {
                        file: path.to_path_buf(),
                        channel: name.clone(),
                        first_topic: first.clone(),
                        topic: info.topic.clone(),
                    });
                }
                owner.insert(name.clone(), info.topic.clone());
                let f = scale / opts.sensitivity(name);
                factor.push(f);
                channels.push(name.clone());
                dtypes.push(info.dtype);
                full_scale.push(info.dtype.full_scale().map(|(lo, hi)| {
                    let (a, b) = (lo * f, hi * f);
                    (a.min(b), a.max(b))
                }));
            }
            let layout = Layout {
                dtype: info.dtype,
                factor,
            };
            groups.push(GroupReader {
                cur: vec![Vec::new(); info.channels.len()],
                stream: BlockStream::open(path, rec.id, layout)?,
                info,
                expected: None,
                cur_start: 0,
                pos: 0,
                eof: false,
            });
        }
        opts.check_required(path, &channels)?;
        for g in &mut groups {
            g.fill(path, opts.allow_gaps)?;
        }
        let live: Vec<&GroupReader> = groups.iter().filter(|g| !g.eof).collect();
        if live.is_empty() {
            return Err(Error::Empty {
                file: path.to_path_buf(),
            });
        }
        let start_index = live[0].index();
        if let Some(g) = groups.iter().find(|g| g.eof) {
            return Err(Error::GroupEnded {
                file: path.to_path_buf(),
                topic: g.info.topic.clone(),
                end: start_index,
                other_topic: live[0].info.topic.clone(),
                other_index: start_index,
            });
        }
        for g in &groups {
            if g.index() != start_index {
                return Err(Error::MismatchedStart {
                    file: path.to_path_buf(),
                    first_topic: live[0].info.topic.clone(),
                    expected: start_index,
                    topic: g.info.topic.clone(),
                    got: g.index(),
                });
            }
        }
        let (_, sample_rate_hz) = rate0.expect("at least one group");
        Ok(McapSource {
            info: RecordingInfo {
                file: path.to_path_buf(),
                format: Format::Mcap,
                groups: groups.iter().map(|g| g.info.clone()).collect(),
                channels,
                dtypes,
                full_scale,
                sample_rate_hz,
                start_index,
                n_samples: None,
            },
            groups,
            offsets,
            allow_gaps: opts.allow_gaps,
            block_samples: opts.block_samples.max(1),
            produced: 0,
            held: None,
            deferred: None,
            done: false,
        })
    }

    fn file(&self) -> PathBuf {
        self.info.file.clone()
    }

    /// The next block: the samples of consecutive messages joined up to `block_samples`, so
    /// that a recording written in small messages is still handed on in large blocks. A piece
    /// of at least half a block (a chunk's messages, decoded into one) is handed on as it is:
    /// joining it would copy every sample again for little gain. A gap (with gaps allowed)
    /// starts a new block; an error found while joining is returned by the next call, after
    /// the samples before it.
    fn step(&mut self) -> Result<Option<SampleBlock>> {
        if let Some(e) = self.deferred.take() {
            return Err(e);
        }
        let first = match self.held.take() {
            Some(b) => b,
            None => match self.step_one(self.block_samples)? {
                Some(b) => b,
                None => return Ok(None),
            },
        };
        let mut block = first;
        if 2 * block.len() >= self.block_samples {
            return Ok(Some(block));
        }
        while block.len() < self.block_samples {
            let want = self.block_samples - block.len();
            match self.step_one(want) {
                Ok(Some(next)) if next.first_index == block.first_index + block.len() as u64 => {
                    for (c, n) in block.channels.iter_mut().zip(next.channels) {
                        if c.capacity() < self.block_samples {
                            c.reserve_exact(self.block_samples - c.len());
                        }
                        c.extend_from_slice(&n);
                    }
                }
                Ok(Some(next)) => {
                    self.held = Some(next);
                    break;
                }
                Ok(None) => break,
                Err(e) => {
                    self.deferred = Some(e);
                    break;
                }
            }
        }
        Ok(Some(block))
    }

    /// The samples every group has from the current index on, at most `limit` and at most to
    /// the end of the shortest group's current message.
    fn step_one(&mut self, limit: usize) -> Result<Option<SampleBlock>> {
        let file = self.file();
        loop {
            for g in &mut self.groups {
                if g.remaining() == 0 && !g.eof {
                    g.fill(&file, self.allow_gaps)?;
                }
            }
            let n_eof = self.groups.iter().filter(|g| g.eof).count();
            if n_eof == self.groups.len() {
                if self.produced == 0 {
                    return Err(Error::Empty { file });
                }
                return Ok(None);
            }
            if n_eof > 0 {
                let ended = self.groups.iter().find(|g| g.eof).expect("one ended");
                let live = self.groups.iter().find(|g| !g.eof).expect("one live");
                return Err(Error::GroupEnded {
                    file,
                    topic: ended.info.topic.clone(),
                    end: ended.expected.unwrap_or(0),
                    other_topic: live.info.topic.clone(),
                    other_index: live.index(),
                });
            }
            let cur = self
                .groups
                .iter()
                .map(GroupReader::index)
                .max()
                .expect("groups");
            if self.groups.iter().any(|g| g.index() != cur) {
                let lagging = self
                    .groups
                    .iter()
                    .find(|g| g.index() != cur)
                    .expect("lagging");
                if !self.allow_gaps {
                    return Err(Error::SampleGap {
                        file,
                        topic: lagging.info.topic.clone(),
                        expected: lagging.index(),
                        found: cur,
                    });
                }
                // With gaps allowed, keep only the samples every group has.
                for g in &mut self.groups {
                    let skip = (cur - g.index()).min(g.remaining() as u64) as usize;
                    g.pos += skip;
                }
                continue;
            }
            let n = self
                .groups
                .iter()
                .map(GroupReader::remaining)
                .min()
                .expect("groups")
                .min(limit);
            let mut channels = vec![Vec::new(); self.info.channels.len()];
            for (g, &off) in self.groups.iter_mut().zip(&self.offsets) {
                let width = g.cur.len();
                g.take(n, &mut channels[off..off + width]);
            }
            self.produced += n as u64;
            return Ok(Some(SampleBlock {
                first_index: cur,
                channels,
            }));
        }
    }
}

impl BlockSource for McapSource {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn next_block(&mut self) -> Result<Option<SampleBlock>> {
        step_until_stopped(self, |s| &mut s.done, Self::step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dtype::Dtype;
    use crate::recording::{collect, read_all};
    use crate::testutil::{assert_rel_close, fixtures_dir};
    use crate::{GroupSpec, McapWriter, WriterOptions, write_recording};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn opts() -> ReadOptions {
        ReadOptions::default()
    }

    /// Random signals: f64 group (2 ch), f32 group (1 ch), i32 group with scale (2 ch), i16
    /// group with scale (1 ch).
    fn groups(n: usize) -> Vec<(GroupSpec, Vec<Vec<f64>>)> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut uni =
            |lo: f64, hi: f64| -> Vec<f64> { (0..n).map(|_| rng.random_range(lo..hi)).collect() };
        let spec = |topic: &str, ch: &[&str], dtype, scale: Option<Vec<f64>>| GroupSpec {
            topic: topic.into(),
            channels: ch.iter().map(|s| s.to_string()).collect(),
            dtype,
            scale,
        };
        // Integer groups get values that are exact multiples of their scale.
        let counts =
            |v: Vec<f64>, s: f64| -> Vec<f64> { v.into_iter().map(|x| x.round() * s).collect() };
        vec![
            (
                spec("/f64", &["a", "b"], Dtype::F64, None),
                vec![uni(-1e3, 1e3), uni(-1e-9, 1e-9)],
            ),
            (
                spec("/f32", &["c"], Dtype::F32, None),
                vec![
                    uni(-5.0, 5.0)
                        .into_iter()
                        .map(|x| x as f32 as f64)
                        .collect(),
                ],
            ),
            (
                spec("/i32", &["d", "e"], Dtype::I32, Some(vec![0.5, -2.0])),
                vec![counts(uni(-2e9, 2e9), 0.5), counts(uni(-1e9, 1e9), -2.0)],
            ),
            (
                spec("/i16", &["f"], Dtype::I16, Some(vec![1.0 / 1024.0])),
                vec![counts(uni(-32768.0, 32767.0), 1.0 / 1024.0)],
            ),
        ]
    }

    #[test]
    fn round_trip_every_dtype_several_groups_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rt.mcap");
        let n = 5000;
        let g = groups(n);
        let wopts = WriterOptions {
            block_samples: 300,
            start_index: 1000,
            chunk_bytes: 8192,
            ..WriterOptions::default()
        };
        write_recording(&path, 2048.0, &g, &wopts).unwrap();
        let rec = read_all(&path, &opts()).unwrap();
        assert_eq!(rec.info.channels, ["a", "b", "c", "d", "e", "f"]);
        assert_eq!(
            rec.info.dtypes,
            [
                Dtype::F64,
                Dtype::F64,
                Dtype::F32,
                Dtype::I32,
                Dtype::I32,
                Dtype::I16
            ]
        );
        assert_eq!(rec.info.groups.len(), 4);
        assert_eq!(rec.info.groups[2].scale, vec![0.5, -2.0]);
        assert_eq!(rec.info.sample_rate_hz, 2048.0);
        assert_eq!(rec.first_index, 1000);
        assert_eq!(rec.info.n_samples, Some(n as u64));
        assert_eq!(rec.segments, vec![(1000, 0)]);
        let expected: Vec<&Vec<f64>> = g.iter().flat_map(|(_, d)| d.iter()).collect();
        for (k, (got, want)) in rec.channels.iter().zip(expected).enumerate() {
            assert_eq!(got.len(), n);
            for (i, (x, y)) in got.iter().zip(want).enumerate() {
                assert!(
                    x.to_bits() == y.to_bits(),
                    "channel {k} sample {i}: {x} != {y}"
                );
            }
        }
    }

    #[test]
    fn streaming_small_blocks_equals_read_all() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.mcap");
        write_recording(
            &path,
            100.0,
            &groups(3001),
            &WriterOptions {
                block_samples: 97,
                ..Default::default()
            },
        )
        .unwrap();
        let all = read_all(&path, &opts()).unwrap();
        let mut src = McapSource::open(
            &path,
            &ReadOptions {
                block_samples: 10,
                ..opts()
            },
        )
        .unwrap();
        let mut chans = vec![Vec::new(); 6];
        let mut next = 0;
        while let Some(b) = src.next_block().unwrap() {
            assert!(b.len() <= 10 && !b.is_empty());
            assert_eq!(b.first_index, next);
            next += b.len() as u64;
            for (c, v) in chans.iter_mut().zip(b.channels) {
                c.extend(v);
            }
        }
        assert_eq!(next, 3001);
        assert_eq!(chans, all.channels);
        assert!(src.next_block().unwrap().is_none());
    }

    #[test]
    fn sensitivity_and_scale_calibrate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cal.mcap");
        let spec = GroupSpec {
            topic: "/adc".into(),
            channels: vec!["acc".into()],
            dtype: Dtype::I16,
            scale: Some(vec![0.01]),
        };
        // 1.0 V recorded; 100 counts at 0.01 V/count.
        write_recording(
            &path,
            10.0,
            &[(spec, vec![vec![1.0; 20]])],
            &WriterOptions::default(),
        )
        .unwrap();
        let o = ReadOptions {
            sensitivities: [("acc".to_string(), 0.1)].into(),
            ..opts()
        };
        let rec = read_all(&path, &o).unwrap();
        // 1 V ÷ 0.1 V/(m/s²) = 10 m/s².
        for &x in &rec.channels[0] {
            assert_rel_close(x, 10.0, 1e-15, "calibrated sample");
        }
        let (lo, hi) = rec.info.full_scale[0].unwrap();
        assert_rel_close(lo, -3276.8, 1e-15, "calibrated full scale low");
        assert_rel_close(hi, 3276.7, 1e-15, "calibrated full scale high");
    }

    #[test]
    fn python_written_file_matches_its_formulas() {
        let path = fixtures_dir().join("python-mcap/two-groups.mcap");
        let rec = read_all(
            &path,
            &ReadOptions {
                channels: vec!["base".into(), "disk2".into()],
                ..opts()
            },
        )
        .unwrap();
        assert_eq!(rec.info.channels, ["base", "disk1", "disk2"]);
        assert_eq!(
            rec.info
                .groups
                .iter()
                .map(|g| g.topic.as_str())
                .collect::<Vec<_>>(),
            ["/daq/ab", "/daq/c"]
        );
        assert_eq!(rec.info.groups[1].dtype, Dtype::I16);
        assert_eq!(rec.info.sample_rate_hz, 1000.0);
        assert_eq!(rec.n_samples(), 3000);
        let mut max_err: f64 = 0.0;
        for i in 0..3000 {
            let t = i as f64 / 1000.0;
            let base = (2.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()) as f32 as f64;
            let disk1 =
                (0.5 * (2.0 * std::f64::consts::PI * 13.0 * t).cos() + 0.1 * t) as f32 as f64;
            let counts = ((i * 37) % 2001) as f64 - 1000.0;
            max_err = max_err
                .max((rec.channels[0][i] - base).abs())
                .max((rec.channels[1][i] - disk1).abs());
            assert_eq!(rec.channels[2][i], counts * 0.001, "disk2 sample {i}");
        }
        // numpy and Rust may round sin() differently in the last f64 ulp, which can move the
        // f32 value by one f32 ulp (2.4e-7 at 2.0).
        assert!(max_err <= 2.4e-7, "max error {max_err}");
        assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    }

    #[test]
    fn allow_gaps_yields_jumping_blocks() {
        let dir = tempfile::tempdir().unwrap();
        crate::testutil::generate_bad_corpus(dir.path());
        let path = dir.path().join("recordings/gap.mcap");
        let rec = read_all(
            &path,
            &ReadOptions {
                allow_gaps: true,
                ..opts()
            },
        )
        .unwrap();
        assert_eq!(rec.segments, vec![(0, 0), (250, 200)]);
        assert_eq!(rec.n_samples(), 300);
        assert_eq!(rec.channels[1][200], 1.0 + 250.0 / 8.0);
    }

    #[test]
    fn missing_required_channel_lists_present() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.mcap");
        write_recording(&path, 10.0, &groups(10)[..1], &WriterOptions::default()).unwrap();
        let e = read_all(
            &path,
            &ReadOptions {
                channels: vec!["z".into()],
                ..opts()
            },
        )
        .unwrap_err();
        let Error::MissingChannel {
            channel, present, ..
        } = &e
        else {
            panic!("{e}")
        };
        assert_eq!(channel, "z");
        assert_eq!(present, &["a", "b"]);
    }

    #[test]
    fn clipping_is_a_warning_not_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("clip.mcap");
        let mut x: Vec<f64> = (0..200).map(|i| 20000.0 * (i as f64 * 0.3).sin()).collect();
        for v in &mut x[50..60] {
            *v = 40000.0; // saturates at 32767
        }
        let spec = GroupSpec {
            topic: "/adc".into(),
            channels: vec!["a".into()],
            dtype: Dtype::I16,
            scale: None,
        };
        write_recording(&path, 10.0, &[(spec, vec![x])], &WriterOptions::default()).unwrap();
        let rec = read_all(&path, &opts()).unwrap();
        assert_eq!(rec.warnings.len(), 1);
        let crate::Warning::Clipping {
            channel,
            samples,
            first_index,
            ..
        } = &rec.warnings[0]
        else {
            panic!("a clipping warning: {:?}", rec.warnings[0]);
        };
        assert_eq!((channel.as_str(), *samples, *first_index), ("a", 10, 50));
        assert_eq!(rec.stats[0].max, 32767.0);
        let mut src = McapSource::open(&path, &opts()).unwrap();
        let (stats, warnings) = crate::scan_stats(&mut src).unwrap();
        assert_eq!(stats, rec.stats);
        assert_eq!(warnings, rec.warnings);
    }

    #[test]
    fn truncation_found_mid_stream_is_an_error_after_blocks() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.mcap");
        let wopts = WriterOptions {
            block_samples: 1000,
            chunk_bytes: 64 * 1024,
            ..Default::default()
        };
        write_recording(&path, 100.0, &groups(200_000)[..1], &wopts).unwrap();
        let len = std::fs::metadata(&path).unwrap().len();
        let mut src = McapSource::open(&path, &opts()).unwrap();
        let mut n = src.next_block().unwrap().unwrap().len();
        // The file is cut while it is being read (as if the copy had not finished).
        std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(len / 2)
            .unwrap();
        let err = loop {
            match src.next_block() {
                Ok(Some(b)) => n += b.len(),
                Ok(None) => panic!("truncated stream ended without error after {n} samples"),
                Err(e) => break e,
            }
        };
        assert!(n > 0 && n < 200_000, "{n}");
        assert!(matches!(err, Error::Truncated { .. }), "{err}");
        assert!(
            src.next_block().unwrap().is_none(),
            "no blocks after the error"
        );
        // Opened after the cut, the file is refused outright (no summary; the scan fails).
        let e = McapSource::open(&path, &opts()).err().unwrap();
        assert!(matches!(e, Error::Truncated { .. }), "{e}");
        let _ = collect;
    }

    /// Writes a 1.07 GB recording (4 f64 channels, 2^25 samples, uncompressed chunks) and
    /// streams it back: memory must stay flat and every sample must arrive.
    /// `cargo test -p ingest --lib streams_a_gigabyte -- --ignored`
    #[test]
    #[ignore = "writes 1 GB into a temporary directory"]
    fn streams_a_gigabyte_in_flat_memory() {
        const N: u64 = 1 << 25;
        const STEP: usize = 1 << 16;
        let value = |i: u64, c: u64| ((i * 7 + c * 13) % 1000) as f64 - 500.0;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.mcap");
        let wopts = WriterOptions {
            block_samples: 8192,
            compress: false,
            chunk_bytes: 4 << 20,
            ..Default::default()
        };
        let mut w = McapWriter::create(&path, 65536.0, &wopts).unwrap();
        let names = ["a", "b", "c", "d"];
        let g = w
            .add_group(&GroupSpec {
                topic: "/daq".into(),
                channels: names.iter().map(|s| s.to_string()).collect(),
                dtype: Dtype::F64,
                scale: None,
            })
            .unwrap();
        let mut want = 0.0;
        let mut buf = vec![vec![0.0; STEP]; 4];
        for start in (0..N).step_by(STEP) {
            for (c, ch) in buf.iter_mut().enumerate() {
                for (k, x) in ch.iter_mut().enumerate() {
                    *x = value(start + k as u64, c as u64);
                    want += *x * (c + 1) as f64;
                }
            }
            let slices: Vec<&[f64]> = buf.iter().map(Vec::as_slice).collect();
            w.write(g, &slices).unwrap();
        }
        w.finish().unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() >= 1 << 30);
        let mut src = McapSource::open(&path, &opts()).unwrap();
        let (mut n, mut got, mut next) = (0u64, 0.0, 0u64);
        while let Some(b) = src.next_block().unwrap() {
            assert_eq!(b.first_index, next);
            next += b.len() as u64;
            n += b.len() as u64;
            for (c, ch) in b.channels.iter().enumerate() {
                got += ch.iter().sum::<f64>() * (c + 1) as f64;
            }
        }
        assert_eq!(n, N);
        // All partial sums are integers below 2^53, so the checksum is exact.
        assert_eq!(got, want);
    }
}

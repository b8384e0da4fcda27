//! `ident run --rerun`: `recording.rrd`, the run's data for the Rerun viewer.
//!
//! The recording (application id `ident`, named after the experiment) holds:
//! - `runs/<run>/<channel>`: every channel of every run in calibrated units (the unit is in the
//!   series name), on the timeline `time`, seconds from the run's first sample, decimated for
//!   display as described below;
//! - `frf/<channel>/{measured,predicted,fitted}/{magnitude_db,phase_deg}` and
//!   `frf/<channel>/coherence`: the FRF of each output channel against the input channel,
//!   20·log₁₀|H| in dB and the phase of H in degrees, wrapped into (−180°, 180°], on the sequence
//!   timeline `frequency_mHz`. Rerun timelines hold integers or times, so the frequency axis is an
//!   integer number of millihertz (15.2 Hz is 15 200), finer than any measured line spacing;
//! - `decays/<run>/<channel>/{signal,envelope}`: each analysed free decay (band-passed) with its
//!   fitted envelope drawn as ±envelope, on `time`. When a channel of a run has several analysed
//!   modes they are `decays/<run>/<channel>/mode-<k>/…`, k from 1 in the order of the report;
//! - `description`: a static text document repeating these conventions.
//!
//! Non-finite values (the dB of an exact zero) are left out. The curves are taken from the
//! [`reports::ReportData`] as given; the only arithmetic is the plotting transform and the
//! decimation.
//!
//! # Decimation
//! A 10-minute run at 10 kHz is 6 M samples per channel, too many to draw. Each channel is cut
//! into consecutive buckets of B = 2^k samples, B the smallest power of two that gives at most
//! [`MAX_BUCKETS`] buckets; each bucket keeps its minimum and its maximum sample, at their own
//! times (one point when they are the same sample). A channel of up to 2·[`MAX_BUCKETS`] samples
//! is thus stored exactly, and no channel has more than 2·[`MAX_BUCKETS`] points. Unlike keeping
//! every n-th sample, min/max keeps every peak, so the drawn envelope of the signal is the true
//! one at any zoom out. The runs are read block by block: memory is bounded by the buckets, not
//! by the length of the recording.

use anyhow::Context;

use ingest::Experiment;
use rerun::datatypes::Rgba32;
use rerun::{Color, Scalars, SeriesLines, TextDocument, TimeColumn};

/// The most buckets per decimated channel; each holds at most two points.
pub const MAX_BUCKETS: usize = 50_000;

/// The file name inside the output directory.
pub const FILE_NAME: &str = "recording.rrd";

/// The timeline of the time series, seconds.
const TIME: &str = "time";
/// The timeline of the FRFs, integer millihertz.
const FREQUENCY: &str = "frequency_mHz";

/// Series colours, as in `report.html` (measured in the first band colour, predicted dark grey,
/// fitted vermilion; Okabe–Ito hues).
const MEASURED: Color = Color(Rgba32::from_rgb(0, 114, 178));
const PREDICTED: Color = Color(Rgba32::from_rgb(60, 60, 60));
const FITTED: Color = Color(Rgba32::from_rgb(213, 94, 0));
const SIGNAL: Color = MEASURED;

/// `recording.rrd`: an encoded Rerun recording, ready to be written by [`reports::OutputDir`].
pub struct Recording {
    bytes: Vec<u8>,
}

impl Recording {
    /// The encoded `.rrd` stream.
    #[cfg(test)]
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
}

impl reports::Exporter for Recording {
    fn file_name(&self) -> &str {
        FILE_NAME
    }

    fn serialize(&self) -> Result<Vec<u8>, reports::Error> {
        Ok(self.bytes.clone())
    }
}

/// Builds the recording of an experiment: its runs, re-read from disk, and the curves of `data`.
pub fn recording(exp: &Experiment, data: &reports::ReportData) -> anyhow::Result<Recording> {
    let (rec, storage) = rerun::RecordingStreamBuilder::new("ident")
        .recording_name(exp.name.clone())
        // Ignore a `RERUN=off` in the environment: the file was asked for with --rerun.
        .enabled(true)
        .memory()
        .context("cannot start the Rerun recording")?;
    rec.log_static(
        "description",
        &TextDocument::from_markdown(description(exp)),
    )?;
    for run in &exp.runs {
        log_run(&rec, exp, run).with_context(|| format!("recording run `{}`", run.name))?;
    }
    for ch in &data.channels {
        log_frf(&rec, ch).with_context(|| format!("recording the FRF of `{}`", ch.channel))?;
    }
    log_decays(&rec, exp, &data.decays)?;
    let bytes = storage
        .drain_as_bytes()
        .context("cannot encode the Rerun recording")?;
    Ok(Recording { bytes })
}

fn description(exp: &Experiment) -> String {
    format!(
        "# {name}\n\n\
         {desc}\n\n\
         - `runs/<run>/<channel>`: every channel of every run, calibrated, on the timeline `time` \
           (s from the first sample). Channels longer than {exact} samples are decimated to the \
           minimum and maximum of each bucket of 2^k samples (at most {buckets} buckets).\n\
         - `frf/<channel>/…`: measured, predicted and fitted FRFs (|H| in dB, phase in degrees, \
           wrapped) and the coherence, on the timeline `frequency_mHz` (millihertz).\n\
         - `decays/<run>/<channel>/…`: the band-passed free decays and ± their fitted envelope, on \
           `time`.\n",
        name = exp.name,
        desc = exp.description,
        exact = 2 * MAX_BUCKETS,
        buckets = MAX_BUCKETS,
    )
}

fn log_run(
    rec: &rerun::RecordingStream,
    exp: &Experiment,
    run: &ingest::RunSpec,
) -> anyhow::Result<()> {
    let mut source = exp.open_run(run)?;
    let info = source.info().clone();
    let fs = info.sample_rate_hz;
    let mut series: Vec<MinMax> = info.channels.iter().map(|_| MinMax::default()).collect();
    while let Some(block) = source.next_block()? {
        let first = block.first_index - info.start_index;
        for (s, x) in series.iter_mut().zip(&block.channels) {
            for (i, &v) in x.iter().enumerate() {
                s.push((first + i as u64) as f64 / fs, v);
            }
        }
    }
    for (name, s) in info.channels.iter().zip(series) {
        let unit = exp
            .channels
            .iter()
            .find(|c| &c.name == name)
            .map(|c| format!(" [{}]", c.unit))
            .unwrap_or_default();
        let path = rerun::EntityPath::from(vec![
            "runs".into(),
            run.name.as_str().into(),
            name.as_str().into(),
        ]);
        let (t, x) = s.finish();
        style(rec, &path, &[format!("{name}{unit}")], &[SIGNAL])?;
        send(rec, path, TimeColumn::new_duration_secs(TIME, t), &x)?;
    }
    Ok(())
}

fn log_frf(rec: &rerun::RecordingStream, ch: &reports::ChannelPlot) -> anyhow::Result<()> {
    let m = &ch.measured;
    let curves = [
        ("measured", Some((&m.f_hz, &m.re, &m.im)), MEASURED),
        (
            "predicted",
            ch.predicted.as_ref().map(|c| (&c.f_hz, &c.re, &c.im)),
            PREDICTED,
        ),
        (
            "fitted",
            ch.fitted.as_ref().map(|c| (&c.f_hz, &c.re, &c.im)),
            FITTED,
        ),
    ];
    for (kind, curve, colour) in curves {
        let Some((f, re, im)) = curve else { continue };
        let points = || f.iter().zip(re).zip(im).map(|((&f, &re), &im)| (f, re, im));
        let magnitude: Vec<(f64, f64)> = points()
            .map(|(f, re, im)| (f, 20.0 * re.hypot(im).log10()))
            .collect();
        let phase: Vec<(f64, f64)> = points()
            .map(|(f, re, im)| (f, im.atan2(re).to_degrees()))
            .collect();
        for (quantity, values, label) in [
            ("magnitude_db", magnitude, "|H| dB"),
            ("phase_deg", phase, "phase °"),
        ] {
            let path = frf_path(&ch.channel, &[kind, quantity]);
            style(rec, &path, &[format!("{kind} {label}")], &[colour])?;
            send_frequency_series(rec, path, &values)?;
        }
    }
    let coherence: Vec<(f64, f64)> = m.f_hz.iter().copied().zip(m.coherence.clone()).collect();
    let path = frf_path(&ch.channel, &["coherence"]);
    style(rec, &path, &["coherence γ²".to_string()], &[MEASURED])?;
    send_frequency_series(rec, path, &coherence)?;
    Ok(())
}

fn frf_path(channel: &str, rest: &[&str]) -> rerun::EntityPath {
    let mut parts: Vec<rerun::EntityPathPart> = vec!["frf".into(), channel.into()];
    parts.extend(rest.iter().map(|&p| p.into()));
    parts.into()
}

fn log_decays(
    rec: &rerun::RecordingStream,
    exp: &Experiment,
    decays: &[reports::DecayPlot],
) -> anyhow::Result<()> {
    let unit = |channel: &str| {
        exp.channels
            .iter()
            .find(|c| c.name == channel)
            .map(|c| format!(" [{}]", c.unit))
            .unwrap_or_default()
    };
    for (i, d) in decays.iter().enumerate() {
        let same = |e: &reports::DecayPlot| e.run == d.run && e.channel == d.channel;
        let mut base: Vec<rerun::EntityPathPart> = vec![
            "decays".into(),
            d.run.as_str().into(),
            d.channel.as_str().into(),
        ];
        if decays.iter().filter(|e| same(e)).count() > 1 {
            let k = decays[..i].iter().filter(|e| same(e)).count() + 1;
            base.push(format!("mode-{k}").into());
        }
        let at = |leaf: &str| -> rerun::EntityPath {
            let mut p = base.clone();
            p.push(leaf.into());
            p.into()
        };
        let unit = unit(&d.channel);

        let mut signal = MinMax::default();
        for (&t, &x) in d.t_s.iter().zip(&d.x) {
            signal.push(t, x);
        }
        let (t, x) = signal.finish();
        let path = at("signal");
        style(rec, &path, &[format!("{}{unit}", d.channel)], &[SIGNAL])?;
        send(rec, path, TimeColumn::new_duration_secs(TIME, t), &x)?;

        // Two series per row: +envelope and −envelope.
        let (t, e): (Vec<f64>, Vec<f64>) = d
            .envelope_t_s
            .iter()
            .zip(&d.envelope)
            .filter(|(t, e)| t.is_finite() && e.is_finite())
            .map(|(&t, &e)| (t, e))
            .unzip();
        let path = at("envelope");
        style(
            rec,
            &path,
            &[format!("+envelope{unit}"), format!("−envelope{unit}")],
            &[FITTED, FITTED],
        )?;
        let pairs = e.iter().flat_map(|&e| [e, -e]);
        rec.send_columns(
            path,
            [TimeColumn::new_duration_secs(TIME, t)],
            Scalars::new(pairs).columns(std::iter::repeat_n(2, e.len()))?,
        )?;
    }
    Ok(())
}

/// Static styling of a series entity: legend names and colours, one per series.
fn style(
    rec: &rerun::RecordingStream,
    path: &rerun::EntityPath,
    names: &[String],
    colours: &[Color],
) -> anyhow::Result<()> {
    rec.log_static(
        path.clone(),
        &SeriesLines::new()
            .with_names(names.iter().map(String::as_str))
            .with_colors(colours.iter().copied()),
    )?;
    Ok(())
}

/// One scalar per row on `index`.
fn send(
    rec: &rerun::RecordingStream,
    path: rerun::EntityPath,
    index: TimeColumn,
    values: &[f64],
) -> anyhow::Result<()> {
    rec.send_columns(
        path,
        [index],
        Scalars::new(values.iter().copied()).columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// `(f_hz, value)` points on the `frequency_mHz` timeline; non-finite points are left out.
fn send_frequency_series(
    rec: &rerun::RecordingStream,
    path: rerun::EntityPath,
    points: &[(f64, f64)],
) -> anyhow::Result<()> {
    let (mhz, values): (Vec<i64>, Vec<f64>) = points
        .iter()
        .filter(|(f, v)| f.is_finite() && v.is_finite())
        .map(|&(f, v)| ((f * 1e3).round() as i64, v))
        .unzip();
    send(rec, path, TimeColumn::new_sequence(FREQUENCY, mhz), &values)
}

/// The minimum and maximum of one bucket, as `(t, x)` points.
#[derive(Debug, Clone, Copy)]
struct Bucket {
    lo: (f64, f64),
    hi: (f64, f64),
}

impl Bucket {
    fn new(p: (f64, f64)) -> Self {
        Bucket { lo: p, hi: p }
    }

    /// Extends the bucket by a later point (ties keep the earlier point).
    fn add(&mut self, p: (f64, f64)) {
        if p.1 < self.lo.1 {
            self.lo = p;
        }
        if p.1 > self.hi.1 {
            self.hi = p;
        }
    }

    /// Merges a bucket that follows this one.
    fn merge(mut self, next: Bucket) -> Bucket {
        self.add(next.lo);
        self.add(next.hi);
        self
    }
}

/// Streaming min/max decimation (module docs): buckets of `len` points, `len` doubling (and
/// neighbouring buckets merging pairwise) whenever more than [`MAX_BUCKETS`] would be needed.
#[derive(Debug)]
struct MinMax {
    len: usize,
    done: Vec<Bucket>,
    current: Option<Bucket>,
    filled: usize,
    max_buckets: usize,
}

impl Default for MinMax {
    fn default() -> Self {
        MinMax::with_max_buckets(MAX_BUCKETS)
    }
}

impl MinMax {
    /// `max_buckets` must be even, so that pairwise merging keeps the bucket boundaries at
    /// multiples of the bucket length.
    fn with_max_buckets(max_buckets: usize) -> Self {
        debug_assert!(max_buckets >= 2 && max_buckets.is_multiple_of(2));
        MinMax {
            len: 1,
            done: Vec::new(),
            current: None,
            filled: 0,
            max_buckets,
        }
    }

    fn push(&mut self, t: f64, x: f64) {
        if self.current.is_none() && self.done.len() == self.max_buckets {
            // A bucket more than allowed would start: double the length. The finished buckets
            // merge pairwise and still end at a multiple of the new length.
            self.done = self
                .done
                .chunks_exact(2)
                .map(|pair| pair[0].merge(pair[1]))
                .collect();
            self.len *= 2;
        }
        match &mut self.current {
            Some(b) => b.add((t, x)),
            None => self.current = Some(Bucket::new((t, x))),
        }
        self.filled += 1;
        if self.filled == self.len {
            self.done
                .push(self.current.take().expect("a bucket is being filled"));
            self.filled = 0;
        }
    }

    /// The kept points in time order.
    fn finish(self) -> (Vec<f64>, Vec<f64>) {
        let mut t = Vec::with_capacity(2 * (self.done.len() + 1));
        let mut x = Vec::with_capacity(t.capacity());
        for b in self.done.iter().chain(self.current.iter()) {
            let (first, second) = if b.lo.0 <= b.hi.0 {
                (b.lo, b.hi)
            } else {
                (b.hi, b.lo)
            };
            t.push(first.0);
            x.push(first.1);
            if second.0 != first.0 {
                t.push(second.0);
                x.push(second.1);
            }
        }
        (t, x)
    }
}

/// The chunks of an encoded recording.
#[cfg(test)]
fn decode(bytes: &[u8]) -> anyhow::Result<Vec<rerun::log::Chunk>> {
    let mut chunks = Vec::new();
    for msg in rerun::external::re_log_encoding::DecoderApp::decode_lazy(bytes) {
        if let rerun::log::LogMsg::ArrowMsg(_, arrow) = msg? {
            chunks.push(rerun::log::Chunk::from_arrow_msg(&arrow)?);
        }
    }
    Ok(chunks)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::path::Path;

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn decimate(x: &[f64], max_buckets: usize) -> (Vec<f64>, Vec<f64>) {
        let mut m = MinMax::with_max_buckets(max_buckets);
        for (i, &v) in x.iter().enumerate() {
            m.push(i as f64, v);
        }
        m.finish()
    }

    /// The naive reference: buckets of `len` consecutive samples, min and max of each.
    fn naive(x: &[f64], len: usize) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for (k, chunk) in x.chunks(len).enumerate() {
            let at = |j: usize| ((k * len + j) as f64, chunk[j]);
            let lo = (0..chunk.len())
                .min_by(|&a, &b| chunk[a].total_cmp(&chunk[b]))
                .unwrap();
            let hi = (0..chunk.len())
                .max_by(|&a, &b| chunk[a].total_cmp(&chunk[b]).then(b.cmp(&a)))
                .unwrap();
            let (a, b) = (lo.min(hi), lo.max(hi));
            out.push(at(a));
            if b != a {
                out.push(at(b));
            }
        }
        out
    }

    #[test]
    fn short_channels_are_kept_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let x: Vec<f64> = (0..40).map(|_| rng.random_range(-1.0..1.0)).collect();
        // 2·max_buckets samples fit in buckets of two, which keep both samples.
        let (t, v) = decimate(&x, 20);
        assert_eq!(v, x);
        assert_eq!(t, (0..40).map(f64::from).collect::<Vec<_>>());
    }

    #[test]
    fn long_channels_keep_min_and_max_of_power_of_two_buckets() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for n in [41usize, 64, 81, 1000, 1023, 4097] {
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let max_buckets = 20;
            // The smallest power of two giving at most max_buckets buckets.
            let len = (1..)
                .map(|k| 1usize << k)
                .find(|len| n.div_ceil(*len) <= max_buckets)
                .unwrap();
            let (t, v) = decimate(&x, max_buckets);
            let got: Vec<(f64, f64)> = t.into_iter().zip(v).collect();
            assert_eq!(got, naive(&x, len), "n = {n}");
            assert!(got.len() <= 2 * max_buckets);
            let max = x.iter().copied().fold(f64::MIN, f64::max);
            let min = x.iter().copied().fold(f64::MAX, f64::min);
            assert!(got.iter().any(|p| p.1 == max) && got.iter().any(|p| p.1 == min));
        }
    }

    fn fixture() -> Experiment {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/one-mass");
        Experiment::load(&dir).unwrap()
    }

    fn curve(f: &[f64], h: impl Fn(f64) -> (f64, f64)) -> reports::ModelCurve {
        let (re, im) = f.iter().map(|&f| h(f)).unzip();
        reports::ModelCurve {
            f_hz: f.to_vec(),
            re,
            im,
        }
    }

    /// A hand-built report of one output channel and one decay with two analysed modes.
    fn report_data(exp: &Experiment) -> reports::ReportData {
        let f: Vec<f64> = (1..=400).map(|i| i as f64 * 0.5).collect();
        // |H| = 1 at every line, phase −90°: 0 dB and −90° exactly.
        let pred = curve(&f, |_| (0.0, -1.0));
        let mut measured_re = pred.re.clone();
        measured_re[0] = 0.0; // |H| = 0 at the first line: −∞ dB, left out.
        let measured_im = {
            let mut im = pred.im.clone();
            im[0] = 0.0;
            im
        };
        let channel = reports::ChannelPlot {
            channel: "disk1".into(),
            measured: reports::MeasuredCurve {
                f_hz: f.clone(),
                re: measured_re,
                im: measured_im,
                rel_err: vec![0.01; f.len()],
                coherence: vec![0.99; f.len()],
                bands: vec!["chirp-low".into()],
                band_of_line: vec![0; f.len()],
            },
            predicted: Some(pred.clone()),
            fitted: None,
            ..Default::default()
        };
        let decay = |n: usize| reports::DecayPlot {
            run: "decay-disk1".into(),
            channel: "disk1".into(),
            t_s: (0..n).map(|i| i as f64 * 1e-3).collect(),
            x: (0..n).map(|i| (i as f64 * 0.1).sin()).collect(),
            envelope_t_s: vec![0.0, 0.5, 1.0],
            envelope: vec![1.0, 0.5, 0.25],
            ..Default::default()
        };
        reports::ReportData {
            summary: reports::Summary::new(exp.name.clone()),
            version: "ident test".into(),
            header: Default::default(),
            channels: vec![channel],
            decays: vec![decay(1000), decay(300_000)],
        }
    }

    /// Rows per entity path (static chunks left out) and the paths of the static chunks.
    fn rows(chunks: &[rerun::log::Chunk]) -> (BTreeMap<String, usize>, Vec<String>) {
        let mut rows = BTreeMap::new();
        let mut statics = Vec::new();
        for c in chunks {
            let path = c.entity_path().to_string();
            if c.is_static() {
                statics.push(path);
            } else {
                *rows.entry(path).or_default() += c.num_rows();
            }
        }
        (rows, statics)
    }

    #[test]
    fn the_one_mass_recording_holds_every_run_frf_and_decay() {
        let exp = fixture();
        let data = report_data(&exp);
        let rec = recording(&exp, &data).unwrap();
        let bytes = rec.bytes();
        assert!(bytes.starts_with(b"RRF2"), "not an RRD stream");
        let (rows, statics) = rows(&decode(bytes).unwrap());

        // Every channel of every run. The fixture's runs are shorter than 2·MAX_BUCKETS
        // samples, so every sample is kept.
        for run in &exp.runs {
            let mut source = exp.open_run(run).unwrap();
            let n = ingest::collect(source.as_mut()).unwrap().channels[0].len();
            assert!(
                n > 1000 && n <= 2 * MAX_BUCKETS,
                "{}: {n} samples",
                run.name
            );
            for ch in &exp.channels {
                let path = format!("/runs/{}/{}", run.name, ch.name);
                assert_eq!(rows.get(&path).copied(), Some(n), "{path}");
                assert!(statics.contains(&path), "{path} has no series style");
            }
        }
        // The FRF: 400 lines, the measured −∞ dB line left out of the magnitude only.
        assert_eq!(rows["/frf/disk1/measured/magnitude_db"], 399);
        assert_eq!(rows["/frf/disk1/measured/phase_deg"], 400);
        assert_eq!(rows["/frf/disk1/predicted/magnitude_db"], 400);
        assert_eq!(rows["/frf/disk1/coherence"], 400);
        assert!(!rows.keys().any(|k| k.starts_with("/frf/disk1/fitted")));
        // Two modes of one channel: distinct paths; the long one decimated.
        assert_eq!(rows["/decays/decay-disk1/disk1/mode-1/signal"], 1000);
        assert!(rows["/decays/decay-disk1/disk1/mode-2/signal"] <= 2 * MAX_BUCKETS);
        assert_eq!(rows["/decays/decay-disk1/disk1/mode-2/envelope"], 3);
        assert!(statics.iter().any(|p| p == "/description"));
    }

    #[test]
    fn frf_values_are_db_and_degrees_on_the_millihertz_timeline() {
        let exp = fixture();
        let mut data = report_data(&exp);
        data.decays.clear();
        let rec = recording(&exp, &data).unwrap();
        let chunks = decode(rec.bytes()).unwrap();
        let scalars = |path: &str| -> (Vec<i64>, Vec<f64>) {
            let mut times = Vec::new();
            let mut values = Vec::new();
            for c in chunks
                .iter()
                .filter(|c| !c.is_static() && c.entity_path().to_string() == path)
            {
                let timeline = c
                    .timelines()
                    .get(&rerun::TimelineName::from_static_str(FREQUENCY))
                    .expect("on the frequency timeline");
                times.extend(timeline.times_raw().iter().copied());
                for v in c.iter_slices::<f64>(Scalars::descriptor_scalars().component) {
                    values.extend(v.iter().copied());
                }
            }
            (times, values)
        };
        let (f, phase) = scalars("/frf/disk1/predicted/phase_deg");
        assert_eq!(f.first(), Some(&500));
        assert_eq!(f.last(), Some(&200_000));
        assert!(phase.iter().all(|p| (p + 90.0).abs() < 1e-12), "{phase:?}");
        let (_, db) = scalars("/frf/disk1/predicted/magnitude_db");
        assert!(db.iter().all(|d| d.abs() < 1e-12));
    }
}

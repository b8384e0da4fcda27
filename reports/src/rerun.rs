//! `recording.rrd` (`ident run --rerun`, cargo feature `rerun`): the run's data for the Rerun
//! viewer.
//!
//! The recording (application id `ident`, named after the experiment) holds:
//! - `runs/<run>/<channel>`: every channel of every run in calibrated units (the unit is in the
//!   series name), on the timeline `time`, seconds from the run's first sample, decimated for
//!   display by [`dsp::MinMaxDecimator`] (taken from the spectral and decay passes: the runs
//!   are not read again);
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
//! [`crate::ReportData`] as given; the only arithmetic is the plotting transform and the
//! decimation of the decay signals.

use std::collections::BTreeMap;

use dsp::{MAX_BUCKETS, MinMaxDecimator};
use rerun::datatypes::Rgba32;
use rerun::{Color, Scalars, SeriesLines, TextDocument, TimeColumn};

use crate::{ChannelPlot, DecayPlot, Error, Exporter, ReportData, TimeSeries};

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

/// `recording.rrd`: an encoded Rerun recording, an [`Exporter`].
pub struct RerunRecording {
    bytes: Vec<u8>,
}

impl RerunRecording {
    /// The recording of the experiment `name` (described by `description`): its runs' `series`
    /// (decimated), and the curves of `data`; `units` gives each channel's unit.
    pub fn new(
        name: &str,
        description: &str,
        series: &[TimeSeries],
        units: &BTreeMap<String, String>,
        data: &ReportData,
    ) -> Result<RerunRecording, Error> {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("ident")
            .recording_name(name.to_string())
            // Ignore a `RERUN=off` in the environment: the file was asked for with --rerun.
            .enabled(true)
            .memory()
            .map_err(|e| rerun_error("starting the recording", e))?;
        rec.log_static(
            "description",
            &TextDocument::from_markdown(conventions(name, description)),
        )
        .map_err(|e| rerun_error("the description", e))?;
        for s in series {
            log_series(&rec, s, units).map_err(|e| {
                rerun_error(&format!("run `{}`, channel `{}`", s.run, s.channel), e)
            })?;
        }
        for ch in &data.channels {
            log_frf(&rec, ch)
                .map_err(|e| rerun_error(&format!("the FRF of `{}`", ch.channel), e))?;
        }
        log_decays(&rec, units, &data.decays).map_err(|e| rerun_error("the decays", e))?;
        let bytes = storage
            .drain_as_bytes()
            .map_err(|e| rerun_error("encoding the recording", e))?;
        Ok(RerunRecording { bytes })
    }

    /// The encoded `.rrd` stream.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
}

impl Exporter for RerunRecording {
    fn file_name(&self) -> &str {
        FILE_NAME
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        Ok(self.bytes.clone())
    }
}

/// A failure of the Rerun SDK, as this crate's error.
fn rerun_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Render {
        file: FILE_NAME.into(),
        message: format!("{what}: {e}"),
    }
}

type Sent = Result<(), Box<dyn std::error::Error + Send + Sync>>;

fn conventions(name: &str, description: &str) -> String {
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
        desc = description,
        exact = 2 * MAX_BUCKETS,
        buckets = MAX_BUCKETS,
    )
}

fn log_series(
    rec: &rerun::RecordingStream,
    s: &TimeSeries,
    units: &BTreeMap<String, String>,
) -> Sent {
    let unit = units
        .get(&s.channel)
        .map(|u| format!(" [{u}]"))
        .unwrap_or_default();
    let path = rerun::EntityPath::from(vec![
        "runs".into(),
        s.run.as_str().into(),
        s.channel.as_str().into(),
    ]);
    style(rec, &path, &[format!("{}{unit}", s.channel)], &[SIGNAL])?;
    send(
        rec,
        path,
        TimeColumn::new_duration_secs(TIME, s.t_s.iter().copied()),
        &s.x,
    )
}

fn log_frf(rec: &rerun::RecordingStream, ch: &ChannelPlot) -> Sent {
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
    units: &BTreeMap<String, String>,
    decays: &[DecayPlot],
) -> Sent {
    let unit = |channel: &str| {
        units
            .get(channel)
            .map(|u| format!(" [{u}]"))
            .unwrap_or_default()
    };
    for (i, d) in decays.iter().enumerate() {
        let same = |e: &DecayPlot| e.run == d.run && e.channel == d.channel;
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

        let mut signal = MinMaxDecimator::default();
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
) -> Sent {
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
) -> Sent {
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
) -> Sent {
    let (mhz, values): (Vec<i64>, Vec<f64>) = points
        .iter()
        .filter(|(f, v)| f.is_finite() && v.is_finite())
        .map(|&(f, v)| ((f * 1e3).round() as i64, v))
        .unzip();
    send(rec, path, TimeColumn::new_sequence(FREQUENCY, mhz), &values)
}

/// The chunks of an encoded recording.
#[cfg(test)]
fn decode(bytes: &[u8]) -> Result<Vec<rerun::log::Chunk>, Box<dyn std::error::Error>> {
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
    use super::*;
    use crate::{MeasuredCurve, ModelCurve, Summary};

    fn curve(f: &[f64], h: impl Fn(f64) -> (f64, f64)) -> ModelCurve {
        let (re, im) = f.iter().map(|&f| h(f)).unzip();
        ModelCurve {
            f_hz: f.to_vec(),
            re,
            im,
        }
    }

    /// A hand-built report of one output channel and one decay with two analysed modes.
    fn report_data() -> ReportData {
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
        let channel = ChannelPlot {
            channel: "disk1".into(),
            measured: MeasuredCurve {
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
            synthesized: None,
            ..Default::default()
        };
        let decay = |n: usize| DecayPlot {
            run: "decay-disk1".into(),
            channel: "disk1".into(),
            t_s: (0..n).map(|i| i as f64 * 1e-3).collect(),
            x: (0..n).map(|i| (i as f64 * 0.1).sin()).collect(),
            envelope_t_s: vec![0.0, 0.5, 1.0],
            envelope: vec![1.0, 0.5, 0.25],
            ..Default::default()
        };
        ReportData {
            summary: Summary::new("one-mass"),
            version: "ident test".into(),
            header: Default::default(),
            channels: vec![channel],
            decays: vec![decay(1000), decay(300_000)],
            stabilisation: Vec::new(),
            distortion: Vec::new(),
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

    /// Two runs of two channels, as the passes decimate them.
    fn series() -> Vec<TimeSeries> {
        let mut out = Vec::new();
        for (run, n) in [("chirp-low", 5000), ("decay-disk1", 300_000)] {
            for channel in ["base", "disk1"] {
                let mut d = MinMaxDecimator::default();
                for i in 0..n {
                    d.push(i as f64 * 1e-3, (i as f64 * 0.01).sin());
                }
                let (t_s, x) = d.finish();
                out.push(TimeSeries {
                    run: run.into(),
                    channel: channel.into(),
                    t_s,
                    x,
                });
            }
        }
        out
    }

    fn units() -> BTreeMap<String, String> {
        [("base", "m/s^2"), ("disk1", "m/s^2")]
            .into_iter()
            .map(|(c, u)| (c.to_string(), u.to_string()))
            .collect()
    }

    #[test]
    fn the_recording_holds_every_series_frf_and_decay() {
        let data = report_data();
        let rec = RerunRecording::new("one-mass", "d", &series(), &units(), &data).unwrap();
        let bytes = rec.bytes();
        assert!(bytes.starts_with(b"RRF2"), "not an RRD stream");
        let (rows, statics) = rows(&decode(bytes).unwrap());

        // Every channel of every run: the short one whole, the long one decimated.
        for channel in ["base", "disk1"] {
            let path = format!("/runs/chirp-low/{channel}");
            assert_eq!(rows.get(&path).copied(), Some(5000), "{path}");
            assert!(statics.contains(&path), "{path} has no series style");
            let long = rows[&format!("/runs/decay-disk1/{channel}")];
            assert!(long <= 2 * MAX_BUCKETS && long > MAX_BUCKETS, "{long}");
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
        let mut data = report_data();
        data.decays.clear();
        let rec = RerunRecording::new("one-mass", "d", &[], &units(), &data).unwrap();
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

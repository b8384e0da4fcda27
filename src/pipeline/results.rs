//! Conversions from the library results to the plain structs that `reports` renders.

use crate::pipeline::spectra::Spectra;

/// Coherence below which a channel's FRF is flagged.
pub const LOW_COHERENCE: f64 = 0.5;

fn in_range(f: f64, range: (f64, f64)) -> bool {
    f >= range.0 && f <= range.1
}

/// Every per-run FRF (inside its band) and every stitched FRF, as `frf.parquet` rows.
pub fn frf_table(s: &Spectra) -> reports::FrfTable {
    let mut curves = Vec::new();
    for (i, channel) in s.outputs.iter().enumerate() {
        for run in &s.runs {
            let frf = &run.frfs[i];
            let (h, rel_err) = frf.best();
            let keep: Vec<usize> = (0..frf.f_hz.len())
                .filter(|&k| in_range(frf.f_hz[k], run.band_hz))
                .collect();
            curves.push(reports::FrfCurve {
                channel: channel.clone(),
                band: run.run.name.clone(),
                f_hz: keep.iter().map(|&k| frf.f_hz[k]).collect(),
                re: keep.iter().map(|&k| h[k].re).collect(),
                im: keep.iter().map(|&k| h[k].im).collect(),
                coherence: keep.iter().map(|&k| frf.coherence[k]).collect(),
                rel_err: keep.iter().map(|&k| rel_err[k]).collect(),
            });
        }
        let st = &s.stitched[i];
        let keep: Vec<usize> = (0..st.f_hz.len())
            .filter(|&k| in_range(st.f_hz[k], s.range_hz))
            .collect();
        curves.push(reports::FrfCurve {
            channel: channel.clone(),
            band: "stitched".into(),
            f_hz: keep.iter().map(|&k| st.f_hz[k]).collect(),
            re: keep.iter().map(|&k| st.h[k].re).collect(),
            im: keep.iter().map(|&k| st.h[k].im).collect(),
            coherence: keep.iter().map(|&k| st.coherence[k]).collect(),
            rel_err: keep.iter().map(|&k| st.rel_err[k]).collect(),
        });
    }
    reports::FrfTable { curves }
}

/// The analysed runs.
pub fn run_summaries(s: &Spectra) -> Vec<reports::RunSummary> {
    s.runs
        .iter()
        .map(|r| reports::RunSummary {
            name: r.run.name.clone(),
            kind: r.run.kind.to_string(),
            sample_rate_hz: r.info.sample_rate_hz,
            n_samples: r.n_samples,
            channels: r.info.channels.clone(),
        })
        .collect()
}

/// The median of the finite values of `v`.
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Per output channel: bands, range, lines and median coherence of the stitched FRF.
pub fn channel_summaries(s: &Spectra) -> Vec<reports::ChannelFrfSummary> {
    s.outputs
        .iter()
        .zip(&s.stitched)
        .map(|(channel, st)| {
            let lines: Vec<usize> = (0..st.f_hz.len())
                .filter(|&k| in_range(st.f_hz[k], s.range_hz))
                .collect();
            reports::ChannelFrfSummary {
                channel: channel.clone(),
                bands: s.stitched_runs.clone(),
                f_min_hz: lines.first().map_or(f64::NAN, |&k| st.f_hz[k]),
                f_max_hz: lines.last().map_or(f64::NAN, |&k| st.f_hz[k]),
                n_lines: lines.len(),
                median_coherence: median(lines.iter().map(|&k| st.coherence[k]).collect()),
            }
        })
        .collect()
}

/// Estimator and stitching warnings, and low coherence.
pub fn spectral_warnings(s: &Spectra) -> Vec<reports::WarningEntry> {
    let mut out = Vec::new();
    for r in &s.runs {
        for w in &r.warnings {
            out.push(reports::WarningEntry {
                code: w.code().into(),
                message: format!("run `{}`: {w}", r.run.name),
            });
        }
    }
    for ((channel, st), summary) in s.outputs.iter().zip(&s.stitched).zip(channel_summaries(s)) {
        for w in &st.warnings {
            out.push(reports::WarningEntry {
                code: w.code().into(),
                message: format!("channel `{channel}`: {w}"),
            });
        }
        if let Some(g) = summary.median_coherence
            && g < LOW_COHERENCE
        {
            out.push(reports::WarningEntry {
                code: "low-coherence".into(),
                message: format!(
                    "channel `{channel}`: median coherence {g:.3} is below {LOW_COHERENCE}: the FRF is \
                     dominated by noise; raise the excitation level or average longer"
                ),
            });
        }
    }
    out
}

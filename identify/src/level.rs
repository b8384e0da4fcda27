//! Level dependence: how each measured mode moves between tests of one structure at several
//! excitation levels.
//!
//! A linear structure has the same modes at every level; a structure with a nonlinear joint
//! does not: a clearance or a friction interface softens (the frequency falls) and dissipates
//! more (the damping rises) as the amplitude grows, a stiffening spring hardens. The tests are
//! taken in order of their level (the input's RMS). Each mode of the lowest level is followed
//! into every other level by the mode of that level that is nearest in frequency among those
//! within [`LEVEL_MATCH_F_REL`] and whose shape agrees (MAC at least [`LEVEL_MATCH_MAC`] over
//! the channels both shapes name); each mode of a level is used once. Between the lowest and
//! the highest level at which a mode is found, a change of its frequency or damping ratio by
//! more than [`LEVEL_SIGMA`] combined standard deviations gives a `level-dependent` warning
//! that says which way it moved.
//!
//! **Levels within one experiment.** FRF runs of one band (bands that overlap over at least
//! [`SAME_BAND_OVERLAP`] of their union, taken transitively) and of one estimator whose inputs'
//! RMS differ by a factor of [`LEVEL_STEP`] or more are at different levels ([`level_series`]):
//! sorted by RMS, a new level starts wherever the RMS rises by that factor from the previous
//! run. Each band with
//! runs at two levels or more is a [`LevelSeries`]; [`level_study`] stitches each level's runs
//! alone, finds their measured modes without a model and follows them across the levels of
//! the band as above. The experiment's own FRFs are made of the highest level of each such band
//! (the best signal-to-noise ratio, and one level, not a mix of lines from several).

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

use crate::identification::{MeasuredModeResult, ShapeEntry, identify_model_free};
use crate::poles::mac;

/// A mode is followed to a mode of another level within this relative frequency difference.
pub const LEVEL_MATCH_F_REL: f64 = 0.05;

/// ... and with at least this MAC between their shapes.
pub const LEVEL_MATCH_MAC: f64 = 0.8;

/// A change larger than this many combined standard deviations is level dependence.
pub const LEVEL_SIGMA: f64 = 3.0;

/// Two runs are of one band when their bands overlap over at least this share of their union.
pub const SAME_BAND_OVERLAP: f64 = 0.8;

/// Runs of one band are at different levels when their inputs' RMS differ by this factor or
/// more (1.9 dB): repeated runs at one setting of the generator differ by a few percent, the
/// level steps of a linearity check by 3 dB or more.
pub const LEVEL_STEP: f64 = 1.25;

/// What [`level_series`] needs of an FRF run: its band, how it was estimated and its input's
/// RMS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunExcitation {
    /// The band the run is stitched in, Hz.
    pub band_hz: (f64, f64),
    /// How its FRFs were estimated: only runs estimated alike (period-locked, Welch, sweep,
    /// impact) are levels of one test; a noise run beside a sweep over the same band is a
    /// second way of measuring, not a second level.
    pub method: dsp::Method,
    /// The RMS of its input over the run (`None`, zero or not finite: the run has no level
    /// and takes part in no series).
    pub input_rms: Option<f64>,
}

/// The FRF runs of one band at several excitation levels.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelSeries {
    /// Each level's runs (indices into the runs given to [`level_series`], in the order
    /// given), by increasing level; at least two levels.
    pub levels: Vec<Vec<usize>>,
    /// Each level's excitation: the mean of its runs' input RMS.
    pub rms: Vec<f64>,
}

impl RunExcitation {
    /// The run's band and estimator, with its input's RMS.
    pub fn of(run: &dsp::RunFrfs, input_rms: Option<f64>) -> Option<RunExcitation> {
        Some(RunExcitation {
            band_hz: run.band_hz,
            method: run.frfs.first()?.method,
            input_rms,
        })
    }
}

impl LevelSeries {
    /// The runs below the highest level: they are not part of the experiment's FRFs.
    pub fn lower_runs(&self) -> impl Iterator<Item = usize> + '_ {
        self.levels[..self.levels.len() - 1]
            .iter()
            .flatten()
            .copied()
    }
}

/// Every band whose runs are at two levels or more (see the module docs), in the order of each
/// band's first run.
pub fn level_series(runs: &[RunExcitation]) -> Vec<LevelSeries> {
    let level = |r: &RunExcitation| r.input_rms.filter(|v| v.is_finite() && *v > 0.0);
    let same_band = |a: &RunExcitation, b: &RunExcitation| {
        let (a_hz, b_hz) = (a.band_hz, b.band_hz);
        let overlap = a_hz.1.min(b_hz.1) - a_hz.0.max(b_hz.0);
        let union = a_hz.1.max(b_hz.1) - a_hz.0.min(b_hz.0);
        std::mem::discriminant(&a.method) == std::mem::discriminant(&b.method)
            && union > 0.0
            && overlap >= SAME_BAND_OVERLAP * union
    };
    // The bands: connected groups of the runs that have a level.
    let mut band_of: Vec<Option<usize>> = vec![None; runs.len()];
    let mut n_bands = 0;
    for i in 0..runs.len() {
        if band_of[i].is_some() || level(&runs[i]).is_none() {
            continue;
        }
        band_of[i] = Some(n_bands);
        let mut stack = vec![i];
        while let Some(j) = stack.pop() {
            for k in 0..runs.len() {
                if band_of[k].is_none()
                    && level(&runs[k]).is_some()
                    && same_band(&runs[j], &runs[k])
                {
                    band_of[k] = Some(n_bands);
                    stack.push(k);
                }
            }
        }
        n_bands += 1;
    }
    (0..n_bands)
        .filter_map(|b| {
            let mut members: Vec<(usize, f64)> = (0..runs.len())
                .filter(|&i| band_of[i] == Some(b))
                .filter_map(|i| Some((i, level(&runs[i])?)))
                .collect();
            members.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
            let mut levels: Vec<Vec<(usize, f64)>> = Vec::new();
            for (i, rms) in members {
                match levels.last_mut() {
                    Some(l) if l.last().is_some_and(|prev| rms < LEVEL_STEP * prev.1) => {
                        l.push((i, rms));
                    }
                    _ => levels.push(vec![(i, rms)]),
                }
            }
            (levels.len() >= 2).then(|| LevelSeries {
                rms: levels
                    .iter()
                    .map(|l| l.iter().map(|m| m.1).sum::<f64>() / l.len() as f64)
                    .collect(),
                levels: levels
                    .into_iter()
                    .map(|l| {
                        let mut runs: Vec<usize> = l.into_iter().map(|m| m.0).collect();
                        runs.sort_unstable();
                        runs
                    })
                    .collect(),
            })
        })
        .collect()
}

/// Follows the measured modes of every series across its levels: each level's runs of
/// `runs` (the experiment's FRF runs, indexed as the series index them) stitched alone over
/// `range_hz`, their modes found without a model, then [`level_dependence`]. The tracks of all
/// series, series by series; each level is named by its runs' names.
pub fn level_study(
    outputs: &[String],
    runs: &[dsp::RunFrfs],
    range_hz: (f64, f64),
    series: &[LevelSeries],
) -> Result<Vec<ModeTrack>, dsp::StitchError> {
    let mut tracks = Vec::new();
    for s in series {
        let mut names = Vec::with_capacity(s.levels.len());
        let mut modes = Vec::with_capacity(s.levels.len());
        for level in &s.levels {
            let level_runs: Vec<dsp::RunFrfs> = level.iter().map(|&i| runs[i].clone()).collect();
            names.push(
                level_runs
                    .iter()
                    .map(|r| r.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            );
            let measured = dsp::Measurement::stitch(outputs.to_vec(), level_runs, range_hz)?;
            modes.push(identify_model_free(Some(&measured)).measured_modes);
        }
        let levels: Vec<LevelModes> = names
            .iter()
            .zip(&modes)
            .zip(&s.rms)
            .map(|((name, modes), &level)| LevelModes { name, level, modes })
            .collect();
        tracks.extend(level_dependence(&levels));
    }
    Ok(tracks)
}

/// The measured modes of one test at one level.
#[derive(Debug, Clone, Copy)]
pub struct LevelModes<'a> {
    /// The test's display name.
    pub name: &'a str,
    /// Its excitation level (the input's RMS, in its unit).
    pub level: f64,
    /// Its measured modes.
    pub modes: &'a [MeasuredModeResult],
}

/// One mode at one level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LevelPoint {
    /// The test's display name: the experiment's (`ident compare`), or the names of the runs
    /// at this level (levels within one experiment).
    pub experiment: String,
    /// The excitation level.
    pub level: f64,
    /// Natural frequency, Hz, and one standard deviation.
    pub f_hz: f64,
    /// One standard deviation of `f_hz`.
    pub f_std_hz: Option<f64>,
    /// Damping ratio.
    pub zeta: f64,
    /// One standard deviation of `zeta`.
    pub zeta_std: Option<f64>,
    /// The MAC of its shape with the mode's shape at the lowest level (1 there).
    pub mac: f64,
}

/// How a mode moved between the lowest and the highest level it was found at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, strum::Display)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum LevelTrend {
    /// The frequency falls with level.
    Softening,
    /// The frequency rises with level.
    Hardening,
    /// The damping ratio rises with level.
    MoreDampingWithLevel,
    /// The damping ratio falls with level.
    LessDampingWithLevel,
}

/// One mode followed across the levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeTrack {
    /// The mode's index at the lowest level.
    pub index: usize,
    /// Its values at each level it was found at, by increasing level.
    pub points: Vec<LevelPoint>,
    /// The frequency change from the lowest to the highest level, in combined standard
    /// deviations (`None` without two points or without standard deviations).
    pub f_change_sigma: Option<f64>,
    /// The damping change, likewise.
    pub zeta_change_sigma: Option<f64>,
    /// The changes beyond [`LEVEL_SIGMA`].
    pub trends: Vec<LevelTrend>,
}

impl ModeTrack {
    /// The `level-dependent` warning's message, when the mode moved.
    pub fn warning(&self) -> Option<String> {
        let (first, last) = (self.points.first()?, self.points.last()?);
        if self.trends.is_empty() {
            return None;
        }
        let trends: Vec<String> = self.trends.iter().map(|t| t.to_string()).collect();
        Some(format!(
            "mode {} ({:.4} Hz): {} from level {} (`{}`) to {} (`{}`): f {:.4} → {:.4} Hz \
             ({:+.1} σ), ζ {:.4} → {:.4} ({:+.1} σ); the structure is not linear there",
            self.index,
            first.f_hz,
            trends.join(", ").replace('-', " "),
            short(first.level),
            first.experiment,
            short(last.level),
            last.experiment,
            first.f_hz,
            last.f_hz,
            self.f_change_sigma.unwrap_or(f64::NAN),
            first.zeta,
            last.zeta,
            self.zeta_change_sigma.unwrap_or(f64::NAN),
        ))
    }
}

/// A level with four significant digits.
fn short(v: f64) -> String {
    format!("{v:.4}")
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

/// Follows every mode of the lowest level through the others (see the module docs); empty
/// with fewer than two levels.
pub fn level_dependence(levels: &[LevelModes]) -> Vec<ModeTrack> {
    if levels.len() < 2 {
        return Vec::new();
    }
    let mut order: Vec<&LevelModes> = levels.iter().collect();
    order.sort_by(|a, b| a.level.total_cmp(&b.level));
    let base = order[0];
    let mut used: Vec<Vec<bool>> = order.iter().map(|l| vec![false; l.modes.len()]).collect();
    base.modes
        .iter()
        .map(|m| {
            let mut points = vec![point(base, m, 1.0)];
            for (li, l) in order.iter().enumerate().skip(1) {
                let best = l
                    .modes
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| !used[li][*j])
                    .filter(|(_, o)| ((o.f_hz - m.f_hz) / m.f_hz).abs() <= LEVEL_MATCH_F_REL)
                    .map(|(j, o)| (j, o, shape_mac(&m.shape, &o.shape)))
                    .filter(|(_, _, mac)| *mac >= LEVEL_MATCH_MAC)
                    .min_by(|a, b| {
                        (a.1.f_hz - m.f_hz)
                            .abs()
                            .total_cmp(&(b.1.f_hz - m.f_hz).abs())
                    });
                if let Some((j, o, mac)) = best {
                    used[li][j] = true;
                    points.push(point(l, o, mac));
                }
            }
            track(m.index, points)
        })
        .collect()
}

fn point(l: &LevelModes, m: &MeasuredModeResult, mac: f64) -> LevelPoint {
    LevelPoint {
        experiment: l.name.to_string(),
        level: l.level,
        f_hz: m.f_hz,
        f_std_hz: m.f_std_hz,
        zeta: m.zeta,
        zeta_std: m.zeta_std,
        mac,
    }
}

fn track(index: usize, points: Vec<LevelPoint>) -> ModeTrack {
    let change = |a: f64, sa: Option<f64>, b: f64, sb: Option<f64>| {
        let s = (sa? * sa? + sb? * sb?).sqrt();
        (s > 0.0).then(|| (b - a) / s)
    };
    let (f_change_sigma, zeta_change_sigma) = match (points.first(), points.last()) {
        (Some(a), Some(b)) if points.len() >= 2 => (
            change(a.f_hz, a.f_std_hz, b.f_hz, b.f_std_hz),
            change(a.zeta, a.zeta_std, b.zeta, b.zeta_std),
        ),
        _ => (None, None),
    };
    let mut trends = Vec::new();
    match f_change_sigma {
        Some(s) if s < -LEVEL_SIGMA => trends.push(LevelTrend::Softening),
        Some(s) if s > LEVEL_SIGMA => trends.push(LevelTrend::Hardening),
        _ => {}
    }
    match zeta_change_sigma {
        Some(s) if s > LEVEL_SIGMA => trends.push(LevelTrend::MoreDampingWithLevel),
        Some(s) if s < -LEVEL_SIGMA => trends.push(LevelTrend::LessDampingWithLevel),
        _ => {}
    }
    ModeTrack {
        index,
        points,
        f_change_sigma,
        zeta_change_sigma,
        trends,
    }
}

/// The MAC of two shapes over the channels both name (0 without a common channel).
fn shape_mac(a: &[ShapeEntry], b: &[ShapeEntry]) -> f64 {
    let (x, y): (Vec<Complex64>, Vec<Complex64>) = a
        .iter()
        .filter_map(|ea| {
            b.iter()
                .find(|eb| eb.channel == ea.channel)
                .map(|eb| (Complex64::new(ea.re, ea.im), Complex64::new(eb.re, eb.im)))
        })
        .unzip();
    mac(&x, &y)
}

#[cfg(test)]
mod tests {
    use super::*;

    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    const LOCKED: dsp::Method = dsp::Method::Synchronous { period_samples: 64 };

    fn run(band_hz: (f64, f64), rms: f64) -> RunExcitation {
        RunExcitation {
            band_hz,
            method: LOCKED,
            input_rms: Some(rms),
        }
    }

    #[test]
    fn runs_of_one_band_are_split_into_levels_by_their_rms_and_other_bands_are_not() {
        let runs = [
            // Two bands of a three-mass style test at different RMS: no series.
            run((0.5, 8.0), 1.0),
            run((8.0, 60.0), 3.0),
            // One band at 36.8 N twice (a few percent apart) and at 73.6 N, given out of order.
            run((2.0, 15.0), 73.6),
            run((2.0, 15.0), 36.8),
            run((2.1, 15.0), 38.0),
            // A run without a level takes part in nothing.
            RunExcitation {
                band_hz: (2.0, 15.0),
                method: LOCKED,
                input_rms: None,
            },
            // A sweep over the same band is another way of measuring, not another level.
            RunExcitation {
                band_hz: (2.0, 15.0),
                method: dsp::Method::Sweep { ir_samples: 4096 },
                input_rms: Some(20.0),
            },
        ];
        let series = level_series(&runs);
        assert_eq!(series.len(), 1, "{series:?}");
        assert_eq!(series[0].levels, vec![vec![3, 4], vec![2]]);
        assert!((series[0].rms[0] - 37.4).abs() < 1e-12);
        assert_eq!(series[0].rms[1], 73.6);
        assert_eq!(series[0].lower_runs().collect::<Vec<_>>(), vec![3, 4]);
        // Just below the step, one level; at it, two.
        let step = |r: f64| level_series(&[run((1.0, 2.0), 1.0), run((1.0, 2.0), r)]).len();
        assert_eq!(step(LEVEL_STEP * 0.999), 0);
        assert_eq!(step(LEVEL_STEP), 1);
        // Bands overlapping over less than SAME_BAND_OVERLAP of their union are not one band.
        assert!(level_series(&[run((1.0, 10.0), 1.0), run((2.9, 10.0), 4.0)]).is_empty());
        assert_eq!(
            level_series(&[run((1.0, 10.0), 1.0), run((2.7, 10.0), 4.0)]).len(),
            1
        );
    }

    /// A Welch noise run of two outputs through one mode at `f0` Hz (ζ = 0.02), input RMS
    /// `level`, output noise 1 % of the response's RMS.
    fn noise_run(name: &str, f0: f64, level: f64, seed: u64) -> dsp::RunFrfs {
        let (fs, n) = (128.0, 1 << 17);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let x: Vec<f64> = (0..n)
            .map(|_| {
                let e: f64 = StandardNormal.sample(&mut rng);
                level * e
            })
            .collect();
        let h = |f: f64| {
            let r = f / f0;
            num_complex::Complex64::new(1.0, 0.0)
                / num_complex::Complex64::new(1.0 - r * r, 0.04 * r)
        };
        let mut spec = dsp::rfft(&x, n);
        for (k, c) in spec.iter_mut().enumerate() {
            *c *= h(k as f64 * fs / n as f64) / n as f64;
        }
        spec[0].im = 0.0;
        let last = spec.len() - 1;
        spec[last].im = 0.0;
        let clean = dsp::irfft_unnormalised(spec, n);
        let rms = (clean.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        let ys: Vec<Vec<f64>> = [1.0, 0.6]
            .iter()
            .map(|g| {
                clean
                    .iter()
                    .map(|v| {
                        let e: f64 = StandardNormal.sample(&mut rng);
                        g * v + 0.01 * rms * e
                    })
                    .collect()
            })
            .collect();
        let cfg = dsp::AnalysisSettings::default()
            .welch_config(fs, Some(n as u64))
            .unwrap();
        let mut est = dsp::RunEstimator::welch(&cfg, 2).unwrap();
        est.push(&[&x, &ys[0], &ys[1]]).unwrap();
        let outputs = ["a".to_string(), "b".to_string()];
        est.finish_run(name, (2.0, 20.0), n as u64, fs, &outputs)
            .unwrap()
    }

    #[test]
    fn a_level_study_follows_each_levels_modes_and_finds_the_softening_one() {
        // Two runs at one level and a third at twice it, whose mode is 1.5 % lower.
        let runs = vec![
            noise_run("low-a", 8.0, 1.0, 1),
            noise_run("high", 7.88, 2.0, 2),
            noise_run("low-b", 8.0, 1.05, 3),
        ];
        let rms = [1.0, 2.0, 1.05];
        let series = series_of(&runs, &rms);
        assert_eq!(series.len(), 1);
        let outputs = ["a".to_string(), "b".to_string()];
        let tracks = level_study(&outputs, &runs, (2.0, 20.0), &series).unwrap();
        let t = tracks
            .iter()
            .find(|t| (t.points[0].f_hz - 8.0).abs() < 0.1)
            .unwrap_or_else(|| panic!("no track of the 8 Hz mode: {tracks:?}"));
        assert_eq!(t.points.len(), 2, "{t:?}");
        assert_eq!(t.points[0].experiment, "low-a, low-b");
        assert_eq!(t.points[1].experiment, "high");
        assert!((t.points[1].f_hz - 7.88).abs() < 0.02, "{t:?}");
        assert!(t.trends.contains(&LevelTrend::Softening), "{t:?}");
        assert!(t.points[1].mac > 0.99, "{t:?}");
        // The same structure at both levels: nothing moves beyond the noise.
        let runs = vec![
            noise_run("low", 8.0, 1.0, 4),
            noise_run("high", 8.0, 2.0, 5),
        ];
        let tracks =
            level_study(&outputs, &runs, (2.0, 20.0), &series_of(&runs, &[1.0, 2.0])).unwrap();
        assert!(
            tracks.iter().all(|t| t.trends.is_empty()),
            "a linear structure moved: {tracks:?}"
        );
    }

    fn series_of(runs: &[dsp::RunFrfs], rms: &[f64]) -> Vec<LevelSeries> {
        level_series(
            &runs
                .iter()
                .zip(rms)
                .map(|(r, &rms)| RunExcitation::of(r, Some(rms)).unwrap())
                .collect::<Vec<_>>(),
        )
    }

    fn mode(index: usize, f: f64, zeta: f64, shape: [f64; 3]) -> MeasuredModeResult {
        MeasuredModeResult {
            index,
            f_hz: f,
            f_std_hz: Some(0.002),
            zeta,
            zeta_std: Some(0.0002),
            band: None,
            stable_orders: 10,
            shape: ["a", "b", "c"]
                .iter()
                .zip(shape)
                .map(|(c, re)| ShapeEntry {
                    channel: c.to_string(),
                    re,
                    im: 0.0,
                })
                .collect(),
        }
    }

    #[test]
    fn a_softening_mode_is_warned_and_a_steady_one_is_not() {
        let low = [
            mode(1, 5.0, 0.010, [1.0, 0.5, 0.2]),
            mode(2, 7.3, 0.006, [0.3, 1.0, 0.9]),
        ];
        // Mode 2 falls by 0.05 Hz (18 σ) and its damping doubles; mode 1 moves by 0.5 σ.
        // Listed high level first: the levels are ordered by their value.
        let high = [
            mode(1, 5.0014, 0.0101, [1.0, 0.52, 0.2]),
            mode(2, 7.25, 0.012, [0.32, 1.0, 0.88]),
        ];
        let tracks = level_dependence(&[
            LevelModes {
                name: "high",
                level: 73.6,
                modes: &high,
            },
            LevelModes {
                name: "low",
                level: 36.8,
                modes: &low,
            },
        ]);
        assert_eq!(tracks.len(), 2);
        assert!(tracks[0].trends.is_empty() && tracks[0].warning().is_none());
        assert_eq!(tracks[0].points[0].experiment, "low");
        let t = &tracks[1];
        assert_eq!(
            t.trends,
            vec![LevelTrend::Softening, LevelTrend::MoreDampingWithLevel]
        );
        assert!((t.f_change_sigma.unwrap() + 0.05 / (0.002 * 2f64.sqrt())).abs() < 1e-9);
        let w = t.warning().unwrap();
        assert!(w.contains("softening, more damping with level"), "{w}");
        assert!(w.contains("36.8") && w.contains("73.6"), "{w}");
    }

    #[test]
    fn modes_are_matched_by_shape_not_by_index_or_nearness_alone() {
        // Two close modes whose order swaps at the higher level: each follows its shape.
        let low = [
            mode(1, 3.40, 0.02, [1.0, 0.9, 0.8]),
            mode(2, 3.90, 0.02, [1.0, -0.5, -0.6]),
        ];
        let high = [
            mode(1, 3.42, 0.02, [1.0, -0.5, -0.6]),
            mode(2, 3.88, 0.02, [1.0, 0.9, 0.8]),
        ];
        let tracks = level_dependence(&[
            LevelModes {
                name: "low",
                level: 1.0,
                modes: &low,
            },
            LevelModes {
                name: "high",
                level: 2.0,
                modes: &high,
            },
        ]);
        // 3.40 Hz's shape is at 3.88 Hz, which is 14 % away: not followed. 3.90's is at 3.42,
        // 12 % away: not followed either. Nothing is matched to the wrong shape.
        assert!(tracks.iter().all(|t| t.points.len() == 1), "{tracks:?}");
        // Within the frequency window the shape decides.
        let high = [
            mode(1, 3.41, 0.02, [1.0, -0.5, -0.6]),
            mode(2, 3.43, 0.02, [1.0, 0.9, 0.8]),
        ];
        let tracks = level_dependence(&[
            LevelModes {
                name: "low",
                level: 1.0,
                modes: &low[..1],
            },
            LevelModes {
                name: "high",
                level: 2.0,
                modes: &high,
            },
        ]);
        assert_eq!(tracks[0].points[1].f_hz, 3.43);
        assert!(
            level_dependence(&[LevelModes {
                name: "one",
                level: 1.0,
                modes: &low
            }])
            .is_empty()
        );
    }
}

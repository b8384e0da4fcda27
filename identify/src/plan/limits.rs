//! What the shaker can do: the peak input amplitude it may drive at each frequency, its stroke,
//! and the time a test may take.
//!
//! The amplitude limit is piecewise constant over frequency ([`AmplitudeLimit`]); a band-limited
//! chirp drives one amplitude over its whole band, so a band may drive the least of the limit
//! over the band. The stroke bounds a base motion's displacement: a sinusoid of peak
//! acceleration A at f moves the table by A/(2πf)², so a band whose lowest frequency is f_lo may
//! drive at most stroke·(2πf_lo)² (velocity: stroke·2πf_lo; displacement: the stroke itself).

use crate::error::{Error, Result};
use crate::quantity::Quantity;
use dsp::Complex64;

/// One piece of an [`AmplitudeLimit`]: from `lo_hz` to `hi_hz`, at most `peak`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitSegment {
    /// Its lower edge, Hz.
    pub lo_hz: f64,
    /// Its upper edge, Hz (may be infinite).
    pub hi_hz: f64,
    /// The peak input amplitude allowed there, in the input channel's SI unit.
    pub peak: f64,
}

/// The peak input amplitude allowed, piecewise constant over frequency; frequencies no segment
/// covers are not known to be safe and are not excited.
#[derive(Debug, Clone, PartialEq)]
pub struct AmplitudeLimit {
    segments: Vec<LimitSegment>,
}

impl AmplitudeLimit {
    /// A limit from breakpoints `(f_hz, peak)` in increasing frequency: the limit at f is the
    /// peak of the last breakpoint at or below f, the first one's below it (a manifest's
    /// `[shaker] amplitude`). `what` names the field in errors.
    pub fn from_breakpoints(what: &str, points: &[(f64, f64)]) -> Result<AmplitudeLimit> {
        if points.is_empty() {
            return Err(Error::InvalidValue {
                what: what.into(),
                expected: "at least one [frequency_hz, peak] pair".into(),
                got: 0.0,
            });
        }
        for (i, &(f, peak)) in points.iter().enumerate() {
            Error::non_negative(format!("{what}[{i}][0] (frequency, Hz)"), f)?;
            Error::positive(format!("{what}[{i}][1] (peak amplitude)"), peak)?;
            if i > 0 && f <= points[i - 1].0 {
                return Err(Error::InvalidValue {
                    what: format!("{what}[{i}][0] (frequency, Hz)"),
                    expected: format!("above the previous breakpoint's {} Hz", points[i - 1].0),
                    got: f,
                });
            }
        }
        let segments = points
            .iter()
            .enumerate()
            .map(|(i, &(f, peak))| LimitSegment {
                lo_hz: if i == 0 { 0.0 } else { f },
                hi_hz: points.get(i + 1).map_or(f64::INFINITY, |p| p.0),
                peak,
            })
            .collect();
        Ok(AmplitudeLimit { segments })
    }

    /// The envelope of recorded runs, each `(band_hz, peak)`: at every frequency the largest
    /// peak a run reached over a band that holds it. What lies outside every run's band is not
    /// covered.
    pub fn from_runs(runs: &[((f64, f64), f64)]) -> Result<AmplitudeLimit> {
        for (i, &((lo, hi), peak)) in runs.iter().enumerate() {
            Error::positive(format!("recorded run {i}: peak input"), peak)?;
            if !(lo >= 0.0 && lo < hi) {
                return Err(Error::InvalidValue {
                    what: format!("recorded run {i}: band_hz[1]"),
                    expected: format!("above band_hz[0] = {lo} Hz"),
                    got: hi,
                });
            }
        }
        let mut edges: Vec<f64> = runs.iter().flat_map(|((lo, hi), _)| [*lo, *hi]).collect();
        edges.sort_by(f64::total_cmp);
        edges.dedup();
        let mut segments: Vec<LimitSegment> = Vec::new();
        for w in edges.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            let peak = runs
                .iter()
                .filter(|((a, b), _)| *a <= lo && *b >= hi)
                .map(|(_, p)| *p)
                .fold(0.0, f64::max);
            if peak <= 0.0 {
                continue;
            }
            match segments.last_mut() {
                Some(s) if s.hi_hz == lo && s.peak == peak => s.hi_hz = hi,
                _ => segments.push(LimitSegment {
                    lo_hz: lo,
                    hi_hz: hi,
                    peak,
                }),
            }
        }
        if segments.is_empty() {
            return Err(Error::Missing {
                part: "shaker limits".into(),
                key: "[shaker] amplitude".into(),
                hint: "no recorded run has an excitation band and an input level to take it from"
                    .into(),
            });
        }
        Ok(AmplitudeLimit { segments })
    }

    /// Its pieces, in increasing frequency.
    pub fn segments(&self) -> &[LimitSegment] {
        &self.segments
    }

    /// The least peak over `band`, `None` where some part of it is not covered.
    pub fn over(&self, (lo, hi): (f64, f64)) -> Option<f64> {
        let mut covered = lo;
        let mut least = f64::INFINITY;
        for s in &self.segments {
            if s.hi_hz <= lo || s.lo_hz >= hi {
                continue;
            }
            if s.lo_hz > covered {
                return None;
            }
            covered = covered.max(s.hi_hz);
            least = least.min(s.peak);
        }
        (covered >= hi).then_some(least)
    }

    /// The covered stretches of `range`, merged where they touch.
    pub fn covered(&self, (lo, hi): (f64, f64)) -> Vec<(f64, f64)> {
        let mut out: Vec<(f64, f64)> = Vec::new();
        for s in &self.segments {
            let (a, b) = (s.lo_hz.max(lo), s.hi_hz.min(hi));
            if a >= b {
                continue;
            }
            match out.last_mut() {
                Some(last) if last.1 >= a => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        out
    }
}

/// The limits of the shaker and of the test.
#[derive(Debug, Clone, PartialEq)]
pub struct ShakerLimits {
    /// The peak input amplitude per frequency.
    pub amplitude: AmplitudeLimit,
    /// The peak displacement of a base motion, m.
    pub stroke_m: Option<f64>,
    /// The whole test's time at most, s.
    pub max_test_s: Option<f64>,
}

impl ShakerLimits {
    /// The peak amplitude a chirp over `band` may drive an input of `quantity`: the amplitude
    /// limit's least over the band, and the stroke's at its lowest frequency; `None` where the
    /// band is not covered.
    pub fn allowed(&self, band: (f64, f64), quantity: Quantity) -> Option<f64> {
        let mut a = self.amplitude.over(band)?;
        if let Some(stroke) = self.stroke_m {
            let w = std::f64::consts::TAU * band.0;
            let by_stroke = match quantity {
                Quantity::Displacement => stroke,
                Quantity::Velocity => stroke * w,
                Quantity::Acceleration => stroke * w * w,
                Quantity::Force => f64::INFINITY,
            };
            a = a.min(by_stroke);
        }
        (a > 0.0).then_some(a)
    }

    /// The peak amplitude a periodic signal over `band` may drive an input of `quantity`, its
    /// one period at peak 1 being `unit` (at `sample_rate_hz`): the amplitude limit's least over
    /// the band, and the stroke over the peak of the base displacement the signal makes (its
    /// spectrum integrated once for a velocity, twice for an acceleration); `None` where the
    /// band is not covered.
    pub fn allowed_periodic(
        &self,
        band: (f64, f64),
        quantity: Quantity,
        unit: &[f64],
        sample_rate_hz: f64,
    ) -> Option<f64> {
        let mut a = self.amplitude.over(band)?;
        let integrations = match quantity {
            Quantity::Displacement => Some(0),
            Quantity::Velocity => Some(1),
            Quantity::Acceleration => Some(2),
            Quantity::Force => None,
        };
        if let (Some(stroke), Some(p)) = (self.stroke_m, integrations) {
            let n = unit.len();
            let mut spectrum = dsp::rfft(unit, n);
            let df = sample_rate_hz / n as f64;
            for (k, x) in spectrum.iter_mut().enumerate() {
                let iw = Complex64::new(0.0, std::f64::consts::TAU * k as f64 * df);
                *x = if k == 0 {
                    Complex64::new(0.0, 0.0)
                } else {
                    *x / iw.powi(p)
                };
            }
            let displacement = dsp::irfft_unnormalised(spectrum, n);
            let peak = displacement
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs() / n as f64));
            if peak > 0.0 {
                a = a.min(stroke / peak);
            }
        }
        (a > 0.0).then_some(a)
    }

    /// Checks that a stroke is given only for a base motion.
    pub fn validate(&self, quantity: Quantity) -> Result<()> {
        if let Some(s) = self.stroke_m {
            Error::positive("[shaker] stroke_m", s)?;
            if quantity == Quantity::Force {
                return Err(Error::Unsupported {
                    part: "[shaker] stroke_m".into(),
                    reason: "the input is a force: a stroke bounds a base motion's displacement"
                        .into(),
                });
            }
        }
        if let Some(t) = self.max_test_s {
            Error::positive("[shaker] max_test_s", t)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn breakpoints_hold_from_each_frequency_up() {
        let l = AmplitudeLimit::from_breakpoints("a", &[(5.0, 2.0), (300.0, 10.0)]).unwrap();
        assert_eq!(l.over((1.0, 100.0)), Some(2.0));
        assert_eq!(l.over((350.0, 5000.0)), Some(10.0));
        assert_eq!(l.over((100.0, 500.0)), Some(2.0), "the least over the band");
        let e = AmplitudeLimit::from_breakpoints("a", &[(5.0, 2.0), (5.0, 3.0)]).unwrap_err();
        assert!(e.to_string().contains("a[1][0]"), "{e}");
    }

    #[test]
    fn recorded_runs_give_their_envelope_and_nothing_outside() {
        let l = AmplitudeLimit::from_runs(&[
            ((5.0, 400.0), 2.0),
            ((300.0, 1000.0), 10.0),
            ((1200.0, 2000.0), 20.0),
        ])
        .unwrap();
        assert_eq!(l.over((5.0, 400.0)), Some(2.0));
        assert_eq!(
            l.over((300.0, 400.0)),
            Some(10.0),
            "the larger where runs overlap"
        );
        assert_eq!(
            l.over((500.0, 1100.0)),
            None,
            "1000–1200 Hz was never driven"
        );
        assert_eq!(l.over((1.0, 10.0)), None);
        assert_eq!(
            l.covered((0.0, 3000.0)),
            vec![(5.0, 1000.0), (1200.0, 2000.0)]
        );
    }

    #[test]
    fn the_stroke_bounds_a_base_acceleration_at_the_lowest_frequency() {
        let limits = ShakerLimits {
            amplitude: AmplitudeLimit::from_breakpoints("a", &[(0.0, 100.0)]).unwrap(),
            stroke_m: Some(1e-3),
            max_test_s: None,
        };
        let w = std::f64::consts::TAU * 5.0;
        let a = limits.allowed((5.0, 50.0), Quantity::Acceleration).unwrap();
        assert!((a - 1e-3 * w * w).abs() < 1e-12);
        assert_eq!(limits.allowed((5.0, 50.0), Quantity::Force), Some(100.0));
        assert!(limits.validate(Quantity::Force).is_err());
    }

    /// A periodic signal's stroke bound is the stroke over the peak of the displacement it
    /// makes: for one sine of unit peak at f, s·(2πf)² as an acceleration, s·2πf as a velocity;
    /// two sines (5 and 15 Hz, equal amplitude) move the base less than the lower alone at the
    /// sum of their peaks would, more than it alone does.
    #[test]
    fn the_stroke_bounds_a_periodic_signal_by_the_displacement_it_makes() {
        let limits = ShakerLimits {
            amplitude: AmplitudeLimit::from_breakpoints("a", &[(0.0, 1e6)]).unwrap(),
            stroke_m: Some(1e-3),
            max_test_s: None,
        };
        let (fs, n) = (256.0, 512);
        let sine = |f: f64| -> Vec<f64> {
            (0..n)
                .map(|i| (std::f64::consts::TAU * f * i as f64 / fs).sin())
                .collect()
        };
        let w = std::f64::consts::TAU * 5.0;
        let band = (1.0, 100.0);
        let a = limits
            .allowed_periodic(band, Quantity::Acceleration, &sine(5.0), fs)
            .unwrap();
        assert!((a / (1e-3 * w * w) - 1.0).abs() < 1e-9, "{a}");
        let v = limits
            .allowed_periodic(band, Quantity::Velocity, &sine(5.0), fs)
            .unwrap();
        assert!((v / (1e-3 * w) - 1.0).abs() < 1e-9, "{v}");
        let two: Vec<f64> = sine(5.0)
            .iter()
            .zip(sine(15.0))
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        let peak = two.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let unit: Vec<f64> = two.iter().map(|x| x / peak).collect();
        let b = limits
            .allowed_periodic(band, Quantity::Acceleration, &unit, fs)
            .unwrap();
        assert!(b > a && b < 2.0 * a / peak, "{b} against {a}");
        assert_eq!(
            limits.allowed_periodic(band, Quantity::Force, &unit, fs),
            Some(1e6),
            "no stroke bound on a force"
        );
    }
}

//! Which bands a test may use: one band per group of neighbouring modes, each just wide enough
//! to hold its modes wherever the prior's uncertainty may put them, with periods long enough to
//! resolve them, at the most the shaker may drive there; and the naive alternative, one chirp
//! over the whole analysis range.
//!
//! A mode at f with damping ratio ζ, known to a relative uncertainty u, lies anywhere in
//! f·(1 ± u); its half-power band is 2ζf wide. Its band covers f·(1 ± (u + w·ζ)), w
//! [`DesignConfig::half_widths`] half-power half-widths beyond the uncertainty, and its period
//! puts [`DesignConfig::lines_per_half_power`] lines into the half-power band of the mode at
//! the low end, T ≥ n / (2ζf(1 − u)). So T ≥ 2π·n/2 time constants 1/(2πζf) as well: the
//! transient the estimator drops with the first period has decayed to e^{−πn} of itself.
//! Periods are rounded up to a quarter of their octave (at most 25 % more), sample rates to
//! the next of 2^k or 1.25·2^k Hz at least 2.56 times the band's top (the usual anti-aliasing
//! margin of acquisition systems).
//!
//! Putting the whole test's energy where the modes are is the spectral shaping: a chirp over B
//! Hz at peak amplitude A has the power spectral density A²/(2B), so a band ten times
//! narrower has ten times the density at the same drive level. Bands whose mode regions
//! overlap are one band; neighbouring ones may be joined ([`partitions`]), which saves the
//! transient period of one of them and the limit of periods per band, at the cost of density.

use super::design::{BandDesign, BandExcitation};
use super::limits::ShakerLimits;
use crate::error::{Error, Result};
use crate::quantity::Quantity;

/// The fewest lines a band holds.
pub const MIN_BAND_LINES: f64 = 8.0;

/// How bands are drawn around the modes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignConfig {
    /// Frequency lines per half-power band 2ζf of every mode.
    pub lines_per_half_power: f64,
    /// Half-power half-widths ζf a band reaches beyond a mode's uncertain region.
    pub half_widths: f64,
    /// The relative uncertainty of the prior's mode frequencies when the prior is the design
    /// model: 0.2 holds a stiffness 36 % below its design value (f ∝ √k).
    pub nominal_frequency_uncertainty: f64,
    /// The sample rate at least this many times a band's top frequency.
    pub oversampling: f64,
    /// What drives the bands.
    pub excitation: ExcitationKind,
    /// The chirps' sweep law.
    pub shape: dsp::ChirpShape,
    /// A multisine's relative amplitude at the lines of its band between the regions of its
    /// modes.
    pub gap_level: f64,
}

/// What drives the planned bands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExcitationKind {
    /// A band-limited periodic chirp: the same density over the whole band.
    #[default]
    Chirp,
    /// A multisine: full level over the regions of its modes, [`DesignConfig::gap_level`]
    /// between them.
    Multisine,
}

impl Default for DesignConfig {
    fn default() -> Self {
        Self {
            lines_per_half_power: 2.0,
            half_widths: 3.0,
            nominal_frequency_uncertainty: 0.2,
            oversampling: 2.56,
            excitation: ExcitationKind::Chirp,
            shape: dsp::ChirpShape::Linear,
            gap_level: 0.1,
        }
    }
}

impl DesignConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        Error::positive("plan: lines_per_half_power", self.lines_per_half_power)?;
        Error::non_negative("plan: half_widths", self.half_widths)?;
        let u = self.nominal_frequency_uncertainty;
        if !(u.is_finite() && (0.0..0.9).contains(&u)) {
            return Err(Error::InvalidValue {
                what: "plan: frequency uncertainty".into(),
                expected: "in [0, 0.9)".into(),
                got: u,
            });
        }
        if !(self.gap_level.is_finite() && (0.0..=1.0).contains(&self.gap_level)) {
            return Err(Error::InvalidValue {
                what: "plan: gap_level".into(),
                expected: "in [0, 1]".into(),
                got: self.gap_level,
            });
        }
        if !(self.oversampling.is_finite() && self.oversampling > 2.0) {
            return Err(Error::InvalidValue {
                what: "plan: oversampling".into(),
                expected: "above 2 (the Nyquist rate)".into(),
                got: self.oversampling,
            });
        }
        Ok(())
    }
}

/// What a resonance a band must hold is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResonanceKind {
    /// A mode of the prior.
    Mode,
    /// A predicted violin mode ([`super::PlannedViolin`]).
    Violin,
}

/// A resonance a band must hold: the prior's frequency, damping ratio and relative frequency
/// uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resonance {
    /// A mode or a violin mode.
    pub kind: ResonanceKind,
    /// A mode's index among the prior's modes (1-based); a violin mode's place in the list of
    /// violin modes planned for (0-based).
    pub index: usize,
    /// Frequency, Hz.
    pub f_hz: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Relative uncertainty of `f_hz`.
    pub uncertainty: f64,
}

impl Resonance {
    /// The stretch of frequency it may occupy: f·(1 ± (u + w·ζ)).
    pub fn region(&self, cfg: &DesignConfig) -> (f64, f64) {
        let w = self.uncertainty + cfg.half_widths * self.zeta;
        (self.f_hz * (1.0 - w).max(0.05), self.f_hz * (1.0 + w))
    }

    /// The longest period it asks for: n lines in the half-power band at the low end of its
    /// uncertainty.
    pub fn period_s(&self, cfg: &DesignConfig) -> f64 {
        cfg.lines_per_half_power / (2.0 * self.zeta * self.f_hz * (1.0 - self.uncertainty))
    }
}

/// A period rounded up to a quarter of its octave.
pub fn round_period(t: f64) -> f64 {
    let step = 2f64.powf(t.log2().floor()) / 4.0;
    (t / step - 1e-9).ceil() * step
}

/// The least of 2^k and 1.25·2^k Hz at or above `f`.
pub fn round_sample_rate(f: f64) -> f64 {
    let p = 2f64.powf(f.log2().floor());
    [p, 1.25 * p, 2.0 * p]
        .into_iter()
        .find(|&r| r >= f)
        .unwrap_or(2.0 * p)
}

/// One band over `band_hz` whose period resolves every mode of `modes` (at most
/// `max_period_s`), driven at the most the limits allow; `None` where the limits do not cover
/// the band.
pub fn band_for(
    name: String,
    band_hz: (f64, f64),
    modes: &[Resonance],
    limits: &ShakerLimits,
    input: Quantity,
    cfg: &DesignConfig,
    max_period_s: f64,
) -> Option<BandDesign> {
    let period = modes
        .iter()
        .map(|m| m.period_s(cfg))
        .fold(0.0, f64::max)
        // Enough lines for the band to be a band.
        .max(MIN_BAND_LINES / (band_hz.1 - band_hz.0));
    let mut band = BandDesign {
        name,
        band_hz,
        period_s: round_period(period).min(max_period_s),
        periods: super::search::MIN_PERIODS,
        sample_rate_hz: round_sample_rate(cfg.oversampling * band_hz.1),
        amplitude: 1.0,
        excitation: BandExcitation::Chirp(cfg.shape),
    };
    if cfg.excitation == ExcitationKind::Multisine {
        band.excitation = BandExcitation::Multisine(gaps(band_hz, modes, cfg));
    }
    // A multisine's stroke bound is the displacement it makes, from one period generated; a
    // period beyond what a band may have is not generated: the chirp's amplitude stands and the
    // band's validation refuses it by name.
    let generated = cfg.excitation == ExcitationKind::Multisine
        && band.period_s * band.sample_rate_hz <= super::design::MAX_PERIOD_SAMPLES as f64;
    band.amplitude = if generated {
        let unit = band.signal().ok()?;
        limits.allowed_periodic(band_hz, input, &unit, band.sample_rate_hz)?
    } else {
        limits.allowed(band_hz, input)?
    };
    Some(band)
}

/// The stretches of `band_hz` between its modes' regions, at the gap level.
fn gaps(band_hz: (f64, f64), modes: &[Resonance], cfg: &DesignConfig) -> Vec<dsp::MultisineLevel> {
    let mut regions: Vec<(f64, f64)> = modes.iter().map(|m| m.region(cfg)).collect();
    regions.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut from = band_hz.0;
    for (lo, hi) in regions {
        if lo > from {
            out.push((from, lo.min(band_hz.1)));
        }
        from = from.max(hi);
    }
    if from < band_hz.1 {
        out.push((from, band_hz.1));
    }
    out.into_iter()
        .filter(|(lo, hi)| hi > lo)
        .map(|(lo_hz, hi_hz)| dsp::MultisineLevel {
            lo_hz,
            hi_hz,
            level: cfg.gap_level,
        })
        .collect()
}

/// Groups of consecutive modes whose regions overlap (within the covered stretch of the
/// limits): each group must be one band. Modes outside `range_hz` or where the limits cover
/// nothing are returned apart, as not excitable.
pub fn clusters(
    modes: &[Resonance],
    range_hz: (f64, f64),
    limits: &ShakerLimits,
    cfg: &DesignConfig,
) -> (Vec<Cluster>, Vec<Resonance>) {
    let stretches = limits.amplitude.covered(range_hz);
    let mut out: Vec<Cluster> = Vec::new();
    let mut apart = Vec::new();
    let mut sorted = modes.to_vec();
    sorted.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    for m in sorted {
        let Some(&(lo, hi)) = stretches
            .iter()
            .find(|(lo, hi)| m.f_hz >= *lo && m.f_hz <= *hi)
        else {
            apart.push(m);
            continue;
        };
        let (a, b) = m.region(cfg);
        let region = (a.max(lo), b.min(hi));
        match out.last_mut() {
            Some(c) if c.band_hz.1 >= region.0 && c.stretch == (lo, hi) => {
                c.band_hz.1 = c.band_hz.1.max(region.1);
                c.modes.push(m);
            }
            _ => out.push(Cluster {
                band_hz: region,
                stretch: (lo, hi),
                modes: vec![m],
            }),
        }
    }
    (out, apart)
}

/// Modes that share one band, and the covered stretch of frequency they lie in.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// The band that holds them.
    pub band_hz: (f64, f64),
    /// The stretch the limits cover around them (a band cannot leave it).
    pub stretch: (f64, f64),
    /// The modes.
    pub modes: Vec<Resonance>,
}

/// The most groupings [`partitions`] enumerates: all of them for up to seven clusters.
pub const MAX_PARTITIONS: usize = 64;

/// Every way of joining neighbouring clusters of one stretch into bands: 2^(n−1) for n
/// clusters, the finest (one band per cluster) first. Joined clusters are one band from the
/// first's low edge to the last's high edge. Beyond [`MAX_PARTITIONS`] only the finest, the
/// coarsest and those with a single join are given.
pub fn partitions(clusters: &[Cluster]) -> Vec<Vec<Cluster>> {
    let n = clusters.len();
    if n == 0 {
        return Vec::new();
    }
    // Join i set: clusters i and i + 1 are one band (possible only within a stretch).
    let joinable: Vec<bool> = clusters
        .windows(2)
        .map(|w| w[0].stretch == w[1].stretch)
        .collect();
    let joins: Vec<Vec<bool>> = if n - 1 <= MAX_PARTITIONS.trailing_zeros() as usize {
        (0u64..(1u64 << (n - 1)))
            .map(|mask| (0..n - 1).map(|i| mask & (1 << i) != 0).collect())
            .collect()
    } else {
        let mut v = vec![vec![false; n - 1]];
        v.extend((0..n - 1).map(|j| (0..n - 1).map(|i| i == j).collect()));
        v.push(vec![true; n - 1]);
        v
    };
    let mut out = Vec::new();
    for join in joins {
        if join.iter().zip(&joinable).any(|(j, ok)| *j && !ok) {
            continue;
        }
        let mut bands: Vec<Cluster> = vec![clusters[0].clone()];
        for (c, &joined) in clusters[1..].iter().zip(&join) {
            match bands.last_mut() {
                Some(last) if joined => {
                    last.band_hz.1 = c.band_hz.1;
                    last.modes.extend(c.modes.iter().copied());
                }
                _ => bands.push(c.clone()),
            }
        }
        out.push(bands);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::limits::AmplitudeLimit;

    fn limits() -> ShakerLimits {
        ShakerLimits {
            amplitude: AmplitudeLimit::from_breakpoints("a", &[(0.0, 2.0)]).unwrap(),
            stroke_m: None,
            max_test_s: None,
        }
    }

    fn mode(index: usize, f_hz: f64, zeta: f64) -> Resonance {
        Resonance {
            kind: ResonanceKind::Mode,
            index,
            f_hz,
            zeta,
            uncertainty: 0.2,
        }
    }

    #[test]
    fn periods_and_rates_round_up_a_little() {
        assert_eq!(round_period(18.2), 20.0);
        assert_eq!(round_period(16.0), 16.0);
        assert_eq!(round_period(0.3), 0.3125);
        assert_eq!(round_sample_rate(570.0), 640.0);
        assert_eq!(round_sample_rate(1024.0), 1024.0);
        assert_eq!(round_sample_rate(1300.0), 2048.0);
    }

    #[test]
    fn a_band_resolves_its_slowest_mode_at_the_low_end_of_its_uncertainty() {
        let cfg = DesignConfig::default();
        let m = mode(1, 18.1, 0.0038);
        let b = band_for(
            "m1".into(),
            m.region(&cfg),
            &[m],
            &limits(),
            Quantity::Acceleration,
            &cfg,
            1e3,
        )
        .unwrap();
        let lines = 2.0 * m.zeta * m.f_hz * (1.0 - m.uncertainty) * b.period_s;
        assert!((2.0..2.5).contains(&lines), "{lines} lines");
        assert!(b.band_hz.0 < 0.8 * 18.1 && b.band_hz.1 > 1.2 * 18.1);
        assert!(b.sample_rate_hz >= 2.56 * b.band_hz.1);
        assert_eq!(b.amplitude, 2.0);
    }

    #[test]
    fn overlapping_modes_share_a_band_and_neighbours_may_be_joined() {
        let cfg = DesignConfig::default();
        let modes = [
            mode(1, 18.0, 0.004),
            mode(2, 20.0, 0.004),
            mode(3, 67.0, 0.018),
            mode(4, 168.0, 0.019),
        ];
        let (c, apart) = clusters(&modes, (5.0, 2000.0), &limits(), &cfg);
        assert!(apart.is_empty());
        assert_eq!(c.len(), 3, "{c:?}");
        assert_eq!(c[0].modes.len(), 2);
        let p = partitions(&c);
        assert_eq!(p.len(), 4);
        assert_eq!(p[0].len(), 3, "the finest first");
        assert!(p.iter().any(|bands| bands.len() == 1));
        // Many clusters: a handful of groupings, not 2^(n−1).
        let many: Vec<Resonance> = (0..80)
            .map(|i| mode(i + 1, 10.0 * 2f64.powi(i as i32), 0.001))
            .collect();
        let (c, _) = clusters(&many, (1.0, 1e30), &limits(), &cfg);
        assert_eq!(c.len(), 80);
        assert_eq!(partitions(&c).len(), 81);
        // A mode outside the range is apart.
        let (_, apart) = clusters(&modes, (5.0, 100.0), &limits(), &cfg);
        assert_eq!(apart.len(), 1);
    }
}

//! Quality warnings, returned as values.

use std::fmt;

/// A quality problem found during an estimate. The estimate is still returned; the warning says
/// what is doubtful and (in its `Display`) how to fix it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub enum Warning {
    /// The excitation period is not a whole number of samples, so period-locked (synchronous)
    /// averaging would leak; a Welch estimate was computed instead.
    NonIntegerPeriod {
        /// The period, in samples.
        period_samples: f64,
    },
    /// The record (after the skipped leading periods) is not a whole number of periods; the
    /// trailing partial period was not used.
    PartialPeriod {
        /// Samples in the record.
        record_samples: usize,
        /// The period, in samples.
        period_samples: usize,
        /// Samples left over after the last whole period (dropped).
        remainder_samples: usize,
    },
    /// Two bands disagree in their overlap by more than their error bars allow.
    BandMismatch {
        /// Name of the first band.
        band_a: String,
        /// Name of the second band.
        band_b: String,
        /// Lower edge of the overlap, Hz.
        f_lo_hz: f64,
        /// Upper edge of the overlap, Hz.
        f_hi_hz: f64,
        /// Median of |H_b| / |H_a| over the overlap.
        median_gain_ratio: f64,
        /// Fraction of overlap lines that disagree by more than 3 combined standard deviations.
        fraction_outside_3sigma: f64,
    },
    /// There is a frequency gap between the excitation bands of consecutive runs.
    BandGap {
        /// Upper edge of the band below the gap, Hz.
        f_lo_hz: f64,
        /// Lower edge of the band above the gap, Hz.
        f_hi_hz: f64,
    },
    /// An output's nonlinear distortion at the detection lines of a sparse periodic excitation
    /// exceeds the noise ([`crate::NonlinearDistortion`]).
    NonlinearDistortion {
        /// The output channel.
        channel: String,
        /// Each class of detection lines whose distortion exceeds the noise, with the
        /// distortion over the output at the excited lines, dB.
        levels: Vec<(crate::LineClass, f64)>,
        /// The noise over the output at the excited lines, dB (the lowest of those classes).
        noise_db: f64,
    },
    /// A sine sweep crosses a measured mode's half-power band in less than one of its time
    /// constants ([`crate::SweepLaw::too_fast_for`]).
    SweepTooFast {
        /// The mode's frequency, Hz.
        f_hz: f64,
        /// Its damping ratio.
        zeta: f64,
        /// The sweep's rate there, Hz/s.
        rate_hz_per_s: f64,
        /// The fastest rate that spends one time constant in the band, Hz/s.
        max_rate_hz_per_s: f64,
        /// The same in the sweep's own unit, and that unit (`Hz/s` or `octaves/s`).
        max_rate_own: f64,
        /// `Hz/s` or `octaves/s`.
        unit: &'static str,
    },
    /// `[analysis]` gives Welch settings that a run not analysed by Welch does not use.
    AnalysisSettingsUnused {
        /// The keys given.
        keys: Vec<&'static str>,
        /// How the run was analysed instead (`period-locked averaging`, `deconvolution of the
        /// whole sweep`).
        method: &'static str,
    },
    /// A hit of an impact run was not used ([`crate::HitCheck`]).
    HitDropped {
        /// The hit, 1-based.
        hit: usize,
        /// Its start, s.
        t_s: f64,
        /// Why: a double hit or an overload.
        reason: String,
    },
    /// The force before a hit's trigger exceeds 5 % of its peak.
    HitPretrigger {
        /// The hit, 1-based.
        hit: usize,
        /// Its start, s.
        t_s: f64,
        /// The largest |force| before the trigger over the peak.
        ratio: f64,
    },
    /// A hit's response has not decayed by the end of its record.
    HitNotDecayed {
        /// The hit, 1-based.
        hit: usize,
        /// Its start, s.
        t_s: f64,
        /// The output least decayed, 0-based in the order of the outputs.
        output: usize,
        /// That output's RMS over the record's last 5 % over its peak.
        ratio: f64,
    },
    /// A channel's stitched FRF has a median coherence below the threshold: noise dominates.
    LowCoherence {
        /// The median coherence over the analysis lines.
        median_coherence: f64,
        /// The threshold ([`crate::LOW_COHERENCE`]).
        threshold: f64,
    },
}

impl Warning {
    /// A short stable code, e.g. for `summary.json` (`"band-mismatch"`).
    pub fn code(&self) -> &'static str {
        match self {
            Warning::NonIntegerPeriod { .. } => "non-integer-period",
            Warning::PartialPeriod { .. } => "partial-period",
            Warning::BandMismatch { .. } => "band-mismatch",
            Warning::BandGap { .. } => "band-gap",
            Warning::NonlinearDistortion { .. } => "nonlinear-distortion",
            Warning::SweepTooFast { .. } => "sweep-too-fast",
            Warning::AnalysisSettingsUnused { .. } => "analysis-settings-unused",
            Warning::HitDropped { .. } => "hit-dropped",
            Warning::HitPretrigger { .. } => "hit-pretrigger",
            Warning::HitNotDecayed { .. } => "hit-not-decayed",
            Warning::LowCoherence { .. } => "low-coherence",
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::NonIntegerPeriod { period_samples } => write!(
                f,
                "the excitation period is {period_samples:.4} samples, not a whole number, so a \
                 windowed Welch estimate was used instead of synchronous averaging; choose the \
                 sample rate or the period so that the period is a whole number of samples"
            ),
            Warning::PartialPeriod {
                record_samples,
                period_samples,
                remainder_samples,
            } => write!(
                f,
                "the record ({record_samples} samples) is not a whole number of periods of \
                 {period_samples} samples: the last {remainder_samples} samples were dropped; \
                 record a whole number of periods or check the period"
            ),
            Warning::BandMismatch {
                band_a,
                band_b,
                f_lo_hz,
                f_hi_hz,
                median_gain_ratio,
                fraction_outside_3sigma,
            } => write!(
                f,
                "bands `{band_a}` and `{band_b}` disagree between {f_lo_hz:.3} and {f_hi_hz:.3} Hz \
                 (median gain ratio {median_gain_ratio:.4}, {:.0} % of lines outside 3 sigma); \
                 check the channel sensitivities of both runs, or lower the excitation level if \
                 the system is nonlinear",
                100.0 * fraction_outside_3sigma
            ),
            Warning::BandGap { f_lo_hz, f_hi_hz } => write!(
                f,
                "no run excites the range {f_lo_hz:.3}..{f_hi_hz:.3} Hz, so the stitched FRF has \
                 a gap there; add a run covering it or widen the excitation bands"
            ),
            Warning::NonlinearDistortion {
                channel,
                levels,
                noise_db,
            } => {
                let levels: Vec<String> = levels
                    .iter()
                    .map(|(class, db)| format!("{class} lines {db:.1} dB"))
                    .collect();
                write!(
                    f,
                    "output `{channel}` is not linear: its unexcited lines hold distortion above \
                     the noise ({}, noise {noise_db:.1} dB, relative to the output at the \
                     excited lines); the FRF is the best linear approximation at this excitation \
                     level: compare runs at other levels",
                    levels.join(", ")
                )
            }
            Warning::SweepTooFast {
                f_hz,
                zeta,
                rate_hz_per_s,
                max_rate_hz_per_s,
                max_rate_own,
                unit,
            } => {
                write!(
                    f,
                    "the sweep passes the mode at {f_hz:.4} Hz (ζ {zeta:.4}) at {rate_hz_per_s:.4} \
                     Hz/s, crossing its half-power band in less than one time constant: its \
                     response never builds up there and the FRF's error is large; sweep at most \
                     {max_rate_hz_per_s:.4} Hz/s there"
                )?;
                // A linear sweep's own unit is Hz/s: the rate is not said twice.
                if *unit != "Hz/s" {
                    write!(f, " ({max_rate_own:.4} {unit})")?;
                }
                Ok(())
            }
            Warning::AnalysisSettingsUnused { keys, method } => write!(
                f,
                "[analysis] {} {} for Welch (noise) runs; this run is analysed by {method} and \
                 does not use {}",
                keys.join(", "),
                if keys.len() == 1 { "is" } else { "are" },
                if keys.len() == 1 { "it" } else { "them" }
            ),
            Warning::HitDropped { hit, t_s, reason } => write!(
                f,
                "hit {hit} (at {t_s:.4} s) is {reason} and was left out of the average; hit \
                 again, more softly or with a harder tip held firmly"
            ),
            Warning::HitPretrigger { hit, t_s, ratio } => write!(
                f,
                "hit {hit} (at {t_s:.4} s): the force before the trigger reaches {:.0} % of the \
                 peak; the structure was moving or the hammer touched it before the hit",
                100.0 * ratio
            ),
            Warning::HitNotDecayed {
                hit,
                t_s,
                output,
                ratio,
            } => write!(
                f,
                "hit {hit} (at {t_s:.4} s): the response of output {} (in the order of the \
                 outputs) has not decayed by the end of its record (its last 5 % at {:.0} % of \
                 its peak); the exponential window forces it and its damping is removed from \
                 every ζ, but a longer record between hits would need less of it",
                output + 1,
                100.0 * ratio
            ),
            Warning::LowCoherence {
                median_coherence,
                threshold,
            } => write!(
                f,
                "median coherence {median_coherence:.3} is below {threshold}: the FRF is \
                 dominated by noise; raise the excitation level or average longer"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sweep_rate_is_said_in_its_own_unit_only_when_that_differs() {
        let warning = |unit| Warning::SweepTooFast {
            f_hz: 5.14,
            zeta: 0.011,
            rate_hz_per_s: 0.05,
            max_rate_hz_per_s: 0.0427,
            max_rate_own: if unit == "Hz/s" { 0.0427 } else { 0.012 },
            unit,
        };
        let linear = warning("Hz/s").to_string();
        assert!(
            linear.ends_with("sweep at most 0.0427 Hz/s there"),
            "{linear}"
        );
        let log = warning("octaves/s").to_string();
        assert!(
            log.ends_with("0.0427 Hz/s there (0.0120 octaves/s)"),
            "{log}"
        );
    }
}

//! The sensor model: accelerometer roll-off, noise, clipping and ADC quantisation.

use crate::error::{Error, Result};
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::f64::consts::{PI, SQRT_2};

/// What the sensors and the acquisition do to a clean signal, in this order: roll-off and
/// sampling delay, noise, clipping, quantisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Noise RMS as a signal-to-noise ratio in dB relative to the channel's clean RMS (after
    /// the roll-off): σ = RMS·10^(−snr/20). A channel whose clean signal is zero (the fixed
    /// base of a free decay) takes its σ from the strongest channel of the same call.
    pub snr_db: Option<f64>,
    /// Absolute noise RMS in the signal's units, for every channel (instead of `snr_db`).
    pub noise_rms: Option<f64>,
    /// Corner of the 2nd-order Butterworth high-pass, Hz; 0 switches it off.
    pub rolloff_hz: f64,
    /// ADC resolution, bits (2..=32): full scale is 2^(bits−1) − 1 counts.
    pub adc_bits: u32,
    /// Full scale as a multiple of the channel's peak (>= 1).
    pub headroom: f64,
    /// Clip at this fraction of the peak (0, 1]: the ADC rails sit there and the signal is
    /// clamped to them (`headroom` is then unused).
    pub clip_fraction: Option<f64>,
    /// Per channel (in the order of the signals measured), the instant each is sampled after the
    /// true time, s: the record is x(t − τ), its spectrum times e^{−iωτ} (a DAQ's
    /// channel-to-channel skew). Empty or shorter: 0 for the channels not given.
    pub delays_s: Vec<f64>,
    /// Per channel (in the order of the signals measured), a white-noise floor as a one-sided
    /// amplitude spectral density in the signal's unit per √Hz, σ = ASD·√(f_s/2), replacing
    /// `snr_db` and `noise_rms` for that channel. Empty or shorter, or `None`: those rules.
    pub noise_asd: Vec<Option<f64>>,
}

impl Default for Sensor {
    fn default() -> Self {
        Self {
            snr_db: None,
            noise_rms: None,
            rolloff_hz: 0.0,
            adc_bits: 24,
            headroom: 1.25,
            clip_fraction: None,
            delays_s: Vec::new(),
            noise_asd: Vec::new(),
        }
    }
}

/// Skews for [`Sensor::delays_s`]: channel c's drawn from N(0, `std_s[c]`²) when it has one (in
/// channel order, from a generator seeded by `seed`), 0 otherwise.
pub fn drawn_delays(std_s: &[Option<f64>], seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    std_s
        .iter()
        .map(|s| match s {
            Some(std) => {
                let z: f64 = rng.sample(StandardNormal);
                z * std
            }
            None => 0.0,
        })
        .collect()
}

/// Measured channels: counts and the scale that maps them back to the signal's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// `[channel][sample]` ADC counts.
    pub counts: Vec<Vec<i32>>,
    /// Signal units per count, per channel.
    pub scale: Vec<f64>,
    /// RMS of the clean signal after the roll-off, per channel.
    pub clean_rms: Vec<f64>,
    /// The noise σ used, per channel.
    pub noise_rms: Vec<f64>,
}

/// Applies `sensor` to every `clean` channel sampled at `sample_rate_hz`.
///
/// `periodic` says the signals are periodic over the record (the roll-off is then applied
/// circularly, exactly); otherwise they are zero before the record and zero-padded by
/// max(N, 40/(2π f_c)·fs) samples, so the filter sees them start from rest. `seed` and `stream`
/// select the noise (see the module docs).
pub fn measure(
    clean: &[Vec<f64>],
    sample_rate_hz: f64,
    periodic: bool,
    sensor: &Sensor,
    seed: u64,
    stream: u64,
) -> Result<Measured> {
    let fs = Error::positive("sensor: sample_rate_hz", sample_rate_hz)?;
    check(sensor)?;
    let filtered: Vec<Vec<f64>> = clean
        .iter()
        .enumerate()
        .map(|(c, x)| {
            let delay = sensor.delays_s.get(c).copied().unwrap_or(0.0);
            filter(x, fs, sensor.rolloff_hz, delay, periodic)
        })
        .collect();
    let clean_rms: Vec<f64> = filtered.iter().map(|x| rms(x)).collect();
    let loudest = clean_rms.iter().copied().fold(0.0, f64::max);
    let mut out = Measured {
        counts: Vec::with_capacity(clean.len()),
        scale: Vec::with_capacity(clean.len()),
        clean_rms: clean_rms.clone(),
        noise_rms: Vec::with_capacity(clean.len()),
    };
    for (c, mut x) in filtered.into_iter().enumerate() {
        let by_level = || match (sensor.snr_db, sensor.noise_rms) {
            (_, Some(s)) => s,
            (Some(db), None) => {
                let reference = if clean_rms[c] > 0.0 {
                    clean_rms[c]
                } else {
                    loudest
                };
                reference * 10f64.powf(-db / 20.0)
            }
            (None, None) => 0.0,
        };
        let sigma = match sensor.noise_asd.get(c).copied().flatten() {
            Some(asd) => asd * (fs / 2.0).sqrt(),
            None => by_level(),
        };
        if sigma > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream((stream << 16) | c as u64);
            for v in &mut x {
                let e: f64 = rng.sample(StandardNormal);
                *v += sigma * e;
            }
        }
        let peak = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let full_scale = match sensor.clip_fraction {
            Some(f) => f * peak,
            None => sensor.headroom * peak,
        };
        let max_count = (2f64).powi(sensor.adc_bits as i32 - 1) - 1.0;
        let scale = if full_scale > 0.0 {
            full_scale / max_count
        } else {
            1.0
        };
        let counts = x
            .iter()
            .map(|v| {
                (v.clamp(-full_scale, full_scale) / scale)
                    .round()
                    .clamp(-max_count, max_count) as i32
            })
            .collect();
        out.counts.push(counts);
        out.scale.push(scale);
        out.noise_rms.push(sigma);
    }
    Ok(out)
}

fn check(s: &Sensor) -> Result<()> {
    if s.snr_db.is_some() && s.noise_rms.is_some() {
        return Err(Error::Unsupported {
            part: "sensor".into(),
            reason: "give snr_db or noise_rms, not both".into(),
        });
    }
    if let Some(db) = s.snr_db
        && !db.is_finite()
    {
        return Err(Error::InvalidValue {
            what: "sensor: snr_db".into(),
            expected: "a finite number".into(),
            got: db,
        });
    }
    if let Some(r) = s.noise_rms {
        Error::non_negative("sensor: noise_rms", r)?;
    }
    for (c, a) in s.noise_asd.iter().enumerate() {
        if let Some(a) = a {
            Error::positive(format!("sensor: noise_asd of channel {c}"), *a)?;
        }
    }
    Error::non_negative("sensor: rolloff_hz", s.rolloff_hz)?;
    if let Some(&d) = s.delays_s.iter().find(|d| !d.is_finite()) {
        return Err(Error::InvalidValue {
            what: "sensor: delays_s".into(),
            expected: "finite delays".into(),
            got: d,
        });
    }
    if !(2..=32).contains(&s.adc_bits) {
        return Err(Error::InvalidValue {
            what: "sensor: adc_bits".into(),
            expected: "2..=32".into(),
            got: f64::from(s.adc_bits),
        });
    }
    if !(s.headroom >= 1.0 && s.headroom.is_finite()) {
        return Err(Error::InvalidValue {
            what: "sensor: headroom".into(),
            expected: ">= 1".into(),
            got: s.headroom,
        });
    }
    if let Some(f) = s.clip_fraction
        && !(f > 0.0 && f <= 1.0)
    {
        return Err(Error::InvalidValue {
            what: "sensor: clip_fraction".into(),
            expected: "in (0, 1]".into(),
            got: f,
        });
    }
    Ok(())
}

fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// The 2nd-order Butterworth high-pass s²/(s² + √2ω_c s + ω_c²), applied by DFT.
#[cfg(test)]
pub(crate) fn rolloff(x: &[f64], fs: f64, corner_hz: f64, periodic: bool) -> Vec<f64> {
    filter(x, fs, corner_hz, 0.0, periodic)
}

/// The roll-off ([`rolloff`], `corner_hz` 0: none) and a delay of `delay_s` (e^{−iωτ}), applied
/// by DFT: circularly for a periodic record, else on the record padded with zeros.
fn filter(x: &[f64], fs: f64, corner_hz: f64, delay_s: f64, periodic: bool) -> Vec<f64> {
    if (corner_hz <= 0.0 && delay_s == 0.0) || x.is_empty() {
        return x.to_vec();
    }
    let wc = 2.0 * PI * corner_hz;
    let mut n = x.len();
    if !periodic {
        let settle = if corner_hz > 0.0 {
            (40.0 / wc * fs).ceil() as usize
        } else {
            0
        };
        n += x.len().max(settle);
        n += n % 2;
    }
    let mut spec = dsp::rfft(x, n);
    let n_bins = spec.len();
    for (k, v) in spec.iter_mut().enumerate() {
        let w = 2.0 * PI * k as f64 * fs / n as f64;
        let s = Complex64::new(0.0, w);
        if corner_hz > 0.0 {
            *v *= s * s / (s * s + SQRT_2 * wc * s + wc * wc);
        }
        *v *= Complex64::from_polar(1.0, -w * delay_s);
    }
    if corner_hz > 0.0 {
        spec[0] = Complex64::new(0.0, 0.0);
    }
    if n.is_multiple_of(2) {
        spec[n_bins - 1].im = 0.0;
    }
    let mut out = dsp::irfft(spec, n);
    out.truncate(x.len());
    out
}

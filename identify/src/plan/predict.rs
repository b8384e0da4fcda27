//! The FRFs a planned band gives, with their expected random errors (module docs of `plan`).

use super::design::BandDesign;
use crate::error::{Error, Result};
use crate::model::{Model, window_omega};
use crate::quantity::{ChannelMap, channel_frfs};
use dsp::ChannelNoise;
use dsp::{AveragedFrf, Complex64, FrfEstimate, Measurement, Method, RunFrfs};

/// The run `band` gives `model` as the channels of `maps` measure it, with the noise of `noise`:
/// per output, the noise-free averaged-spectra FRF with its expected random error and input
/// share, and the expected auto- and cross-spectra of one period (unnormalised DFT units), from
/// which the coherence and the H1 estimate follow. Lines outside the band carry no estimate.
pub fn predicted_run(
    model: &dyn Model,
    maps: &[ChannelMap],
    band: &BandDesign,
    noise: &ChannelNoise,
) -> Result<RunFrfs> {
    band.validate()?;
    if noise.output_asd.len() != maps.len() {
        return Err(Error::Dimension {
            what: "planned noise: output_asd".into(),
            expected: format!("one per output channel ({})", maps.len()),
            got: noise.output_asd.len().to_string(),
        });
    }
    Error::positive("planned noise: input_asd", noise.input_asd)?;
    for (j, &a) in noise.output_asd.iter().enumerate() {
        Error::positive(format!("planned noise: output_asd[{j}]"), a)?;
    }
    let fs = band.sample_rate_hz;
    let signal = band.signal()?;
    let n = signal.len();
    let x = dsp::rfft(&signal, n);
    let df = fs / n as f64;
    let f_hz: Vec<f64> = (0..x.len()).map(|k| k as f64 * df).collect();
    // The lines the excitation drives: inside its band, with energy.
    let excited: Vec<usize> = (0..x.len())
        .filter(|&k| f_hz[k] >= band.band_hz.0 && f_hz[k] <= band.band_hz.1 && x[k].norm() > 0.0)
        .collect();
    let omega: Vec<Complex64> = excited
        .iter()
        .map(|&k| window_omega(f_hz[k], 0.0))
        .collect();
    let h = channel_frfs(model, maps, &omega)?;
    let m = band.averaged_periods();
    let vx = n as f64 * ChannelNoise::variance(noise.input_asd, fs);
    let frfs = h
        .iter()
        .zip(&noise.output_asd)
        .map(|(h, &asd)| {
            let vy = n as f64 * ChannelNoise::variance(asd, fs);
            line_estimates(&f_hz, &x, &excited, h, vx, vy, m, n)
        })
        .collect();
    Ok(RunFrfs {
        name: band.name.clone(),
        band_hz: band.band_hz,
        sample_rate_hz: fs,
        n_samples: (n * band.periods) as u64,
        frfs,
        excitation: None,
        distortion: None,
        sweep: None,
        hits: Vec::new(),
        warnings: Vec::new(),
    })
}

/// One output's [`FrfEstimate`] at the `excited` lines (H there is `h`, in order); every other
/// line is empty (NaN H, infinite error, zero coherence). `vx`, `vy`: the noise variance of one
/// DFT coefficient of the input and the output; `m` periods averaged of `n` samples.
///
/// The averaged-spectra estimate is `dsp`'s own ([`AveragedFrf::from_moments`]) on the moments
/// whose sample (co)variances are the expected ones: X̄ = X, Ȳ = H·X and the mean auto-spectra
/// |X|² + vx·(m − 1)/m, |Y|² + vy·(m − 1)/m (the estimator rescales by m/(m − 1)); the coherence
/// and H1 come from the expected auto-spectra |X|² + vx, |Y|² + vy ([`FrfEstimate::from_spectra`]).
#[allow(clippy::too_many_arguments)]
fn line_estimates(
    f_hz: &[f64],
    x: &[Complex64],
    excited: &[usize],
    h: &[Complex64],
    vx: f64,
    vy: f64,
    m: usize,
    n: usize,
) -> FrfEstimate {
    let len = f_hz.len();
    let zero = Complex64::new(0.0, 0.0);
    let mut y = vec![zero; len];
    for (&k, &hk) in excited.iter().zip(h) {
        y[k] = hk * x[k];
    }
    let excited_line = |k: usize| excited.binary_search(&k).is_ok();
    let sample = (m as f64 - 1.0) / m as f64;
    let mut sxx_mean = vec![0.0; len];
    let mut syy_mean = vec![0.0; len];
    let mut sxy = vec![zero; len];
    let mut sxx = vec![0.0; len];
    let mut syy = vec![0.0; len];
    for k in 0..len {
        if excited_line(k) {
            sxx_mean[k] = x[k].norm_sqr() + vx * sample;
            syy_mean[k] = y[k].norm_sqr() + vy * sample;
            sxy[k] = x[k].conj() * y[k];
            sxx[k] = x[k].norm_sqr() + vx;
            syy[k] = y[k].norm_sqr() + vy;
        }
    }
    let mut xs = x.to_vec();
    for (k, v) in xs.iter_mut().enumerate() {
        if !excited_line(k) {
            *v = zero;
        }
    }
    let averaged = AveragedFrf::from_moments(&xs, &y, &sxx_mean, &syy_mean, &sxy, m);
    FrfEstimate::from_spectra(
        f_hz.to_vec(),
        sxx,
        syy,
        sxy,
        averaged,
        m,
        m as f64,
        Method::Synchronous { period_samples: n },
    )
}

/// The measurement a planned test gives: every band of `bands` predicted ([`predicted_run`])
/// and stitched over `range_hz` as `ident run` stitches measured runs; `outputs` names the
/// output channels, in the order of `maps`.
pub fn predicted_measurement(
    model: &dyn Model,
    maps: &[ChannelMap],
    outputs: Vec<String>,
    bands: &[BandDesign],
    noise: &ChannelNoise,
    range_hz: (f64, f64),
) -> Result<Measurement> {
    let runs = bands
        .iter()
        .map(|b| predicted_run(model, maps, b, noise))
        .collect::<Result<Vec<_>>>()?;
    Measurement::stitch(outputs, runs, range_hz).map_err(|e| Error::Unsupported {
        part: "planned test".into(),
        reason: e.to_string(),
    })
}

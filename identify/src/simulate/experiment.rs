//! One simulated run: the excitation, and the clean signal of every channel of the experiment
//! (steady state through the truth's FRF, or the free decay of its lumped form), in SI units.
//!
//! - A channel on the base of a base-driven model records the base motion (the excitation, in
//!   the channel's quantity); the input channel of a force-driven model records the force.
//! - Every other channel records the response of its dof in its quantity: the steady state
//!   through the truth FRF (every frequency-dependent term included: violin coupling,
//!   continuous links, devices), or the free decay.
//! - Free decays release the truth's lumped form from the static offset of a force on one dof,
//!   base fixed; base channels then record zeros.
//! - Units: the excitation amplitude and the release are SI; a model written in other units
//!   ([`crate::ModelUnits`], the \[NASA\] seeds' inch-pound) has its forces and lengths converted.

use crate::error::{Error, Result};
use crate::mck::Input;
use crate::quantity::Quantity;

use super::decay::{DecayConfig, Release, decay_time_s, free_decay};
use super::steady::{SteadyState, steady_state};
use super::truth::Truth;

/// Decay times of the slowest mode appended to a sweep before the circular DFT.
pub const SWEEP_TAIL_TIME_CONSTANTS: f64 = 10.0;

/// The most samples one simulated run records per channel (2^27: seven hours at 5 kHz); a
/// simulation spec asking for more is refused, and a test plan gives no band more.
pub const MAX_RUN_SAMPLES: usize = 1 << 27;

/// What excites a simulated run.
#[derive(Debug, Clone, PartialEq)]
pub enum SimExcitation {
    /// A periodic chirp; with `band_limited`, no energy outside its band
    /// ([`dsp::BandLimitedChirp`]).
    Chirp {
        /// The chirp.
        chirp: dsp::PeriodicChirp,
        /// Whether the lines of one period outside the band are zeroed.
        band_limited: bool,
    },
    /// A periodic multisine.
    Multisine(dsp::Multisine),
    /// Band-limited noise (periodic over the record).
    Noise(dsp::BandNoise),
    /// A logarithmic sine sweep, followed by silence.
    Sweep(dsp::LogSweep),
    /// A free decay.
    Decay {
        /// The dof held before the release.
        dof: usize,
        /// What holds it.
        hold: Hold,
        /// Length of the record, s.
        duration_s: f64,
    },
}

/// What holds a body before a free decay, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hold {
    /// A static force, N.
    Force(f64),
    /// A static offset of the dof, m.
    Displacement(f64),
}

impl SimExcitation {
    /// Whether the excitation is periodic over the record (a chirp of whole periods, circular
    /// noise), which the sensor model's roll-off can then treat circularly.
    pub fn is_periodic(&self) -> bool {
        matches!(
            self,
            SimExcitation::Chirp { .. } | SimExcitation::Multisine(_) | SimExcitation::Noise(_)
        )
    }
}

/// What a channel records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelSource {
    /// The excitation itself (base motion or force).
    Excitation,
    /// The response of a dof (an index into the model's dofs), in a quantity.
    Dof(usize, Quantity),
}

/// The clean signal of every channel of `sources` (in that order), SI units, of a run of
/// `excitation` at `sample_rate_hz`; `input` is the input channel's quantity.
pub fn simulate_run(
    truth: &Truth,
    sources: &[ChannelSource],
    input: Quantity,
    excitation: &SimExcitation,
    sample_rate_hz: f64,
) -> Result<Vec<Vec<f64>>> {
    let mck = truth.model.mck()?;
    let force_driven = matches!(mck.input, Input::Force { .. });
    let fs = sample_rate_hz;
    let units = truth.units;
    let (signal, tail_s) = match excitation {
        SimExcitation::Chirp {
            chirp,
            band_limited: true,
        } => (
            dsp::generate(&dsp::BandLimitedChirp { chirp: *chirp })?,
            None,
        ),
        SimExcitation::Chirp { chirp, .. } => (dsp::generate(chirp)?, None),
        SimExcitation::Multisine(m) => (dsp::generate(m)?, None),
        SimExcitation::Noise(n) => (dsp::generate(n)?, None),
        SimExcitation::Sweep(s) => (
            dsp::generate(s)?,
            Some(decay_time_s(&mck, SWEEP_TAIL_TIME_CONSTANTS)?),
        ),
        SimExcitation::Decay {
            dof,
            hold,
            duration_s,
        } => {
            let release = match *hold {
                Hold::Force(f) => Release::Force {
                    dof: *dof,
                    force: f * units.force_per_n,
                },
                Hold::Displacement(d) => Release::Displacement {
                    dof: *dof,
                    displacement: d * units.length_per_m,
                },
            };
            let decay = free_decay(
                &mck,
                &DecayConfig {
                    sample_rate_hz: fs,
                    n_samples: (duration_s * fs).round() as usize,
                    release,
                },
            )?;
            let n = decay.displacement[0].len();
            return Ok(sources
                .iter()
                .map(|s| match s {
                    ChannelSource::Excitation => vec![0.0; n],
                    ChannelSource::Dof(d, q) => {
                        let x = match q {
                            Quantity::Displacement => &decay.displacement[*d],
                            Quantity::Velocity => &decay.velocity[*d],
                            _ => &decay.acceleration[*d],
                        };
                        x.iter().map(|v| v / units.length_per_m).collect()
                    }
                })
                .collect());
        }
    };
    // A force-driven model's FRF is per force; a base-driven one's per base motion in the input
    // channel's quantity.
    let input = if input.is_motion() {
        input
    } else {
        Quantity::Acceleration
    };
    let outputs = truth.model.outputs();
    let mut out = Vec::with_capacity(sources.len());
    for s in sources {
        match s {
            ChannelSource::Excitation => out.push(signal.clone()),
            ChannelSource::Dof(d, q) => {
                let order = if force_driven {
                    q.derivative_order()
                } else {
                    q.derivative_order() - input.derivative_order()
                };
                let o = outputs
                    .iter()
                    .position(|o| o == d)
                    .ok_or_else(|| Error::UnknownName {
                        kind: "output dof".into(),
                        name: d.to_string(),
                        valid: truth.model.output_names().join(", "),
                    })?;
                let config = SteadyState {
                    sample_rate_hz: fs,
                    tail_s,
                    derivative_order: order,
                };
                // Force input: SI force to model units in, model lengths to SI out.
                let gain = if force_driven {
                    units.force_per_n / units.length_per_m
                } else {
                    1.0
                };
                let mut y = steady_state(truth.model.as_ref(), &signal, &config)?.swap_remove(o);
                y.iter_mut().for_each(|v| *v *= gain);
                out.push(y);
            }
        }
    }
    Ok(out)
}

use serde::{Deserialize, Serialize};

use crate::Summary;

/// Everything `report.html` shows: the summary plus the curves behind the plots.
///
/// The caller fills every field from its results; the report formats them and computes nothing
/// but the plotting transforms (|H| in dB, phase in degrees) and the relative differences shown
/// in the mode table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportData {
    /// The `summary.json` contents: the tables, the warnings and the verdict come from it.
    pub summary: Summary,
    /// The version of the program that produced the results (e.g. `ident 0.1.0`).
    pub version: String,
    /// What was run.
    pub header: ExperimentHeader,
    /// One entry per output channel: the Bode and coherence plots.
    pub channels: Vec<ChannelPlot>,
    /// One entry per analysed free decay: the time history and ζ versus amplitude.
    pub decays: Vec<DecayPlot>,
    /// The stabilisation diagram of the nonparametric estimate, every order of every band
    /// (`band_hz` of each order says which; one figure per band).
    #[serde(default)]
    pub stabilisation: Vec<identify::StabilisationOrder>,
    /// One entry per output of every run with a sparse periodic excitation: its output at
    /// the excited and the detection lines, and the noise.
    #[serde(default)]
    pub distortion: Vec<DistortionPlot>,
}

/// One output's spectrum over a sparse periodic run's band, relative to its mean power at the
/// excited lines (`dsp::NonlinearDistortion`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DistortionPlot {
    /// The run name.
    pub run: String,
    /// The output channel.
    pub channel: String,
    /// The lines, Hz.
    pub f_hz: Vec<f64>,
    /// What each line is.
    pub class: Vec<dsp::LineClass>,
    /// |Ȳ|² at each line, dB relative to the mean over the excited lines.
    pub level_db: Vec<f64>,
    /// The noise σ² of Ȳ at each line, on the same scale.
    pub noise_db: Vec<f64>,
}

impl DistortionPlot {
    /// The plots of every output of `d`, a distortion found in run `run`.
    pub fn of(run: &str, d: &dsp::NonlinearDistortion) -> Vec<DistortionPlot> {
        d.channels
            .iter()
            .map(|c| {
                let db = |v: &[f64]| -> Vec<f64> {
                    v.iter()
                        .map(|p| 10.0 * (p / c.output_power).log10())
                        .collect()
                };
                DistortionPlot {
                    run: run.to_string(),
                    channel: c.channel.clone(),
                    f_hz: d.f_hz.clone(),
                    class: d.class.clone(),
                    level_db: db(&c.power),
                    noise_db: db(&c.noise),
                }
            })
            .collect()
    }
}

/// The experiment header: what was run, and on what.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExperimentHeader {
    /// The experiment description from `experiment.toml` (may be empty).
    pub description: String,
    /// The input (reference) channel of every FRF.
    pub input_channel: String,
    /// The runs, in the order they were analysed.
    pub runs: Vec<RunHeader>,
}

/// One run of the experiment header.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunHeader {
    /// The run name.
    pub name: String,
    /// The run kind as written in `experiment.toml` (`periodic-chirp`, `noise`, `sweep`, `free-decay`).
    pub kind: String,
    /// Excitation band `[low, high]`, Hz; `None` for free decays or when not given.
    pub band_hz: Option<[f64; 2]>,
    /// Duration of the recording, s.
    pub duration_s: f64,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The channels recorded, in storage order.
    pub channels: Vec<String>,
}

/// The plots of one output channel: Bode magnitude and phase, and coherence.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChannelPlot {
    /// The output channel.
    pub channel: String,
    /// The measured (stitched) FRF.
    pub measured: MeasuredCurve,
    /// The FRF of the nominal (design) model at the measured lines or on its own grid.
    pub predicted: Option<ModelCurve>,
    /// The FRF of the fitted model.
    pub fitted: Option<ModelCurve>,
    /// The FRF rebuilt from the measured modes and residual terms (the modal synthesis).
    #[serde(default)]
    pub synthesized: Option<ModelCurve>,
    /// Natural frequencies of the predicted model, Hz (vertical markers).
    pub modes_pred_hz: Vec<f64>,
    /// Natural frequencies of the fitted model, Hz (vertical markers).
    pub modes_fit_hz: Vec<f64>,
    /// Measured violin-mode frequencies, Hz (markers at the top of the magnitude plot).
    pub violin_hz: Vec<f64>,
    /// Whether some of the lines were measured through an exponential window (impact bands):
    /// there the model curves are the models at ω − iσ, as the measured FRF is, not their
    /// steady state.
    #[serde(default)]
    pub models_through_window: bool,
}

/// A measured FRF: one value per frequency line.
///
/// All per-line vectors have the length of `f_hz`. `re`/`im` are H1 (output over input, in the
/// calibrated units of each channel), `rel_err` the normalised random error ε of |H| (the plot shows
/// |H|·(1 ± ε)), `coherence` γ² in [0, 1].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeasuredCurve {
    /// Frequency lines, Hz (increasing).
    pub f_hz: Vec<f64>,
    /// Real part of H.
    pub re: Vec<f64>,
    /// Imaginary part of H.
    pub im: Vec<f64>,
    /// Normalised random error ε of |H|.
    pub rel_err: Vec<f64>,
    /// Ordinary coherence γ².
    pub coherence: Vec<f64>,
    /// The band (run) names that were stitched, in legend order.
    pub bands: Vec<String>,
    /// For each line, the index into `bands` of the band that dominates it.
    pub band_of_line: Vec<usize>,
}

/// A model FRF: one value per frequency line.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelCurve {
    /// Frequency lines, Hz (increasing).
    pub f_hz: Vec<f64>,
    /// Real part of H.
    pub re: Vec<f64>,
    /// Imaginary part of H.
    pub im: Vec<f64>,
}

/// The plots of one free decay.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DecayPlot {
    /// The run name.
    pub run: String,
    /// The channel analysed.
    pub channel: String,
    /// Damped frequency of the mode analysed, Hz (a channel may hold several modes).
    pub f_hz: Option<f64>,
    /// Time of each sample, s.
    pub t_s: Vec<f64>,
    /// The (band-passed) response, in the channel's unit.
    pub x: Vec<f64>,
    /// Time of each envelope point, s.
    pub envelope_t_s: Vec<f64>,
    /// The fitted envelope (drawn as ± envelope).
    pub envelope: Vec<f64>,
    /// Damping ratio against amplitude: `(amplitude, zeta)` pairs, amplitude in the channel's unit.
    pub zeta_vs_amplitude: Vec<(f64, f64)>,
    /// The damping ratio by each estimator.
    pub estimates: Vec<DecayEstimateRow>,
}

/// The damping ratio of one decay by one estimator.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DecayEstimateRow {
    /// The estimator (e.g. `log-decrement`, `hilbert-envelope`, `damped-sine`).
    pub method: String,
    /// Damping ratio; `None` when the estimator failed.
    pub zeta: Option<f64>,
    /// One standard deviation of `zeta`.
    pub zeta_std: Option<f64>,
    /// Whether the estimate passed the estimator's quality checks.
    pub passed: bool,
}

/// One channel of one run as a decimated time series (`recording.rrd`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    /// The run.
    pub run: String,
    /// The channel.
    pub channel: String,
    /// Seconds from the run's first sample.
    pub t_s: Vec<f64>,
    /// The samples at `t_s`, in the channel's unit.
    pub x: Vec<f64>,
}

//! Nonparametric modal estimation from measured FRFs.
//!
//! The frequencies and damping ratios of the measured peaks are estimated independently of any
//! physical model, by a least-squares complex-frequency (LSCF, "poly-reference LSCF" / PolyMAX
//! family) common-denominator fit with automatic pole selection by stabilisation across model
//! orders. These give `f_meas_hz` / `zeta_meas`.
//!
//! # Model and basis
//!
//! Every output `o` shares one denominator:
//!
//! ```text
//! H_o(ω) ≈ N_o(z) / A(z),   N_o(z) = Σ_j β_oj z^j,   A(z) = Σ_j α_j z^j,   z = exp(iωΔt)
//! ```
//!
//! with real coefficients (Guillaume et al., "A poly-reference implementation of the
//! least-squares complex frequency-domain estimator", IMAC 2003; Peeters et al., "The PolyMAX
//! frequency-domain method: a new standard for modal parameter estimation?", Shock and
//! Vibration 11, 2004). The basis is normalised to the analysed band: `Δt = 1 / (2 f_max)` where
//! `f_max` is the top of the band, never a sampling rate, so the band always covers the upper half
//! of the unit circle and a 0.27 Hz mode on a 0.05–5 Hz band is as well conditioned as a 141 Hz
//! mode on a 5–400 Hz band. A root `z_r` of `A` gives the continuous pole `λ_r = ln(z_r) / Δt`,
//! and, with the convention of the rest of the crate, `f = Im λ / 2π` (damped frequency) and
//! `ζ = −Re λ / |λ|`.
//!
//! # Normal equations
//!
//! The equation error `ε_o(ω_k) = w_o(ω_k) (N_o(z_k) − H_o(ω_k) A(z_k))` is minimised in least
//! squares. With `R_o = Re(Γ_oᴴ Γ_o)`, `S_o = Re(Γ_oᴴ Υ_o)`, `T_o = Re(Υ_oᴴ Υ_o)`
//! (`Γ_o[k, j] = w z_k^j`, `Υ_o[k, j] = −w H_o z_k^j`), the numerator coefficients are eliminated
//! and the reduced normal equations
//!
//! ```text
//! M α = 0,   M = Σ_o (T_o − S_oᵀ R_o⁻¹ S_o)
//! ```
//!
//! are solved with the constraint `α_n = 1`. All three blocks are Toeplitz (their entries depend on
//! `j − i` only), so the sums over the frequency lines are computed once for the highest order and
//! every lower order uses leading sub-blocks.
//!
//! The equation error weights a line by `w |A(z)|` in terms of the output error `Ĥ − H`, and
//! `|A| ≈ |N|/|H|` is small at the resonances. To weight the output error by `1/σ`, LSCF therefore
//! uses `w = |H|/σ` (the per-line signal-to-noise ratio) when weights `1/σ` are given (normally
//! from the random error of H1); weighting the equation error by `1/σ` itself would push the fit
//! toward the antiresonances and the roll-off, and lose sharp peaks. Without weights each output
//! is scaled to unit RMS magnitude so that every output counts equally. The residue fit and the
//! nonlinear refinement are output-error fits and use `1/σ` directly.
//!
//! The `|H|/σ` weighting is only as good as σ. [`LscfWeighting::PerOutput`] keeps the
//! unit-RMS scaling of each output for the LSCF equation error even when σ is given (σ still
//! weights the residue fit and the refinement): for FRFs whose σ is not the scatter of many
//! averages. A sweep's σ comes from the residual of its deconvolution, which is concentrated
//! where the structure responds nonlinearly (on the F-16 sweep it is 3–6 times larger around the
//! nonlinear torsion mode than elsewhere), and `|H|/σ` then silences a linear mode beside it; an
//! impact test's σ is the scatter of a few hits (three hits: σ itself uncertain by about 50 %).
//!
//! # Model order
//!
//! A common denominator needs two poles per mode and a margin for the noise and for what lies
//! outside the band. The highest order evaluated is [`PolesConfig::max_order`], raised for a
//! band dense with modes to [`PolesConfig::order_per_peak`] times the number of peaks of the
//! summed `|H|` with a prominence of at least [`PolesConfig::peak_prominence_db`] that stand
//! ten times above σ on some output (given weights only: noise alone has peaks of any
//! prominence between its deep minima) (at most
//! [`PolesConfig::max_order_limit`], and at most a quarter of the band's lines); the step between
//! orders grows with it, so that as many orders are evaluated as `min_order..=max_order` in
//! steps of `order_step` give. The hammer test of a lab structure (19 such peaks in 70–7025 Hz)
//! is evaluated up to order 114 instead of 40: at order 40 two of its modes, 810 and 851 Hz,
//! were missing, and the 900 Hz mode, absorbing a weak neighbour at 906 Hz, had a damping ratio
//! 25 % low.
//!
//! # Automatic pole selection
//!
//! For every model order `n` (from [`PolesConfig::min_order`] to [`PolesConfig::max_order`] in
//! steps of [`PolesConfig::order_step`]) the poles with `0 < ζ < ζ_max` (default 0.5) inside the
//! band are compared with the nearest pole of the previous order:
//! - *stable in f* when `|Δf| / f < 1 %` ([`PolesConfig::stable_df_rel`]),
//! - *stable in ζ* when `|Δζ| / ζ < 30 %` ([`PolesConfig::stable_dzeta_rel`]),
//! - *stable in shape* when the modal assurance criterion of their shapes is at least 0.85
//!   ([`PolesConfig::stable_mac`]). A pole's shape is the numerators at its root, `N_o(z_r)`
//!   over the outputs, with `β_o = −R_o⁻¹ S_o α` (the coefficients the reduced equations
//!   eliminated): the residues up to the factor `1/A'(z_r)` that the outputs share.
//!
//! Poles stable in all three are clustered across orders, from the highest order down so that
//! the low orders, where close modes are still one pole, do not seed the clusters (a cluster
//! takes at most one pole per order, the nearest of those within
//! [`PolesConfig::cluster_df_rel`] in f and [`PolesConfig::cluster_dzeta_rel`] in ζ of the
//! cluster's median). A cluster that holds poles in fewer than
//! [`PolesConfig::min_stable_fraction`] (default 20 %) of the evaluated orders is rejected, and
//! so is one whose frequencies scatter by more than [`PolesConfig::max_drift`] of its
//! half-power half-bandwidth `ζ f` (or of the line spacing, when wider; a `drifting-pole`
//! warning names it): a mode's estimates scatter far less than its width, a pole at a band edge
//! standing for what lies outside wanders across it. Every other cluster becomes one physical
//! pole with the median frequency and damping of its members, if its term in the pole-residue
//! fit stands above the fit's noise ([`PolesConfig::min_significance`]; a `weak-pole` warning
//! names the others). The tolerances are those of measured data: the modes of the F-16 ground
//! vibration test (about ten modes in 2–15 Hz, a nonlinear wing-to-payload joint) wander by up
//! to 1 % in f and 30 % in ζ between orders at the higher excitation level, their shapes reach
//! MAC 0.87–0.999 between orders, and they are stable in only 4 to 15 of the orders 2…40, where
//! pure noise gives stable poles too (in up to 5 of them); what tells them apart is the size of
//! their terms. An order whose normal equations are singular (more coefficients than the lines
//! determine) ends the order sweep; the orders below it stand.
//!
//! # Residues and refinement
//!
//! The selected poles are then used in the pole-residue model
//!
//! ```text
//! H_o(ω) = Σ_r [ R_or / (iω − λ_r) + R_or* / (iω − λ_r*) ] + U_o − L_o / ω²
//! ```
//!
//! (upper residual `U_o`, lower residual `L_o`, both complex and optional), fitted in weighted
//! linear least squares for the residues `R_or` (the mode shapes). The poles are then refined by a
//! weighted nonlinear least-squares fit of the same model (variable projection: the residues are
//! re-solved at every step, the poles follow Gauss–Newton/Levenberg–Marquardt steps with analytic
//! derivatives), each on the lines around it: `f ± max(k ζ f, m/2 line spacings)` with
//! `k =` [`PolesConfig::refine_window`] (5) and `m =` [`PolesConfig::refine_min_lines`] (16),
//! windows that overlap refined together, with their own residual terms for the modes far away
//! and, held where they are, the other poles whose peaks reach into the window. A whole-band refinement is pulled by whatever the selected poles do not describe (a weak mode
//! the selection missed, nonlinear distortion): on the F-16 it halved or doubled the torsion
//! mode's damping against local fits made by hand. The covariance of the refined poles,
//! `s² (JᵀJ)⁻¹` with `s²` the residual variance per degree of freedom of the window, gives
//! `f_std` and `ζ_std`. The relative RMS misfit of the final model over the band on each output is
//! reported as the reconstruction error. A pole that its refinement takes out of its cluster (out
//! of the band, ζ outside `(0, ζ_max)`, or more than 4 × [`PolesConfig::cluster_df_rel`] off) is
//! held at its stabilisation value and the others refined again with it held, until none leaves
//! (`refinement-held`); a window with fewer data than unknowns or a singular covariance keeps its
//! values (`refinement-failed`); both keep the scatter across orders as their spread.
//!
//! [`peak_pick`] finds local maxima of the summed `|H|` for seeding and for finding peaks that a
//! model does not explain.

mod lscf;
mod peaks;
mod refine;
mod residues;
mod stabilise;
#[cfg(test)]
mod tests;

use num_complex::Complex64;
use serde::{Deserialize, Serialize};

pub use peaks::{Peak, peak_pick};
pub use residues::{ResidueFit, fit_residues};
pub(crate) use stabilise::mac;

/// Errors of the nonparametric modal estimation.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PolesError {
    /// No FRF was given.
    #[error("no FRF given")]
    NoFrf,
    /// An FRF (or its weights) does not have one value per frequency line.
    #[error("output {output}: {what} has {got} values, the frequency grid has {expected}")]
    LengthMismatch {
        /// Output index.
        output: usize,
        /// `"frf"` or `"weights"`.
        what: &'static str,
        /// Number of values found.
        got: usize,
        /// Number of frequency lines.
        expected: usize,
    },
    /// A frequency, FRF value or weight is not finite, or a weight is negative.
    #[error("output {output}, line {line}: invalid {what} value {value}")]
    InvalidValue {
        /// Output index (0 for the frequency grid).
        output: usize,
        /// Line index.
        line: usize,
        /// `"frequency"`, `"frf"` or `"weight"`.
        what: &'static str,
        /// The offending value (modulus for complex values).
        value: f64,
    },
    /// The frequency grid is not strictly increasing or not positive.
    #[error("frequency grid not strictly increasing and positive at line {line} ({f_hz} Hz)")]
    BadGrid {
        /// Line index.
        line: usize,
        /// The frequency found there.
        f_hz: f64,
    },
    /// The band is empty, inverted or holds too few lines.
    #[error("band [{lo_hz}, {hi_hz}] Hz holds {lines} lines, at least {needed} are needed")]
    BandTooSmall {
        /// Lower band edge.
        lo_hz: f64,
        /// Upper band edge.
        hi_hz: f64,
        /// Lines inside the band.
        lines: usize,
        /// Lines needed for the highest model order.
        needed: usize,
    },
    /// The order range is invalid.
    #[error("invalid order range: min {min}, max {max}, step {step}")]
    BadOrders {
        /// Minimum order.
        min: usize,
        /// Maximum order.
        max: usize,
        /// Order step.
        step: usize,
    },
    /// A linear solve failed (singular normal equations).
    #[error("singular normal equations at model order {order}")]
    Singular {
        /// The model order.
        order: usize,
    },
}

/// How the LSCF equation error weights the lines (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LscfWeighting {
    /// `|H|/σ` when weights `1/σ` are given, else each output scaled to unit RMS.
    #[default]
    SignalToNoise,
    /// Each output scaled to unit RMS magnitude, whatever weights are given; the weights still
    /// weight the residue fit and the refinement.
    PerOutput,
}

/// What is known of the FRFs' random errors at each line: the weights `1/σ` and, for
/// period-locked runs, the share of each line's error that the input's noise contributes. That
/// share is the same error in every output of the run at the line (the measured input divides
/// them all), so two outputs' errors correlate there with coefficient `√(q_a q_b)`, rotated by
/// the phase between them; the refinement's covariance counts it (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct LineNoise<'a> {
    /// `1/σ` of each output at each line.
    pub weights: &'a [&'a [f64]],
    /// The input share `q` in [0, 1] of each output at each line (NaN where not known); empty
    /// when not known at all.
    pub input_share: &'a [&'a [f64]],
    /// The run each output's value at each line comes from: errors correlate only within one
    /// run. Empty when `input_share` is.
    pub source: &'a [&'a [usize]],
}

impl<'a> LineNoise<'a> {
    /// Weights `1/σ` alone, the outputs' errors independent.
    pub fn independent(weights: &'a [&'a [f64]]) -> Self {
        LineNoise {
            weights,
            input_share: &[],
            source: &[],
        }
    }
}

/// One frequency segment of [`estimate_poles_over`], with the LSCF weighting of its data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleSegment {
    /// The segment, Hz.
    pub band_hz: (f64, f64),
    /// How the LSCF weights its lines.
    pub lscf_weighting: LscfWeighting,
}

impl From<(f64, f64)> for PoleSegment {
    fn from(band_hz: (f64, f64)) -> Self {
        PoleSegment {
            band_hz,
            lscf_weighting: LscfWeighting::default(),
        }
    }
}

/// Settings of [`estimate_poles`]. `Default` gives the documented values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolesConfig {
    /// Analysed band in Hz; `None` uses the whole grid.
    pub band_hz: Option<(f64, f64)>,
    /// Lowest model order (denominator degree, i.e. number of poles counting conjugates).
    pub min_order: usize,
    /// Highest model order.
    pub max_order: usize,
    /// Order step between consecutive evaluated orders.
    pub order_step: usize,
    /// Orders per peak of the band (default 6): a band with more peaks than
    /// `max_order / order_per_peak` is evaluated to `order_per_peak` times its peaks.
    pub order_per_peak: usize,
    /// The prominence of a peak counted by [`PolesConfig::order_per_peak`], dB (default 10).
    pub peak_prominence_db: f64,
    /// The highest order the peak count may raise the evaluation to (default 160).
    pub max_order_limit: usize,
    /// The weighting of the LSCF equation error (default [`LscfWeighting::SignalToNoise`]).
    pub lscf_weighting: LscfWeighting,
    /// Stability tolerance in frequency, relative (default 0.01).
    pub stable_df_rel: f64,
    /// Stability tolerance in damping ratio, relative (default 0.3).
    pub stable_dzeta_rel: f64,
    /// Stability threshold of the mode shape: the smallest modal assurance criterion between a
    /// pole's shape and that of the nearest pole of the previous order (default 0.85).
    pub stable_mac: f64,
    /// Largest accepted damping ratio (default 0.5); poles with ζ ≤ 0 are always rejected.
    pub zeta_max: f64,
    /// Clustering tolerance in frequency, relative to the cluster median (default 0.01).
    pub cluster_df_rel: f64,
    /// Clustering tolerance in damping ratio, relative to the cluster median (default 0.5).
    pub cluster_dzeta_rel: f64,
    /// The largest scatter of a cluster's frequencies over the orders (scaled median absolute
    /// deviation) in units of its half-power half-bandwidth `ζ f`, or of the line spacing when
    /// that is wider (default 0.5).
    pub max_drift: f64,
    /// Minimum fraction of evaluated orders in which a cluster must hold a stable pole
    /// (default 0.2).
    pub min_stable_fraction: f64,
    /// Include the upper residual `U_o` in the pole-residue model (default true).
    pub upper_residual: bool,
    /// Include the lower residual `−L_o/ω²` in the pole-residue model (default true).
    pub lower_residual: bool,
    /// Refine the selected poles by nonlinear least squares (default true).
    pub refine: bool,
    /// Half-width of the window a pole is refined on, in units of its half-power half-bandwidth
    /// `ζ f` (default 5).
    pub refine_window: f64,
    /// The fewest lines a refinement window spans, at the line spacing of the band (default 16;
    /// fewer at a band edge, at least 4).
    pub refine_min_lines: usize,
    /// The smallest [`ResidueFit::significance`] of a pole reported as a mode: how many times
    /// the RMS noise of the fit its term must reach at its peak (default 1: on pure noise the
    /// poles that pass the stability rules reach at most 0.23 over 40 seeds; the weakest modes
    /// of the F-16 ground test 3, those of the fixtures 3.7 and more).
    pub min_significance: f64,
}

impl Default for PolesConfig {
    fn default() -> Self {
        Self {
            band_hz: None,
            min_order: 2,
            max_order: 40,
            order_step: 2,
            order_per_peak: 6,
            peak_prominence_db: 10.0,
            max_order_limit: 160,
            lscf_weighting: LscfWeighting::SignalToNoise,
            stable_df_rel: 0.01,
            stable_dzeta_rel: 0.3,
            stable_mac: 0.85,
            zeta_max: 0.5,
            cluster_df_rel: 0.01,
            cluster_dzeta_rel: 0.5,
            max_drift: 0.5,
            min_stable_fraction: 0.2,
            upper_residual: true,
            lower_residual: true,
            refine: true,
            refine_window: 5.0,
            refine_min_lines: 16,
            min_significance: 1.0,
        }
    }
}

/// One physical pole selected from the stabilisation diagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicalPole {
    /// Damped natural frequency `Im λ / 2π` in Hz.
    pub f_hz: f64,
    /// Damping ratio `−Re λ / |λ|`.
    pub zeta: f64,
    /// Standard deviation of `f_hz` (from the refinement covariance, else the scatter across
    /// orders); `None` when not available.
    pub f_std: Option<f64>,
    /// Standard deviation of `zeta`, same origin as `f_std`.
    pub zeta_std: Option<f64>,
    /// The continuous-time pole `λ` (rad/s, `Im λ > 0`).
    pub lambda: Complex64,
    /// Number of model orders in which the pole was stable.
    pub stable_orders: usize,
    /// `stable_orders` over the number of evaluated orders.
    pub stable_fraction: f64,
    /// Residue `R_or` of this pole for every output (the complex mode shape).
    pub residues: Vec<Complex64>,
}

/// One pole of one model order in the stabilisation diagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilisationPole {
    /// Damped frequency in Hz.
    pub f_hz: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Frequency within `stable_df_rel` of the nearest pole of the previous order.
    pub stable_f: bool,
    /// Damping within `stable_dzeta_rel` of that same pole.
    pub stable_zeta: bool,
    /// Mode shape (the residues over the outputs) within `stable_mac` of that same pole's, by
    /// the modal assurance criterion.
    pub stable_shape: bool,
}

impl StabilisationPole {
    /// Stable in frequency, damping and shape: what the clusters are made of.
    pub fn is_stable(&self) -> bool {
        self.stable_f && self.stable_zeta && self.stable_shape
    }
}

/// All accepted poles (inside the band, `0 < ζ < ζ_max`) of one model order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilisationOrder {
    /// Model order (denominator degree).
    pub order: usize,
    /// The band of the estimate this order belongs to, Hz (the lowest and highest line of it):
    /// an estimate over several bands or segments has one diagram per band.
    pub band_hz: (f64, f64),
    /// Its poles, sorted by frequency.
    pub poles: Vec<StabilisationPole>,
}

/// A quality problem found during the estimation, returned as a value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolesWarning {
    /// Short machine-readable code, e.g. `"no-stable-pole"`.
    pub code: String,
    /// Human-readable explanation with the facts.
    pub message: String,
    /// The frequency of the pole the warning is about, Hz, when it is about one.
    pub f_hz: Option<f64>,
}

/// Result of [`estimate_poles`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModalEstimate {
    /// Physical poles, sorted by frequency.
    pub poles: Vec<PhysicalPole>,
    /// The stabilisation diagram, one entry per evaluated order.
    pub stabilisation: Vec<StabilisationOrder>,
    /// Relative RMS misfit `‖w (H − Ĥ)‖ / ‖w H‖` of the pole-residue model, per output.
    pub reconstruction_error: Vec<f64>,
    /// The analysed band in Hz.
    pub band_hz: (f64, f64),
    /// Warnings.
    pub warnings: Vec<PolesWarning>,
}

/// Validated data restricted to the analysed band.
pub(crate) struct BandData {
    /// Frequencies in Hz.
    pub f_hz: Vec<f64>,
    /// FRFs, one vector per output.
    pub h: Vec<Vec<Complex64>>,
    /// Output-error weights, one vector per output (`1/σ` as given, else `1/RMS|H_o|`).
    pub w: Vec<Vec<f64>>,
    /// Weights of the LSCF equation error (`|H|/σ` when weights were given, else `w`).
    pub w_lscf: Vec<Vec<f64>>,
    /// Input share of each output's error at each line (NaN where not known); empty when not
    /// known ([`LineNoise::input_share`]).
    pub share: Vec<Vec<f64>>,
    /// The run each output's line comes from; empty with `share`.
    pub source: Vec<Vec<usize>>,
}

impl BandData {
    /// The mean line spacing, Hz (0 for fewer than two lines).
    pub(crate) fn spacing(&self) -> f64 {
        match self.f_hz.len() {
            0 | 1 => 0.0,
            n => (self.f_hz[n - 1] - self.f_hz[0]) / (n - 1) as f64,
        }
    }

    /// The data at the given lines only (the LSCF weights left out: only the output-error fits
    /// use such a subset).
    pub(crate) fn lines(&self, lines: &[usize]) -> BandData {
        let pick = |v: &[f64]| lines.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        BandData {
            f_hz: pick(&self.f_hz),
            h: self
                .h
                .iter()
                .map(|h| lines.iter().map(|&i| h[i]).collect())
                .collect(),
            w: self.w.iter().map(|w| pick(w)).collect(),
            w_lscf: Vec::new(),
            share: self.share.iter().map(|q| pick(q)).collect(),
            source: self
                .source
                .iter()
                .map(|s| lines.iter().map(|&i| s[i]).collect())
                .collect(),
        }
    }
}

/// Checks the inputs and restricts them to the band.
pub(crate) fn band_data(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    noise: Option<&LineNoise>,
    band_hz: Option<(f64, f64)>,
    lscf_weighting: LscfWeighting,
) -> Result<BandData, PolesError> {
    let weights = noise.map(|n| n.weights);
    if frfs.is_empty() {
        return Err(PolesError::NoFrf);
    }
    for (line, &f) in f_hz.iter().enumerate() {
        if !f.is_finite() {
            return Err(PolesError::InvalidValue {
                output: 0,
                line,
                what: "frequency",
                value: f,
            });
        }
        if f <= 0.0 || (line > 0 && f <= f_hz[line - 1]) {
            return Err(PolesError::BadGrid { line, f_hz: f });
        }
    }
    for (o, h) in frfs.iter().enumerate() {
        if h.len() != f_hz.len() {
            return Err(PolesError::LengthMismatch {
                output: o,
                what: "frf",
                got: h.len(),
                expected: f_hz.len(),
            });
        }
        if let Some((line, v)) = h.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(PolesError::InvalidValue {
                output: o,
                line,
                what: "frf",
                value: v.norm(),
            });
        }
    }
    if let Some(ws) = weights {
        if ws.len() != frfs.len() {
            return Err(PolesError::LengthMismatch {
                output: ws.len().min(frfs.len()),
                what: "weights",
                got: ws.len(),
                expected: frfs.len(),
            });
        }
        for (o, w) in ws.iter().enumerate() {
            if w.len() != f_hz.len() {
                return Err(PolesError::LengthMismatch {
                    output: o,
                    what: "weights",
                    got: w.len(),
                    expected: f_hz.len(),
                });
            }
            if let Some((line, &v)) = w
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite() || **v < 0.0)
            {
                return Err(PolesError::InvalidValue {
                    output: o,
                    line,
                    what: "weight",
                    value: v,
                });
            }
        }
    }
    let (share, source) = match noise {
        Some(n) if !n.input_share.is_empty() => {
            check_per_line(
                n.input_share.iter().map(|q| q.len()),
                frfs.len(),
                f_hz.len(),
                "input share",
            )?;
            check_per_line(
                n.source.iter().map(|q| q.len()),
                frfs.len(),
                f_hz.len(),
                "source",
            )?;
            (n.input_share, n.source)
        }
        _ => (&[][..], &[][..]),
    };
    let (lo, hi) = band_hz.unwrap_or((
        f_hz.first().copied().unwrap_or(0.0),
        f_hz.last().copied().unwrap_or(0.0),
    ));
    let idx: Vec<usize> = (0..f_hz.len())
        .filter(|&k| f_hz[k] >= lo && f_hz[k] <= hi)
        .collect();
    let h: Vec<Vec<Complex64>> = frfs
        .iter()
        .map(|h| idx.iter().map(|&k| h[k]).collect())
        .collect();
    let unit_rms = || -> Vec<Vec<f64>> {
        h.iter()
            .map(|h| {
                let rms =
                    (h.iter().map(|v| v.norm_sqr()).sum::<f64>() / h.len().max(1) as f64).sqrt();
                let s = if rms > 0.0 { 1.0 / rms } else { 1.0 };
                vec![s; h.len()]
            })
            .collect()
    };
    let w: Vec<Vec<f64>> = match weights {
        Some(ws) => ws
            .iter()
            .map(|w| idx.iter().map(|&k| w[k]).collect())
            .collect(),
        None => unit_rms(),
    };
    let w_lscf = match (weights, lscf_weighting) {
        (Some(_), LscfWeighting::SignalToNoise) => h
            .iter()
            .zip(&w)
            .map(|(h, w)| h.iter().zip(w).map(|(h, w)| h.norm() * w).collect())
            .collect(),
        (Some(_), LscfWeighting::PerOutput) => unit_rms(),
        (None, _) => w.clone(),
    };
    Ok(BandData {
        f_hz: idx.iter().map(|&k| f_hz[k]).collect(),
        h,
        w,
        w_lscf,
        share: share
            .iter()
            .map(|q| idx.iter().map(|&k| q[k]).collect())
            .collect(),
        source: source
            .iter()
            .map(|s| idx.iter().map(|&k| s[k]).collect())
            .collect(),
    })
}

/// Checks that a per-output, per-line input has one vector per output of one value per line.
fn check_per_line(
    lens: impl ExactSizeIterator<Item = usize>,
    outputs: usize,
    lines: usize,
    what: &'static str,
) -> Result<(), PolesError> {
    if lens.len() != outputs {
        return Err(PolesError::LengthMismatch {
            output: lens.len().min(outputs),
            what,
            got: lens.len(),
            expected: outputs,
        });
    }
    for (o, got) in lens.enumerate() {
        if got != lines {
            return Err(PolesError::LengthMismatch {
                output: o,
                what,
                got,
                expected: lines,
            });
        }
    }
    Ok(())
}

/// Converts a continuous pole to `(f_hz, zeta)` with `f = Im λ / 2π`, `ζ = −Re λ / |λ|`.
pub(crate) fn pole_f_zeta(lambda: Complex64) -> (f64, f64) {
    (
        lambda.im / (2.0 * std::f64::consts::PI),
        -lambda.re / lambda.norm(),
    )
}

/// Converts `(f_hz, zeta)` back to the continuous pole with `Im λ > 0`.
pub(crate) fn pole_from_f_zeta(f_hz: f64, zeta: f64) -> Complex64 {
    let wd = 2.0 * std::f64::consts::PI * f_hz;
    let wn = wd / (1.0 - zeta * zeta).sqrt();
    Complex64::new(-zeta * wn, wd)
}

/// Estimates the physical poles of one or several FRFs (several outputs, one input) on a common
/// frequency grid.
///
/// `f_hz` must be positive and strictly increasing (it may be non-uniform); `frfs[o][k]` is output
/// `o` at line `k`; `weights[o][k]`, when given, weights that line (normally `1/σ` from the random
/// error). See the module documentation for the method and the selection rules.
pub fn estimate_poles(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    weights: Option<&[&[f64]]>,
    cfg: &PolesConfig,
) -> Result<ModalEstimate, PolesError> {
    estimate_with(
        f_hz,
        frfs,
        weights.map(LineNoise::independent).as_ref(),
        cfg,
    )
}

/// [`estimate_poles`] with what is known of the lines' errors.
fn estimate_with(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    noise: Option<&LineNoise>,
    cfg: &PolesConfig,
) -> Result<ModalEstimate, PolesError> {
    if cfg.order_step == 0 || cfg.min_order == 0 || cfg.max_order < cfg.min_order {
        return Err(PolesError::BadOrders {
            min: cfg.min_order,
            max: cfg.max_order,
            step: cfg.order_step,
        });
    }
    let data = band_data(f_hz, frfs, noise, cfg.band_hz, cfg.lscf_weighting)?;
    let cfg = &orders_for_peaks(cfg, &data, noise.is_some());
    let n_out = data.h.len();
    let lines = data.f_hz.len();
    let (lo, hi) = cfg.band_hz.unwrap_or((
        data.f_hz.first().copied().unwrap_or(0.0),
        data.f_hz.last().copied().unwrap_or(0.0),
    ));
    let needed = cfg.max_order + 2;
    if lines < needed || hi <= lo {
        return Err(PolesError::BandTooSmall {
            lo_hz: lo,
            hi_hz: hi,
            lines,
            needed,
        });
    }
    let band = (data.f_hz[0], data.f_hz[lines - 1]);
    let orders = lscf::lscf_orders(&data, cfg)?;
    let (stabilisation, clusters) = stabilise::stabilise(&orders, band, cfg);
    let n_orders = orders.len();
    let mut warnings = Vec::new();

    let mut selected: Vec<stabilise::Cluster> = clusters
        .into_iter()
        .filter(|c| c.members.len() as f64 >= cfg.min_stable_fraction * n_orders as f64)
        .collect();
    selected.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
    if selected.is_empty() {
        warnings.push(PolesWarning {
            code: "no-stable-pole".into(),
            f_hz: None,
            message: format!(
                "no pole was stable in at least {:.0} % of the {} orders {}..={} in [{:.4}, {:.4}] Hz",
                100.0 * cfg.min_stable_fraction,
                n_orders,
                cfg.min_order,
                cfg.max_order,
                band.0,
                band.1
            ),
        });
    }
    // A mode's frequency scatters over the orders by much less than its bandwidth (or, for a
    // peak narrower than a line, than the line spacing); a pole that drifts across its own
    // bandwidth (typically one at a band edge standing for what lies outside) is not a mode.
    let spacing = data.spacing();
    selected.retain(|c| {
        let drift = c.f_std / (c.zeta * c.f_hz).max(spacing);
        if drift <= cfg.max_drift {
            return true;
        }
        warnings.push(PolesWarning {
            code: "drifting-pole".into(),
            f_hz: Some(c.f_hz),
            message: format!(
                "a pole near {:.4} Hz (ζ = {:.4}, stable in {} of {} orders) scatters by {:.2} \
                 of its half-power half-bandwidth ζf from order to order (at most {} for a \
                 mode); it is not reported as a mode",
                c.f_hz,
                c.zeta,
                c.members.len(),
                n_orders,
                drift,
                cfg.max_drift
            ),
        });
        false
    });
    let mut lambdas = cluster_poles(&selected);
    let mut fit = residues::fit_band(&data, &lambdas, cfg.upper_residual, cfg.lower_residual);
    // A pole whose term does not stand above the noise of the fit is not a mode: each such pole
    // is named in a warning, and the others are fitted again without it.
    if fit.significance.iter().any(|&s| s < cfg.min_significance) {
        let mut significance = fit.significance.iter();
        selected.retain(|c| {
            let s = *significance.next().expect("one significance per pole");
            if s < cfg.min_significance {
                warnings.push(PolesWarning {
                    code: "weak-pole".into(),
                    f_hz: Some(c.f_hz),
                    message: format!(
                        "a pole at {:.4} Hz (ζ = {:.4}, stable in {} of {} orders) stands only \
                         {s:.1} times above the noise of the fit (at least {} needed); it is not \
                         reported as a mode",
                        c.f_hz,
                        c.zeta,
                        c.members.len(),
                        n_orders,
                        cfg.min_significance
                    ),
                });
            }
            s >= cfg.min_significance
        });
        lambdas = cluster_poles(&selected);
        fit = residues::fit_band(&data, &lambdas, cfg.upper_residual, cfg.lower_residual);
    }
    let mut final_lambdas = lambdas.clone();
    let mut stds: Vec<Option<(f64, f64)>> = selected
        .iter()
        .map(|c| Some((c.f_std, c.zeta_std)))
        .collect();
    if cfg.refine && !lambdas.is_empty() {
        // A pole the refinement takes out of its cluster (out of the band, to ζ outside
        // (0, ζ_max), or more than 4 × cluster_df_rel off) is one its window's output-error fit
        // does not want there, typically a weak mode among nonlinear distortion: it is held at
        // its stabilisation-diagram value, in the model of the windows it reaches into, and the
        // others are refined again, until no pole leaves its cluster.
        let out_of_cluster = |lambdas: &[Complex64]| -> Vec<bool> {
            lambdas
                .iter()
                .zip(&selected)
                .map(|(l, c)| {
                    let (f, z) = pole_f_zeta(*l);
                    !(f.is_finite() && f >= band.0 && f <= band.1 && z > 0.0 && z < cfg.zeta_max)
                        || (f - c.f_hz).abs() > MOVED_REL * cfg.cluster_df_rel * c.f_hz
                })
                .collect()
        };
        let refine_with = |fixed: &[bool]| {
            refine::refine_local(
                &data,
                &lambdas,
                fixed,
                cfg.refine_window,
                cfg.refine_min_lines,
                cfg.upper_residual,
                cfg.lower_residual,
            )
        };
        let mut fixed = vec![false; lambdas.len()];
        let mut refined = refine_with(&fixed);
        loop {
            let moved = out_of_cluster(&refined.lambdas);
            if !moved.contains(&true) {
                break;
            }
            for (held, m) in fixed.iter_mut().zip(moved) {
                *held |= m;
            }
            refined = refine_with(&fixed);
        }
        for (r, c) in selected.iter().enumerate() {
            let (code, what) = if fixed[r] {
                ("refinement-held", "took it out of its cluster")
            } else if refined.std_f_zeta[r].is_none() {
                (
                    "refinement-failed",
                    "could not be made (its window holds fewer data than unknowns, or the covariance is singular)",
                )
            } else {
                continue;
            };
            warnings.push(PolesWarning {
                code: code.into(),
                f_hz: Some(c.f_hz),
                message: format!(
                    "the nonlinear refinement of the pole at {:.4} Hz (ζ = {:.4}) {what}; it \
                     is kept at its stabilisation-diagram value",
                    c.f_hz, c.zeta
                ),
            });
        }
        final_lambdas = refined.lambdas;
        stds = refined
            .std_f_zeta
            .into_iter()
            .zip(stds)
            .map(|(refined, scatter)| refined.or(scatter))
            .collect();
        fit = residues::fit_band(
            &data,
            &final_lambdas,
            cfg.upper_residual,
            cfg.lower_residual,
        );
    }
    let poles = selected
        .iter()
        .enumerate()
        .map(|(r, c)| {
            let (f, z) = pole_f_zeta(final_lambdas[r]);
            PhysicalPole {
                f_hz: f,
                zeta: z,
                f_std: stds[r].map(|s| s.0),
                zeta_std: stds[r].map(|s| s.1),
                lambda: final_lambdas[r],
                stable_orders: c.members.len(),
                stable_fraction: c.members.len() as f64 / n_orders.max(1) as f64,
                residues: (0..n_out).map(|o| fit.residues[o][r]).collect(),
            }
        })
        .collect();
    let mut est = ModalEstimate {
        poles,
        stabilisation,
        reconstruction_error: fit.rel_error,
        band_hz: band,
        warnings,
    };
    drop_warnings_about_reported(&mut est, cfg);
    Ok(est)
}

/// The signal-to-noise ratio `|H|/σ` at which a peak counts for the model order.
const PEAK_SNR: f64 = 10.0;

/// `cfg` with [`PolesConfig::max_order`] and [`PolesConfig::order_step`] raised for a band dense
/// with peaks (module documentation, "Model order"): the peaks of the summed `|H|` over the
/// lines that carry weight and whose `|H|/σ` reaches [`PEAK_SNR`] on some output (only data
/// with weights `1/σ`), times [`PolesConfig::order_per_peak`], bounded by
/// [`PolesConfig::max_order_limit`] and by a quarter of the lines; as many orders evaluated as
/// before, the step even so that every order is even.
fn orders_for_peaks(cfg: &PolesConfig, data: &BandData, weighted: bool) -> PolesConfig {
    if !weighted {
        return cfg.clone();
    }
    let carried: Vec<usize> = (0..data.f_hz.len())
        .filter(|&k| data.w.iter().any(|w| w[k] > 0.0))
        .collect();
    let f: Vec<f64> = carried.iter().map(|&k| data.f_hz[k]).collect();
    let h: Vec<Vec<Complex64>> = data
        .h
        .iter()
        .map(|h| carried.iter().map(|&k| h[k]).collect())
        .collect();
    let hs: Vec<&[Complex64]> = h.iter().map(Vec::as_slice).collect();
    // A peak counts where it stands clear of the noise on some output: noise alone has peaks
    // of any prominence between its deep minima.
    let peaks = peak_pick(&f, &hs, cfg.peak_prominence_db)
        .iter()
        .filter(|p| {
            let k = carried[p.line];
            data.h
                .iter()
                .zip(&data.w)
                .any(|(h, w)| h[k].norm() * w[k] >= PEAK_SNR)
        })
        .count();
    let wanted = (cfg.order_per_peak * peaks)
        .min(cfg.max_order_limit)
        .min(data.f_hz.len() / SEGMENT_LINES_PER_ORDER);
    if wanted <= cfg.max_order || cfg.order_step == 0 {
        return cfg.clone();
    }
    let intervals = ((cfg.max_order - cfg.min_order) / cfg.order_step).max(1);
    let step = (wanted - cfg.min_order).div_ceil(2 * intervals) * 2;
    PolesConfig {
        max_order: cfg.min_order + step * intervals,
        order_step: step.max(cfg.order_step),
        ..cfg.clone()
    }
}

/// Drops the warnings about a rejected pole (`weak-pole`, `drifting-pole`) that lies on a
/// reported one (within [`PolesConfig::cluster_df_rel`]): a second, poorer cluster of a mode
/// that was found, not a close mode beside it.
fn drop_warnings_about_reported(est: &mut ModalEstimate, cfg: &PolesConfig) {
    let poles = &est.poles;
    est.warnings.retain(|w| {
        let rejected = matches!(w.code.as_str(), "weak-pole" | "drifting-pole");
        !rejected
            || w.f_hz.is_none_or(|f| {
                !poles
                    .iter()
                    .any(|p| (p.f_hz - f).abs() <= cfg.cluster_df_rel * p.f_hz)
            })
    });
}

/// How far, in units of [`PolesConfig::cluster_df_rel`], the refinement may move a pole from its
/// cluster's frequency before the pole is held (see [`estimate_poles`]).
const MOVED_REL: f64 = 4.0;

/// The pole of each cluster, from its median frequency and damping.
fn cluster_poles(clusters: &[stabilise::Cluster]) -> Vec<Complex64> {
    clusters
        .iter()
        .map(|c| pole_from_f_zeta(c.f_hz, c.zeta))
        .collect()
}

/// Ratio f_max / f_min of one segment of [`estimate_poles_segmented`].
pub const SEGMENT_RATIO: f64 = 100.0;
/// A segment of [`estimate_poles_segmented`] is widened until it holds this many lines per unit
/// of [`PolesConfig::max_order`]: fewer lines than a few per coefficient make every high order
/// fit the noise, and nothing stabilises (a decade at the bottom of a uniform grid holds few).
pub const SEGMENT_LINES_PER_ORDER: usize = 4;

/// [`estimate_poles`] over overlapping frequency segments, merged.
///
/// One common-denominator polynomial over several decades needs an order high enough for every
/// peak at once, and a low, sharp mode occupies a tiny arc of the unit circle next to a high band
/// full of peaks: it is then missed. The band (`cfg.band_hz`, else the grid) is cut into
/// segments `[a, a·R]` with `R =` [`SEGMENT_RATIO`] (widened to hold at least
/// [`SEGMENT_LINES_PER_ORDER`] lines per order), starting every `√R`, each with its own basis (`Δt = 1/(2 f_max)` of the segment). A pole is
/// kept from the segment whose logarithmic centre `√(a·b)` is nearest to it, so the segments'
/// edges, where a pole is poorly determined, never decide ([`estimate_poles_over`]). A band no
/// wider than `R` is one segment, exactly [`estimate_poles`]. `R` is two decades: a lightly
/// damped 15 Hz mode is lost on a 5–2000 Hz band but found on 5–500 Hz, while a heavily damped
/// mode (ζ ≈ 0.4) spreads over a decade and must stay inside its segment to be fitted.
pub fn estimate_poles_segmented(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    weights: Option<&[&[f64]]>,
    cfg: &PolesConfig,
) -> Result<ModalEstimate, PolesError> {
    segmented_with(
        f_hz,
        frfs,
        weights.map(LineNoise::independent).as_ref(),
        cfg,
    )
}

/// [`estimate_poles_segmented`] with what is known of the lines' errors.
fn segmented_with(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    noise: Option<&LineNoise>,
    cfg: &PolesConfig,
) -> Result<ModalEstimate, PolesError> {
    let (lo, hi) = cfg.band_hz.unwrap_or((
        f_hz.first().copied().unwrap_or(0.0),
        f_hz.last().copied().unwrap_or(0.0),
    ));
    if !(lo > 0.0 && hi > lo) || hi / lo <= SEGMENT_RATIO {
        return estimate_with(f_hz, frfs, noise, cfg);
    }
    let step = SEGMENT_RATIO.sqrt();
    let min_lines = SEGMENT_LINES_PER_ORDER * cfg.max_order;
    // The upper edge of a segment from `a`: a·R, or further until it holds `min_lines` lines.
    let upper = |a: f64| {
        let i = f_hz.partition_point(|&f| f < a);
        let by_lines = f_hz.get(i + min_lines).copied().unwrap_or(f64::INFINITY);
        (a * SEGMENT_RATIO).max(by_lines)
    };
    let mut segments = Vec::new();
    let mut a = lo;
    loop {
        let b = upper(a);
        if b >= hi {
            segments.push((hi / SEGMENT_RATIO, hi));
            break;
        }
        segments.push((a, b));
        a *= step;
    }
    // The segments made here are estimated as they are: split again, a segment widened to
    // hold enough lines (or one whose ratio rounds past R) would be cut the same way for ever.
    let segments: Vec<PoleSegment> = segments
        .into_iter()
        .map(|band_hz| PoleSegment {
            band_hz,
            lscf_weighting: cfg.lscf_weighting,
        })
        .collect();
    estimate_over(f_hz, frfs, noise, cfg, &segments, false)
}

/// The segment of `segments` that [`estimate_poles_over`] keeps a pole at `f_hz` from: among
/// those that contain it, the one whose logarithmic centre `√(a·b)` is nearest.
pub fn nearest_segment(segments: &[(f64, f64)], f_hz: f64) -> Option<usize> {
    let distance = |s: &(f64, f64)| (f_hz / (s.0 * s.1).sqrt()).ln().abs();
    segments
        .iter()
        .enumerate()
        .filter(|(_, s)| f_hz >= s.0 && f_hz <= s.1)
        .min_by(|x, y| distance(x.1).total_cmp(&distance(y.1)))
        .map(|(j, _)| j)
}

/// [`estimate_poles_segmented`] on each of the given frequency `segments` (for example the bands
/// of the runs a stitched FRF is made of), merged: a pole is kept from the segment whose
/// logarithmic centre `√(a·b)` is nearest to it. Segments with too few lines are skipped; an
/// error is returned only when every segment fails (the first error). The `no-stable-pole`
/// warning of a segment is dropped when other segments found poles.
pub fn estimate_poles_over(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    noise: Option<&LineNoise>,
    cfg: &PolesConfig,
    segments: &[PoleSegment],
) -> Result<ModalEstimate, PolesError> {
    estimate_over(f_hz, frfs, noise, cfg, segments, true)
}

/// [`estimate_poles_over`], each segment split by [`estimate_poles_segmented`] when `split`,
/// else estimated whole by [`estimate_poles`].
fn estimate_over(
    f_hz: &[f64],
    frfs: &[&[Complex64]],
    noise: Option<&LineNoise>,
    cfg: &PolesConfig,
    segments: &[PoleSegment],
    split: bool,
) -> Result<ModalEstimate, PolesError> {
    let bands: Vec<(f64, f64)> = segments.iter().map(|s| s.band_hz).collect();
    let segments_hz = bands.as_slice();
    let lo = bands.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let hi = bands.iter().map(|s| s.1).fold(f64::NEG_INFINITY, f64::max);
    let mut out: Option<ModalEstimate> = None;
    let mut first_err = None;
    // The segments are estimated in parallel and merged in their order, so the result does not
    // depend on the number of threads.
    let estimates: Vec<Result<ModalEstimate, PolesError>> = {
        use rayon::prelude::*;
        segments
            .par_iter()
            .map(|seg| {
                let seg_cfg = PolesConfig {
                    band_hz: Some(seg.band_hz),
                    lscf_weighting: seg.lscf_weighting,
                    ..cfg.clone()
                };
                if split {
                    segmented_with(f_hz, frfs, noise, &seg_cfg)
                } else {
                    estimate_with(f_hz, frfs, noise, &seg_cfg)
                }
            })
            .collect()
    };
    for (i, est) in estimates.into_iter().enumerate() {
        let mut est = match est {
            Ok(e) => e,
            Err(e) => {
                first_err.get_or_insert(e);
                continue;
            }
        };
        let kept: Vec<PhysicalPole> = std::mem::take(&mut est.poles)
            .into_iter()
            .filter(|p| nearest_segment(segments_hz, p.f_hz) == Some(i))
            .collect();
        // A warning about one pole counts from the segment that pole would be kept from:
        // another segment's view of it, near that segment's edge, is not the estimate.
        est.warnings.retain(|w| {
            w.f_hz
                .is_none_or(|f| nearest_segment(segments_hz, f) == Some(i))
        });
        match &mut out {
            None => {
                out = Some(ModalEstimate {
                    poles: kept,
                    band_hz: (lo, hi),
                    ..est
                });
            }
            Some(acc) => {
                acc.poles.extend(kept);
                acc.stabilisation.extend(est.stabilisation);
                acc.reconstruction_error = acc
                    .reconstruction_error
                    .iter()
                    .zip(&est.reconstruction_error)
                    .map(|(x, y)| x.max(*y))
                    .collect();
                acc.warnings.extend(est.warnings);
            }
        }
    }

    match out {
        Some(mut est) => {
            est.poles.sort_by(|a, b| a.f_hz.total_cmp(&b.f_hz));
            // A segment without a resonance is normal when the others have some.
            if !est.poles.is_empty() {
                est.warnings.retain(|w| w.code != "no-stable-pole");
            }
            drop_warnings_about_reported(&mut est, cfg);
            Ok(est)
        }
        None => Err(first_err.unwrap_or(PolesError::NoFrf)),
    }
}

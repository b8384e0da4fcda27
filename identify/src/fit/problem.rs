//! The weighted complex-log least-squares problem: used lines, weights, residuals, Jacobian.

use super::eval::{Direction, Evaluator};
use super::lm::LeastSquares;
use super::params::FreeParam;
use super::{FitConfig, FitData, FitError, FitResultOf, Weighting};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;

/// One channel's used lines.
#[derive(Debug, Clone)]
pub(crate) struct Channel {
    /// Index of each used line into the evaluator's lines.
    pub line: Vec<usize>,
    /// Weight of each used line.
    pub weight: Vec<f64>,
    /// Output-noise part of each used line's error variance, absolute: (1 − q)·(ε·|H_meas|)²,
    /// smoothed over neighbouring lines ([`NOISE_SMOOTH_LINES`]) where q is known.
    pub out_var: Vec<f64>,
    /// Input-noise part, relative: q·ε², smoothed likewise (0 where q is not known).
    pub in_var: Vec<f64>,
    /// ln H_meas = ln|H| + i·arg H of each used line.
    pub ln_meas: Vec<Complex64>,
    /// Input-noise share of each used line's error under the current weights (NaN when not
    /// known).
    pub input_share: Vec<f64>,
    /// Recording of each used line.
    pub source: Vec<usize>,
    /// Angular frequency of each used line, rad/s.
    pub omega: Vec<f64>,
    /// Standard deviation of the channel's skew, s ([`super::FitChannel::skew_std_s`]).
    pub skew_std_s: f64,
}

/// The fit problem.
pub(crate) struct Problem {
    base: Box<dyn Model>,
    /// The free parameters.
    pub free: Vec<FreeParam>,
    eval: Evaluator,
    /// The channels, in data order.
    pub channels: Vec<Channel>,
    /// The data (for coherence diagnostics).
    pub data: FitData,
    /// The band filter.
    pub band_hz: Option<(f64, f64)>,
    /// The weighting.
    pub weighting: Weighting,
}

/// Largest factor by which the model magnitude may differ from the measured one in
/// [`Problem::reweight`].
pub(crate) const REWEIGHT_CLAMP: f64 = 3.0;

/// Adjacent lines (in data order) grouped into one cluster of the robust covariance: leakage-free
/// lines are independent, but windowed (Welch) lines correlate with their neighbours.
pub(crate) const CLUSTER_LINES: usize = 4;

/// Lines on each side over which the noise estimates of a period-locked band are averaged. Each
/// line's estimate has only 2(M − 1) degrees of freedom (M periods), and weights that noisy make a
/// least-squares fit less precise than its (JᵀJ)⁻¹ says by about ν/(ν − 4) in variance (≈ 1.1 in
/// σ for M = 12); averaging 2·8 + 1 lines removes that. Both parts are smooth in frequency: the
/// output sensor's noise over the input's spectrum, and the input's relative noise.
pub(crate) const NOISE_SMOOTH_LINES: usize = 8;

/// Fills `ch.out_var`, `ch.in_var` and the first weights from the data: the error of each used
/// line split into its output- and input-noise parts with the line's input share q, each part
/// averaged over the neighbouring used lines of the same recording (within
/// [`NOISE_SMOOTH_LINES`]) where q is known, and the weights taken at |H_meas|.
fn noise_model(ch: &mut Channel, data: &super::FitChannel, used: &[usize]) {
    let n = used.len();
    let abs2: Vec<f64> = used
        .iter()
        .map(|&j| (data.rel_err[j] * data.h[j].norm()).powi(2))
        .collect();
    let rel2: Vec<f64> = used.iter().map(|&j| data.rel_err[j].powi(2)).collect();
    let q = &ch.input_share;
    ch.out_var = abs2.clone();
    ch.in_var = vec![0.0; n];
    for i in 0..n {
        if !q[i].is_finite() {
            continue;
        }
        let lo = i.saturating_sub(NOISE_SMOOTH_LINES);
        let hi = (i + NOISE_SMOOTH_LINES + 1).min(n);
        let (mut so, mut si, mut count) = (0.0, 0.0, 0usize);
        for k in lo..hi {
            if q[k].is_finite() && ch.source[k] == ch.source[i] && abs2[k].is_finite() {
                so += (1.0 - q[k]) * abs2[k];
                si += q[k] * rel2[k];
                count += 1;
            }
        }
        ch.out_var[i] = so / count as f64;
        ch.in_var[i] = si / count as f64;
    }
    for i in 0..n {
        let meas = ch.ln_meas[i].re.exp();
        ch.set_error(i, meas);
    }
}

impl Channel {
    /// Weight and input share of used line `i` for a model magnitude `h_abs`:
    /// ε² = out_var/|H|² + in_var, w = 1/ε.
    fn set_error(&mut self, i: usize, h_abs: f64) {
        let e2 = self.out_var[i] / (h_abs * h_abs) + self.in_var[i];
        if e2 > 0.0 && e2.is_finite() {
            self.weight[i] = 1.0 / e2.sqrt();
            if self.input_share[i].is_finite() {
                self.input_share[i] = self.in_var[i] / e2;
            }
        }
    }
}

/// Wraps an angle to (−π, π].
pub(crate) fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI { PI } else { w }
}

/// ln z = ln|z| + i·arg z, with ln|z| = ½·ln|z|² (no hypot) while |z|² is a normal number.
pub(crate) fn ln(z: Complex64) -> Complex64 {
    let n2 = z.norm_sqr();
    let re = if n2.is_normal() {
        0.5 * n2.ln()
    } else {
        z.norm().ln()
    };
    Complex64::new(re, z.arg())
}

impl Problem {
    pub fn new(
        model: &dyn Model,
        data: &FitData,
        free: Vec<FreeParam>,
        cfg: &FitConfig,
    ) -> FitResultOf<Self> {
        let n_out = model.outputs().len();
        let nl = data.f_hz.len();
        if data.outputs.is_empty() {
            return Err(FitError::NoUsableLines {
                reason: "the fit data have no channels".into(),
            });
        }
        for (c, ch) in data.outputs.iter().enumerate() {
            if ch.output_index >= n_out {
                return Err(FitError::OutputIndex {
                    channel: c,
                    output_index: ch.output_index,
                    outputs: n_out,
                });
            }
            for (what, len) in [
                ("h", ch.h.len()),
                ("rel_err", ch.rel_err.len()),
                ("coherence", ch.coherence.len()),
            ] {
                if len != nl {
                    return Err(FitError::Length {
                        channel: c,
                        what: what.into(),
                        expected: nl,
                        got: len,
                    });
                }
            }
        }
        let in_band = |f: f64| {
            f.is_finite() && f > 0.0 && cfg.band_hz.is_none_or(|(lo, hi)| f >= lo && f <= hi)
        };
        // Lines used by any channel, in data order.
        let mut used_any = vec![false; nl];
        let mut keep: Vec<Vec<usize>> = Vec::with_capacity(data.outputs.len());
        for ch in &data.outputs {
            let mut k = Vec::new();
            for (j, used) in used_any.iter_mut().enumerate() {
                let h = ch.h[j];
                let e = ch.rel_err[j];
                let err_ok = match cfg.weighting {
                    Weighting::RandomError => e.is_finite() && e > 0.0,
                    Weighting::Uniform => true,
                };
                if in_band(data.f_hz[j])
                    && h.is_finite()
                    && h.norm() > 0.0
                    && err_ok
                    && ch.coherence[j] >= cfg.coherence_min
                {
                    k.push(j);
                    *used = true;
                }
            }
            keep.push(k);
        }
        let lines: Vec<usize> = (0..nl).filter(|&j| used_any[j]).collect();
        if lines.is_empty() {
            return Err(FitError::NoUsableLines {
                reason: format!(
                    "{nl} lines, none inside band_hz {:?} with finite positive rel_err and \
                     coherence >= coherence_min {}; widen band_hz or lower coherence_min",
                    cfg.band_hz, cfg.coherence_min
                ),
            });
        }
        let mut eval_index = vec![usize::MAX; nl];
        for (i, &j) in lines.iter().enumerate() {
            eval_index[j] = i;
        }
        let mut channels: Vec<Channel> = data
            .outputs
            .iter()
            .zip(&keep)
            .map(|(ch, k)| Channel {
                line: k.iter().map(|&j| eval_index[j]).collect(),
                weight: k
                    .iter()
                    .map(|&j| match cfg.weighting {
                        Weighting::RandomError => 1.0 / ch.rel_err[j],
                        Weighting::Uniform => 1.0,
                    })
                    .collect(),
                out_var: Vec::new(),
                in_var: Vec::new(),
                ln_meas: k.iter().map(|&j| ln(ch.h[j])).collect(),
                input_share: k
                    .iter()
                    .map(|&j| ch.input_share.get(j).copied().unwrap_or(f64::NAN))
                    .collect(),
                source: k
                    .iter()
                    .map(|&j| ch.source.get(j).copied().unwrap_or(0))
                    .collect(),
                omega: k.iter().map(|&j| 2.0 * PI * data.f_hz[j]).collect(),
                skew_std_s: if ch.skew_std_s.is_finite() && ch.skew_std_s > 0.0 {
                    ch.skew_std_s
                } else {
                    0.0
                },
            })
            .collect();
        if cfg.weighting == Weighting::RandomError {
            for (ch, (data_ch, k)) in channels.iter_mut().zip(data.outputs.iter().zip(&keep)) {
                noise_model(ch, data_ch, k);
            }
        }
        let sigma: Vec<f64> = lines
            .iter()
            .map(|&j| data.window_decay_per_s.get(j).copied().unwrap_or(0.0))
            .collect();
        let eval = Evaluator::windowed(
            lines.iter().map(|&j| data.f_hz[j]).collect(),
            &sigma,
            data.outputs.iter().map(|c| c.output_index).collect(),
        );
        Ok(Self {
            base: model.clone_model(),
            free,
            eval,
            channels,
            data: data.clone(),
            band_hz: cfg.band_hz,
            weighting: cfg.weighting,
        })
    }

    /// Number of (channel, line) pairs.
    pub fn lines_used(&self) -> usize {
        self.channels.iter().map(|c| c.line.len()).sum()
    }

    /// x = 0 (the nominal values), clamped to the bounds.
    pub fn initial_x(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.free.len(),
            self.free.iter().map(|p| 0.0f64.clamp(p.lower, p.upper)),
        )
    }

    /// Lower bounds on x.
    pub fn lower(&self) -> DVector<f64> {
        DVector::from_iterator(self.free.len(), self.free.iter().map(|p| p.lower))
    }

    /// Upper bounds on x.
    pub fn upper(&self) -> DVector<f64> {
        DVector::from_iterator(self.free.len(), self.free.iter().map(|p| p.upper))
    }

    /// The model with the free parameters at x.
    pub fn model_at(&self, x: &DVector<f64>) -> FitResultOf<Box<dyn Model>> {
        let mut m = self.base.clone_model();
        for (p, &xi) in self.free.iter().zip(x.iter()) {
            for (t, v) in p.targets.iter().zip(p.values(xi)) {
                m.set(t, v)?;
            }
        }
        Ok(m)
    }

    /// Whether the fit holds anything known only to ±σ: parameters of `consider`, or the skew of
    /// a channel.
    pub fn holds_uncertain(&self, consider: &[super::ConsiderParam]) -> bool {
        !consider.is_empty() || self.channels.iter().any(|c| c.skew_std_s > 0.0)
    }

    /// ∂r/∂ν·σ_ν at `x` for each held direction of `consider` and each channel with a skew
    /// uncertainty (one column each): the weighted residuals' change per standard deviation
    /// along that direction. A skew τ multiplies the channel's model by e^{−iωτ}: its column is
    /// w·(0, −ω·σ_τ) on the channel's rows and zero elsewhere.
    pub fn consider_jacobian(
        &self,
        x: &DVector<f64>,
        consider: &[super::ConsiderParam],
    ) -> FitResultOf<DMatrix<f64>> {
        let params = self.consider_param_jacobian(x, consider)?;
        let skewed: Vec<usize> = (0..self.channels.len())
            .filter(|&c| self.channels[c].skew_std_s > 0.0)
            .collect();
        let mut jac = params.resize_horizontally(consider.len() + skewed.len(), 0.0);
        let mut row = 0;
        for (c, ch) in self.channels.iter().enumerate() {
            let col = skewed.iter().position(|&s| s == c);
            for (i, &w) in ch.weight.iter().enumerate() {
                if let Some(k) = col {
                    jac[(row + 1, consider.len() + k)] = -w * ch.omega[i] * ch.skew_std_s;
                }
                row += 2;
            }
        }
        Ok(jac)
    }

    /// The columns of [`Problem::consider_jacobian`] for the model parameters of `consider`.
    fn consider_param_jacobian(
        &self,
        x: &DVector<f64>,
        consider: &[super::ConsiderParam],
    ) -> FitResultOf<DMatrix<f64>> {
        if consider.is_empty() {
            return Ok(DMatrix::zeros(2 * self.lines_used(), 0));
        }
        let model = self.model_at(x)?;
        let dirs: Vec<Direction<'_>> = consider
            .iter()
            .map(|c| Direction {
                targets: &c.targets,
                slopes: c.steps.clone(),
            })
            .collect();
        let (h, dh) = self.eval.evaluate(model.as_ref(), &dirs)?;
        let mut jac = DMatrix::zeros(2 * self.lines_used(), consider.len());
        let mut row = 0;
        for (c, ch) in self.channels.iter().enumerate() {
            for (i, &j) in ch.line.iter().enumerate() {
                self.log_derivative_rows(&mut jac, row, ch.weight[i], h[c][j].inv(), &dh, c, j)?;
                row += 2;
            }
        }
        self.eval.recycle((h, dh));
        Ok(jac)
    }

    /// Rows `row`, `row + 1` of a Jacobian of the weighted log residual: w·Re, w·Im of
    /// dH/dx_k · (1/H) for every direction k of `dh`, at channel `c`, evaluator line `j`.
    #[allow(clippy::too_many_arguments)]
    fn log_derivative_rows(
        &self,
        jac: &mut DMatrix<f64>,
        row: usize,
        w: f64,
        inv: Complex64,
        dh: &[Vec<Vec<Complex64>>],
        c: usize,
        j: usize,
    ) -> FitResultOf<()> {
        for (k, d) in dh.iter().enumerate() {
            let g = d[c][j] * inv;
            if !g.is_finite() {
                return Err(FitError::Model(crate::error::Error::Singular {
                    f_hz: self.eval.f_hz()[j],
                }));
            }
            jac[(row, k)] = w * g.re;
            jac[(row + 1, k)] = w * g.im;
        }
        Ok(())
    }

    fn evaluate(
        &self,
        x: &DVector<f64>,
        with_jacobian: bool,
    ) -> FitResultOf<(DVector<f64>, Option<DMatrix<f64>>)> {
        let model = self.model_at(x)?;
        let dirs: Vec<Direction<'_>> = if with_jacobian {
            self.free
                .iter()
                .zip(x.iter())
                .map(|(p, &xi)| Direction {
                    targets: &p.targets,
                    slopes: p.slopes(xi),
                })
                .collect()
        } else {
            Vec::new()
        };
        let (h, dh) = self.eval.evaluate(model.as_ref(), &dirs)?;
        let m = 2 * self.lines_used();
        let mut r = DVector::zeros(m);
        let mut jac = with_jacobian.then(|| DMatrix::zeros(m, self.free.len()));
        let mut row = 0;
        for (c, ch) in self.channels.iter().enumerate() {
            for (i, &j) in ch.line.iter().enumerate() {
                let hm = h[c][j];
                if !(hm.is_finite() && hm.norm_sqr() > 0.0) {
                    return Err(FitError::Model(crate::error::Error::Singular {
                        f_hz: self.eval.f_hz()[j],
                    }));
                }
                let d = ln(hm) - ch.ln_meas[i];
                let w = ch.weight[i];
                r[row] = w * d.re;
                r[row + 1] = w * wrap(d.im);
                if let Some(jm) = jac.as_mut() {
                    self.log_derivative_rows(jm, row, w, hm.inv(), &dh, c, j)?;
                }
                row += 2;
            }
        }
        self.eval.recycle((h, dh));
        Ok((r, jac))
    }

    /// Re-derives the random-error weights with the model magnitude at `x`: ε² = out_var/|H|² +
    /// in_var (module documentation, "Weights"). The measured magnitude is not independent of
    /// its own noise; the model's is. It is clamped to a factor [`REWEIGHT_CLAMP`] of the measured
    /// one, so that a line the model misses entirely (a noise-floor line, an unmodelled peak)
    /// keeps a weight of the order of its own.
    ///
    /// Returns the factor new/old weight of every residual row: at the same x the residuals and
    /// the Jacobian under the new weights are the old ones with their rows scaled by it.
    pub fn reweight(&mut self, x: &DVector<f64>) -> FitResultOf<DVector<f64>> {
        let mut scale = DVector::from_element(2 * self.lines_used(), 1.0);
        if self.weighting != Weighting::RandomError {
            return Ok(scale);
        }
        let model = self.model_at(x)?;
        let (h, _) = self.eval.evaluate(model.as_ref(), &[])?;
        let mut row = 0;
        for (c, ch) in self.channels.iter_mut().enumerate() {
            for i in 0..ch.line.len() {
                let meas = ch.ln_meas[i].re.exp();
                let hm = h[c][ch.line[i]].norm();
                if hm.is_finite() && hm > 0.0 {
                    let m = hm.clamp(meas / REWEIGHT_CLAMP, meas * REWEIGHT_CLAMP);
                    let old = ch.weight[i];
                    ch.set_error(i, m);
                    scale[row] = ch.weight[i] / old;
                    scale[row + 1] = scale[row];
                }
                row += 2;
            }
        }
        self.eval.recycle((h, Vec::new()));
        Ok(scale)
    }

    /// The cluster of every residual row: rows of lines [`CLUSTER_LINES`] apart or less, on any
    /// channel, share a cluster (see `diagnostics::covariance_robust`). Returns the cluster index
    /// per row and the number of clusters.
    pub fn clusters(&self) -> (Vec<usize>, usize) {
        let mut rows = Vec::with_capacity(2 * self.lines_used());
        for ch in &self.channels {
            for &j in &ch.line {
                let g = j / CLUSTER_LINES;
                rows.extend([g, g]);
            }
        }
        let n = self.eval.f_hz().len().div_ceil(CLUSTER_LINES);
        (rows, n)
    }

    /// Correlated pairs of residual rows: the same component (log-magnitude or phase) of two
    /// channels at the same line from the same recording, with correlation √(q_a q_b) from their
    /// input-noise shares. `None` when no line has a known share.
    pub fn correlated_rows(&self) -> Option<Vec<(usize, usize, f64)>> {
        if !self
            .channels
            .iter()
            .any(|c| c.input_share.iter().any(|q| q.is_finite()))
        {
            return None;
        }
        // (row, q, source) of each channel at each evaluator line.
        let mut at_line: Vec<Vec<(usize, f64, usize)>> = vec![Vec::new(); self.eval.f_hz().len()];
        let mut row = 0;
        for ch in &self.channels {
            for (i, &j) in ch.line.iter().enumerate() {
                at_line[j].push((row, ch.input_share[i], ch.source[i]));
                row += 2;
            }
        }
        let mut pairs = Vec::new();
        for rows in &at_line {
            for (a, &(ra, qa, sa)) in rows.iter().enumerate() {
                for &(rb, qb, sb) in &rows[a + 1..] {
                    let rho = (qa * qb).sqrt();
                    if sa == sb && rho.is_finite() && rho > 0.0 {
                        pairs.push((ra, rb, rho));
                        pairs.push((ra + 1, rb + 1, rho));
                    }
                }
            }
        }
        Some(pairs)
    }

    /// Unweighted RMS of |ln H_model − ln H_meas| over the used lines.
    pub fn rms_log_residual(&self, x: &DVector<f64>) -> FitResultOf<f64> {
        let (r, _) = self.evaluate(x, false)?;
        let mut sum = 0.0;
        let mut row = 0;
        for ch in &self.channels {
            for &w in &ch.weight {
                sum += (r[row] / w).powi(2) + (r[row + 1] / w).powi(2);
                row += 2;
            }
        }
        Ok((sum / self.lines_used() as f64).sqrt())
    }
}

impl LeastSquares for Problem {
    fn residuals_and_jacobian(&mut self, x: &DVector<f64>) -> Option<(DVector<f64>, DMatrix<f64>)> {
        let (r, j) = self.evaluate(x, true).ok()?;
        r.iter()
            .all(|v| v.is_finite())
            .then(|| (r, j.expect("asked for")))
    }
}

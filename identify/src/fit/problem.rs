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
    /// ln H_meas = ln|H| + i·arg H of each used line.
    pub ln_meas: Vec<Complex64>,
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

/// Wraps an angle to (−π, π].
pub(crate) fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI { PI } else { w }
}

/// ln z = ln|z| + i·arg z.
pub(crate) fn ln(z: Complex64) -> Complex64 {
    Complex64::new(z.norm().ln(), z.arg())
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
        let channels = data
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
                ln_meas: k.iter().map(|&j| ln(ch.h[j])).collect(),
            })
            .collect();
        let eval = Evaluator::new(
            lines.iter().map(|&j| data.f_hz[j]).collect(),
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
                if !(hm.is_finite() && hm.norm() > 0.0) {
                    return Err(FitError::Model(crate::error::Error::Singular {
                        f_hz: self.eval.f_hz()[j],
                    }));
                }
                let d = ln(hm) - ch.ln_meas[i];
                let w = ch.weight[i];
                r[row] = w * d.re;
                r[row + 1] = w * wrap(d.im);
                if let Some(jm) = jac.as_mut() {
                    for k in 0..dh.len() {
                        let g = dh[k][c][j] / hm;
                        if !g.is_finite() {
                            return Err(FitError::Model(crate::error::Error::Singular {
                                f_hz: self.eval.f_hz()[j],
                            }));
                        }
                        jm[(row, k)] = w * g.re;
                        jm[(row + 1, k)] = w * g.im;
                    }
                }
                row += 2;
            }
        }
        Ok((r, jac))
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

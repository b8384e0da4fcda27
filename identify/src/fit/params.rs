//! The free parameters of a fit: which model parameters each moves, how the optimiser's x maps
//! to values, bounds, and whether it is stiffness-like (enters K or M) or damping.

use super::{FitConfig, FitError, FitParams, FitResultOf};
use crate::mck::Mck;
use crate::model::Model;
use nalgebra::DMatrix;

/// What a parameter does to the lumped matrices (from central differences of `Model::mck`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    /// Changes K: moves natural frequencies.
    Stiffness,
    /// Changes M but not K (a mass or inertia): moves natural frequencies too, but the modal
    /// start holds it (masses are weighed; the start solves the stiffnesses).
    Inertia,
    /// Changes only B or K_loss.
    Damping,
    /// Changes nothing lumped (frequency-dependent parts only).
    Other,
}

/// How x maps to the targets' values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Transform {
    /// value = reference·eˣ.
    Log,
    /// value = reference + scale·x.
    Linear {
        /// The unit step of x.
        scale: f64,
    },
}

/// One free parameter as the optimiser sees it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FreeParam {
    /// Reported name.
    pub name: String,
    /// Model parameters moved together.
    pub targets: Vec<String>,
    /// Nominal values of the targets.
    pub nominal: Vec<f64>,
    /// Reference values of the targets (x = 0); the nominal values unless those are 0 for a
    /// log-transformed damping parameter.
    pub reference: Vec<f64>,
    /// The x ↦ value map.
    pub transform: Transform,
    /// Bounds on x.
    pub lower: f64,
    /// Bounds on x.
    pub upper: f64,
    /// Stiffness-like, damping or other.
    pub role: Role,
    /// A shared correction (reported as a factor).
    pub shared: bool,
}

impl FreeParam {
    /// The values of the targets at x.
    pub fn values(&self, x: f64) -> Vec<f64> {
        self.reference.iter().map(|&r| self.value(r, x)).collect()
    }

    fn value(&self, reference: f64, x: f64) -> f64 {
        match self.transform {
            Transform::Log => reference * x.exp(),
            Transform::Linear { scale } => reference + scale * x,
        }
    }

    /// dvalue/dx of each target at x.
    pub fn slopes(&self, x: f64) -> Vec<f64> {
        self.reference
            .iter()
            .map(|&r| match self.transform {
                Transform::Log => r * x.exp(),
                Transform::Linear { scale } => scale,
            })
            .collect()
    }

    /// The reported (value, factor) at x, and d(value)/dx, d(factor)/dx.
    pub fn report(&self, x: f64) -> (f64, f64, f64, f64) {
        if self.shared {
            let f = x.exp();
            return (f, f, f, f);
        }
        let v = self.value(self.reference[0], x);
        let dv = self.slopes(x)[0];
        let n = self.nominal[0];
        if n != 0.0 {
            (v, v / n, dv, dv / n)
        } else {
            (v, f64::NAN, dv, f64::NAN)
        }
    }

    /// The reported nominal value.
    pub fn reported_nominal(&self) -> f64 {
        if self.shared { 1.0 } else { self.nominal[0] }
    }
}

/// The damping parameter name of a link, if the model exposes one.
fn damping_name(names: &[String], link: &str) -> Option<String> {
    ["damping_ratio", "loss_factor"]
        .iter()
        .map(|f| format!("{link}.{f}"))
        .find(|n| names.contains(n))
}

/// Builds the free parameters of `cfg` for `model`.
pub(crate) fn select(model: &dyn Model, cfg: &FitConfig) -> FitResultOf<Vec<FreeParam>> {
    let (lo, hi) = cfg.factor_bounds;
    if !(lo > 0.0 && lo < 1.0 && hi > 1.0 && hi.is_finite()) {
        return Err(FitError::InvalidConfig {
            what: "factor_bounds".into(),
            expected: "0 < lo < 1 < hi < inf".into(),
            got: format!("{:?}", cfg.factor_bounds),
        });
    }
    let (dlo, dhi) = cfg.damping_bounds;
    if !(dlo > 0.0 && dhi > dlo && dhi.is_finite()) {
        return Err(FitError::InvalidConfig {
            what: "damping_bounds".into(),
            expected: "0 < lo < hi < inf".into(),
            got: format!("{:?}", cfg.damping_bounds),
        });
    }
    let names = model.param_names();
    let links: Vec<String> = names
        .iter()
        .filter_map(|n| n.strip_suffix(".stiffness").map(str::to_string))
        .filter(|l| !l.starts_with("violin."))
        .collect();
    let mut stiff = Vec::new();
    let mut damp = Vec::new();
    match &cfg.params {
        FitParams::Named(list) => {
            if list.is_empty() {
                return Err(FitError::NoParameters {
                    reason: "FitParams::Named is empty; name parameters such as wire1.stiffness"
                        .into(),
                });
            }
            stiff.extend(list.iter().map(|n| (n.clone(), vec![n.clone()], false)));
        }
        FitParams::PerLink | FitParams::Shared => {
            let (targets, dnames): (Vec<String>, Vec<String>) = if links.is_empty() {
                (
                    names
                        .iter()
                        .filter(|n| *n == "stiffness.scale")
                        .cloned()
                        .collect(),
                    names
                        .iter()
                        .filter(|n| *n == "damping.scale")
                        .cloned()
                        .collect(),
                )
            } else {
                (
                    links.iter().map(|l| format!("{l}.stiffness")).collect(),
                    links
                        .iter()
                        .filter_map(|l| damping_name(&names, l))
                        .collect(),
                )
            };
            if targets.is_empty() {
                return Err(FitError::NoParameters {
                    reason: format!(
                        "the model has no LINK.stiffness or stiffness.scale parameter; use \
                         FitParams::Named with some of: {}",
                        names.join(", ")
                    ),
                });
            }
            if cfg.params == FitParams::Shared && targets.len() > 1 {
                stiff.push(("stiffness.shared".to_string(), targets, true));
            } else {
                stiff.extend(targets.into_iter().map(|t| (t.clone(), vec![t], false)));
            }
            if cfg.free_damping {
                damp.extend(dnames);
            }
        }
    }
    for name in &cfg.extra {
        let taken =
            stiff.iter().any(|(n, t, _)| n == name || t.contains(name)) || damp.contains(name);
        if !taken {
            damp.push(name.clone());
        }
    }
    let mut out = Vec::new();
    let is_damping_name = |n: &str| {
        n.ends_with(".damping_ratio") || n.ends_with(".loss_factor") || n == "damping.scale"
    };
    for (name, targets, shared) in stiff.into_iter().chain(
        damp.into_iter()
            .map(|n| (n.clone(), vec![n], false))
            .collect::<Vec<_>>(),
    ) {
        let nominal = targets
            .iter()
            .map(|t| model.get(t))
            .collect::<crate::error::Result<Vec<f64>>>()?;
        let damping = !shared && is_damping_name(&name);
        let positive = nominal.iter().all(|&v| v > 0.0 && v.is_finite());
        let (reference, transform, lower, upper) = if damping && name != "damping.scale" {
            let r: Vec<f64> = nominal
                .iter()
                .map(|&v| if v > 0.0 { v } else { 0.01 })
                .collect();
            let r0 = r[0];
            (r, Transform::Log, (dlo / r0).ln(), (dhi / r0).ln())
        } else if positive {
            (nominal.clone(), Transform::Log, lo.ln(), hi.ln())
        } else {
            let scale = nominal[0].abs().max(1.0);
            (
                nominal.clone(),
                Transform::Linear { scale },
                f64::NEG_INFINITY,
                f64::INFINITY,
            )
        };
        let mut p = FreeParam {
            name,
            targets,
            nominal,
            reference,
            transform,
            lower,
            upper,
            role: Role::Other,
            shared,
        };
        p.role = classify(model, &p)?;
        out.push(p);
    }
    Ok(out)
}

/// Central differences of the lumped matrices with respect to x of `p` at x = `x`:
/// (dK, dM, dB, dK_loss).
pub(crate) fn matrix_derivatives(
    model: &dyn Model,
    p: &FreeParam,
    x: f64,
) -> FitResultOf<[DMatrix<f64>; 4]> {
    let h = 1e-6;
    let at = |xv: f64| -> FitResultOf<Mck> {
        let mut m = model.clone_model();
        for (t, v) in p.targets.iter().zip(p.values(xv)) {
            m.set(t, v)?;
        }
        Ok(m.mck()?)
    };
    let (a, b) = (at(x + h)?, at(x - h)?);
    let n = a.n();
    let loss = |m: &Mck| m.k_loss.clone().unwrap_or_else(|| DMatrix::zeros(n, n));
    Ok([
        (&a.k - &b.k) / (2.0 * h),
        (&a.m - &b.m) / (2.0 * h),
        (&a.b - &b.b) / (2.0 * h),
        (loss(&a) - loss(&b)) / (2.0 * h),
    ])
}

fn classify(model: &dyn Model, p: &FreeParam) -> FitResultOf<Role> {
    let x0 = 0.0;
    let mut m = model.clone_model();
    for (t, v) in p.targets.iter().zip(p.values(x0)) {
        m.set(t, v)?;
    }
    let base = m.mck()?;
    let [dk, dm, db, dl] = matrix_derivatives(m.as_ref(), p, x0)?;
    let rel = |d: &DMatrix<f64>, s: &DMatrix<f64>| d.amax() > 1e-9 * s.amax();
    if rel(&dk, &base.k) {
        return Ok(Role::Stiffness);
    }
    if rel(&dm, &base.m) {
        return Ok(Role::Inertia);
    }
    let zero = DMatrix::zeros(base.n(), base.n());
    if rel(&db, &base.b) || rel(&dl, base.k_loss.as_ref().unwrap_or(&zero)) {
        return Ok(Role::Damping);
    }
    Ok(Role::Other)
}

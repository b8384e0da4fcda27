//! A direction of the parameters that the data cannot see, fixed after the fit by what is known
//! of the parameters along it ([`ScaleGauge`]).
//!
//! Scaling every stiffness, inertia and damper of a chain driven at its base by one factor
//! leaves its transmissibilities unchanged (Z(ω) = −ω²M + iωB + K and the base forcing scale
//! together; b = 2ζ√(km) scales with them at fixed ζ): the data determine the masses only
//! relative to each other, the stiffnesses only relative to the masses. The fit therefore holds
//! one of the uncertain masses (the *anchor*) at its nominal value, fits the others and the
//! stiffnesses relative to it, and then places the common factor where the masses' priors put
//! it.
//!
//! With xᵢ = ln(mᵢ/mᵢ,nominal) and independent priors xᵢ ~ N(0, σᵢ²), wᵢ = 1/σᵢ², W = Σwᵢ over
//! the anchor and the freed masses, the data give dᵢ = xᵢ − x_anchor; the posterior of the common
//! log-factor is N(s, 1/W) with s = −Σ_{freed} wᵢdᵢ/W (minimising Σwᵢ(x_anchor + dᵢ)²). Every
//! parameter along the direction (log-factor x) moves by s: x' = x + g·s with gᵢ = 1 on the
//! direction, and the anchor's own log-factor is s. With T = [I + g·aᵀ; aᵀ], aᵢ = −wᵢ/W on the
//! freed masses, the covariance of (x', x_anchor) is T·C·Tᵀ + ĝĝᵀ/W, ĝ = [g; 1]: the data's part
//! carried through s, and the prior's spread of the common factor, a systematic part (it does
//! not shrink with more data). The anchor is reported as one more fitted parameter.

use super::params::{FreeParam, Transform};
use super::{FitError, FitResultOf};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

/// A parameter known before the test to a relative standard deviation (a weighed mass).
#[derive(Debug, Clone, PartialEq)]
pub struct KnownParam {
    /// The model parameter, e.g. `disk2.mass`.
    pub name: String,
    /// Its standard deviation over its nominal value.
    pub rel_std: f64,
}

/// The common scale of a base-driven chain (module documentation): which parameters it moves,
/// the held anchor and the freed parameters whose priors place it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleGauge {
    /// Every model parameter the common factor scales (stiffnesses and inertias); damping
    /// ratios do not change along it.
    pub targets: Vec<String>,
    /// The parameter held at its nominal value during the fit.
    pub anchor: KnownParam,
    /// Freed parameters known beforehand (each must be free, by [`super::FitConfig::extra`]).
    pub known: Vec<KnownParam>,
}

/// A [`ScaleGauge`] resolved against the free parameters of a fit.
#[derive(Debug, Clone)]
pub(crate) struct Placement {
    /// 1 for each free parameter along the direction, else 0.
    g: DVector<f64>,
    /// −wᵢ/W for each freed known parameter, else 0.
    a: DVector<f64>,
    /// Σwᵢ over the anchor and the known parameters.
    w: f64,
    /// The anchor's name and nominal value.
    pub anchor: String,
    pub anchor_nominal: f64,
}

impl Placement {
    /// Checks `gauge` against `free` and `model`: the anchor is a positive model parameter that is
    /// not free, every known parameter is free with a log transform, every σ finite and
    /// positive.
    pub fn new(gauge: &ScaleGauge, free: &[FreeParam], model: &dyn Model) -> FitResultOf<Self> {
        let invalid = |what: String, expected: &str, got: String| FitError::InvalidConfig {
            what,
            expected: expected.into(),
            got,
        };
        let std_ok = |k: &KnownParam| -> FitResultOf<f64> {
            if k.rel_std.is_finite() && k.rel_std > 0.0 {
                Ok(1.0 / (k.rel_std * k.rel_std))
            } else {
                Err(invalid(
                    format!("gauge: relative standard deviation of {}", k.name),
                    "finite and positive",
                    format!("{}", k.rel_std),
                ))
            }
        };
        let anchor_nominal = model.get(&gauge.anchor.name)?;
        if !(anchor_nominal.is_finite() && anchor_nominal > 0.0) {
            return Err(invalid(
                format!("gauge anchor {}", gauge.anchor.name),
                "a positive parameter",
                format!("{anchor_nominal}"),
            ));
        }
        if free.iter().any(|p| p.targets.contains(&gauge.anchor.name)) {
            return Err(invalid(
                format!("gauge anchor {}", gauge.anchor.name),
                "a parameter the fit holds",
                "a free parameter".into(),
            ));
        }
        let mut w = std_ok(&gauge.anchor)?;
        let n = free.len();
        let mut a = DVector::zeros(n);
        for k in &gauge.known {
            let wk = std_ok(k)?;
            let i = free
                .iter()
                .position(|p| p.targets.len() == 1 && p.targets[0] == k.name)
                .filter(|&i| free[i].transform == Transform::Log)
                .ok_or_else(|| {
                    invalid(
                        format!("gauge: known parameter {}", k.name),
                        "a free parameter fitted as a factor (FitConfig::extra)",
                        "not free".into(),
                    )
                })?;
            a[i] = wk;
            w += wk;
        }
        a /= -w;
        let g = DVector::from_iterator(
            n,
            free.iter().map(|p| {
                let along = p.transform == Transform::Log
                    && p.targets.iter().all(|t| gauge.targets.contains(t));
                if along { 1.0 } else { 0.0 }
            }),
        );
        Ok(Self {
            g,
            a,
            w,
            anchor: gauge.anchor.name.clone(),
            anchor_nominal,
        })
    }

    /// The common log-factor s at the fitted x.
    pub fn shift(&self, x: &DVector<f64>) -> f64 {
        self.a.dot(x)
    }

    /// The placed x' = x + g·s (the anchor's log-factor is [`Placement::shift`]).
    pub fn placed(&self, x: &DVector<f64>) -> DVector<f64> {
        x + &self.g * self.shift(x)
    }

    /// T = [I + g·aᵀ; aᵀ], (n + 1) × n.
    fn transform(&self) -> DMatrix<f64> {
        let n = self.g.len();
        let mut t = DMatrix::identity(n + 1, n);
        for r in 0..n {
            for c in 0..n {
                t[(r, c)] += self.g[r] * self.a[c];
            }
        }
        for c in 0..n {
            t[(n, c)] = self.a[c];
        }
        t
    }

    /// The prior's spread of the common factor, ĝĝᵀ/W, (n + 1) × (n + 1).
    fn prior_part(&self) -> DMatrix<f64> {
        let n = self.g.len();
        let gh = DVector::from_iterator(n + 1, self.g.iter().copied().chain([1.0]));
        &gh * gh.transpose() / self.w
    }

    /// The covariance of (x', x_anchor) from the fit's covariance `cov` of x: T·C·Tᵀ, plus the
    /// prior's part when `with_prior`. Undetermined (infinite) variances stay infinite.
    pub fn covariance(&self, cov: &DMatrix<f64>, with_prior: bool) -> DMatrix<f64> {
        let n = self.g.len();
        let finite = cov.iter().all(|v| v.is_finite());
        let mut out = if finite {
            let t = self.transform();
            &t * cov * t.transpose()
        } else {
            // An undetermined direction makes everything it touches undetermined; keep the
            // structure without mixing infinities (∞ − ∞) into the determined entries.
            let mut c = DMatrix::zeros(n + 1, n + 1);
            c.view_mut((0, 0), (n, n)).copy_from(cov);
            let anchor_touched = (0..n).any(|i| self.a[i] != 0.0 && !cov[(i, i)].is_finite());
            c[(n, n)] = if anchor_touched { f64::INFINITY } else { 0.0 };
            c
        };
        if with_prior {
            out += self.prior_part();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::params::Role;
    use crate::fit::synth::three_mass;

    fn free(name: &str, transform: Transform) -> FreeParam {
        FreeParam {
            name: name.into(),
            targets: vec![name.into()],
            nominal: vec![1.0],
            reference: vec![1.0],
            transform,
            lower: -1.0,
            upper: 1.0,
            role: Role::Stiffness,
            shared: false,
        }
    }

    /// The placement is the minimiser of the priors' cost over the common factor, and its
    /// covariance the exact posterior's: checked against a direct solve of the same Gaussian
    /// problem written in the masses' own coordinates.
    #[test]
    fn placement_is_the_posterior_of_the_common_factor() {
        // Anchor m1 (σ 2 %), freed m2 (σ 1 %), m3 (σ 4 %), and one stiffness along the direction;
        // a damping ratio off it.
        let names = [
            "disk2.mass",
            "cylinder.mass",
            "wire1.stiffness",
            "wire1.damping_ratio",
        ];
        let frees: Vec<FreeParam> = names.iter().map(|n| free(n, Transform::Log)).collect();
        let gauge = ScaleGauge {
            targets: [
                "disk1.mass",
                "disk2.mass",
                "cylinder.mass",
                "wire1.stiffness",
            ]
            .map(String::from)
            .to_vec(),
            anchor: KnownParam {
                name: "disk1.mass".into(),
                rel_std: 0.02,
            },
            known: vec![
                KnownParam {
                    name: "disk2.mass".into(),
                    rel_std: 0.01,
                },
                KnownParam {
                    name: "cylinder.mass".into(),
                    rel_std: 0.04,
                },
            ],
        };
        let model = three_mass([1.0; 3], [0.01; 3]);
        let p = Placement::new(&gauge, &frees, &model).unwrap();
        // Fitted relative to the anchor: d2, d3, and the stiffness's log-factor.
        let x = DVector::from_vec(vec![0.03, -0.05, 0.1, 0.2]);
        let s = p.shift(&x);
        // Direct: minimise w1·c² + w2·(c + d2)² + w3·(c + d3)² over c.
        let w = [
            1.0 / 0.02f64.powi(2),
            1.0 / 0.01f64.powi(2),
            1.0 / 0.04f64.powi(2),
        ];
        let c = -(w[1] * x[0] + w[2] * x[1]) / (w[0] + w[1] + w[2]);
        assert!((s - c).abs() < 1e-15, "{s} vs {c}");
        let placed = p.placed(&x);
        assert!((placed[0] - (x[0] + c)).abs() < 1e-15);
        assert!((placed[2] - (x[2] + c)).abs() < 1e-15);
        assert_eq!(placed[3], x[3], "a damping ratio does not move");
        // The prior's part alone: the common factor's posterior variance 1/W on every parameter
        // along the direction, the anchor included, and none on the damping ratio.
        let zero = DMatrix::zeros(4, 4);
        let cov = p.covariance(&zero, true);
        let var = 1.0 / (w[0] + w[1] + w[2]);
        for i in [0, 1, 2, 4] {
            assert!(
                (cov[(i, i)] - var).abs() < 1e-12 * var,
                "{i}: {}",
                cov[(i, i)]
            );
        }
        assert_eq!(cov[(3, 3)], 0.0);
        // The data's part is carried through s: a variance on d2 alone reaches the anchor as
        // (w2/W)², the stiffness as (w2/W)² and m2 as (1 − w2/W)².
        let mut c2 = DMatrix::zeros(4, 4);
        c2[(0, 0)] = 1.0;
        let cov = p.covariance(&c2, false);
        let f = w[1] / (w[0] + w[1] + w[2]);
        assert!((cov[(4, 4)] - f * f).abs() < 1e-12);
        assert!((cov[(2, 2)] - f * f).abs() < 1e-12);
        assert!((cov[(0, 0)] - (1.0 - f) * (1.0 - f)).abs() < 1e-12);
    }

    #[test]
    fn a_gauge_must_hold_its_anchor_and_free_its_known_parameters() {
        let model = three_mass([1.0; 3], [0.01; 3]);
        let frees = vec![free("disk2.mass", Transform::Log)];
        let known = |n: &str, s: f64| KnownParam {
            name: n.into(),
            rel_std: s,
        };
        let gauge = |anchor: KnownParam, known: Vec<KnownParam>| ScaleGauge {
            targets: vec!["disk1.mass".into(), "disk2.mass".into()],
            anchor,
            known,
        };
        let err = |g: ScaleGauge| Placement::new(&g, &frees, &model).unwrap_err().to_string();
        let (m1, m2) = ("disk1.mass", "disk2.mass");
        assert!(err(gauge(known(m2, 0.02), vec![])).contains("a parameter the fit holds"));
        assert!(err(gauge(known(m1, 0.02), vec![known(m1, 0.02)])).contains("not free"));
        assert!(err(gauge(known(m1, 0.0), vec![])).contains("finite and positive"));
        assert!(err(gauge(known(m1, 0.02), vec![known(m2, f64::NAN)])).contains(m2));
        let ok = gauge(known(m1, 0.02), vec![known(m2, 0.02)]);
        assert!(Placement::new(&ok, &frees, &model).is_ok());
    }
}

//! Free decay from a static offset, by the exact matrix exponential of the state matrix.

use crate::error::{Error, Result};
use crate::mck::Mck;
use crate::modes::damped_modes;
use nalgebra::{DMatrix, DVector};

/// How the model is released.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Release {
    /// A static force on one dof (model units, e.g. N), removed at t = 0: x₀ = K⁻¹F.
    Force {
        /// Index of the loaded dof.
        dof: usize,
        /// The force.
        force: f64,
    },
    /// The offset of a static force on `dof`, scaled so that dof moves by `displacement`.
    Displacement {
        /// Index of the loaded dof.
        dof: usize,
        /// Its initial displacement (model units, e.g. m).
        displacement: f64,
    },
}

/// A free-decay simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct DecayConfig {
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Number of samples, the first at t = 0 (the release).
    pub n_samples: usize,
    /// The initial condition.
    pub release: Release,
}

impl Default for DecayConfig {
    fn default() -> Self {
        Self {
            sample_rate_hz: 1024.0,
            n_samples: 10 * 1024,
            release: Release::Force { dof: 0, force: 1.0 },
        }
    }
}

/// A free decay: `[dof][sample]` displacement, velocity and acceleration.
#[derive(Debug, Clone, PartialEq)]
pub struct Decay {
    /// The static offset x₀ released at t = 0.
    pub x0: Vec<f64>,
    /// x(t).
    pub displacement: Vec<Vec<f64>>,
    /// ẋ(t).
    pub velocity: Vec<Vec<f64>>,
    /// ẍ(t) = −M⁻¹(Kx + Bẋ).
    pub acceleration: Vec<Vec<f64>>,
}

/// The free decay of the lumped model `mck` (base fixed, v₀ = 0); see the module docs.
///
/// Hysteretic loss has no time-domain form: a model with `k_loss` is refused.
pub fn free_decay(mck: &Mck, config: &DecayConfig) -> Result<Decay> {
    let fs = Error::positive("free decay: sample_rate_hz", config.sample_rate_hz)?;
    let n = mck.n();
    if mck
        .k_loss
        .as_ref()
        .is_some_and(|l| l.iter().any(|&v| v != 0.0))
    {
        return Err(Error::Unsupported {
            part: "free decay".into(),
            reason: "hysteretic loss (k_loss) has no time-domain equivalent; use viscous damping"
                .into(),
        });
    }
    let (dof, amount, is_force) = match config.release {
        Release::Force { dof, force } => (dof, force, true),
        Release::Displacement { dof, displacement } => (dof, displacement, false),
    };
    if dof >= n {
        return Err(Error::Dimension {
            what: "free decay: released dof".into(),
            expected: format!("an index below {n}"),
            got: dof.to_string(),
        });
    }
    let mut unit = DVector::zeros(n);
    unit[dof] = 1.0;
    let k_lu = mck.k.clone().lu();
    let mut x0 = k_lu.solve(&unit).ok_or(Error::Singular { f_hz: 0.0 })?;
    if x0.iter().any(|v| !v.is_finite()) {
        return Err(Error::Singular { f_hz: 0.0 });
    }
    if is_force {
        x0 *= amount;
    } else {
        x0 *= amount / x0[dof];
    }
    let m_inv = mck
        .m
        .clone()
        .try_inverse()
        .ok_or_else(|| Error::MassNotPositiveDefinite {
            reason: "singular".into(),
        })?;
    let mk = -&m_inv * &mck.k;
    let mb = -&m_inv * &mck.b;
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..n {
            a[(n + i, j)] = mk[(i, j)];
            a[(n + i, n + j)] = mb[(i, j)];
        }
    }
    let phi = (a / fs).exp();
    let mut z = DVector::zeros(2 * n);
    z.rows_mut(0, n).copy_from(&x0);
    let mut out = Decay {
        x0: x0.iter().copied().collect(),
        displacement: vec![Vec::with_capacity(config.n_samples); n],
        velocity: vec![Vec::with_capacity(config.n_samples); n],
        acceleration: vec![Vec::with_capacity(config.n_samples); n],
    };
    for _ in 0..config.n_samples {
        let x = z.rows(0, n);
        let v = z.rows(n, n);
        let acc = &mk * x + &mb * v;
        for i in 0..n {
            out.displacement[i].push(x[i]);
            out.velocity[i].push(v[i]);
            out.acceleration[i].push(acc[i]);
        }
        z = &phi * z;
    }
    Ok(out)
}

/// `time_constants` times the longest modal decay time 1/(ζω) of `mck`, s: the tail that makes
/// the circular wrap of a zero-padded response smaller than e^{−time_constants}.
pub fn decay_time_s(mck: &Mck, time_constants: f64) -> Result<f64> {
    let modes = damped_modes(mck)?;
    let slowest = modes
        .iter()
        .map(|m| -m.eigenvalue.re)
        .filter(|s| *s > 0.0)
        .fold(f64::INFINITY, f64::min);
    if !slowest.is_finite() {
        return Err(Error::Unsupported {
            part: "decay time".into(),
            reason: "the model has no damped mode (every mode is undamped or unstable)".into(),
        });
    }
    Ok(time_constants / slowest)
}

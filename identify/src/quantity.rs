//! What a channel measures, and the one conversion between a measured FRF and the model's.
//!
//! A model gives the displacement of its dofs per unit input: X/F (receptance) for a force
//! input, X/X_g (transmissibility) for base motion. A channel measures its own quantity over the
//! input channel's: an accelerometer over a force sensor measures −ω²·X/F, two accelerometers
//! (base and body) measure X/X_g itself. With time dependence e^{iωt} each time derivative is a
//! factor iω, so
//!
//! ```text
//! H_measured(ω) = (iω)^order · H_model(ω),   order = d(channel quantity) − d(input quantity)
//! ```
//!
//! with d the number of time derivatives of displacement ([`Quantity::derivative_order`]; a
//! force counts 0, since the model is per unit force). [`ChannelMap`] carries that order with the
//! model output a channel reads; every conversion in the workspace goes through it.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use strum::{Display, EnumString, IntoStaticStr, VariantNames};

use crate::error::{Error, Result};
use crate::model::Model;

/// The physical quantity a channel measures (the manifest's `quantity`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Serialize,
    Deserialize,
    Display,
    EnumString,
    IntoStaticStr,
    VariantNames,
)]
#[serde(rename_all = "kebab-case")]
#[strum(serialize_all = "kebab-case")]
pub enum Quantity {
    /// Acceleration (m/s² or rad/s²).
    Acceleration,
    /// Velocity (m/s or rad/s).
    Velocity,
    /// Displacement (m or rad).
    Displacement,
    /// Force (N or N·m).
    Force,
}

impl Quantity {
    /// How many times the quantity differentiates displacement: 0 for displacement and force,
    /// 1 for velocity, 2 for acceleration.
    pub fn derivative_order(self) -> i32 {
        match self {
            Quantity::Displacement | Quantity::Force => 0,
            Quantity::Velocity => 1,
            Quantity::Acceleration => 2,
        }
    }

    /// Whether the quantity is a motion (not a force).
    pub fn is_motion(self) -> bool {
        self != Quantity::Force
    }
}

/// Where a measured channel reads the model, and in which quantity: measured FRF =
/// (iω)^`order` · model FRF of output row `output` (· e^{−iωτ} for a channel sampled τ after the
/// input; τ is taken as 0, known to ±`skew_std_s`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelMap {
    /// The row of [`Model::frf`] (an index into [`Model::outputs`]).
    pub output: usize,
    /// The dof the channel sits on (an index into [`Model::dof_names`]).
    pub dof: usize,
    /// Time derivatives between the model's quantity and the channel's.
    pub order: i32,
    /// Standard deviation of the channel's sampling instant relative to the input channel's, s
    /// (a DAQ's channel-to-channel skew; 0: exact). The fit holds the skew at zero and counts
    /// its spread in every σ as a systematic part.
    pub skew_std_s: f64,
}

impl ChannelMap {
    /// The map of a channel measuring `quantity` on the dof named `dof` of `model`, over an
    /// input channel measuring `input` (`None`: no input channel, the model's own quantity).
    pub fn locate(
        model: &dyn Model,
        dof: &str,
        quantity: Quantity,
        input: Option<Quantity>,
    ) -> Result<ChannelMap> {
        let dofs = model.dof_names();
        let unknown = || Error::UnknownName {
            kind: "output dof".into(),
            name: dof.into(),
            valid: model.output_names().join(", "),
        };
        let index = dofs.iter().position(|d| d == dof).ok_or_else(unknown)?;
        let output = model
            .outputs()
            .iter()
            .position(|&o| o == index)
            .ok_or_else(unknown)?;
        Ok(ChannelMap {
            output,
            dof: index,
            order: quantity.derivative_order() - input.map_or(0, Quantity::derivative_order),
            skew_std_s: 0.0,
        })
    }

    /// (iω)^order at `f_hz` (the steady state).
    pub fn factor(&self, f_hz: f64) -> Complex64 {
        self.factor_at(crate::model::window_omega(f_hz, 0.0))
    }

    /// (iω)^order at the complex angular frequency `omega`
    /// ([`window_omega`](crate::window_omega)): a derivative
    /// seen through an exponential window is the window's view of the derivative.
    pub fn factor_at(&self, omega: Complex64) -> Complex64 {
        (Complex64::i() * omega).powi(self.order)
    }

    /// A value measured through an exponential window at the complex angular frequency `omega`
    /// in the model's quantity.
    pub fn to_model_at(&self, measured: Complex64, omega: Complex64) -> Complex64 {
        measured / self.factor_at(omega)
    }

    /// A measured value at `f_hz` in the model's quantity.
    pub fn to_model(&self, measured: Complex64, f_hz: f64) -> Complex64 {
        measured / self.factor(f_hz)
    }

    /// A model value at `f_hz` in the channel's quantity.
    pub fn to_channel(&self, model: Complex64, f_hz: f64) -> Complex64 {
        model * self.factor(f_hz)
    }

    /// A model value at the complex angular frequency `omega` in the channel's quantity, as it is
    /// measured through an exponential window ([`window_omega`](crate::window_omega)).
    pub fn to_channel_at(&self, model: Complex64, omega: Complex64) -> Complex64 {
        model * self.factor_at(omega)
    }
}

/// The FRF of `model` as each channel of `maps` measures it, at the complex angular frequencies
/// `omega` ([`window_omega`](crate::window_omega): σ = 0 for a steady-state line, the window's
/// decay rate for a line measured through an exponential window): one vector per map, one value
/// per frequency. The model is evaluated once for every output.
pub fn channel_frfs(
    model: &dyn Model,
    maps: &[ChannelMap],
    omega: &[Complex64],
) -> Result<Vec<Vec<Complex64>>> {
    let h = model.frf_at(omega)?;
    Ok(maps
        .iter()
        .map(|map| {
            h[map.output]
                .iter()
                .zip(omega)
                .map(|(&z, &w)| map.to_channel_at(z, w))
                .collect()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::{Body, ChainDef, ChainModel, Link};

    #[test]
    fn an_accelerometer_over_a_force_sensor_is_minus_omega_squared_times_receptance() {
        let model = ChainModel::new(ChainDef {
            bodies: vec![Body::with_mass("m", 2.0)],
            links: vec![Link::spring("k", 800.0, 0.0)],
            ..Default::default()
        })
        .unwrap();
        let acc =
            ChannelMap::locate(&model, "m", Quantity::Acceleration, Some(Quantity::Force)).unwrap();
        assert_eq!((acc.output, acc.dof, acc.order), (0, 0, 2));
        let f = 3.0;
        let w = 2.0 * std::f64::consts::PI * f;
        let x = Complex64::new(0.25, -0.5);
        let a = acc.to_channel(x, f);
        assert!((a - x * (-w * w)).norm() < 1e-12 * a.norm());
        assert!((acc.to_model(a, f) - x).norm() < 1e-15);
        // Base and body accelerometers measure the transmissibility itself.
        let same = ChannelMap::locate(
            &model,
            "m",
            Quantity::Acceleration,
            Some(Quantity::Acceleration),
        )
        .unwrap();
        assert_eq!(same.order, 0);
        assert_eq!(same.to_channel(x, f), x);
        // A velocity sensor over a displacement input: one factor iω.
        let v = ChannelMap::locate(
            &model,
            "m",
            Quantity::Velocity,
            Some(Quantity::Displacement),
        )
        .unwrap();
        assert!((v.factor(f) - Complex64::new(0.0, w)).norm() < 1e-12);
        assert!(ChannelMap::locate(&model, "q", Quantity::Velocity, None).is_err());
    }

    /// Through an exponential window exp(−σt) a channel sees the model at ω − iσ: for one mass on
    /// a spring and damper, base acceleration in and acceleration out, the transmissibility
    /// (k + sb)/(k + sb + s²m) at s = iω + σ, written out by hand; at σ = 0 the steady state.
    #[test]
    fn channel_frfs_through_a_window_are_the_model_at_the_shifted_frequency() {
        let (m, k, zeta) = (2.0, 800.0, 0.02);
        let model = ChainModel::new(ChainDef {
            bodies: vec![Body::with_mass("m", m)],
            links: vec![Link::spring("k", k, zeta)],
            ..Default::default()
        })
        .unwrap();
        let b = 2.0 * zeta * (k * m).sqrt();
        let acc = ChannelMap::locate(
            &model,
            "m",
            Quantity::Acceleration,
            Some(Quantity::Acceleration),
        )
        .unwrap();
        let f = [1.0, 3.18, 7.5];
        for sigma in [0.0, 2.5] {
            let omega: Vec<Complex64> = f.iter().map(|&f| crate::window_omega(f, sigma)).collect();
            let h = channel_frfs(&model, &[acc], &omega).unwrap();
            for (&w, &got) in omega.iter().zip(&h[0]) {
                let s = Complex64::i() * w;
                let expected = (k + s * b) / (k + s * b + s * s * m);
                assert!(
                    (got - expected).norm() <= 1e-12 * expected.norm(),
                    "σ {sigma}, ω {w}: {got} vs {expected}"
                );
            }
        }
        // Two time derivatives more than the input (here: over a force sensor): the factor (iω)²
        // is taken at the same shifted frequency.
        let force =
            ChannelMap::locate(&model, "m", Quantity::Acceleration, Some(Quantity::Force)).unwrap();
        let w = crate::window_omega(3.18, 2.5);
        let got = channel_frfs(&model, &[force], &[w]).unwrap()[0][0];
        let s = Complex64::i() * w;
        let expected = s * s * (k + s * b) / (k + s * b + s * s * m);
        assert!((got - expected).norm() <= 1e-12 * expected.norm());
    }
}

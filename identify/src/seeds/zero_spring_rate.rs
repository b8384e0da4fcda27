//! The \[NASA\] zero-spring-rate vertical mechanism (docs/physics.md, "Suspension models").

use std::collections::BTreeMap;
use std::f64::consts::PI;

use nalgebra::{DMatrix, dvector};

use super::{SeedKind, seed_params, value_or_default};
use crate::error::{Error, Result};
use crate::mck::{DynamicSystem, Input, Mck};
use crate::model::Model;
use crate::params::{Parameterized, unknown_parameter};

/// How the \[NASA\] zero-spring-rate mechanism is tuned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZeroSpringTuning {
    /// A given side-spring preload P_c, lb (parameter `preload_lb`).
    PreloadLb(f64),
    /// The preload that gives this natural frequency, Hz (\[NASA\] eq. 9; parameter
    /// `target_frequency_hz`).
    TargetFrequencyHz(f64),
}

impl ZeroSpringTuning {
    /// The parameter names of the two tunings, of which a manifest gives exactly one.
    pub const KEYS: [&'static str; 2] = ["preload_lb", "target_frequency_hz"];

    /// Its parameter name and value.
    pub fn param(self) -> (&'static str, f64) {
        match self {
            ZeroSpringTuning::PreloadLb(p) => (Self::KEYS[0], p),
            ZeroSpringTuning::TargetFrequencyHz(f) => (Self::KEYS[1], f),
        }
    }
}

seed_params! {
    /// \[NASA\] zero-spring-rate vertical mechanism, one vertical dof driven by its support:
    /// K_eff = K_m − 2F_C/r with F_C = P_c·a/L (\[NASA\] eq. 8); for a target frequency,
    /// K_eff = (W/g)·ω² and P_c = (K_m − K_eff)·r·L/(2a) (\[NASA\] eq. 9). Damping
    /// b = 2ζ√(K_eff·W/g).
    ///
    /// Defaults: the 145 lb load and 0.105 Hz tuning of \[NASA\]'s free-decay test; the geometry
    /// (K_m, r, L, a) and ζ are illustrative, since the source prints no values for them.
    /// Parameter names: the field names, plus `preload_lb` or `target_frequency_hz`.
    pub struct ZeroSpringRate {
        /// Load weight W, lb.
        load_weight_lb: None, Positive;
        /// Main spring stiffness K_m, lb/in.
        spring_stiffness_lb_per_in: None, Positive;
        /// Horizontal member length r, in.
        member_length_in: None, Positive;
        /// Vertical member length L, in.
        vertical_length_in: None, Positive;
        /// Side-spring offset a from the upper joint, in.
        side_offset_in: None, Positive;
        /// Damping ratio ζ.
        damping_ratio: Some(0.0), NonNegative;
        /// Gravity g, in/s² (386.4).
        g_in_per_s2: Some(386.4), Positive;
    }
    extra {
        /// Preload or target frequency.
        tuning: ZeroSpringTuning,
    }
}

impl Default for ZeroSpringRate {
    fn default() -> Self {
        Self {
            load_weight_lb: 145.0,
            spring_stiffness_lb_per_in: 20.0,
            member_length_in: 12.0,
            vertical_length_in: 24.0,
            side_offset_in: 6.0,
            damping_ratio: 0.01,
            g_in_per_s2: 386.4,
            tuning: ZeroSpringTuning::TargetFrequencyHz(0.105),
        }
    }
}

impl ZeroSpringRate {
    /// From manifest values by name (the default where a value is absent); exactly one of
    /// [`ZeroSpringTuning::KEYS`] sets the tuning.
    pub fn from_values(values: &BTreeMap<String, f64>) -> Result<Self> {
        let tuning = match (values.get("preload_lb"), values.get("target_frequency_hz")) {
            (Some(&p), None) => ZeroSpringTuning::PreloadLb(p),
            (None, Some(&f)) => ZeroSpringTuning::TargetFrequencyHz(f),
            _ => {
                return Err(Error::Missing {
                    part: "model".into(),
                    key: "preload_lb".into(),
                    hint: "give exactly one of preload_lb or target_frequency_hz".into(),
                });
            }
        };
        let mut out = Self {
            tuning,
            ..Self::default()
        };
        for p in Self::PARAMS {
            let v = value_or_default(values, p.name, p.default)?;
            out.set_param(p.name, v);
        }
        Ok(out)
    }

    /// The effective vertical stiffness K_eff, lb/in.
    pub fn effective_stiffness_lb_per_in(&self) -> f64 {
        match self.tuning {
            ZeroSpringTuning::PreloadLb(pc) => {
                let fc = pc * self.side_offset_in / self.vertical_length_in;
                self.spring_stiffness_lb_per_in - 2.0 * fc / self.member_length_in
            }
            ZeroSpringTuning::TargetFrequencyHz(f) => {
                self.load_weight_lb / self.g_in_per_s2 * (2.0 * PI * f).powi(2)
            }
        }
    }

    /// The side-spring preload P_c, lb (\[NASA\] eq. 9 when tuned by frequency).
    pub fn preload_lb(&self) -> f64 {
        match self.tuning {
            ZeroSpringTuning::PreloadLb(pc) => pc,
            ZeroSpringTuning::TargetFrequencyHz(_) => {
                (self.spring_stiffness_lb_per_in - self.effective_stiffness_lb_per_in())
                    * self.member_length_in
                    * self.vertical_length_in
                    / (2.0 * self.side_offset_in)
            }
        }
    }

    /// The one-dof matrices, base input through K_eff and b.
    pub fn to_mck(&self) -> Result<Mck> {
        let m = Error::positive("load_weight_lb", self.load_weight_lb)? / self.g_in_per_s2;
        let k = self.effective_stiffness_lb_per_in();
        let b = 2.0 * self.damping_ratio * (k.abs() * m).sqrt();
        Mck::new(
            super::dof_names(SeedKind::ZeroSpringRate),
            DMatrix::from_element(1, 1, m),
            DMatrix::from_element(1, 1, k),
        )?
        .with_damping(DMatrix::from_element(1, 1, b))?
        .with_input(Input::base(dvector![k], dvector![b]))
    }
}

impl Parameterized for ZeroSpringRate {
    fn param_names(&self) -> Vec<String> {
        let mut v = self.own_and_base_names();
        v.push(self.tuning.param().0.into());
        v
    }

    fn get(&self, name: &str) -> Result<f64> {
        match self.tuning.param() {
            (key, value) if key == name => Ok(value),
            _ => self
                .param(name)
                .ok_or_else(|| unknown_parameter(name, self.param_names())),
        }
    }

    fn set(&mut self, name: &str, value: f64) -> Result<()> {
        match (name, self.tuning) {
            ("preload_lb", ZeroSpringTuning::PreloadLb(_)) => {
                self.tuning = ZeroSpringTuning::PreloadLb(value)
            }
            ("target_frequency_hz", ZeroSpringTuning::TargetFrequencyHz(_)) => {
                self.tuning = ZeroSpringTuning::TargetFrequencyHz(value)
            }
            _ if self.set_param(name, value) => {}
            _ => return Err(unknown_parameter(name, self.param_names())),
        }
        Ok(())
    }
}

impl Model for ZeroSpringRate {
    fn dof_names(&self) -> Vec<String> {
        super::dof_names(SeedKind::ZeroSpringRate)
    }
    fn outputs(&self) -> Vec<usize> {
        vec![0]
    }
    fn mck(&self) -> Result<Mck> {
        self.to_mck()
    }
    fn dynamic_system(&self, omega: num_complex::Complex64) -> Result<DynamicSystem> {
        Ok(self.to_mck()?.dynamic_system(omega))
    }
    fn clone_model(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }
}

//! The seed models: named model kinds with their own parameters, built exactly as the sources
//! write them (docs/physics.md, "Suspension models" and "Inverted pendulum"). `Default` gives the
//! published inputs where the sources print them.
//!
//! Each kind declares its parameters once, in the struct that holds them ([`SeedParam`]: the
//! manifest key, its default when optional, its range), and its degrees of freedom once
//! ([`SeedKind::dofs`], with the names the sources use). `ingest` reads a manifest's seed
//! `[model]` table against [`SeedKind::params`] into a [`SeedDef`], and [`SeedDef::build`] makes
//! the model from it.
//!
//! Units: the \[NASA\] models work in inches, pounds (force) and seconds, with masses W/g in
//! lb·s²/in and g = 386.4 in/s²; their frequencies come out in Hz ([`SeedKind::units`]). The
//! \[EIB\] inverted pendulum is SI. Parameter names are the field names (`h_in`,
//! `k_x_lb_per_in`, …).
//!
//! Inputs (the sources model free vibration, so the drive is a convention of this crate): the
//! \[NASA\] models are driven by a force on their first dof (the cart force F_c for the cart
//! models), the zero-spring-rate mechanism and the inverted pendulum by motion of their base.

mod cart_pendulum;
mod inverted_pendulum;
mod nasa;
#[cfg(test)]
mod tests;
mod zero_spring_rate;

pub use cart_pendulum::CartPendulum;
pub use inverted_pendulum::InvertedPendulum;
pub use nasa::{NasaLateral2Dof, NasaLateral3Dof, NasaZeroG2Dof};
pub use zero_spring_rate::{ZeroSpringRate, ZeroSpringTuning};

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use strum::{Display, EnumString, IntoStaticStr, VariantNames};

use crate::error::{Error, Result};
use crate::model::Model;

/// The range a seed parameter must lie in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamRange {
    /// Any finite number.
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
}

impl ParamRange {
    /// Whether `x` lies in the range.
    pub fn accepts(self, x: f64) -> bool {
        x.is_finite()
            && match self {
                ParamRange::Finite => true,
                ParamRange::Positive => x > 0.0,
                ParamRange::NonNegative => x >= 0.0,
            }
    }
}

/// One parameter of a seed model, as a manifest gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedParam {
    /// The manifest key and parameter name, e.g. `k_x_lb_per_in`.
    pub name: &'static str,
    /// The value when the manifest leaves the key out; `None`: required.
    pub default: Option<f64>,
    /// The values allowed.
    pub range: ParamRange,
}

/// Model units per SI unit of length and force: how SI forces and lengths convert into the
/// units a model's matrices are written in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelUnits {
    /// Model length units per metre.
    pub length_per_m: f64,
    /// Model force units per newton.
    pub force_per_n: f64,
}

impl ModelUnits {
    /// SI units.
    pub const SI: ModelUnits = ModelUnits {
        length_per_m: 1.0,
        force_per_n: 1.0,
    };
    /// Inches and pounds force (1 in = 0.0254 m, 1 lbf = 4.448 221 615 260 5 N).
    pub const INCH_POUND: ModelUnits = ModelUnits {
        length_per_m: 1.0 / 0.0254,
        force_per_n: 1.0 / 4.448_221_615_260_5,
    };
}

/// The seed model kinds, named as in the manifest's `[model] kind`.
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
pub enum SeedKind {
    /// \[NASA\] 2-DOF lateral/torsion model, cart fixed.
    #[strum(serialize = "nasa-lateral-2dof")]
    #[serde(rename = "nasa-lateral-2dof")]
    NasaLateral2Dof,
    /// \[NASA\] 2-DOF model in zero g (the target modes).
    #[strum(serialize = "nasa-zero-g-2dof")]
    #[serde(rename = "nasa-zero-g-2dof")]
    NasaZeroG2Dof,
    /// \[NASA\] 3-DOF model, cart free.
    #[strum(serialize = "nasa-lateral-3dof")]
    #[serde(rename = "nasa-lateral-3dof")]
    NasaLateral3Dof,
    /// \[NASA\] eq. 12, the pendulum on a moving cart.
    #[strum(serialize = "cart-pendulum")]
    #[serde(rename = "cart-pendulum")]
    CartPendulum,
    /// \[NASA\] zero-spring-rate vertical mechanism.
    #[strum(serialize = "zero-spring-rate")]
    #[serde(rename = "zero-spring-rate")]
    ZeroSpringRate,
    /// \[EIB\] inverted pendulum.
    #[strum(serialize = "inverted-pendulum")]
    #[serde(rename = "inverted-pendulum")]
    InvertedPendulum,
}

impl SeedKind {
    /// The parameters of this kind, in manifest order.
    ///
    /// | kind | parameters (default) |
    /// |---|---|
    /// | nasa-lateral-2dof, nasa-zero-g-2dof | suspended_weight_lb, g_in_per_s2 (386.4), inertia_lb_in2 (I·g), wheel_inertia_lb_in2, length_in, offset_in (b), k_x_lb_per_in, k_theta_lb_in_per_rad, h_in (0) |
    /// | nasa-lateral-3dof | the above plus cart_weight_lb, cart_damping_lb_s_per_in (0), control_gain_lb_per_in (0) |
    /// | cart-pendulum | suspended_weight_lb, cart_weight_lb, length_in, k_lb_per_in, g_in_per_s2 (386.4), cart_damping_lb_s_per_in (0), control_gain_lb_per_in (0) |
    /// | zero-spring-rate | load_weight_lb, spring_stiffness_lb_per_in (K_m), member_length_in (r), vertical_length_in (L), side_offset_in (a), damping_ratio (0), g_in_per_s2 (386.4), and exactly one of [`SeedKind::one_of`] |
    /// | inverted-pendulum | stiffness_n_m_per_rad (k), length_m (L₁), top_mass_kg (m₁), leg_mass_kg (m₂), inertia_kg_m2 (J₀), g_m_per_s2 (9.81), damping_ratio (0) |
    pub fn params(self) -> Vec<SeedParam> {
        match self {
            SeedKind::NasaLateral2Dof | SeedKind::NasaZeroG2Dof => NasaLateral2Dof::PARAMS.to_vec(),
            SeedKind::NasaLateral3Dof => {
                [NasaLateral2Dof::PARAMS, NasaLateral3Dof::PARAMS].concat()
            }
            SeedKind::CartPendulum => CartPendulum::PARAMS.to_vec(),
            SeedKind::ZeroSpringRate => ZeroSpringRate::PARAMS.to_vec(),
            SeedKind::InvertedPendulum => InvertedPendulum::PARAMS.to_vec(),
        }
    }

    /// Keys of which a manifest gives exactly one (each positive), beyond [`SeedKind::params`]:
    /// the zero-spring-rate mechanism is tuned by its preload or by its frequency.
    pub fn one_of(self) -> &'static [&'static str] {
        match self {
            SeedKind::ZeroSpringRate => &ZeroSpringTuning::KEYS,
            _ => &[],
        }
    }

    /// The names of the model's degrees of freedom (which channels name as `body`), as the
    /// sources write them: φ and θ the pendulum and torsion angles, x_o and x_e the \[NASA\]
    /// zero-g coordinates, x_c the cart, x₁ and x₂ the cart and the structure of \[NASA\] eq. 12,
    /// x₁ the \[EIB\] table, x the vertical motion of the zero-spring-rate mechanism.
    pub fn dofs(self) -> &'static [&'static str] {
        match self {
            SeedKind::NasaLateral2Dof => &["phi", "theta"],
            SeedKind::NasaZeroG2Dof => &["x_o", "x_e"],
            SeedKind::NasaLateral3Dof => &["x_c", "phi", "theta"],
            SeedKind::CartPendulum => &["x_1", "x_2"],
            SeedKind::ZeroSpringRate => &["x"],
            SeedKind::InvertedPendulum => &["x_1"],
        }
    }

    /// Older dof names still accepted, each with the name that replaced it: `(old, new)`.
    pub fn renamed_dofs(self) -> &'static [(&'static str, &'static str)] {
        match self {
            SeedKind::CartPendulum => &[("x_cart", "x_1"), ("x_structure", "x_2")],
            SeedKind::ZeroSpringRate => &[("z", "x")],
            SeedKind::InvertedPendulum => &[("x1", "x_1")],
            _ => &[],
        }
    }

    /// The units of the model's matrices.
    pub fn units(self) -> ModelUnits {
        match self {
            SeedKind::InvertedPendulum => ModelUnits::SI,
            _ => ModelUnits::INCH_POUND,
        }
    }
}

/// A seed model as a manifest defines it: its kind and the value of every parameter (defaults
/// filled in), plus the one key of [`SeedKind::one_of`] given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedDef {
    /// The kind.
    pub kind: SeedKind,
    /// Parameter values by name.
    pub params: BTreeMap<String, f64>,
}

impl SeedDef {
    /// A parameter's value.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.params.get(name).copied()
    }

    /// The model.
    pub fn build(&self) -> Result<Box<dyn Model>> {
        let p = &self.params;
        let model: Box<dyn Model> = match self.kind {
            SeedKind::NasaLateral2Dof => Box::new(NasaLateral2Dof::from_values(p)?),
            SeedKind::NasaZeroG2Dof => Box::new(NasaZeroG2Dof {
                base: NasaLateral2Dof::from_values(p)?,
            }),
            SeedKind::NasaLateral3Dof => Box::new(NasaLateral3Dof::from_values(p)?),
            SeedKind::CartPendulum => Box::new(CartPendulum::from_values(p)?),
            SeedKind::ZeroSpringRate => Box::new(ZeroSpringRate::from_values(p)?),
            SeedKind::InvertedPendulum => Box::new(InvertedPendulum::from_values(p)?),
        };
        // Bad values surface here, not in a later stage.
        model.mck()?;
        Ok(model)
    }
}

/// A value of `values`, or `default`; an error naming the key when neither exists.
fn value_or_default(
    values: &BTreeMap<String, f64>,
    name: &str,
    default: Option<f64>,
) -> Result<f64> {
    values
        .get(name)
        .copied()
        .or(default)
        .ok_or_else(|| Error::Missing {
            part: "model".into(),
            key: name.into(),
            hint: "a required parameter of this model kind".into(),
        })
}

fn dof_names(kind: SeedKind) -> Vec<String> {
    kind.dofs().iter().map(|s| s.to_string()).collect()
}

/// Declares a seed model's parameter struct once: its fields (each an `f64` parameter with its
/// documentation, manifest default and range), the `PARAMS` table built from them and the
/// name-based accessors. The struct may start with `base`, the parameters of another seed model
/// it extends (`pub struct A: B { .. }`), and end with fields that are not parameters
/// (`extra { .. }`).
macro_rules! seed_params {
    (
        $(#[$meta:meta])*
        pub struct $ty:ident $(: $base:ty)? {
            $( $(#[$fmeta:meta])* $field:ident: $default:expr, $range:ident; )*
        }
        $( extra { $( $(#[$emeta:meta])* $efield:ident: $ety:ty, )* } )?
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $ty {
            $(
                /// The parameters it extends.
                pub base: $base,
            )?
            $( $(#[$fmeta])* pub $field: f64, )*
            $( $( $(#[$emeta])* pub $efield: $ety, )* )?
        }

        impl $ty {
            /// Its own parameters (beyond `base`): manifest key, default when optional, range.
            pub const PARAMS: &'static [$crate::seeds::SeedParam] = &[
                $( $crate::seeds::SeedParam {
                    name: stringify!($field),
                    default: $default,
                    range: $crate::seeds::ParamRange::$range,
                }, )*
            ];

            /// Every parameter's name, `base` first.
            fn own_and_base_names(&self) -> Vec<String> {
                let mut names: Vec<String> = $crate::seeds::seed_params!(@base_names self $($base)?);
                names.extend([$(stringify!($field).to_string()),*]);
                names
            }

            /// A parameter's value by name.
            fn param(&self, name: &str) -> Option<f64> {
                match name {
                    $( stringify!($field) => Some(self.$field), )*
                    _ => $crate::seeds::seed_params!(@base_get self name $($base)?),
                }
            }

            /// Sets a parameter by name; `false` when there is none of that name.
            fn set_param(&mut self, name: &str, value: f64) -> bool {
                match name {
                    $( stringify!($field) => {
                        self.$field = value;
                        true
                    } )*
                    _ => $crate::seeds::seed_params!(@base_set self name value $($base)?),
                }
            }
        }
    };
    (@base_names $self:ident) => { Vec::new() };
    (@base_names $self:ident $base:ty) => { $crate::params::Parameterized::param_names(&$self.base) };
    (@base_get $self:ident $name:ident) => { None };
    (@base_get $self:ident $name:ident $base:ty) => {
        $crate::params::Parameterized::get(&$self.base, $name).ok()
    };
    (@base_set $self:ident $name:ident $value:ident) => {{
        let _ = $value;
        false
    }};
    (@base_set $self:ident $name:ident $value:ident $base:ty) => {
        $crate::params::Parameterized::set(&mut $self.base, $name, $value).is_ok()
    };
}
pub(crate) use seed_params;

/// `Parameterized` and `Model` for a seed model with `to_mck`, parameters from
/// [`seed_params!`] and the dofs of its [`SeedKind`].
macro_rules! seed_model {
    ($ty:ty, $kind:expr) => {
        impl $crate::params::Parameterized for $ty {
            fn param_names(&self) -> Vec<String> {
                self.own_and_base_names()
            }

            fn get(&self, name: &str) -> $crate::error::Result<f64> {
                self.param(name)
                    .ok_or_else(|| $crate::params::unknown_parameter(name, self.param_names()))
            }

            fn set(&mut self, name: &str, value: f64) -> $crate::error::Result<()> {
                if self.set_param(name, value) {
                    Ok(())
                } else {
                    Err($crate::params::unknown_parameter(name, self.param_names()))
                }
            }
        }

        impl $crate::model::Model for $ty {
            fn dof_names(&self) -> Vec<String> {
                $crate::seeds::dof_names($kind)
            }

            fn outputs(&self) -> Vec<usize> {
                (0..$kind.dofs().len()).collect()
            }

            fn mck(&self) -> $crate::error::Result<$crate::mck::Mck> {
                self.to_mck()
            }

            fn dynamic_system(
                &self,
                omega: num_complex::Complex64,
            ) -> $crate::error::Result<$crate::mck::DynamicSystem> {
                Ok(self.to_mck()?.dynamic_system(omega))
            }

            fn clone_model(&self) -> Box<dyn $crate::model::Model> {
                Box::new(self.clone())
            }
        }
    };
}
pub(crate) use seed_model;

/// `from_values` for a model whose parameters are all declared by [`seed_params!`] (its `base`
/// built first when it extends another).
macro_rules! from_values {
    ($ty:ident $(: $base:ty)?) => {
        impl $ty {
            /// From manifest values by name (the default where a value is absent).
            pub fn from_values(
                values: &std::collections::BTreeMap<String, f64>,
            ) -> $crate::error::Result<Self> {
                let mut out = Self {
                    $( base: <$base>::from_values(values)?, )?
                    ..Self::default()
                };
                for p in Self::PARAMS {
                    let v = $crate::seeds::value_or_default(values, p.name, p.default)?;
                    out.set_param(p.name, v);
                }
                Ok(out)
            }
        }
    };
}
pub(crate) use from_values;

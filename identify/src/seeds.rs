//! The seed models: named model kinds with their own parameter structs, built exactly as
//! PHYSICS.md §4–§6 writes them. `Default` gives the published inputs where the sources print
//! them.
//!
//! Units: the \[NASA\] models work in inches, pounds (force) and seconds, with masses W/g in
//! lb·s²/in and g = 386.4 in/s²; their frequencies come out in Hz. The \[EIB\] inverted pendulum
//! is SI. Parameter names are the struct field names (`h_in`, `k_x_lb_per_in`, …).
//!
//! Inputs (the sources model free vibration, so the drive is a convention of this crate): the
//! \[NASA\] models are driven by a force on their first dof (the cart force F_c for the cart
//! models), the zero-spring-rate mechanism and the inverted pendulum by motion of their base.

use crate::error::{Error, Result};
use crate::mck::{DynamicSystem, Input, Mck};
use crate::model::Model;
use crate::params::{Parameterized, unknown_parameter};
use nalgebra::{DMatrix, DVector, dvector};
use std::f64::consts::PI;

macro_rules! seed_model {
    ($ty:ident, [$($dof:literal),*], { $($field:ident),* $(,)? }) => {
        impl Parameterized for $ty {
            fn param_names(&self) -> Vec<String> {
                vec![$(stringify!($field).to_string()),*]
            }

            fn get(&self, name: &str) -> Result<f64> {
                match name {
                    $(stringify!($field) => Ok(self.$field),)*
                    _ => Err(unknown_parameter(name, self.param_names())),
                }
            }

            fn set(&mut self, name: &str, value: f64) -> Result<()> {
                match name {
                    $(stringify!($field) => {
                        self.$field = value;
                        Ok(())
                    })*
                    _ => Err(unknown_parameter(name, self.param_names())),
                }
            }
        }

        impl Model for $ty {
            fn dof_names(&self) -> Vec<String> {
                vec![$($dof.to_string()),*]
            }

            fn outputs(&self) -> Vec<usize> {
                (0..[$($dof),*].len()).collect()
            }

            fn mck(&self) -> Result<Mck> {
                self.to_mck()
            }

            fn dynamic_system(&self, omega: f64) -> Result<DynamicSystem> {
                Ok(self.to_mck()?.dynamic_system(omega))
            }

            fn clone_model(&self) -> Box<dyn Model> {
                Box::new(self.clone())
            }
        }
    };
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

fn mat(n: usize, rows: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(n, n, rows)
}

/// \[NASA\] 2-DOF lateral/torsion model with the cart fixed, dofs [φ, θ] (PHYSICS.md §5):
/// M = [[Mℓ², −Mℓh], [−Mℓh, I_T + Mh²]],
/// K = [[k_xℓ² + Mgℓ, −k_xℓ(h+b)], [−k_xℓ(h+b), k_θ + Mgh + k_x(h+b)²]],
/// with M = W/g, I = 1777/g, I_w = 338/g, I_T = I + I_w.
#[derive(Debug, Clone, PartialEq)]
pub struct NasaLateral2Dof {
    /// Suspended weight Mg, lb (99.48).
    pub suspended_weight_lb: f64,
    /// Gravity g, in/s² (386.4).
    pub g_in_per_s2: f64,
    /// Structure inertia times g, lb·in² (1777): I = 1777/g.
    pub inertia_lb_in2: f64,
    /// Wheel inertia times g, lb·in² (338): I_w = 338/g.
    pub wheel_inertia_lb_in2: f64,
    /// Pendulum length ℓ, in (88.625).
    pub length_in: f64,
    /// Offset b, in (3).
    pub offset_in: f64,
    /// Lateral spring k_x, lb/in (0.756).
    pub k_x_lb_per_in: f64,
    /// Torsion spring k_θ, lb·in/rad (194.5).
    pub k_theta_lb_in_per_rad: f64,
    /// h = h₁ − h₂, in (0).
    pub h_in: f64,
}

impl Default for NasaLateral2Dof {
    fn default() -> Self {
        Self {
            suspended_weight_lb: 99.48,
            g_in_per_s2: 386.4,
            inertia_lb_in2: 1777.0,
            wheel_inertia_lb_in2: 338.0,
            length_in: 88.625,
            offset_in: 3.0,
            k_x_lb_per_in: 0.756,
            k_theta_lb_in_per_rad: 194.5,
            h_in: 0.0,
        }
    }
}

impl NasaLateral2Dof {
    fn masses(&self) -> (f64, f64) {
        let g = self.g_in_per_s2;
        (
            self.suspended_weight_lb / g,
            (self.inertia_lb_in2 + self.wheel_inertia_lb_in2) / g,
        )
    }

    /// The matrices of PHYSICS.md §5, force input on φ.
    pub fn to_mck(&self) -> Result<Mck> {
        let (m, it) = self.masses();
        let (g, l, b, h) = (self.g_in_per_s2, self.length_in, self.offset_in, self.h_in);
        let (kx, kt) = (self.k_x_lb_per_in, self.k_theta_lb_in_per_rad);
        let mm = mat(2, &[m * l * l, -m * l * h, -m * l * h, it + m * h * h]);
        let k = mat(
            2,
            &[
                kx * l * l + m * g * l,
                -kx * l * (h + b),
                -kx * l * (h + b),
                kt + m * g * h + kx * (h + b).powi(2),
            ],
        );
        Mck::new(names(&["phi", "theta"]), mm, k)
    }
}

seed_model!(NasaLateral2Dof, ["phi", "theta"], {
    suspended_weight_lb, g_in_per_s2, inertia_lb_in2, wheel_inertia_lb_in2, length_in,
    offset_in, k_x_lb_per_in, k_theta_lb_in_per_rad, h_in,
});

/// \[NASA\] 2-DOF model in zero g (the target modes), dofs [x_o, x_e] (PHYSICS.md §5):
/// M = [[M + I_T/b², −I_T/b²], [−I_T/b², I_T/b²]], K = [[k_θ/b², −k_θ/b²], [−k_θ/b², k_x + k_θ/b²]].
/// The parameters are those of [`NasaLateral2Dof`] (ℓ and h do not enter).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NasaZeroG2Dof {
    /// The shared \[NASA\] inputs.
    pub base: NasaLateral2Dof,
}

impl NasaZeroG2Dof {
    /// The matrices of PHYSICS.md §5, force input on x_o.
    pub fn to_mck(&self) -> Result<Mck> {
        let (m, it) = self.base.masses();
        let b2 = self.base.offset_in.powi(2);
        let (kx, kt) = (self.base.k_x_lb_per_in, self.base.k_theta_lb_in_per_rad);
        let mm = mat(2, &[m + it / b2, -it / b2, -it / b2, it / b2]);
        let k = mat(2, &[kt / b2, -kt / b2, -kt / b2, kx + kt / b2]);
        Mck::new(names(&["x_o", "x_e"]), mm, k)
    }
}

impl Parameterized for NasaZeroG2Dof {
    fn param_names(&self) -> Vec<String> {
        self.base.param_names()
    }
    fn get(&self, name: &str) -> Result<f64> {
        self.base.get(name)
    }
    fn set(&mut self, name: &str, value: f64) -> Result<()> {
        self.base.set(name, value)
    }
}

impl Model for NasaZeroG2Dof {
    fn dof_names(&self) -> Vec<String> {
        names(&["x_o", "x_e"])
    }
    fn outputs(&self) -> Vec<usize> {
        vec![0, 1]
    }
    fn mck(&self) -> Result<Mck> {
        self.to_mck()
    }
    fn dynamic_system(&self, omega: f64) -> Result<DynamicSystem> {
        Ok(self.to_mck()?.dynamic_system(omega))
    }
    fn clone_model(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }
}

/// \[NASA\] 3-DOF model with the cart free, dofs [x_c, φ, θ] (PHYSICS.md §5):
/// M = [[M + m_w, Mℓ, −Mh], [Mℓ, Mℓ², −Mℓh], [−Mh, −Mℓh, I_T + Mh²]],
/// K = [[k_x, k_xℓ, −k_x(h+b)], [k_xℓ, k_xℓ² + Mgℓ, −k_xℓ(h+b)],
///      [−k_x(h+b), −k_xℓ(h+b), k_θ + Mgh + k_x(h+b)²]].
/// A cart damper c_v adds to the (x_c, x_c) entry of B; proportional control
/// F_c = C_p(x_d − x_c) adds C_p to the (x_c, x_c) entry of K (the drive is then the force C_p·x_d).
#[derive(Debug, Clone, PartialEq)]
pub struct NasaLateral3Dof {
    /// Suspended weight Mg, lb (99.48).
    pub suspended_weight_lb: f64,
    /// Gravity g, in/s² (386.4).
    pub g_in_per_s2: f64,
    /// Structure inertia times g, lb·in² (1777).
    pub inertia_lb_in2: f64,
    /// Wheel inertia times g, lb·in² (338).
    pub wheel_inertia_lb_in2: f64,
    /// Pendulum length ℓ, in (88.625).
    pub length_in: f64,
    /// Offset b, in (3).
    pub offset_in: f64,
    /// Lateral spring k_x, lb/in (0.756).
    pub k_x_lb_per_in: f64,
    /// Torsion spring k_θ, lb·in/rad (194.5).
    pub k_theta_lb_in_per_rad: f64,
    /// h = h₁ − h₂, in (0).
    pub h_in: f64,
    /// Cart weight m_w·g, lb (2).
    pub cart_weight_lb: f64,
    /// Cart damper c_v, lb·s/in (0).
    pub cart_damping_lb_s_per_in: f64,
    /// Proportional control gain C_p, lb/in (0).
    pub control_gain_lb_per_in: f64,
}

impl Default for NasaLateral3Dof {
    fn default() -> Self {
        let b = NasaLateral2Dof::default();
        Self {
            suspended_weight_lb: b.suspended_weight_lb,
            g_in_per_s2: b.g_in_per_s2,
            inertia_lb_in2: b.inertia_lb_in2,
            wheel_inertia_lb_in2: b.wheel_inertia_lb_in2,
            length_in: b.length_in,
            offset_in: b.offset_in,
            k_x_lb_per_in: b.k_x_lb_per_in,
            k_theta_lb_in_per_rad: b.k_theta_lb_in_per_rad,
            h_in: b.h_in,
            cart_weight_lb: 2.0,
            cart_damping_lb_s_per_in: 0.0,
            control_gain_lb_per_in: 0.0,
        }
    }
}

impl NasaLateral3Dof {
    /// The matrices of PHYSICS.md §5, force input on x_c.
    pub fn to_mck(&self) -> Result<Mck> {
        let g = self.g_in_per_s2;
        let m = self.suspended_weight_lb / g;
        let mw = self.cart_weight_lb / g;
        let it = (self.inertia_lb_in2 + self.wheel_inertia_lb_in2) / g;
        let (l, b, h) = (self.length_in, self.offset_in, self.h_in);
        let (kx, kt) = (self.k_x_lb_per_in, self.k_theta_lb_in_per_rad);
        let hb = h + b;
        #[rustfmt::skip]
        let mm = mat(3, &[
            m + mw, m * l, -m * h,
            m * l, m * l * l, -m * l * h,
            -m * h, -m * l * h, it + m * h * h,
        ]);
        #[rustfmt::skip]
        let mut k = mat(3, &[
            kx, kx * l, -kx * hb,
            kx * l, kx * l * l + m * g * l, -kx * l * hb,
            -kx * hb, -kx * l * hb, kt + m * g * h + kx * hb * hb,
        ]);
        k[(0, 0)] += self.control_gain_lb_per_in;
        let mut bm = DMatrix::zeros(3, 3);
        bm[(0, 0)] = self.cart_damping_lb_s_per_in;
        Mck::new(names(&["x_c", "phi", "theta"]), mm, k)?.with_damping(bm)
    }
}

seed_model!(NasaLateral3Dof, ["x_c", "phi", "theta"], {
    suspended_weight_lb, g_in_per_s2, inertia_lb_in2, wheel_inertia_lb_in2, length_in,
    offset_in, k_x_lb_per_in, k_theta_lb_in_per_rad, h_in, cart_weight_lb,
    cart_damping_lb_s_per_in, control_gain_lb_per_in,
});

/// \[NASA\] eq. 12, the pendulum on a moving cart, dofs [x₁ (cart), x₂ (structure)]:
/// m x₁'' + c_v x₁' + (Mg/L)(x₁ − x₂) = F_c, M x₂'' + (Mg/L + k) x₂ − (Mg/L) x₁ = 0.
/// Proportional control F_c = C_p(x_d − x₁) adds C_p to the (x₁, x₁) entry of K.
#[derive(Debug, Clone, PartialEq)]
pub struct CartPendulum {
    /// Suspended weight Mg, lb (100).
    pub suspended_weight_lb: f64,
    /// Cart weight mg, lb (2).
    pub cart_weight_lb: f64,
    /// Pendulum length L, in (88.6).
    pub length_in: f64,
    /// Lateral spring k on the structure, lb/in (0.756).
    pub k_lb_per_in: f64,
    /// Gravity g, in/s² (386.4).
    pub g_in_per_s2: f64,
    /// Cart damper c_v, lb·s/in (0; \[NASA\] measured about 0.04 for its linear bearing).
    pub cart_damping_lb_s_per_in: f64,
    /// Proportional control gain C_p, lb/in (0).
    pub control_gain_lb_per_in: f64,
}

impl Default for CartPendulum {
    fn default() -> Self {
        Self {
            suspended_weight_lb: 100.0,
            cart_weight_lb: 2.0,
            length_in: 88.6,
            k_lb_per_in: 0.756,
            g_in_per_s2: 386.4,
            cart_damping_lb_s_per_in: 0.0,
            control_gain_lb_per_in: 0.0,
        }
    }
}

impl CartPendulum {
    /// The matrices of \[NASA\] eq. 12, force input on the cart.
    pub fn to_mck(&self) -> Result<Mck> {
        let g = self.g_in_per_s2;
        let (mc, ms) = (self.cart_weight_lb / g, self.suspended_weight_lb / g);
        let kp = self.suspended_weight_lb / self.length_in;
        let mm = mat(2, &[mc, 0.0, 0.0, ms]);
        let k = mat(
            2,
            &[
                kp + self.control_gain_lb_per_in,
                -kp,
                -kp,
                kp + self.k_lb_per_in,
            ],
        );
        let b = mat(2, &[self.cart_damping_lb_s_per_in, 0.0, 0.0, 0.0]);
        Mck::new(names(&["x_cart", "x_structure"]), mm, k)?.with_damping(b)
    }

    /// The cart-fixed (c_v → ∞) frequency √(g/L + k/M)/2π, Hz.
    pub fn cart_fixed_frequency_hz(&self) -> f64 {
        let g = self.g_in_per_s2;
        (g / self.length_in + self.k_lb_per_in * g / self.suspended_weight_lb).sqrt() / (2.0 * PI)
    }
}

seed_model!(CartPendulum, ["x_cart", "x_structure"], {
    suspended_weight_lb, cart_weight_lb, length_in, k_lb_per_in, g_in_per_s2,
    cart_damping_lb_s_per_in, control_gain_lb_per_in,
});

/// How the \[NASA\] zero-spring-rate mechanism is tuned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZeroSpringTuning {
    /// A given side-spring preload P_c, lb.
    PreloadLb(f64),
    /// The preload that gives this natural frequency, Hz (\[NASA\] eq. 9).
    TargetFrequencyHz(f64),
}

/// \[NASA\] zero-spring-rate vertical mechanism (PHYSICS.md §4), one vertical dof driven by its
/// support: K_eff = K_m − 2F_C/r with F_C = P_c·a/L (\[NASA\] eq. 8); for a target frequency,
/// K_eff = (W/g)·ω² and P_c = (K_m − K_eff)·r·L/(2a) (\[NASA\] eq. 9). Damping b = 2ζ√(K_eff·W/g).
///
/// Defaults: the 145 lb load and 0.105 Hz tuning of \[NASA\]'s free-decay test; the geometry
/// (K_m, r, L, a) and ζ are illustrative, since PHYSICS.md prints no values for them.
/// Parameter names: the field names, plus `preload_lb` or `target_frequency_hz`.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroSpringRate {
    /// Load weight W, lb.
    pub load_weight_lb: f64,
    /// Main spring stiffness K_m, lb/in.
    pub spring_stiffness_lb_per_in: f64,
    /// Horizontal member length r, in.
    pub member_length_in: f64,
    /// Vertical member length L, in.
    pub vertical_length_in: f64,
    /// Side-spring offset a from the upper joint, in.
    pub side_offset_in: f64,
    /// Preload or target frequency.
    pub tuning: ZeroSpringTuning,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
    /// Gravity g, in/s² (386.4).
    pub g_in_per_s2: f64,
}

impl Default for ZeroSpringRate {
    fn default() -> Self {
        Self {
            load_weight_lb: 145.0,
            spring_stiffness_lb_per_in: 20.0,
            member_length_in: 12.0,
            vertical_length_in: 24.0,
            side_offset_in: 6.0,
            tuning: ZeroSpringTuning::TargetFrequencyHz(0.105),
            damping_ratio: 0.01,
            g_in_per_s2: 386.4,
        }
    }
}

impl ZeroSpringRate {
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
            names(&["z"]),
            DMatrix::from_element(1, 1, m),
            DMatrix::from_element(1, 1, k),
        )?
        .with_damping(DMatrix::from_element(1, 1, b))?
        .with_input(Input::base(dvector![k], dvector![b]))
    }
}

const ZSR_FIELDS: [&str; 7] = [
    "load_weight_lb",
    "spring_stiffness_lb_per_in",
    "member_length_in",
    "vertical_length_in",
    "side_offset_in",
    "damping_ratio",
    "g_in_per_s2",
];

impl Parameterized for ZeroSpringRate {
    fn param_names(&self) -> Vec<String> {
        let mut v = names(&ZSR_FIELDS);
        v.push(match self.tuning {
            ZeroSpringTuning::PreloadLb(_) => "preload_lb".into(),
            ZeroSpringTuning::TargetFrequencyHz(_) => "target_frequency_hz".into(),
        });
        v
    }

    fn get(&self, name: &str) -> Result<f64> {
        Ok(match (name, self.tuning) {
            ("load_weight_lb", _) => self.load_weight_lb,
            ("spring_stiffness_lb_per_in", _) => self.spring_stiffness_lb_per_in,
            ("member_length_in", _) => self.member_length_in,
            ("vertical_length_in", _) => self.vertical_length_in,
            ("side_offset_in", _) => self.side_offset_in,
            ("damping_ratio", _) => self.damping_ratio,
            ("g_in_per_s2", _) => self.g_in_per_s2,
            ("preload_lb", ZeroSpringTuning::PreloadLb(p)) => p,
            ("target_frequency_hz", ZeroSpringTuning::TargetFrequencyHz(f)) => f,
            _ => return Err(unknown_parameter(name, self.param_names())),
        })
    }

    fn set(&mut self, name: &str, value: f64) -> Result<()> {
        match (name, self.tuning) {
            ("load_weight_lb", _) => self.load_weight_lb = value,
            ("spring_stiffness_lb_per_in", _) => self.spring_stiffness_lb_per_in = value,
            ("member_length_in", _) => self.member_length_in = value,
            ("vertical_length_in", _) => self.vertical_length_in = value,
            ("side_offset_in", _) => self.side_offset_in = value,
            ("damping_ratio", _) => self.damping_ratio = value,
            ("g_in_per_s2", _) => self.g_in_per_s2 = value,
            ("preload_lb", ZeroSpringTuning::PreloadLb(_)) => {
                self.tuning = ZeroSpringTuning::PreloadLb(value)
            }
            ("target_frequency_hz", ZeroSpringTuning::TargetFrequencyHz(_)) => {
                self.tuning = ZeroSpringTuning::TargetFrequencyHz(value)
            }
            _ => return Err(unknown_parameter(name, self.param_names())),
        }
        Ok(())
    }
}

impl Model for ZeroSpringRate {
    fn dof_names(&self) -> Vec<String> {
        names(&["z"])
    }
    fn outputs(&self) -> Vec<usize> {
        vec![0]
    }
    fn mck(&self) -> Result<Mck> {
        self.to_mck()
    }
    fn dynamic_system(&self, omega: f64) -> Result<DynamicSystem> {
        Ok(self.to_mck()?.dynamic_system(omega))
    }
    fn clone_model(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }
}

/// \[EIB\] inverted pendulum (PHYSICS.md §6), one dof (the table x₁) driven by the ground x₀:
/// x₁/x₀ = (ω₀² + βω²)/(ω₀² − ω²) without damping, with
/// M_eff = m₁ + m₂/4 + J₀/L², K_eff = k/L² − g(m₁ + m₂/2)/L, ω₀² = K_eff/M_eff and
/// β = (m₂/4 − J₀/L²)/M_eff. As an [`Mck`]: M = M_eff, K = K_eff, B = b = 2ζ√(K_eff·M_eff), and the
/// base input K_g = K_eff, B_g = b, M_g = J₀/L² − m₂/4 (the centre-of-percussion term).
///
/// Defaults are illustrative (PHYSICS.md prints no values): k = 60 N·m/rad, L = 0.5 m,
/// m₁ = 10 kg, a uniform 1 kg leg with J₀ = m₂L²/12, ζ = 0.01, g = 9.81 m/s² (f₀ ≈ 0.29 Hz).
#[derive(Debug, Clone, PartialEq)]
pub struct InvertedPendulum {
    /// Pivot stiffness k, N·m/rad.
    pub stiffness_n_m_per_rad: f64,
    /// Leg length L₁, m.
    pub length_m: f64,
    /// Top (table) mass m₁, kg.
    pub top_mass_kg: f64,
    /// Leg mass m₂, kg.
    pub leg_mass_kg: f64,
    /// Leg moment of inertia about its centre J₀, kg·m².
    pub inertia_kg_m2: f64,
    /// Gravity g, m/s².
    pub g_m_per_s2: f64,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
}

impl Default for InvertedPendulum {
    fn default() -> Self {
        Self {
            stiffness_n_m_per_rad: 60.0,
            length_m: 0.5,
            top_mass_kg: 10.0,
            leg_mass_kg: 1.0,
            inertia_kg_m2: 1.0 * 0.5 * 0.5 / 12.0,
            g_m_per_s2: 9.81,
            damping_ratio: 0.01,
        }
    }
}

impl InvertedPendulum {
    /// (M_eff, K_eff, β).
    pub fn effective(&self) -> (f64, f64, f64) {
        let l = self.length_m;
        let (m1, m2, j0) = (self.top_mass_kg, self.leg_mass_kg, self.inertia_kg_m2);
        let meff = m1 + m2 / 4.0 + j0 / (l * l);
        let keff = self.stiffness_n_m_per_rad / (l * l) - self.g_m_per_s2 * (m1 + m2 / 2.0) / l;
        (meff, keff, (m2 / 4.0 - j0 / (l * l)) / meff)
    }

    /// ω₀, rad/s (NaN when K_eff < 0: the pendulum is unstable).
    pub fn omega0(&self) -> f64 {
        let (m, k, _) = self.effective();
        (k / m).sqrt()
    }

    /// The one-dof matrices with the base coupling described above.
    pub fn to_mck(&self) -> Result<Mck> {
        Error::positive("length_m", self.length_m)?;
        let (m, k, _) = self.effective();
        let b = 2.0 * self.damping_ratio * (k.abs() * m).sqrt();
        let l = self.length_m;
        let mg = self.inertia_kg_m2 / (l * l) - self.leg_mass_kg / 4.0;
        Mck::new(
            names(&["x1"]),
            DMatrix::from_element(1, 1, m),
            DMatrix::from_element(1, 1, k),
        )?
        .with_damping(DMatrix::from_element(1, 1, b))?
        .with_input(Input::Base {
            k_g: dvector![k],
            b_g: dvector![b],
            m_g: DVector::from_element(1, mg),
            k_g_loss: DVector::zeros(1),
        })
    }
}

seed_model!(InvertedPendulum, ["x1"], {
    stiffness_n_m_per_rad, length_m, top_mass_kg, leg_mass_kg, inertia_kg_m2, g_m_per_s2,
    damping_ratio,
});

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modes::{damped_modes, undamped_modes};
    use crate::testutil::{assert_printed, assert_rel_close};
    use num_complex::Complex64;

    fn freqs(mck: &Mck) -> Vec<f64> {
        undamped_modes(mck)
            .unwrap()
            .iter()
            .map(|m| m.f_hz)
            .collect()
    }

    #[test]
    fn nasa_2dof_cart_fixed_published_frequencies() {
        for (h, f1, f2) in [
            (0.0, 0.4263, 0.9668),
            (2.0, 0.4299, 1.3686),
            (-1.6, 0.3302, 0.5330),
        ] {
            let model = NasaLateral2Dof::default()
                .with_params(&[("h_in", h)])
                .unwrap();
            let f = freqs(&model.to_mck().unwrap());
            assert_printed(f[0], f1, 4, &format!("h = {h}: mode 1"));
            assert_printed(f[1], f2, 4, &format!("h = {h}: mode 2"));
        }
    }

    #[test]
    fn nasa_zero_g_published_frequencies() {
        let f = freqs(&NasaZeroG2Dof::default().to_mck().unwrap());
        assert_printed(f[0], 0.2677, 4, "zero-g mode 1");
        assert_printed(f[1], 0.9666, 4, "zero-g mode 2");
    }

    #[test]
    fn nasa_3dof_published_frequencies() {
        let f = freqs(&NasaLateral3Dof::default().to_mck().unwrap());
        // Published in the order 2.3675, 0.2650, 0.9666.
        assert_printed(f[0], 0.2650, 4, "3-DOF mode 1");
        assert_printed(f[1], 0.9666, 4, "3-DOF mode 2");
        assert_printed(f[2], 2.3675, 4, "3-DOF mode 3");
    }

    #[test]
    fn cart_pendulum_limits() {
        let free = CartPendulum::default();
        let f = freqs(&free.to_mck().unwrap());
        // c_v = 0: the structure's lateral mode sits at the zero-g value √(k/(M + m))/2π.
        let g = 386.4;
        let zero_g = (0.756 * g / 102.0f64).sqrt() / (2.0 * PI);
        assert_rel_close(f[0], zero_g, 2e-3, "c_v = 0 lateral mode");
        assert!((f[0] - 0.27).abs() < 0.005, "about 0.27 Hz: {}", f[0]);
        // Large c_v: the cart sticks and the mode moves to √(g/L + k/M)/2π ≈ 0.43 Hz.
        let stuck = free
            .with_params(&[("cart_damping_lb_s_per_in", 1.0e3)])
            .unwrap();
        let d = damped_modes(&stuck.to_mck().unwrap()).unwrap();
        let osc: Vec<_> = d.iter().filter(|m| m.f_hz > 0.0).collect();
        assert_eq!(osc.len(), 1, "the cart mode is overdamped");
        assert_rel_close(
            osc[0].f_hz,
            free.cart_fixed_frequency_hz(),
            1e-3,
            "stuck cart",
        );
        assert!((osc[0].f_hz - 0.43).abs() < 0.005);
        // Intermediate damping damps the lateral mode; c_v = 0.04 lb·s/in ([NASA] measured).
        let measured = free
            .with_params(&[("cart_damping_lb_s_per_in", 0.04)])
            .unwrap();
        let d = damped_modes(&measured.to_mck().unwrap()).unwrap();
        assert!(d[0].zeta > 0.0 && d[0].zeta < 0.5);
    }

    #[test]
    fn zero_spring_rate_tuning_round_trip() {
        let by_f = ZeroSpringRate::default();
        let f = freqs(&by_f.to_mck().unwrap());
        assert_rel_close(f[0], 0.105, 1e-10, "tuned frequency");
        // Eq. 9 then eq. 8 give back the same K_eff.
        let by_p = ZeroSpringRate {
            tuning: ZeroSpringTuning::PreloadLb(by_f.preload_lb()),
            ..by_f.clone()
        };
        assert_rel_close(
            by_p.effective_stiffness_lb_per_in(),
            by_f.effective_stiffness_lb_per_in(),
            1e-12,
            "K_eff",
        );
        assert!(by_p.param_names().contains(&"preload_lb".to_string()));
        assert!(by_f.get("preload_lb").is_err());
    }

    #[test]
    fn inverted_pendulum_matches_eib_transfer() {
        let ip = InvertedPendulum {
            damping_ratio: 0.0,
            ..Default::default()
        };
        let (_, _, beta) = ip.effective();
        let w0 = ip.omega0();
        // ω₀² = (k/L² − g(m₁ + m₂/2)/L)/(m₁ + m₂/4 + J₀/L²) by hand for the defaults.
        let by_hand = ((60.0 / 0.25 - 9.81 * 10.5 / 0.5) / (10.0 + 0.25 + 1.0 / 12.0f64)).sqrt();
        assert_rel_close(w0, by_hand, 1e-12, "omega0 of the defaults");
        let f = [0.05, 0.2, 0.5, 2.0, 20.0];
        let h = ip.frf(&f).unwrap();
        for (j, &fi) in f.iter().enumerate() {
            let w = 2.0 * PI * fi;
            let exact = (w0 * w0 + beta * w * w) / (w0 * w0 - w * w);
            assert!((h[0][j] - Complex64::new(exact, 0.0)).norm() < 1e-10 * exact.abs());
        }
        // β > 0 (uniform leg): the transfer levels off at −β at high frequency.
        assert!(beta > 0.0);
        assert_rel_close(
            ip.frf(&[1e4]).unwrap()[0][0].re,
            -beta,
            1e-6,
            "high-f level",
        );
    }
}

//! The one representation underneath every model: mass, damping and stiffness matrices with an
//! input and an output selection (docs/architecture.md).
//!
//! Equation of motion, with time in seconds and any consistent units:
//!
//! ```text
//! M ẍ + B ẋ + (K + i K_loss) x = M_g ẍ_g + B_g ẋ_g + (K_g + i K_g,loss) x_g   (base input)
//! M ẍ + B ẋ + (K + i K_loss) x = f e_dof                         (force input)
//! ```
//!
//! `K_loss` is the optional hysteretic (structural) part: a link with loss factor η contributes
//! η·k where it contributes k to K. It is only meaningful in the frequency domain.

use crate::error::{Error, Result};
use crate::params::{Parameterized, unknown_parameter};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// What drives an [`Mck`] system.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// Motion x_g of the base, coupled through stiffness, damping and (rarely) inertia vectors.
    /// The right-hand side at ω is `K_g + i K_g,loss + iω B_g − ω² M_g` times X_g.
    Base {
        /// Stiffness coupling K_g to the base.
        k_g: DVector<f64>,
        /// Damping coupling B_g to the base.
        b_g: DVector<f64>,
        /// Inertial coupling M_g to the base acceleration (zero for chains).
        m_g: DVector<f64>,
        /// Hysteretic part of the stiffness coupling (η·k of a hysteretic first link).
        k_g_loss: DVector<f64>,
    },
    /// A force on one dof (index into [`Mck::dofs`]); the FRF is then a receptance.
    Force {
        /// Index of the driven dof.
        dof: usize,
    },
}

impl Input {
    /// A base input with stiffness and damping coupling and no inertial coupling.
    pub fn base(k_g: DVector<f64>, b_g: DVector<f64>) -> Self {
        let n = k_g.len();
        Input::Base {
            k_g,
            b_g,
            m_g: DVector::zeros(n),
            k_g_loss: DVector::zeros(n),
        }
    }
}

/// The complex dynamic stiffness Z(ω) and right-hand side r(ω) of a model at one frequency:
/// the response is X = Z⁻¹ r per unit input.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicSystem {
    /// Z(ω) = −ω² M + iω B + K (+ frequency-dependent terms).
    pub z: DMatrix<Complex64>,
    /// r(ω), e.g. iω B_g + K_g for base excitation.
    pub rhs: DVector<Complex64>,
}

impl DynamicSystem {
    /// An all-zero system of size `n` (used to accumulate derivatives).
    pub fn zeros(n: usize) -> Self {
        Self {
            z: DMatrix::zeros(n, n),
            rhs: DVector::zeros(n),
        }
    }
}

/// Mass, damping and stiffness matrices with input and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Mck {
    /// Names of the degrees of freedom.
    pub dofs: Vec<String>,
    /// Mass matrix M (symmetric positive definite).
    pub m: DMatrix<f64>,
    /// Viscous damping matrix B.
    pub b: DMatrix<f64>,
    /// Stiffness matrix K (may be singular: rigid-body modes).
    pub k: DMatrix<f64>,
    /// Hysteretic loss matrix K_loss (the imaginary part of the complex stiffness).
    pub k_loss: Option<DMatrix<f64>>,
    /// What drives the system.
    pub input: Input,
    /// Indices of the output dofs, in output order.
    pub outputs: Vec<usize>,
}

impl Mck {
    /// An undamped system driven by a force on dof 0, with every dof as an output.
    pub fn new(dofs: Vec<String>, m: DMatrix<f64>, k: DMatrix<f64>) -> Result<Self> {
        let n = dofs.len();
        check_square("mass matrix", &m, n)?;
        check_square("stiffness matrix", &k, n)?;
        for (what, mat) in [("mass matrix", &m), ("stiffness matrix", &k)] {
            if mat.iter().any(|v| !v.is_finite()) {
                return Err(Error::InvalidValue {
                    what: what.into(),
                    expected: "finite entries".into(),
                    got: f64::NAN,
                });
            }
        }
        Ok(Self {
            outputs: (0..n).collect(),
            b: DMatrix::zeros(n, n),
            k_loss: None,
            input: Input::Force { dof: 0 },
            dofs,
            m,
            k,
        })
    }

    /// Sets the viscous damping matrix.
    pub fn with_damping(mut self, b: DMatrix<f64>) -> Result<Self> {
        check_square("damping matrix", &b, self.n())?;
        self.b = b;
        Ok(self)
    }

    /// Sets the hysteretic loss matrix.
    pub fn with_loss(mut self, k_loss: DMatrix<f64>) -> Result<Self> {
        check_square("loss matrix", &k_loss, self.n())?;
        self.k_loss = Some(k_loss);
        Ok(self)
    }

    /// Sets the input.
    pub fn with_input(mut self, input: Input) -> Result<Self> {
        let n = self.n();
        match &input {
            Input::Base {
                k_g,
                b_g,
                m_g,
                k_g_loss,
            } => {
                for (what, v) in [
                    ("base stiffness", k_g),
                    ("base damping", b_g),
                    ("base mass", m_g),
                    ("base loss", k_g_loss),
                ] {
                    if v.len() != n {
                        return Err(Error::Dimension {
                            what: format!("{what} vector"),
                            expected: format!("{n}"),
                            got: format!("{}", v.len()),
                        });
                    }
                }
            }
            Input::Force { dof } => self.check_dof(*dof)?,
        }
        self.input = input;
        Ok(self)
    }

    /// Sets the output dofs by index.
    pub fn with_outputs(mut self, outputs: Vec<usize>) -> Result<Self> {
        for &o in &outputs {
            self.check_dof(o)?;
        }
        self.outputs = outputs;
        Ok(self)
    }

    /// Number of degrees of freedom.
    pub fn n(&self) -> usize {
        self.dofs.len()
    }

    /// Index of the dof called `name`.
    pub fn dof_index(&self, name: &str) -> Result<usize> {
        self.dofs
            .iter()
            .position(|d| d == name)
            .ok_or_else(|| Error::UnknownName {
                kind: "dof".into(),
                name: name.into(),
                valid: self.dofs.join(", "),
            })
    }

    /// Z(ω) = −ω²M + iωB + K + iK_loss and the input's right-hand side at the complex angular
    /// frequency ω ([`window_omega`](crate::window_omega); the hysteretic part iK_loss is kept
    /// as it is at a real ω).
    pub fn dynamic_system(&self, omega: Complex64) -> DynamicSystem {
        let n = self.n();
        let i = Complex64::i();
        let (iw, w2) = (i * omega, omega * omega);
        let mut z = DMatrix::from_fn(n, n, |r, c| {
            self.k[(r, c)] - w2 * self.m[(r, c)] + iw * self.b[(r, c)]
        });
        if let Some(loss) = &self.k_loss {
            z += loss.map(|v| i * v);
        }
        let rhs = match &self.input {
            Input::Base {
                k_g,
                b_g,
                m_g,
                k_g_loss,
            } => DVector::from_fn(n, |r, _| {
                k_g[r] - w2 * m_g[r] + iw * b_g[r] + i * k_g_loss[r]
            }),
            Input::Force { dof } => {
                let mut r = DVector::zeros(n);
                r[*dof] = Complex64::new(1.0, 0.0);
                r
            }
        };
        DynamicSystem { z, rhs }
    }

    fn check_dof(&self, dof: usize) -> Result<()> {
        if dof < self.n() {
            Ok(())
        } else {
            Err(Error::Dimension {
                what: "dof index".into(),
                expected: format!("< {}", self.n()),
                got: format!("{dof}"),
            })
        }
    }
}

fn check_square(what: &str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    if m.nrows() == n && m.ncols() == n {
        Ok(())
    } else {
        Err(Error::Dimension {
            what: what.into(),
            expected: format!("{n}×{n}"),
            got: format!("{}×{}", m.nrows(), m.ncols()),
        })
    }
}

/// The `mck` model kind: explicit matrices with three named scalings, `mass.scale`,
/// `damping.scale` and `stiffness.scale` (all 1 nominally).
///
/// Each scale multiplies its matrix and the matching base coupling vector (M and M_g, B and B_g,
/// K, K_loss and K_g), so a scaled model is the same physical system with scaled elements.
#[derive(Debug, Clone, PartialEq)]
pub struct MckModel {
    /// The nominal matrices.
    pub nominal: Mck,
    /// Multiplier of M and M_g.
    pub mass_scale: f64,
    /// Multiplier of B and B_g.
    pub damping_scale: f64,
    /// Multiplier of K, K_loss and K_g.
    pub stiffness_scale: f64,
}

impl MckModel {
    /// The model with all scales at 1.
    pub fn new(nominal: Mck) -> Self {
        Self {
            nominal,
            mass_scale: 1.0,
            damping_scale: 1.0,
            stiffness_scale: 1.0,
        }
    }

    /// The scaled matrices.
    pub fn scaled(&self) -> Mck {
        scale_mck(
            &self.nominal,
            self.mass_scale,
            self.damping_scale,
            self.stiffness_scale,
        )
    }
}

fn scale_mck(nom: &Mck, sm: f64, sb: f64, sk: f64) -> Mck {
    let mut out = nom.clone();
    out.m *= sm;
    out.b *= sb;
    out.k *= sk;
    if let Some(l) = &mut out.k_loss {
        *l *= sk;
    }
    if let Input::Base {
        k_g,
        b_g,
        m_g,
        k_g_loss,
    } = &mut out.input
    {
        *k_g *= sk;
        *k_g_loss *= sk;
        *b_g *= sb;
        *m_g *= sm;
    }
    out
}

const MCK_PARAMS: [&str; 3] = ["mass.scale", "damping.scale", "stiffness.scale"];

impl Parameterized for MckModel {
    fn param_names(&self) -> Vec<String> {
        MCK_PARAMS.iter().map(|s| s.to_string()).collect()
    }

    fn get(&self, name: &str) -> Result<f64> {
        match name {
            "mass.scale" => Ok(self.mass_scale),
            "damping.scale" => Ok(self.damping_scale),
            "stiffness.scale" => Ok(self.stiffness_scale),
            _ => Err(unknown_parameter(name, self.param_names())),
        }
    }

    fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let slot = match name {
            "mass.scale" => &mut self.mass_scale,
            "damping.scale" => &mut self.damping_scale,
            "stiffness.scale" => &mut self.stiffness_scale,
            _ => return Err(unknown_parameter(name, self.param_names())),
        };
        *slot = value;
        Ok(())
    }
}

impl crate::model::Model for MckModel {
    fn dof_names(&self) -> Vec<String> {
        self.nominal.dofs.clone()
    }

    fn outputs(&self) -> Vec<usize> {
        self.nominal.outputs.clone()
    }

    fn mck(&self) -> Result<Mck> {
        Ok(self.scaled())
    }

    fn dynamic_system(&self, omega: Complex64) -> Result<DynamicSystem> {
        Ok(self.scaled().dynamic_system(omega))
    }

    fn dynamic_system_derivative(
        &self,
        omega: Complex64,
        name: &str,
    ) -> Result<Option<DynamicSystem>> {
        // Z and r are linear in each scale: the derivative is the system with that scale at 1
        // and the other two at 0, minus the force input (which no scale touches).
        let d = match name {
            "mass.scale" => scale_mck(&self.nominal, 1.0, 0.0, 0.0),
            "damping.scale" => scale_mck(&self.nominal, 0.0, 1.0, 0.0),
            "stiffness.scale" => scale_mck(&self.nominal, 0.0, 0.0, 1.0),
            _ => return Err(unknown_parameter(name, self.param_names())),
        };
        let mut sys = d.dynamic_system(omega);
        if matches!(d.input, Input::Force { .. }) {
            sys.rhs.fill(Complex64::new(0.0, 0.0));
        }
        Ok(Some(sys))
    }

    fn clone_model(&self) -> Box<dyn crate::model::Model> {
        Box::new(self.clone())
    }
}

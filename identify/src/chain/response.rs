//! The dynamic stiffness of a chain assembled from per-link two-ports, its parameter
//! derivatives, and the lumped [`Mck`].

use super::ChainModel;
use super::definition::DampingKind;
use super::params::ParamId;
use crate::continuous::rod_two_port;
use crate::error::Result;
use crate::mck::{DynamicSystem, Input, Mck};
use crate::model::Model;
use crate::violin::ViolinParam;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

impl ChainModel {
    /// Viscous damping constant of link i: 2ζ√(k·m_i).
    pub(super) fn viscous_b(&self, i: usize) -> f64 {
        2.0 * self.links[i].damping * (self.links[i].k.abs() * self.inertia[i]).sqrt()
    }

    /// The two-port (d, o) of link i at ω, or its derivative with respect to `wrt`.
    pub(super) fn link_port(
        &self,
        i: usize,
        omega: Complex64,
        wrt: Option<ParamId>,
    ) -> (Complex64, Complex64) {
        let zero = Complex64::new(0.0, 0.0);
        let l = &self.links[i];
        let v = l
            .violin
            .as_ref()
            .map_or(Complex64::new(1.0, 0.0), |v| v.factor(omega));
        let iw = Complex64::i() * omega;
        let hyst = self.def.damping == DampingKind::Hysteretic;
        // A violin parameter of this link moves only the factor v: the derivative is the port's
        // with v replaced by dv/dp and the viscous term (independent of v) dropped.
        let dv = match wrt {
            Some(ParamId::ViolinCoupling(j)) if j == i => Some(ViolinParam::Coupling),
            Some(ParamId::ViolinFrequency(j, n)) if j == i => Some(ViolinParam::Frequency(n)),
            Some(ParamId::ViolinDamping(j, n)) if j == i => Some(ViolinParam::Damping(n)),
            _ => None,
        }
        .map(|p| {
            l.violin
                .as_ref()
                .expect("parsed")
                .factor_derivative(omega, p)
        });
        if let Some((rho_a, len)) = l.wave {
            let eta = if hyst { l.damping } else { 2.0 * l.damping };
            let loss = Complex64::new(1.0, eta);
            let s = l.k * len * loss * v;
            let (d, o, dd, dod) = rod_two_port(s, rho_a, len, omega);
            let ds = match wrt {
                None => return (d, o),
                _ if dv.is_some() => l.k * len * loss * dv.expect("checked"),
                Some(ParamId::Stiffness(j)) if j == i => len * loss * v,
                Some(ParamId::Damping(j)) if j == i => {
                    l.k * len * v * Complex64::new(0.0, if hyst { 1.0 } else { 2.0 })
                }
                _ => return (zero, zero),
            };
            return (dd * ds, dod * ds);
        }
        let kstar = match wrt {
            _ if dv.is_some() => {
                let dv = dv.expect("checked");
                if hyst {
                    l.k * dv * Complex64::new(1.0, l.damping)
                } else {
                    l.k * dv
                }
            }
            None => {
                if hyst {
                    l.k * v * Complex64::new(1.0, l.damping)
                } else {
                    l.k * v + iw * self.viscous_b(i)
                }
            }
            Some(ParamId::Stiffness(j)) if j == i => {
                if hyst {
                    v * Complex64::new(1.0, l.damping)
                } else if l.k != 0.0 {
                    v + iw * self.viscous_b(i) / (2.0 * l.k)
                } else {
                    v
                }
            }
            Some(ParamId::Damping(j)) if j == i => {
                if hyst {
                    l.k * v * Complex64::i()
                } else {
                    iw * 2.0 * (l.k.abs() * self.inertia[i]).sqrt()
                }
            }
            Some(ParamId::Inertia(j)) if j == i && !hyst && self.inertia[i] > 0.0 => {
                iw * self.viscous_b(i) / (2.0 * self.inertia[i])
            }
            _ => zero,
        };
        (kstar, -kstar)
    }

    /// Z and r at the complex angular frequency ω ([`window_omega`](crate::window_omega)), or
    /// their derivatives with respect to `wrt` (`None` when the derivative is
    /// not available analytically).
    pub(super) fn assemble(&self, omega: Complex64, wrt: Option<ParamId>) -> Option<DynamicSystem> {
        if matches!(wrt, Some(ParamId::Sky(_) | ParamId::Shunt(_))) {
            return None;
        }
        let n = self.inertia.len();
        let mut sys = DynamicSystem::zeros(n);
        let w2 = omega * omega;
        let iw = Complex64::i() * omega;
        for j in 0..n {
            sys.z[(j, j)] += match wrt {
                None => -w2 * self.inertia[j],
                Some(ParamId::Inertia(k)) if k == j => -w2,
                _ => Complex64::new(0.0, 0.0),
            };
        }
        for i in 0..n {
            let (d, o) = self.link_port(i, omega, wrt);
            sys.z[(i, i)] += d;
            if i == 0 {
                sys.rhs[0] -= o;
            } else {
                sys.z[(i - 1, i - 1)] += d;
                sys.z[(i - 1, i)] += o;
                sys.z[(i, i - 1)] += o;
            }
        }
        if let Some((c, gain, tau)) = self.control {
            sys.z[(c, c)] += match wrt {
                None => gain * (1.0 + iw * tau),
                Some(ParamId::ControlGain) => 1.0 + iw * tau,
                Some(ParamId::ControlTime) => iw * gain,
                _ => Complex64::new(0.0, 0.0),
            };
        }
        if let (Some((j, s, r)), None) = (&self.shunt, wrt) {
            let z = s.dynamic_stiffness(omega, *r);
            sys.z[(*j, *j)] += z;
            sys.rhs[*j] += z;
        }
        if let Some((j, sky)) = &self.skyhook {
            let t = sky.loop_term(omega);
            let col = &sys.rhs * t;
            for r in 0..n {
                sys.z[(r, *j)] += col[r];
            }
        }
        Some(sys)
    }
}

impl Model for ChainModel {
    fn dof_names(&self) -> Vec<String> {
        self.def.bodies.iter().map(|b| b.name.clone()).collect()
    }

    fn outputs(&self) -> Vec<usize> {
        (0..self.inertia.len()).collect()
    }

    fn mck(&self) -> Result<Mck> {
        let n = self.inertia.len();
        let m = DMatrix::from_diagonal(&DVector::from_vec(self.inertia.clone()));
        let mut k = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, n);
        let mut loss = DMatrix::zeros(n, n);
        let hyst = self.def.damping == DampingKind::Hysteretic;
        let mut k_g = DVector::zeros(n);
        let mut b_g = DVector::zeros(n);
        let mut l_g = DVector::zeros(n);
        for i in 0..n {
            let ki = self.links[i].k;
            let (bi, li) = if hyst {
                (0.0, ki * self.links[i].damping)
            } else {
                (self.viscous_b(i), 0.0)
            };
            for (mat, v) in [(&mut k, ki), (&mut b, bi), (&mut loss, li)] {
                mat[(i, i)] += v;
                if i > 0 {
                    mat[(i - 1, i - 1)] += v;
                    mat[(i - 1, i)] -= v;
                    mat[(i, i - 1)] -= v;
                }
            }
            if i == 0 {
                k_g[0] = ki;
                b_g[0] = bi;
                l_g[0] = li;
            }
        }
        if let Some((c, gain, tau)) = self.control {
            k[(c, c)] += gain;
            b[(c, c)] += gain * tau;
        }
        let mut mck = Mck::new(self.dof_names(), m, k)?.with_damping(b)?;
        if hyst {
            mck = mck.with_loss(loss)?;
        }
        mck.with_input(Input::Base {
            k_g,
            b_g,
            m_g: DVector::zeros(n),
            k_g_loss: l_g,
        })
    }

    fn dynamic_system(&self, omega: Complex64) -> Result<DynamicSystem> {
        Ok(self
            .assemble(omega, None)
            .expect("value is always available"))
    }

    fn dynamic_system_derivative(
        &self,
        omega: Complex64,
        name: &str,
    ) -> Result<Option<DynamicSystem>> {
        let id = self.parse(name)?;
        Ok(self.assemble(omega, Some(id)))
    }

    fn clone_model(&self) -> Box<dyn Model> {
        Box::new(self.clone())
    }
}

//! Continuous links: the exact longitudinal rod and transverse string transfers of docs/physics.md ("Continuous rod", "Strings and violin modes")
//! (\[GRAIL\] ch. 3, App. G), their resonances, the lumped n-segment rod and the optimum rod length.
//!
//! Both resonance conditions reduce to the same equation α·tan α = β with β = ρAl/m (link mass
//! over end mass):
//! - longitudinal, α = ωl/c with c = √(E/ρ): roots are the normal mode (α₀ ≈ √β) and the internal
//!   modes (αₖ ≈ kπ);
//! - transverse, α = ωl/c with c = √(P/μ), P = m·g, μ = ρA: cos α − (α/β) sin α = 0 is the same
//!   equation; α₀ gives the pendulum mode ω ≈ √(g/l) and αₖ ≈ kπ the violin modes
//!   fₖ ≈ (k/2l)·√(P/μ).
//!
//! The roots are found without any initial guess: g(α) = α sin α − β cos α has exactly one root
//! in each interval [kπ, kπ + π/2] (there α tan α rises monotonically from 0 to +∞ while
//! g changes sign), and Brent's method refines it inside that bracket.

use crate::element::load_sized_area;
use crate::error::{Error, Result};
use crate::material::Material;
use crate::mck::{Input, Mck};
use crate::roots::{brent_root, golden_section_min};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

/// The first `count` roots of α·tan α = β (β > 0), in increasing order.
pub fn alpha_tan_alpha_roots(beta: f64, count: usize) -> Result<Vec<f64>> {
    Error::positive("β = rod mass / end mass", beta)?;
    (0..count)
        .map(|k| {
            let lo = k as f64 * PI;
            let hi = lo + PI / 2.0;
            brent_root(
                |a| a * a.sin() - beta * a.cos(),
                lo,
                hi,
                1e-15 * hi.max(1.0),
            )
        })
        .collect()
}

/// A rod (or wire) driven longitudinally at its top, carrying an end mass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LongitudinalRod {
    /// Young's modulus E, N/m².
    pub youngs_modulus_pa: f64,
    /// Density ρ, kg/m³.
    pub density_kg_m3: f64,
    /// Cross-section A (all parallel strands together), m².
    pub area_m2: f64,
    /// Length l, m.
    pub length_m: f64,
    /// End mass m, kg.
    pub end_mass_kg: f64,
    /// Loss factor η of a complex modulus E(1 + iη) (0: lossless).
    pub loss_factor: f64,
}

impl LongitudinalRod {
    /// A lossless rod of `material`.
    pub fn new(material: &Material, area_m2: f64, length_m: f64, end_mass_kg: f64) -> Self {
        Self {
            youngs_modulus_pa: material.youngs_modulus_pa,
            density_kg_m3: material.density_kg_m3,
            area_m2,
            length_m,
            end_mass_kg,
            loss_factor: 0.0,
        }
    }

    /// Wave speed c = √(E/ρ), m/s.
    pub fn wave_speed(&self) -> f64 {
        (self.youngs_modulus_pa / self.density_kg_m3).sqrt()
    }

    /// Static (spring-model) stiffness EA/l, N/m.
    pub fn stiffness(&self) -> f64 {
        self.youngs_modulus_pa * self.area_m2 / self.length_m
    }

    /// β = ρAl/m.
    pub fn beta(&self) -> f64 {
        self.density_kg_m3 * self.area_m2 * self.length_m / self.end_mass_kg
    }

    /// H_long(ω) = u(l)/u(0) = EA / (EA cos(ωl/c) − m c ω sin(ωl/c)), with E → E(1 + iη).
    pub fn transfer(&self, omega: f64) -> Complex64 {
        let e = Complex64::new(
            self.youngs_modulus_pa,
            self.youngs_modulus_pa * self.loss_factor,
        );
        let c = (e / self.density_kg_m3).sqrt();
        let ea = e * self.area_m2;
        let th = omega * self.length_m / c;
        ea / (ea * th.cos() - self.end_mass_kg * c * omega * th.sin())
    }

    /// H_long at each frequency in Hz.
    pub fn frf(&self, f_hz: &[f64]) -> Vec<Complex64> {
        f_hz.iter().map(|&f| self.transfer(2.0 * PI * f)).collect()
    }

    /// The first `count` resonances in Hz (lossless): the normal mode, then the internal modes.
    pub fn mode_frequencies_hz(&self, count: usize) -> Result<Vec<f64>> {
        let c = self.wave_speed();
        Ok(alpha_tan_alpha_roots(self.beta(), count)?
            .into_iter()
            .map(|a| a * c / (2.0 * PI * self.length_m))
            .collect())
    }
}

/// A string (wire) under the tension of the mass it carries, excited transversally at its top.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StringModel {
    /// Density ρ, kg/m³.
    pub density_kg_m3: f64,
    /// Cross-section of one strand, m².
    pub area_m2: f64,
    /// Length l, m.
    pub length_m: f64,
    /// Mass carried by this strand, kg (tension P = m·g).
    pub end_mass_kg: f64,
    /// Gravity g, m/s².
    pub g_m_per_s2: f64,
}

impl StringModel {
    /// A strand of `material` with diameter-derived `area_m2` carrying `end_mass_kg` in 9.81 m/s².
    pub fn new(material: &Material, area_m2: f64, length_m: f64, end_mass_kg: f64) -> Self {
        Self {
            density_kg_m3: material.density_kg_m3,
            area_m2,
            length_m,
            end_mass_kg,
            g_m_per_s2: 9.81,
        }
    }

    /// Tension P = m·g, N.
    pub fn tension_n(&self) -> f64 {
        self.end_mass_kg * self.g_m_per_s2
    }

    /// Transverse wave speed c = √(P/μ), μ = ρA, m/s.
    pub fn wave_speed(&self) -> f64 {
        (self.tension_n() / (self.density_kg_m3 * self.area_m2)).sqrt()
    }

    /// H_trans(ω) = v(l)/v(0) = 1 / (cos(ωl/c) − (ωc/g) sin(ωl/c)).
    pub fn transfer(&self, omega: f64) -> Complex64 {
        let c = self.wave_speed();
        let th = omega * self.length_m / c;
        Complex64::new(
            1.0 / (th.cos() - omega * c / self.g_m_per_s2 * th.sin()),
            0.0,
        )
    }

    /// The first `count` resonances in Hz: the pendulum mode, then the violin modes.
    pub fn mode_frequencies_hz(&self, count: usize) -> Result<Vec<f64>> {
        let beta = self.density_kg_m3 * self.area_m2 * self.length_m / self.end_mass_kg;
        let c = self.wave_speed();
        Ok(alpha_tan_alpha_roots(beta, count)?
            .into_iter()
            .map(|a| a * c / (2.0 * PI * self.length_m))
            .collect())
    }

    /// The first `count` violin modes (orders 1..=count) in Hz.
    pub fn violin_frequencies_hz(&self, count: usize) -> Result<Vec<f64>> {
        let mut f = self.mode_frequencies_hz(count + 1)?;
        f.remove(0);
        Ok(f)
    }
}

/// The lumped version of `rod` (\[GRAIL\] Fig. 3.5): `n` point masses ρAl/n joined by springs
/// n·EA/l, the first spring attached to the driven base and the end mass added to the last
/// point. Dofs `segment1`…`segmentN`; the only output is the last one (the end mass). The
/// lumped rod is lossless (`loss_factor` is not used).
pub fn lumped_rod(rod: &LongitudinalRod, n: usize) -> Result<Mck> {
    if n == 0 {
        return Err(Error::InvalidValue {
            what: "lumped rod segment count".into(),
            expected: ">= 1".into(),
            got: 0.0,
        });
    }
    let ks = n as f64 * rod.stiffness();
    let ms = rod.density_kg_m3 * rod.area_m2 * rod.length_m / n as f64;
    let mut m = DMatrix::from_diagonal_element(n, n, ms);
    m[(n - 1, n - 1)] += rod.end_mass_kg;
    let mut k = DMatrix::zeros(n, n);
    for i in 0..n {
        k[(i, i)] += ks;
        if i + 1 < n {
            k[(i, i)] += ks;
            k[(i, i + 1)] -= ks;
            k[(i + 1, i)] -= ks;
        }
    }
    let mut k_g = DVector::zeros(n);
    k_g[0] = ks;
    let dofs = (1..=n).map(|i| format!("segment{i}")).collect();
    Mck::new(dofs, m, k)?
        .with_input(Input::base(k_g, DVector::zeros(n)))?
        .with_outputs(vec![n - 1])
}

/// The two-port dynamic stiffness of a continuous rod of complex axial rigidity `ea`, mass per
/// length `rho_a` and length `l` at the complex angular frequency ω
/// ([`window_omega`](crate::window_omega)): forces (F₀, F₁) = [[d, o], [o, d]]·(u₀, u₁) with
/// d = EA·κ·cot(κl), o = −EA·κ / sin(κl), κ = ω√(ρA/EA). Returns (d, o) and their derivatives
/// with respect to EA.
pub(crate) fn rod_two_port(
    ea: Complex64,
    rho_a: f64,
    l: f64,
    omega: Complex64,
) -> (Complex64, Complex64, Complex64, Complex64) {
    if omega.norm_sqr() == 0.0 {
        let k = ea / l;
        return (
            k,
            -k,
            Complex64::new(1.0 / l, 0.0),
            Complex64::new(-1.0 / l, 0.0),
        );
    }
    let sq = (ea * rho_a).sqrt();
    let kappa = omega * (rho_a / ea).sqrt();
    let x = kappa * l;
    let (s, c) = (x.sin(), x.cos());
    let d = sq * omega * c / s;
    let o = -sq * omega / s;
    let pre = omega * rho_a.sqrt() / (2.0 * ea.sqrt());
    let dd = pre * (c / s + x / (s * s));
    let dod = -pre * (1.0 / s + x * c / (s * s));
    (d, o, dd, dod)
}

/// What to optimise in [`optimum_length`].
#[derive(Debug, Clone, PartialEq)]
pub struct OptimumLengthConfig {
    /// Rod material (E, ρ, σ_max).
    pub material: Material,
    /// End mass carried by the rod, kg.
    pub end_mass_kg: f64,
    /// Safety factor α of the load-sized cross-section A = α·m·g/σ_max.
    pub safety_factor: f64,
    /// Frequency at which isolation is maximised, Hz.
    pub frequency_hz: f64,
    /// Gravity, m/s².
    pub g_m_per_s2: f64,
    /// Shortest rod considered, m.
    pub min_length_m: f64,
    /// Longest rod considered, m.
    pub max_length_m: f64,
    /// Number of scan points over [min, max].
    pub scan_points: usize,
    /// Loss factor of the rod's complex modulus.
    pub loss_factor: f64,
}

impl Default for OptimumLengthConfig {
    fn default() -> Self {
        Self {
            material: Material::steel(),
            end_mass_kg: 1.0,
            safety_factor: 3.0,
            frequency_hz: 700.0,
            g_m_per_s2: 9.81,
            min_length_m: 1e-3,
            max_length_m: 10.0,
            scan_points: 4000,
            loss_factor: 0.0,
        }
    }
}

/// The result of [`optimum_length`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimumLength {
    /// The optimum rod length, m.
    pub length_m: f64,
    /// The load-sized cross-section, m².
    pub area_m2: f64,
    /// H_long at the optimum.
    pub transmissibility: Complex64,
    /// 20·log₁₀|H_long| at the optimum, dB.
    pub attenuation_db: f64,
}

/// The shortest rod length minimising |H_long| at `frequency_hz`, for a cross-section sized by
/// the end mass (A = α·m·g/σ_max, docs/physics.md, "Continuous rod").
///
/// Search: |H| is evaluated on `scan_points` uniformly spaced lengths; every interior local
/// minimum of the scan is refined by golden-section search between its two neighbours; the
/// result is the shortest refined minimum whose |H| is within 1e-6 (relative) of the best one.
/// (For a lossless rod |H| is periodic in l with period c/(2f), so all minima are equal and the
/// shortest is returned.) In the lossless case the optimum has the closed form
/// ωl/c = π − atan(q), q = c·ω·σ_max/(E·α·g).
pub fn optimum_length(cfg: &OptimumLengthConfig) -> Result<OptimumLength> {
    Error::positive("end_mass_kg", cfg.end_mass_kg)?;
    Error::positive("safety_factor", cfg.safety_factor)?;
    Error::positive("frequency_hz", cfg.frequency_hz)?;
    Error::positive("min_length_m", cfg.min_length_m)?;
    if cfg.max_length_m <= cfg.min_length_m || cfg.scan_points < 3 {
        return Err(Error::InvalidValue {
            what: "optimum length search interval".into(),
            expected: "max_length_m > min_length_m and scan_points >= 3".into(),
            got: cfg.max_length_m,
        });
    }
    let area = load_sized_area(
        cfg.safety_factor,
        cfg.end_mass_kg,
        cfg.g_m_per_s2,
        cfg.material.yield_stress_pa,
    );
    let omega = 2.0 * PI * cfg.frequency_hz;
    let rod_of = |l: f64| LongitudinalRod {
        loss_factor: cfg.loss_factor,
        ..LongitudinalRod::new(&cfg.material, area, l, cfg.end_mass_kg)
    };
    let mag = |l: f64| rod_of(l).transfer(omega).norm();
    let n = cfg.scan_points;
    let dl = (cfg.max_length_m - cfg.min_length_m) / (n - 1) as f64;
    let ls: Vec<f64> = (0..n).map(|i| cfg.min_length_m + i as f64 * dl).collect();
    let hs: Vec<f64> = ls.iter().map(|&l| mag(l)).collect();
    let mut minima = Vec::new();
    for i in 1..n - 1 {
        if hs[i] <= hs[i - 1] && hs[i] <= hs[i + 1] {
            let (l, h) = golden_section_min(mag, ls[i - 1], ls[i + 1], 1e-12 * ls[i + 1]);
            minima.push((l, h));
        }
    }
    if minima.is_empty() {
        return Err(Error::InvalidValue {
            what: "optimum length: no interior minimum of |H| in the search interval; max_length_m"
                .into(),
            expected: "a longer interval".into(),
            got: cfg.max_length_m,
        });
    }
    let best = minima.iter().map(|m| m.1).fold(f64::INFINITY, f64::min);
    let (length_m, _) = *minima
        .iter()
        .find(|m| m.1 <= best * (1.0 + 1e-6))
        .expect("best is one of the minima");
    let h = rod_of(length_m).transfer(omega);
    Ok(OptimumLength {
        length_m,
        area_m2: area,
        transmissibility: h,
        attenuation_db: 20.0 * h.norm().log10(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::circle_area;
    use crate::mck::MckModel;
    use crate::model::Model;
    use crate::modes::undamped_modes;
    use crate::testutil::{assert_abs_close, assert_rel_close};

    /// \[GRAIL\] ch. 4: 3.35 kg on one 0.7 mm steel wire.
    fn grail_wire() -> LongitudinalRod {
        let steel = Material::steel();
        let area = circle_area(0.7e-3);
        let m = 3.35;
        // Infer the length from the published normal mode, 63.6 Hz, via k = EA/l = m ω².
        let k = m * (2.0 * PI * 63.6f64).powi(2);
        let l = steel.youngs_modulus_pa * area / k;
        assert_rel_close(l, 0.151, 0.005, "inferred wire length");
        LongitudinalRod::new(&steel, area, l, m)
    }

    #[test]
    fn grail_normal_and_internal_modes() {
        let rod = grail_wire();
        let f = rod.mode_frequencies_hz(3).unwrap();
        // The continuous normal mode agrees with the spring model (c ≫ ωl).
        assert_rel_close(f[0], 63.6, 1e-4, "normal mode");
        assert_rel_close(f[1], 17181.5, 2e-3, "first internal longitudinal mode");
        assert!(f[2] > 1.9 * f[1]);
    }

    #[test]
    fn grail_first_violin_mode() {
        let rod = grail_wire();
        let s = StringModel::new(&Material::steel(), rod.area_m2, rod.length_m, 3.35);
        let f = s.mode_frequencies_hz(3).unwrap();
        assert_rel_close(
            f[0],
            (9.81 / rod.length_m).sqrt() / (2.0 * PI),
            1e-3,
            "pendulum",
        );
        assert_rel_close(f[1], 346.5, 2e-3, "first violin mode");
        // String formula f_n ≈ (n/2l)·√(P/μ).
        assert_rel_close(
            f[2],
            2.0 * s.wave_speed() / (2.0 * rod.length_m),
            1e-3,
            "2nd violin",
        );
        assert_eq!(s.violin_frequencies_hz(2).unwrap()[0], f[1]);
        // The transfer blows up at the resonances.
        assert!(s.transfer(2.0 * PI * f[1]).norm() > 1e6);
    }

    #[test]
    fn roots_satisfy_the_equation() {
        for beta in [1e-4, 0.3, 1.0, 20.0] {
            let r = alpha_tan_alpha_roots(beta, 5).unwrap();
            for (k, a) in r.iter().enumerate() {
                assert!(*a >= k as f64 * PI && *a <= k as f64 * PI + PI / 2.0);
                assert_abs_close(a * a.sin() - beta * a.cos(), 0.0, 1e-12, "residual");
            }
        }
        assert!(alpha_tan_alpha_roots(0.0, 1).is_err());
    }

    #[test]
    fn lumped_rod_converges_to_continuous() {
        // A heavy rod relative to its end mass makes the difference visible.
        let rod = LongitudinalRod::new(&Material::steel(), 1e-4, 1.0, 0.5);
        let exact = rod.mode_frequencies_hz(2).unwrap();
        let f_test = [0.6 * exact[1]];
        let h_exact = rod.frf(&f_test)[0];
        let mut last = (f64::INFINITY, f64::INFINITY);
        for n in [2, 4, 8] {
            let mck = lumped_rod(&rod, n).unwrap();
            let modes = undamped_modes(&mck).unwrap();
            let e_mode = (modes[1].f_hz - exact[1]).abs() / exact[1];
            let h = MckModel::new(mck).frf(&f_test).unwrap()[0][0];
            let e_frf = (h - h_exact).norm() / h_exact.norm();
            // Measured: 15.7 %, 5.2 %, 1.8 % for n = 2, 4, 8 (about 3× per doubling).
            assert!(
                e_mode < last.0 / 2.5,
                "mode error {e_mode} not decreasing at n = {n}"
            );
            assert!(
                e_frf < last.1,
                "FRF error {e_frf} not decreasing at n = {n}"
            );
            last = (e_mode, e_frf);
        }
        assert!(last.0 < 0.02, "n = 8 internal-mode error {}", last.0);
    }

    #[test]
    fn continuous_and_spring_agree_at_low_frequency() {
        let rod = grail_wire();
        let (k, m) = (rod.stiffness(), rod.end_mass_kg);
        for f in [1.0, 10.0, 30.0, 200.0] {
            let w = 2.0 * PI * f;
            let spring = k / (k - m * w * w);
            let cont = rod.transfer(w);
            assert_rel_close(cont.re, spring, 1e-3, "spring vs continuous");
            assert_abs_close(cont.im, 0.0, 1e-12, "lossless");
        }
    }

    #[test]
    fn rod_two_port_reduces_to_h_long() {
        let rod = grail_wire();
        let ea = Complex64::new(rod.youngs_modulus_pa * rod.area_m2, 0.0);
        let rho_a = rod.density_kg_m3 * rod.area_m2;
        for f in [5.0, 500.0, 9000.0] {
            let w = 2.0 * PI * f;
            let (d, o, dd, dod) = rod_two_port(ea, rho_a, rod.length_m, Complex64::from(w));
            let h = -o / (d - rod.end_mass_kg * w * w);
            assert_rel_close((h - rod.transfer(w)).norm(), 0.0, 1.0, "two-port");
            assert!((h - rod.transfer(w)).norm() < 1e-9 * h.norm());
            let step = ea * 1e-6;
            let (dp, op, _, _) = rod_two_port(ea + step, rho_a, rod.length_m, Complex64::from(w));
            let (dm, om, _, _) = rod_two_port(ea - step, rho_a, rod.length_m, Complex64::from(w));
            let fd_d = (dp - dm) / (2.0 * step);
            let fd_o = (op - om) / (2.0 * step);
            assert!((fd_d - dd).norm() < 1e-6 * dd.norm(), "dd/dEA at {f}");
            assert!((fd_o - dod).norm() < 1e-6 * dod.norm(), "do/dEA at {f}");
        }
    }

    #[test]
    fn optimum_length_is_a_minimum_and_matches_closed_form() {
        let cfg = OptimumLengthConfig::default();
        let opt = optimum_length(&cfg).unwrap();
        let s = &cfg.material;
        let c = s.longitudinal_wave_speed();
        let w = 2.0 * PI * cfg.frequency_hz;
        let q = c * w * s.yield_stress_pa / (s.youngs_modulus_pa * cfg.safety_factor * 9.81);
        let l_exact = (PI - q.atan()) * c / w;
        assert_rel_close(opt.length_m, l_exact, 1e-6, "closed-form optimum");
        let rod = |l: f64| LongitudinalRod::new(s, opt.area_m2, l, cfg.end_mass_kg);
        let h0 = rod(opt.length_m).transfer(w).norm();
        for dl in [1e-3, 1e-2, 0.1] {
            assert!(rod(opt.length_m * (1.0 + dl)).transfer(w).norm() > h0);
            assert!(rod(opt.length_m * (1.0 - dl)).transfer(w).norm() > h0);
        }
        assert!(opt.attenuation_db < -50.0, "{} dB", opt.attenuation_db);
        // With loss the optimum still is a local minimum.
        let lossy = OptimumLengthConfig {
            loss_factor: 1e-3,
            ..cfg.clone()
        };
        let o2 = optimum_length(&lossy).unwrap();
        let mag = |l: f64| {
            LongitudinalRod {
                loss_factor: 1e-3,
                ..rod(l)
            }
            .transfer(w)
            .norm()
        };
        assert!(mag(o2.length_m * 1.001) > mag(o2.length_m));
        assert!(mag(o2.length_m * 0.999) > mag(o2.length_m));
    }
}

//! Materials: the built-in \[GRAIL\] Table A.2 values and user materials.

use serde::{Deserialize, Serialize};

/// Mechanical properties of a material, SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Name as used in the manifest (`steel`, or a `[materials.NAME]` key).
    pub name: String,
    /// Maximum allowed stress σ_max, N/m².
    pub sigma_max_pa: f64,
    /// Young's modulus E, N/m².
    pub youngs_modulus_pa: f64,
    /// Shear modulus G, N/m².
    pub shear_modulus_pa: f64,
    /// Density ρ, kg/m³.
    pub density_kg_m3: f64,
    /// Poisson's ratio ν, when known.
    pub poisson_ratio: Option<f64>,
}

impl Material {
    /// Steel, \[GRAIL\] Table A.2.
    pub fn steel() -> Self {
        Self::table("steel", 2.4e8, 2.10e11, 8.08e10, 7.8e3, Some(0.30))
    }

    /// Copper, \[GRAIL\] Table A.2 (G as printed, not E/(2(1+ν))).
    pub fn copper() -> Self {
        Self::table("copper", 2.7e8, 1.23e11, 4.70e10, 8.9e3, Some(0.33))
    }

    /// Titanium, \[GRAIL\] Table A.2.
    pub fn titanium() -> Self {
        Self::table("titanium", 7.6e8, 1.05e11, 3.87e10, 4.5e3, Some(0.35))
    }

    /// Neoprene, \[GRAIL\] Table A.2: E is an effective compression modulus of bonded disks.
    pub fn neoprene() -> Self {
        Self::table("neoprene", 3.2e6, 3.0e7, 1.3e6, 1.3e3, None)
    }

    /// The built-in material called `name` (case-sensitive), if any.
    pub fn builtin(name: &str) -> Option<Self> {
        match name {
            "steel" => Some(Self::steel()),
            "copper" => Some(Self::copper()),
            "titanium" => Some(Self::titanium()),
            "neoprene" => Some(Self::neoprene()),
            _ => None,
        }
    }

    /// Names of the built-in materials.
    pub fn builtin_names() -> &'static [&'static str] {
        &["steel", "copper", "titanium", "neoprene"]
    }

    /// Longitudinal wave speed c = √(E/ρ), m/s.
    pub fn longitudinal_wave_speed(&self) -> f64 {
        (self.youngs_modulus_pa / self.density_kg_m3).sqrt()
    }

    fn table(name: &str, sigma: f64, e: f64, g: f64, rho: f64, nu: Option<f64>) -> Self {
        Self {
            name: name.into(),
            sigma_max_pa: sigma,
            youngs_modulus_pa: e,
            shear_modulus_pa: g,
            density_kg_m3: rho,
            poisson_ratio: nu,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_a2_values_as_printed() {
        let s = Material::builtin("steel").unwrap();
        assert_eq!(s.youngs_modulus_pa, 2.10e11);
        assert_eq!(s.shear_modulus_pa, 8.08e10);
        assert_eq!(s.density_kg_m3, 7.8e3);
        assert_eq!(s.sigma_max_pa, 2.4e8);
        let c = Material::builtin("copper").unwrap();
        assert_eq!(c.shear_modulus_pa, 4.70e10);
        let n = Material::builtin("neoprene").unwrap();
        assert_eq!(n.poisson_ratio, None);
        assert_eq!(n.youngs_modulus_pa, 3.0e7);
        assert!(Material::builtin("brass").is_none());
        for name in Material::builtin_names() {
            assert_eq!(&Material::builtin(name).unwrap().name, name);
        }
    }

    #[test]
    fn steel_wave_speed() {
        let c = Material::steel().longitudinal_wave_speed();
        assert!((c - (2.1e11f64 / 7800.0).sqrt()).abs() < 1e-9);
        assert!((c - 5188.7).abs() < 0.1);
    }
}

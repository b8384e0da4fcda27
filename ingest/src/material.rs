//! Materials: the built-in table of [GRAIL] Table A.2 and `[materials.NAME]` tables.

use serde::Serialize;

use crate::error::Result;
use crate::walk::{Rule, Tbl};

/// Elastic and strength properties of a material, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Material {
    /// Young's modulus E [Pa].
    pub youngs_modulus_pa: f64,
    /// Shear modulus G [Pa].
    pub shear_modulus_pa: f64,
    /// Density ρ [kg/m³].
    pub density_kg_m3: f64,
    /// Allowed (yield) stress σ_max [Pa], used to size rods by their load.
    pub yield_stress_pa: f64,
    /// Poisson's ratio ν, when known.
    pub poisson_ratio: Option<f64>,
}

/// One row of Table A.2: `(name, σ_max, E, G, ρ, ν)`.
type TableRow = (&'static str, f64, f64, f64, f64, Option<f64>);

/// The built-in materials, exactly as printed in [GRAIL] Table A.2 (PHYSICS.md §1).
const BUILTIN: [TableRow; 4] = [
    ("steel", 2.4e8, 2.10e11, 8.08e10, 7.8e3, Some(0.30)),
    ("copper", 2.7e8, 1.23e11, 4.70e10, 8.9e3, Some(0.33)),
    ("titanium", 7.6e8, 1.05e11, 3.87e10, 4.5e3, Some(0.35)),
    ("neoprene", 3.2e6, 3.0e7, 1.3e6, 1.3e3, None),
];

/// The keys of a `[materials.NAME]` table.
pub(crate) const MATERIAL_KEYS: &[&str] = &[
    "youngs_modulus_pa",
    "shear_modulus_pa",
    "density_kg_m3",
    "yield_stress_pa",
    "poisson_ratio",
];

impl Material {
    /// A built-in material by name (`steel`, `copper`, `titanium`, `neoprene`).
    pub fn builtin(name: &str) -> Option<Material> {
        BUILTIN
            .iter()
            .find(|m| m.0 == name)
            .map(|&(_, s, e, g, rho, nu)| Material {
                youngs_modulus_pa: e,
                shear_modulus_pa: g,
                density_kg_m3: rho,
                yield_stress_pa: s,
                poisson_ratio: nu,
            })
    }

    /// The names of the built-in materials.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        BUILTIN.iter().map(|m| m.0)
    }

    /// Parses `[materials.NAME]`. Keys absent from a table that overrides a built-in keep the
    /// built-in value; a new material needs the four moduli/density/stress keys.
    pub(crate) fn parse(t: Tbl<'_>, base: Option<Material>) -> Result<Material> {
        t.check_keys(MATERIAL_KEYS)?;
        let get = |key: &str, fallback: Option<f64>| -> Result<f64> {
            match (t.opt_f64(key, Rule::Positive)?, fallback) {
                (Some(x), _) => Ok(x),
                (None, Some(x)) => Ok(x),
                (None, None) => Err(t.missing(key, None)),
            }
        };
        Ok(Material {
            youngs_modulus_pa: get("youngs_modulus_pa", base.map(|m| m.youngs_modulus_pa))?,
            shear_modulus_pa: get("shear_modulus_pa", base.map(|m| m.shear_modulus_pa))?,
            density_kg_m3: get("density_kg_m3", base.map(|m| m.density_kg_m3))?,
            yield_stress_pa: get("yield_stress_pa", base.map(|m| m.yield_stress_pa))?,
            poisson_ratio: t
                .opt_f64("poisson_ratio", Rule::OpenClosed(-1.0, 0.5))?
                .or(base.and_then(|m| m.poisson_ratio)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_are_table_a2_values() {
        let steel = Material::builtin("steel").unwrap();
        assert_eq!(steel.youngs_modulus_pa, 2.10e11);
        assert_eq!(steel.shear_modulus_pa, 8.08e10);
        assert_eq!(steel.density_kg_m3, 7.8e3);
        assert_eq!(steel.yield_stress_pa, 2.4e8);
        assert_eq!(steel.poisson_ratio, Some(0.30));
        let cu = Material::builtin("copper").unwrap();
        assert_eq!(
            (cu.youngs_modulus_pa, cu.shear_modulus_pa),
            (1.23e11, 4.70e10)
        );
        let ti = Material::builtin("titanium").unwrap();
        assert_eq!((ti.yield_stress_pa, ti.density_kg_m3), (7.6e8, 4.5e3));
        let neo = Material::builtin("neoprene").unwrap();
        assert_eq!(neo.youngs_modulus_pa, 3.0e7);
        assert_eq!(neo.shear_modulus_pa, 1.3e6);
        assert_eq!(neo.poisson_ratio, None);
        assert!(Material::builtin("brass").is_none());
        assert_eq!(Material::builtin_names().count(), 4);
    }
}

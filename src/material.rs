//! Materials and the mixing rules of SPEC §4, plus the Rayleigh time step of SPEC §5.
//!
//! Every mixing rule is a named helper with its formula; the per-pair constants are
//! tabulated once in [`PairTable`] so the contact loop only looks them up.

use crate::error::{check_positive, check_range, SimError};
use std::f64::consts::PI;

/// Bulk and surface properties of one species (SI units). A rigid wall has
/// `youngs_modulus_pa = f64::INFINITY`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Density ρ in kg/m³.
    pub density_kg_m3: f64,
    /// Young's modulus E in Pa, as simulated (already scaled).
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// Coefficient of restitution e (with its own species and with walls).
    pub restitution: f64,
    /// Sliding friction coefficient μ_s with its own species.
    pub friction: f64,
    /// Rolling friction coefficient μ_r with its own species.
    pub rolling_friction: f64,
    /// Work of adhesion W in J/m², as simulated.
    pub work_of_adhesion_j_m2: f64,
}

impl Material {
    /// Validates every field, naming it as `prefix.field`.
    pub fn validate(&self, prefix: &str) -> Result<(), SimError> {
        check_positive(&format!("{prefix}.density_kg_m3"), self.density_kg_m3, "kg/m³")?;
        if !(self.youngs_modulus_pa > 0.0) {
            return Err(SimError::invalid(
                format!("{prefix}.youngs_modulus_pa"),
                format!("{} Pa must be > 0", self.youngs_modulus_pa),
            ));
        }
        check_range(&format!("{prefix}.poisson_ratio"), self.poisson_ratio, -0.99, 0.499, "")?;
        check_range(&format!("{prefix}.restitution"), self.restitution, 1e-4, 1.0, "")?;
        check_range(&format!("{prefix}.friction"), self.friction, 0.0, 10.0, "")?;
        check_range(
            &format!("{prefix}.rolling_friction"),
            self.rolling_friction,
            0.0,
            1.0,
            "",
        )?;
        check_range(
            &format!("{prefix}.work_of_adhesion_j_m2"),
            self.work_of_adhesion_j_m2,
            0.0,
            10.0,
            "J/m²",
        )
    }

    /// Shear modulus G = E / (2(1+ν)).
    pub fn shear_modulus_pa(&self) -> f64 {
        self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Normal compliance term (1−ν²)/E of the E* rule (0 for a rigid wall).
    pub fn normal_compliance(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus_pa
    }

    /// Tangential compliance term 2(2−ν)(1+ν)/E of the G* rule (0 for a rigid wall).
    pub fn shear_compliance(&self) -> f64 {
        2.0 * (2.0 - self.poisson_ratio) * (1.0 + self.poisson_ratio) / self.youngs_modulus_pa
    }
}

/// Effective radius R* = R_iR_j/(R_i+R_j); pass `f64::INFINITY` for a wall (then R* = R_i).
#[inline]
pub fn effective_radius(r_i: f64, r_j: f64) -> f64 {
    if r_j.is_infinite() {
        r_i
    } else {
        r_i * r_j / (r_i + r_j)
    }
}

/// Effective mass m* = m_im_j/(m_i+m_j); `f64::INFINITY` stands for a wall or a fixed
/// element (then m* is the other mass).
#[inline]
pub fn effective_mass(m_i: f64, m_j: f64) -> f64 {
    if m_j.is_infinite() {
        m_i
    } else if m_i.is_infinite() {
        m_j
    } else {
        m_i * m_j / (m_i + m_j)
    }
}

/// Effective modulus 1/E* = (1−ν_i²)/E_i + (1−ν_j²)/E_j.
pub fn effective_youngs_modulus(a: &Material, b: &Material) -> f64 {
    1.0 / (a.normal_compliance() + b.normal_compliance())
}

/// Effective shear modulus 1/G* = 2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j (Mindlin form).
pub fn effective_shear_modulus(a: &Material, b: &Material) -> f64 {
    1.0 / (a.shear_compliance() + b.shear_compliance())
}

/// Pair restitution e_ij = √(e_i e_j).
pub fn pair_restitution(e_i: f64, e_j: f64) -> f64 {
    (e_i * e_j).sqrt()
}

/// Pair work of adhesion W_ij = √(W_i W_j).
pub fn pair_work_of_adhesion(w_i: f64, w_j: f64) -> f64 {
    (w_i * w_j).sqrt()
}

/// Damping ratio β = ln e / √(ln² e + π²) (β < 0 for e < 1, 0 for e = 1).
pub fn damping_beta(e: f64) -> f64 {
    let l = e.ln();
    l / (l * l + PI * PI).sqrt()
}

/// Rayleigh time step of one element, Eq. 7: π R/(0.1631ν + 0.8766) · √(ρ/G).
pub fn rayleigh_time_step(radius_m: f64, m: &Material) -> f64 {
    PI * radius_m / (0.1631 * m.poisson_ratio + 0.8766) * (m.density_kg_m3 / m.shear_modulus_pa()).sqrt()
}

/// Constants of the contact laws for one pair of materials (particle–particle or particle–wall).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairParams {
    /// E* in Pa.
    pub e_star: f64,
    /// G* in Pa.
    pub g_star: f64,
    /// β of the pair restitution (≤ 0).
    pub beta: f64,
    /// Sliding friction μ_s of the pair.
    pub friction: f64,
    /// Rolling friction μ_r of the pair.
    pub rolling_friction: f64,
    /// Work of adhesion W of the pair in J/m² (0: no cohesion).
    pub work_of_adhesion: f64,
}

/// Per-pair constants for `n` species, stored row-major; plus one row per wall.
#[derive(Clone, Debug, Default)]
pub struct PairTable {
    n: usize,
    pairs: Vec<PairParams>,
}

impl PairTable {
    /// Builds the table with the SPEC §4 mixing rules. `friction_override[i][j]`, where
    /// `Some`, replaces the default μ_s of the pair (SPEC §2 gives PA12–CF = 0.4 explicitly).
    pub fn new(materials: &[Material], friction_override: &[(usize, usize, f64)]) -> Self {
        let n = materials.len();
        let mut pairs = vec![PairParams::default(); n * n];
        for (i, a) in materials.iter().enumerate() {
            for (j, b) in materials.iter().enumerate() {
                pairs[i * n + j] = PairParams {
                    e_star: effective_youngs_modulus(a, b),
                    g_star: effective_shear_modulus(a, b),
                    beta: damping_beta(pair_restitution(a.restitution, b.restitution)),
                    friction: 0.5 * (a.friction + b.friction),
                    rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
                    work_of_adhesion: pair_work_of_adhesion(a.work_of_adhesion_j_m2, b.work_of_adhesion_j_m2),
                };
            }
        }
        for &(i, j, mu) in friction_override {
            if i < n && j < n {
                pairs[i * n + j].friction = mu;
                pairs[j * n + i].friction = mu;
            }
        }
        PairTable { n, pairs }
    }

    /// Number of species.
    pub fn species(&self) -> usize {
        self.n
    }

    /// Constants of the pair (i, j).
    #[inline]
    pub fn get(&self, i: u16, j: u16) -> &PairParams {
        &self.pairs[i as usize * self.n + j as usize]
    }
}

/// A wall's material and its contact rules with each particle species (SPEC §2: friction
/// with a wall is a factor times the species' μ_s; restitution is the particle's e).
#[derive(Clone, Debug)]
pub struct WallMaterial {
    /// Bulk properties of the wall (steel by default; `f64::INFINITY` modulus for a rigid wall).
    pub material: Material,
    /// μ_wall = factor × μ_s of the species.
    pub friction_factor: f64,
    /// Work of adhesion with the wall in J/m² (0: no wall cohesion, SPEC §4 default).
    pub work_of_adhesion_j_m2: f64,
}

impl WallMaterial {
    /// Per-species contact constants of this wall.
    pub fn pair_params(&self, species: &[Material]) -> Vec<PairParams> {
        species
            .iter()
            .map(|s| PairParams {
                e_star: effective_youngs_modulus(s, &self.material),
                g_star: effective_shear_modulus(s, &self.material),
                beta: damping_beta(s.restitution),
                friction: self.friction_factor * s.friction,
                rolling_friction: s.rolling_friction,
                work_of_adhesion: self.work_of_adhesion_j_m2,
            })
            .collect()
    }

    /// Validates the wall, naming fields under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), SimError> {
        if !(self.material.youngs_modulus_pa > 0.0) {
            return Err(SimError::invalid(format!("{prefix}.youngs_modulus_pa"), "must be > 0"));
        }
        check_range(
            &format!("{prefix}.poisson_ratio"),
            self.material.poisson_ratio,
            -0.99,
            0.499,
            "",
        )?;
        check_range(
            &format!("{prefix}.friction_factor"),
            self.friction_factor,
            0.0,
            100.0,
            "",
        )?;
        check_range(
            &format!("{prefix}.work_of_adhesion_j_m2"),
            self.work_of_adhesion_j_m2,
            0.0,
            10.0,
            "J/m²",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pa12() -> Material {
        Material {
            density_kg_m3: 1010.0,
            youngs_modulus_pa: 2.3e7,
            poisson_ratio: 0.4,
            restitution: 0.8,
            friction: 0.3,
            rolling_friction: 0.01,
            work_of_adhesion_j_m2: 0.38e-3,
        }
    }

    #[test]
    fn rayleigh_step_of_spec_section_5() {
        // SPEC §5: PA12 alone (R = 15 µm) gives about 5.5e-7 s.
        let dt = rayleigh_time_step(15e-6, &pa12());
        assert!((dt - 5.55e-7).abs() / 5.55e-7 < 0.01, "{dt}");
    }

    #[test]
    fn beta_limits() {
        assert_eq!(damping_beta(1.0), 0.0);
        assert!(damping_beta(0.5) < 0.0);
    }
}

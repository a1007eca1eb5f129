//! Normal law: Hertz elastic force with the viscous damping of SPEC §4 (paper's Eq. 1).

/// √(5/6), the factor of the Hertz–Mindlin damping coefficients.
pub const SQRT_5_6: f64 = 0.912_870_929_175_276_9;

/// Elastic state of a normal contact for a given contact radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalElastic {
    /// Contact radius a in m.
    pub contact_radius_m: f64,
    /// Normal stiffness S_n = 2E*a in N/m.
    pub stiffness_n_m: f64,
    /// Elastic (Hertz) part F_n,el = 4E*a³/(3R*) in N; positive is repulsive.
    pub elastic_force_n: f64,
}

/// Hertz contact at overlap δ > 0: a = √(R*δ).
#[inline]
pub fn hertz(e_star: f64, r_eff: f64, overlap: f64) -> NormalElastic {
    let a = (r_eff * overlap).sqrt();
    hertz_at_radius(e_star, r_eff, a)
}

/// The Hertz terms for a given contact radius a (also used with the JKR radius).
#[inline]
pub fn hertz_at_radius(e_star: f64, r_eff: f64, a: f64) -> NormalElastic {
    NormalElastic {
        contact_radius_m: a,
        stiffness_n_m: 2.0 * e_star * a,
        elastic_force_n: 4.0 * e_star * a * a * a / (3.0 * r_eff),
    }
}

/// Damping coefficient c = −2√(5/6) β √(S m*) (positive for β < 0), in N·s/m.
#[inline]
pub fn damping_coefficient(beta: f64, stiffness: f64, m_eff: f64) -> f64 {
    -2.0 * SQRT_5_6 * beta * (stiffness * m_eff).sqrt()
}

/// Elastic energy stored by a Hertz contact at overlap δ: (8/15) E* √R* δ^{5/2}.
#[inline]
pub fn hertz_energy(e_star: f64, r_eff: f64, overlap: f64) -> f64 {
    if overlap <= 0.0 {
        return 0.0;
    }
    8.0 / 15.0 * e_star * r_eff.sqrt() * overlap * overlap * overlap.sqrt()
}

/// Closed-form Hertz contact duration t_c = 2.868 (m*²/(R*E*²v₀))^{1/5} (SPEC §8).
pub fn hertz_contact_duration(m_eff: f64, r_eff: f64, e_star: f64, v0: f64) -> f64 {
    2.868 * (m_eff * m_eff / (r_eff * e_star * e_star * v0)).powf(0.2)
}

/// ∫₀¹ (1 − x^{5/2})^{−1/2} dx = (2/5) Γ(2/5) Γ(1/2) / Γ(9/10): the exact Hertz duration is
/// t_c = 2 I δ_max / v₀ (SPEC's 2.868 is this constant times (15/16)^{2/5}, rounded).
pub const HERTZ_DURATION_INTEGRAL: f64 = 1.471_637_592_162_352_3;

/// Duration of an undamped Hertz impact at normal speed v₀ (s): 2 I δ_max / v₀.
pub fn hertz_contact_time(m_eff: f64, r_eff: f64, e_star: f64, v0: f64) -> f64 {
    2.0 * HERTZ_DURATION_INTEGRAL * hertz_max_overlap(m_eff, r_eff, e_star, v0) / v0
}

/// Closed-form Hertz peak overlap δ_max = (15 m* v₀²/(16 E* √R*))^{2/5} (SPEC §8).
pub fn hertz_max_overlap(m_eff: f64, r_eff: f64, e_star: f64, v0: f64) -> f64 {
    (15.0 * m_eff * v0 * v0 / (16.0 * e_star * r_eff.sqrt())).powf(0.4)
}

#[cfg(test)]
mod tests {
    use super::*;
    /// Against the textbook form t_c = 2.868 (m*²/(R* E*² v₀))^{1/5} (SPEC's, whose constant
    /// is rounded to 4 digits: hence 2e-4).
    #[test]
    fn contact_time_is_the_textbook_hertz_duration() {
        for (m, r, e, v) in [
            (1e-12, 1e-5, 1e6, 0.1),
            (3e-9, 2.5e-5, 2.3e7, 1.5),
            (5e-12, 5e-6, 1.3e6, 0.01),
        ] {
            let t = hertz_contact_time(m, r, e, v);
            let want = 2.868 * (m * m / (r * e * e * v)).powf(0.2);
            assert!((t / want - 1.0).abs() < 2e-4, "{t} {want}");
        }
    }

    #[test]
    fn force_is_derivative_of_energy() {
        let (e, r, d) = (1e9, 1e-5, 1e-7);
        let h = 1e-12;
        let num = (hertz_energy(e, r, d + h) - hertz_energy(e, r, d - h)) / (2.0 * h);
        let f = hertz(e, r, d).elastic_force_n;
        assert!((num - f).abs() / f < 1e-6);
    }
}

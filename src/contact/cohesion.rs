//! JKR cohesion (paper's Eq. 4, without its stray 1/(1−ν²); SPEC §4).
//!
//! The contact radius follows from δ = a²/R* − √(2πWa/E*). A contact, once made (δ ≥ 0), is
//! held in tension until δ_c = −(3/4)(π²W²R*/E*²)^{1/3}, where the force is −(5/6)πWR*.

use std::f64::consts::PI;

/// JKR contact radius a for overlap δ, or `None` below the critical overlap δ_c
/// (where no equilibrium radius exists and the contact breaks).
///
/// With s = √a the relation is g(s) = s⁴/R* − k s − δ = 0, k = √(2πW/E*); g is convex for
/// s > 0, so Newton's method from a point right of the root converges monotonically. The
/// start s₀ = max((2R*k)^{1/3}, (2R*max(δ,0))^{1/4}) has g(s₀) ≥ 0.
///
/// Two cube roots are taken only where they can decide the result (they cost about as much
/// as the Newton steps, for every cohesive contact at every step): δ_c < 0, so a contact in
/// compression (δ ≥ 0) is held without it; and where the quartic start beats the cubic one
/// by a margin (q³ > x (1 + 10⁻⁹), far beyond the few ulps of error in q³ and in `cbrt`),
/// `max` would pick q, so q is taken without `cbrt(x)`. For R* > 0 and a normal (not
/// subnormal) 2R*k — every contact a scene can make — the result is bit-identical to the
/// plain formula (test `the_shortcuts_give_the_plain_formulas_bits`).
#[inline]
pub fn jkr_contact_radius(overlap: f64, r_eff: f64, e_star: f64, work: f64) -> Option<f64> {
    if overlap < 0.0 && overlap < critical_overlap(r_eff, e_star, work) {
        return None;
    }
    let k = (2.0 * PI * work / e_star).sqrt();
    let inv_r = 1.0 / r_eff;
    let quartic = (2.0 * r_eff * overlap.max(0.0)).sqrt().sqrt();
    let x = 2.0 * r_eff * k;
    let mut s = if quartic * quartic * quartic > x * (1.0 + 1e-9) {
        quartic
    } else {
        x.cbrt().max(quartic)
    };
    for _ in 0..50 {
        let s2 = s * s;
        let g = s2 * s2 * inv_r - k * s - overlap;
        let dg = 4.0 * s2 * s * inv_r - k;
        if dg <= 0.0 {
            break;
        }
        let step = g / dg;
        s -= step;
        if step.abs() <= 1e-15 * s {
            break;
        }
    }
    Some(s * s)
}

/// Adhesive force √(8πWE*a³) subtracted from the normal force (N).
#[inline]
pub fn adhesion_force(a: f64, e_star: f64, work: f64) -> f64 {
    (8.0 * PI * work * e_star * a * a * a).sqrt()
}

/// Critical (most negative) overlap δ_c = −(3/4)(π²W²R*/E*²)^{1/3} at which a JKR contact breaks.
#[inline]
pub fn critical_overlap(r_eff: f64, e_star: f64, work: f64) -> f64 {
    -0.75 * (PI * PI * work * work * r_eff / (e_star * e_star)).cbrt()
}

/// Pull-off force (3/2)πWR* (the largest tensile force a JKR contact sustains).
pub fn pull_off_force(r_eff: f64, work: f64) -> f64 {
    1.5 * PI * work * r_eff
}

/// Net JKR elastic force at overlap δ (positive repulsive): 4E*a³/(3R*) − √(8πWE*a³).
pub fn jkr_net_force(overlap: f64, r_eff: f64, e_star: f64, work: f64) -> Option<f64> {
    let a = jkr_contact_radius(overlap, r_eff, e_star, work)?;
    Some(4.0 * e_star * a * a * a / (3.0 * r_eff) - adhesion_force(a, e_star, work))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn radius_satisfies_relation_and_force_at_critical_point() {
        let (r, e, w) = (1e-5, 1.4e7, 0.38e-3);
        for d in [1e-7, 1e-8, 0.0, -1e-9] {
            let a = jkr_contact_radius(d, r, e, w).expect("radius");
            let back = a * a / r - (2.0 * PI * w * a / e).sqrt();
            assert!((back - d).abs() < 1e-12 * r, "{d} {back}");
        }
        let dc = critical_overlap(r, e, w);
        let f = jkr_net_force(dc * (1.0 - 1e-12), r, e, w).expect("force at δ_c");
        let want = -5.0 / 6.0 * PI * w * r;
        assert!((f - want).abs() / want.abs() < 1e-4, "{f} {want}");
        assert!(jkr_contact_radius(dc * 1.001, r, e, w).is_none());
        // At δ_c itself the contact still holds (it breaks below): the radius there is
        // a_c = (πWR*²/(8E*))^{1/3}, where dδ/da = 0 (the end of the pull-off branch;
        // Newton converges only linearly onto that double root, hence 1e-6). (A `<=` in place of the
        // `<` of the test survived the physics suite, which never lands on δ_c exactly.)
        let a_c = jkr_contact_radius(dc, r, e, w).expect("held at δ_c");
        let want_a = (PI * w * r * r / (8.0 * e)).cbrt();
        assert!((a_c - want_a).abs() < 1e-6 * want_a, "{a_c} {want_a}");
    }

    /// The radius as first written: δ_c and both starts taken at every call.
    fn plain_radius(overlap: f64, r_eff: f64, e_star: f64, work: f64) -> Option<f64> {
        if overlap < critical_overlap(r_eff, e_star, work) {
            return None;
        }
        let k = (2.0 * PI * work / e_star).sqrt();
        let inv_r = 1.0 / r_eff;
        let mut s = (2.0 * r_eff * k)
            .cbrt()
            .max((2.0 * r_eff * overlap.max(0.0)).sqrt().sqrt());
        for _ in 0..50 {
            let s2 = s * s;
            let g = s2 * s2 * inv_r - k * s - overlap;
            let dg = 4.0 * s2 * s * inv_r - k;
            if dg <= 0.0 {
                break;
            }
            let step = g / dg;
            s -= step;
            if step.abs() <= 1e-15 * s {
                break;
            }
        }
        Some(s * s)
    }

    /// The shortcuts change no bit: over the radii, moduli and works of the scenes (and
    /// beyond), overlaps from past δ_c through zero and the crossing of the two starts
    /// (where q³ = x, probed to a few ulps either side) up to 10 % of R*, the radius is the
    /// plain formula's to the bit, and `None` exactly where it is `None`.
    #[test]
    fn the_shortcuts_give_the_plain_formulas_bits() {
        let mut checked = 0;
        for r in [2.5e-6, 4e-6, 1.1e-5, 1.7e-5, 3.5e-5, 5e-3] {
            for e in [1.4e6, 1.4e7, 1.2e8, 1.4e9, 1e11] {
                for w in [1e-5, 0.38e-3, 0.76e-3, 5e-2] {
                    let dc = critical_overlap(r, e, w);
                    let k = (2.0 * PI * w / e).sqrt();
                    // δ where (2R*δ)^{1/4} = (2R*k)^{1/3}.
                    let cross = (2.0 * r * k).powf(4.0 / 3.0) / (2.0 * r);
                    let mut overlaps = vec![-0.0, 0.0, dc, dc * (1.0 + 1e-12), dc * (1.0 - 1e-12), 0.5 * dc];
                    for f in -40..=40 {
                        overlaps.push(cross * (1.0 + f as f64 * 1e-10));
                        overlaps.push(cross * (1.0 + f as f64 * 2.2e-16));
                    }
                    for f in 0..200 {
                        overlaps.push(dc + (0.1 * r - dc) * (f as f64 / 199.0).powi(3));
                    }
                    for d in overlaps {
                        let (got, want) = (jkr_contact_radius(d, r, e, w), plain_radius(d, r, e, w));
                        assert_eq!(
                            got.map(f64::to_bits),
                            want.map(f64::to_bits),
                            "δ {d:e} R* {r:e} E* {e:e} W {w:e}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 40_000, "{checked}");
    }
}

//! Rolling resistance (paper's Eq. 6 with R* on both sides, SPEC §4).

use glam::DVec3;

/// Torque on element i: −μ_r F_n,el R* ω̂_t, with ω_t the relative angular velocity ω_i − ω_j
/// projected on the tangent plane. The magnitude is capped so that over one step Δt it can
/// at most stop the relative rotation, never reverse it: |M| ≤ |ω_t| / (Δt (1/I_i + 1/I_j)).
#[inline]
pub fn rolling_torque(
    omega_rel: DVec3,
    n: DVec3,
    mu_r: f64,
    f_elastic: f64,
    r_eff: f64,
    inv_inertia_sum: f64,
    dt: f64,
) -> DVec3 {
    let w_t = omega_rel - n * n.dot(omega_rel);
    let w = w_t.length();
    if w == 0.0 || f_elastic <= 0.0 {
        return DVec3::ZERO;
    }
    let full = mu_r * f_elastic * r_eff;
    let cap = if inv_inertia_sum > 0.0 {
        w / (dt * inv_inertia_sum)
    } else {
        f64::INFINITY
    };
    -w_t * (full.min(cap) / w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spin about the contact normal (twist) meets no rolling resistance: only the
    /// tangential part of ω_i − ω_j is opposed, by μ_r F_n R* (the cap far above it here).
    /// (Adding the normal part instead of removing it survived the physics cases, whose
    /// relative rotation is all tangential.)
    #[test]
    fn only_the_tangential_relative_rotation_is_opposed() {
        let (n, mu_r, f, r, inv_i, dt) = (DVec3::Z, 0.1, 1e-3, 1e-5, 1e9, 1e-7);
        assert_eq!(
            rolling_torque(DVec3::new(0.0, 0.0, 3.0), n, mu_r, f, r, inv_i, dt),
            DVec3::ZERO
        );
        let t = rolling_torque(DVec3::new(2.0, 0.0, 5.0), n, mu_r, f, r, inv_i, dt);
        let want = DVec3::new(-mu_r * f * r, 0.0, 0.0);
        assert!((t - want).length() <= 1e-12 * want.length(), "{t} against {want}");
    }

    /// A slow relative rotation: the full torque μ_r F_n R* would reverse it within one
    /// step, so the torque is capped at |ω_t| / (Δt (1/I_i + 1/I_j)), the torque that stops
    /// it exactly in one step; with 1/I_i + 1/I_j = 0 (two fixed bodies) nothing caps it.
    /// (The cap was never reached by a physics case: six mutants of it survived them.)
    #[test]
    fn a_slow_rotation_is_stopped_in_one_step_not_reversed() {
        let (n, mu_r, f, r, inv_i, dt) = (DVec3::Z, 0.1, 1e-3, 1e-5, 1e9, 1e-7);
        // Full torque 1e-9 N·m; Δt (1/I_i + 1/I_j) = 100, so the cap at |ω_t| = 3e-11 rad/s is
        // 3e-13 N·m (below the full torque) and at 3e-2 rad/s 3e-4 N·m (above it).
        let full = mu_r * f * r;
        let omega = DVec3::new(0.0, 3e-11, 0.0);
        let t = rolling_torque(omega, n, mu_r, f, r, inv_i, dt);
        let cap = omega.length() / (dt * inv_i);
        assert!(cap < full, "the case is capped: {cap} against {full}");
        assert!(
            (t - DVec3::new(0.0, -cap, 0.0)).length() <= 1e-12 * cap,
            "{t} against {cap}"
        );
        // One step of it stops the relative rotation: Δω = M Δt (1/I_i + 1/I_j) = −ω_t.
        assert!((omega + t * dt * inv_i).length() <= 1e-12 * omega.length());
        let free = rolling_torque(omega, n, mu_r, f, r, 0.0, dt);
        assert!((free - DVec3::new(0.0, -full, 0.0)).length() <= 1e-12 * full, "{free}");
        // Fast rotation: the full torque, below the cap.
        let fast = rolling_torque(DVec3::new(0.0, 3e-2, 0.0), n, mu_r, f, r, inv_i, dt);
        assert!((fast - DVec3::new(0.0, -full, 0.0)).length() <= 1e-12 * full, "{fast}");
    }
}

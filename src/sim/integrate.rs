//! The free spheres' velocity-Verlet arithmetic, in one place. Every pass that kicks,
//! drifts or predicts a free sphere — the fused first kick and drift (`step.rs`: `advance`),
//! the force pass's drift and second kick (`forces.rs`: `drift_part`, `kick_part`, which
//! also predicts the next drift to decide on rebuilds) and the predicted velocity the
//! contact law reads (`ElementView::pred`) — calls these functions, so the bits they
//! produce are the same by construction rather than by keeping copies alike.
//!
//! The scheme (SPEC §5): v_{n+½} = v_n + ½Δt a_n, x_{n+1} = x_n + Δt v_{n+½},
//! v_{n+1} = v_{n+½} + ½Δt a_{n+1}, with a = F/m + g and α = τ/I (spheres: I scalar).

use crate::particles::Wrench;
use glam::DVec3;

/// The half-kick increments (Δv, Δω) = ((F·(1/m) + g)·½Δt, τ·((1/I)·½Δt)) of `wrench`.
#[inline(always)]
pub(crate) fn kick_increment(wrench: &Wrench, inv_mass: f64, inv_inertia: f64, g: DVec3, half: f64) -> (DVec3, DVec3) {
    (
        (wrench.force * inv_mass + g) * half,
        wrench.torque * (inv_inertia * half),
    )
}

/// Δv of a zero wrench, (+0 + g)·½Δt: the same bits as [`kick_increment`] of
/// `Wrench::default()` (+0·(1/m) is +0 for any finite 1/m ≥ 0), so a pass may skip reading
/// a wrench it knows is +0. Its Δω is +0.
#[inline(always)]
pub(crate) fn gravity_increment(g: DVec3, half: f64) -> DVec3 {
    (DVec3::ZERO + g) * half
}

/// x + Δt v.
#[inline(always)]
pub(crate) fn drift(pos: DVec3, vel: DVec3, dt: f64) -> DVec3 {
    pos + vel * dt
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_wrench_kicks_by_gravity_alone_to_the_bit() {
        let g = DVec3::new(0.0, 0.0, -9.81);
        let half = 0.5 * 3.7e-9;
        for inv_mass in [0.0, 1.0, 3.3e11] {
            let (dv, dw) = kick_increment(&Wrench::default(), inv_mass, 2.0e19, g, half);
            assert_eq!(
                dv.to_array().map(f64::to_bits),
                gravity_increment(g, half).to_array().map(f64::to_bits)
            );
            assert_eq!(
                dw.to_array().map(f64::to_bits),
                DVec3::ZERO.to_array().map(f64::to_bits)
            );
        }
    }
}

//! Tangential law: Mindlin spring with contact history, dashpot and Coulomb limit (Eq. 2, SPEC §4).

use glam::DVec3;

/// Rotates the stored spring ξ into the current tangent plane (normal `n`), keeping its length.
#[inline]
pub fn rotate_into_plane(xi: DVec3, n: DVec3) -> DVec3 {
    let len2 = xi.length_squared();
    if len2 == 0.0 {
        return xi;
    }
    let projected = xi - n * n.dot(xi);
    let p2 = projected.length_squared();
    if p2 == 0.0 {
        DVec3::ZERO
    } else {
        projected * (len2 / p2).sqrt()
    }
}

/// Result of one tangential update.
#[derive(Clone, Copy, Debug)]
pub struct TangentialOutput {
    /// Tangential force on element i (N).
    pub force: DVec3,
    /// Spring displacement to store for the next step (m).
    pub xi: DVec3,
    /// True when the Coulomb limit was hit this step.
    pub sliding: bool,
}

/// One step of the Mindlin law: ξ ← rot(ξ) + v_t,½ Δt (half-step slip); F_t = −S_t ξ − c_t v_t
/// (end-of-step slip); if |F_t| > μ F_n,el then F_t is scaled to the limit and ξ = −F_t/S_t
/// (no energy from sliding).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn mindlin(
    xi_old: DVec3,
    n: DVec3,
    v_t_half: DVec3,
    v_t: DVec3,
    dt: f64,
    stiffness: f64,
    damping: f64,
    limit: f64,
) -> TangentialOutput {
    let xi = rotate_into_plane(xi_old, n) + v_t_half * dt;
    let f = -stiffness * xi - damping * v_t;
    let f2 = f.length_squared();
    let lim = limit.max(0.0);
    if f2 > lim * lim {
        let scaled = if f2 > 0.0 { f * (lim / f2.sqrt()) } else { DVec3::ZERO };
        TangentialOutput {
            force: scaled,
            xi: -scaled / stiffness,
            sliding: true,
        }
    } else {
        TangentialOutput {
            force: f,
            xi,
            sliding: false,
        }
    }
}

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
///
/// A contact that is sliding (`stuck` false: it slid at the last step, or it is new) goes on
/// sliding while the dashpot pushes the force past the limit with the spring held at the
/// limit, |μF_n,el ξ̂ + c_t v_t| > μF_n,el: that is what the equations do in continuous time,
/// where the reset keeps S_t|ξ| at the limit and the dashpot adds to it for as long as the
/// slip goes on in the same sense. Without this test the scheme re-sticks a sliding contact
/// as soon as the spring's growth over one step falls short of the limit's by more than the
/// dashpot force: a margin ∝ Δt that the continuous solution never has. At 0.2 Δt_R that
/// turned Chung & Ooi test 5 (v_t/v_n = 0.04) from slide-then-stick into stick at once and
/// lost 99 % of the spin change. A new contact counts as sliding because at δ → 0 the
/// dashpot (∝ δ^¼) always exceeds the limit (∝ δ^{3/2}).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn mindlin(
    xi_old: DVec3,
    stuck: bool,
    n: DVec3,
    v_t_half: DVec3,
    v_t: DVec3,
    dt: f64,
    stiffness: f64,
    damping: f64,
    limit: f64,
) -> TangentialOutput {
    let xi_rot = rotate_into_plane(xi_old, n);
    let lim = limit.max(0.0);
    let mut xi = xi_rot + v_t_half * dt;
    let slid = !stuck;
    if slid && slip_goes_on(xi_rot, damping * v_t, lim) {
        return slide(-stiffness * xi - damping * v_t, stiffness, lim);
    }
    if slid && xi_rot != DVec3::ZERO {
        xi = restick(xi_rot, v_t_half, v_t, dt, lim / stiffness);
    }
    let f = -stiffness * xi - damping * v_t;
    if f.length_squared() > lim * lim {
        slide(f, stiffness, lim)
    } else {
        TangentialOutput {
            force: f,
            xi,
            sliding: false,
        }
    }
}

/// The trial force `f` scaled to the limit, and the spring reset to carry it.
#[inline]
fn slide(f: DVec3, stiffness: f64, lim: f64) -> TangentialOutput {
    let f2 = f.length_squared();
    let scaled = if f2 > 0.0 { f * (lim / f2.sqrt()) } else { DVec3::ZERO };
    TangentialOutput {
        force: scaled,
        xi: -scaled / stiffness,
        sliding: true,
    }
}

/// The spring of a contact that slid up to some instant of this step and sticks from
/// there on. With the slip along the spring ξ̂ taken as linear in time through its
/// half-step value v½ and its end-of-step value v₁, the slip stops at the fraction θ of the
/// step; the spring is then at the limit of that instant, interpolated between the last
/// step's, |ξ|, and this step's, μF_n,el/S_t, and it grows by the slip after the stop. The
/// plain update, ξ + v½Δt, holds the spring at the last step's limit instead: while the
/// contact loads, the limit grows ∝ δ^{3/2} and that lost up to a fifth of the spring force
/// in the step of the stop, which made the spin after Chung & Ooi test 5 depend by ±20 % on
/// where in a step the impact began (±5 % with the interpolation, in a separate 2-D
/// integration of the same law); the engine's error in that spin at 0.2 Δt_R is 24 %
/// without it and 0.2 % with it.
#[inline]
fn restick(xi_rot: DVec3, v_half: DVec3, v_end: DVec3, dt: f64, at_limit: f64) -> DVec3 {
    let len = xi_rot.length();
    let dir = xi_rot / len;
    let (vh, ve) = (v_half.dot(dir), v_end.dot(dir));
    let theta = if vh > 0.0 {
        if ve < 0.0 {
            0.5 + 0.5 * vh / (vh - ve)
        } else {
            1.0
        }
    } else if ve < vh {
        (0.5 + 0.5 * vh / (vh - ve)).max(0.0)
    } else {
        0.0
    };
    let after = if theta > 0.0 { 0.5 * ve * (1.0 - theta) } else { vh };
    dir * ((1.0 - theta) * len + theta * at_limit + after * dt) + (v_half - dir * vh) * dt
}

/// True when a spring at the limit along `xi` plus the dashpot force `cv` exceeds the limit:
/// |lim ξ̂ + cv|² > lim², i.e. 2 lim (ξ̂·cv) + |cv|² > 0 (ξ = 0, a new contact: cv ≠ 0).
#[inline]
fn slip_goes_on(xi: DVec3, cv: DVec3, lim: f64) -> bool {
    let c2 = cv.length_squared();
    if c2 == 0.0 {
        return false;
    }
    let along = xi.dot(cv);
    if along >= 0.0 {
        return true;
    }
    // along < 0: |cv|² |ξ| > −2 lim (ξ·cv), squared (both sides positive).
    c2 * c2 * xi.length_squared() > 4.0 * lim * lim * along * along
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: DVec3 = DVec3::Z;

    /// A sliding contact whose trial force cancels exactly (spring against dashpot) slides
    /// with no force and no spring, not with a NaN from scaling a zero vector to the limit.
    #[test]
    fn a_trial_force_of_zero_on_the_sliding_path_gives_zero_not_nan() {
        // S_t ξ = 1 N along +x against a dashpot force of 1 N along −x (powers of two: exact).
        let (k, c, lim, dt) = (1024.0, 1.0, 0.125, 1e-7);
        let xi = DVec3::new(1.0 / 1024.0, 0.0, 0.0);
        let v = DVec3::new(-1.0, 0.0, 0.0);
        let out = mindlin(xi, false, N, DVec3::ZERO, v, dt, k, c, lim);
        assert!(out.sliding);
        assert_eq!((out.force, out.xi), (DVec3::ZERO, DVec3::ZERO));
    }

    /// The stored spring is turned into the new tangent plane with its length kept: a
    /// spring tilted 30° out of the plane comes back in it (⊥ n), as long as before and
    /// pointing the way its in-plane part did; one already in the plane, or zero, is kept.
    #[test]
    fn the_spring_is_rotated_into_the_plane_at_its_length() {
        let xi = DVec3::new(3.0_f64.sqrt(), 0.0, 1.0) * 1e-7; // |ξ| = 2e-7, 30° out of plane
        let r = rotate_into_plane(xi, N);
        assert!(r.z.abs() <= 1e-22, "in the plane: {r}");
        assert!((r.length() - 2e-7).abs() <= 1e-20, "length kept: {}", r.length());
        assert!((r.x - 2e-7).abs() <= 1e-20 && r.y == 0.0, "{r}");
        let flat = DVec3::new(1e-7, -2e-7, 0.0);
        assert_eq!(rotate_into_plane(flat, N), flat);
        assert_eq!(rotate_into_plane(DVec3::ZERO, N), DVec3::ZERO);
        // Along the normal: no in-plane direction to keep, so it is dropped.
        assert_eq!(rotate_into_plane(DVec3::new(0.0, 0.0, 1e-7), N), DVec3::ZERO);
    }

    /// A sliding contact whose slip goes on in the same sense stays at the limit even when
    /// the spring's growth over the step is short of the limit's (the continuous solution).
    #[test]
    fn a_sliding_contact_stays_at_the_limit_while_the_slip_goes_on() {
        let (k, c, lim, dt) = (1.0e6, 2.0, 1.0, 1e-7);
        // Spring at 90 % of the limit, slip 0.1 m/s loading it: the plain trial is
        // 0.9 + 0.01 (spring growth) + 0.02 (dashpot) = 0.93 of the limit.
        let xi = DVec3::new(0.9 * lim / k, 0.0, 0.0);
        let v = DVec3::new(0.1, 0.0, 0.0);
        let stuck = mindlin(xi, true, N, v, v, dt, k, 0.1 * c, lim);
        assert!(!stuck.sliding, "a stuck contact under the limit sticks");
        let slid = mindlin(xi, false, N, v, v, dt, k, 0.1 * c, lim);
        assert!(slid.sliding);
        assert!((slid.force.length() - lim).abs() < 1e-12 * lim);
        assert!(slid.force.x < 0.0, "the force opposes the slip");
        assert!(
            (slid.xi.x - lim / k).abs() < 1e-12 * lim / k,
            "spring reset to the limit"
        );
    }

    /// Once the slip reverses against the spring, the contact sticks again; with the slip
    /// reversed for the whole step (θ = 0) the spring unloads by the plain v½Δt.
    #[test]
    fn a_reversed_slip_sticks() {
        let (k, c, lim, dt) = (1.0e6, 0.2, 1.0, 1e-7);
        let xi = DVec3::new(lim / k, 0.0, 0.0);
        let v = DVec3::new(-0.1, 0.0, 0.0);
        let out = mindlin(xi, false, N, v, v, dt, k, c, lim);
        assert!(!out.sliding);
        assert!(out.force.length() < lim);
        assert!((out.xi - (xi + v * dt)).length() < 1e-15 * xi.length());
    }

    /// The stop inside the step: slip +v at the half step and −v at its end stops at
    /// θ = ¾; the spring is at the limit interpolated ¾ of the way from the last step's
    /// (|ξ|) to this one's, plus the slip after the stop, ½·(−v)·¼Δt.
    #[test]
    fn a_stop_inside_the_step_takes_the_limit_of_that_instant() {
        let (dt, v) = (1e-7, 0.1);
        let xi = DVec3::new(1e-6, 0.0, 0.0);
        let at_limit = 2e-6;
        let got = restick(xi, DVec3::X * v, DVec3::X * -v, dt, at_limit);
        let want = 0.25 * 1e-6 + 0.75 * 2e-6 - 0.5 * v * 0.25 * dt;
        assert!((got.x - want).abs() < 1e-15, "{} vs {want}", got.x);
        assert_eq!((got.y, got.z), (0.0, 0.0));
        // The slip across the spring is added as in the plain update.
        let side = restick(xi, DVec3::new(v, 0.3, 0.0), DVec3::X * -v, dt, at_limit);
        assert!((side.y - 0.3 * dt).abs() < 1e-20);
    }

    /// The other two ways a slip can run through a step: reversed already before the half
    /// step (−v at the half step, −3v at its end: along the linear slip it stopped at
    /// θ = ¼) and not stopping at all (+v throughout: θ = 1, the spring at this step's
    /// limit, nothing after the stop).
    #[test]
    fn a_slip_that_stopped_early_or_never_stopped() {
        let (dt, v) = (1e-7, 0.1);
        let xi = DVec3::new(1e-6, 0.0, 0.0);
        let at_limit = 2e-6;
        let early = restick(xi, DVec3::X * -v, DVec3::X * (-3.0 * v), dt, at_limit);
        let want = 0.75 * 1e-6 + 0.25 * 2e-6 + 0.5 * (-3.0 * v) * 0.75 * dt;
        assert!((early.x - want).abs() < 1e-15, "{} vs {want}", early.x);
        // Reversed late in the first half (end slip −1.5v: θ = 0.5 + 0.5·(−v)/(0.5v) = −0.5,
        // so none of the step was slip): the plain update ξ + v½Δt.
        let late = restick(xi, DVec3::X * -v, DVec3::X * (-1.5 * v), dt, at_limit);
        assert!((late.x - (1e-6 - v * dt)).abs() < 1e-15, "{}", late.x);
        let never = restick(xi, DVec3::X * v, DVec3::X * v, dt, at_limit);
        assert!((never.x - at_limit).abs() < 1e-15, "{}", never.x);
    }

    /// A new contact with slip slides; one without slip or without a dashpot does not.
    #[test]
    fn a_new_contact_slides_only_with_a_dashpot_and_slip() {
        let (k, lim, dt) = (1.0e6, 1.0, 1e-7);
        let v = DVec3::new(0.1, 0.0, 0.0);
        assert!(mindlin(DVec3::ZERO, false, N, v, v, dt, k, 0.2, lim).sliding);
        assert!(!mindlin(DVec3::ZERO, false, N, v, v, dt, k, 0.0, lim).sliding);
        assert!(!mindlin(DVec3::ZERO, false, N, DVec3::ZERO, DVec3::ZERO, dt, k, 0.2, lim).sliding);
    }

    /// slip_goes_on against the plain vector form |lim ξ̂ + cv| > lim.
    #[test]
    fn slip_goes_on_matches_the_vector_form() {
        // Limits other than 1 too: at lim = 1, lim·lim and lim/lim are the same number.
        for (xi, cv, lim) in [
            (DVec3::X, DVec3::new(-0.3, 0.2, 0.0)),
            (DVec3::X, DVec3::new(-0.01, 0.5, 0.0)),
            (DVec3::X * 3.0, DVec3::new(-1.5, 0.0, 0.0)),
            (DVec3::X * 3.0, DVec3::new(-2.5, 0.0, 0.0)),
            (DVec3::Y, DVec3::new(0.1, 0.1, 0.0)),
        ]
        .into_iter()
        .flat_map(|(xi, cv)| [1.0, 0.7, 2.5].map(|lim| (xi, cv, lim)))
        {
            let want = (xi.normalize() * lim + cv).length() > lim;
            assert_eq!(slip_goes_on(xi, cv, lim), want, "ξ {xi} cv {cv} lim {lim}");
        }
    }
}

//! Contact laws of SPEC §4, one file per category, combined by [`resolve`].
//!
//! The geometry of a contact (normal, overlap, R*, m*, relative velocities) is computed once
//! by the caller; each law is a pure function of it (as LAMMPS' granular sub-models).

pub mod cohesion;
pub mod normal;
pub mod rolling;
pub mod tangential;

use crate::material::{effective_mass, PairParams};
use glam::DVec3;

/// Switches of the contact model that a scene chooses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactModel {
    /// JKR cohesion on (pairs with W > 0 only).
    pub cohesion: bool,
    /// Rolling resistance on.
    pub rolling: bool,
    /// Clip the net repulsive normal force (elastic + damping) at zero.
    pub clip_normal: bool,
}

impl ContactModel {
    /// Hertz–Mindlin with damping only: no cohesion, no rolling resistance, no clip (the
    /// two-body verification cases).
    pub const PLAIN: ContactModel = ContactModel {
        cohesion: false,
        rolling: false,
        clip_normal: false,
    };
}

impl Default for ContactModel {
    fn default() -> Self {
        ContactModel {
            cohesion: true,
            rolling: true,
            clip_normal: false,
        }
    }
}

/// Geometry and kinematics of one contact, seen from element i.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Unit normal from i to j.
    pub normal: DVec3,
    /// Overlap δ (m); negative only for a JKR contact held in tension.
    pub overlap: f64,
    /// R* (m).
    pub r_eff: f64,
    /// m* (kg).
    pub m_eff: f64,
    /// Velocity of i's surface relative to j's at the contact point, predicted to the end
    /// of the step (m/s): what the dashpots see.
    pub v_rel: DVec3,
    /// The same relative velocity at the half step (m/s): the midpoint rule for the
    /// tangential spring increment ξ ← ξ + v_t Δt, exact to second order like x ← x + vΔt.
    pub v_rel_half: DVec3,
    /// ω_i − ω_j (rad/s).
    pub omega_rel: DVec3,
    /// 1/I_i + 1/I_j, for the rolling limiter (1/(kg·m²)).
    pub inv_inertia_sum: f64,
}

/// One element of a pair as the contact input needs it: radius, mass, 1/I, and its
/// velocities predicted to the end of the step and at the half step.
#[derive(Clone, Copy, Debug)]
pub struct PairSide {
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg): a fibre element carries its whole fibre's.
    pub mass: f64,
    /// 1/I (1/(kg·m²)).
    pub inv_inertia: f64,
    /// Velocity predicted to the end of the step (m/s).
    pub vel: DVec3,
    /// Angular velocity predicted to the end of the step (rad/s).
    pub omega: DVec3,
    /// Velocity at the half step (m/s).
    pub vel_half: DVec3,
    /// Angular velocity at the half step (rad/s).
    pub omega_half: DVec3,
}

impl PairSide {
    /// An element at rest (a frozen or fixed one).
    pub fn at_rest(radius: f64, mass: f64, inv_inertia: f64) -> Self {
        Self {
            radius,
            mass,
            inv_inertia,
            vel: DVec3::ZERO,
            omega: DVec3::ZERO,
            vel_half: DVec3::ZERO,
            omega_half: DVec3::ZERO,
        }
    }
}

/// The law's input for the pair (i, j) — j's centre at `d` from i's, `dist` = |d| > 0 —
/// and the lever arms l_i = r_i − δ/2, l_j = r_j − δ/2 from each centre to the contact
/// point. The one assembly of a pair's input: the force pass and every report of contacts
/// call it.
#[inline(always)]
pub fn pair_input(i: &PairSide, j: &PairSide, d: DVec3, dist: f64) -> (ContactInput, f64, f64) {
    let sum_r = i.radius + j.radius;
    let n = d / dist;
    let overlap = sum_r - dist;
    let li = i.radius - 0.5 * overlap;
    let lj = j.radius - 0.5 * overlap;
    let v_rel = (i.vel + i.omega.cross(n * li)) - (j.vel - j.omega.cross(n * lj));
    let v_rel_half = (i.vel_half + i.omega_half.cross(n * li)) - (j.vel_half - j.omega_half.cross(n * lj));
    let input = ContactInput {
        normal: n,
        overlap,
        r_eff: i.radius * j.radius / sum_r,
        m_eff: effective_mass(i.mass, j.mass),
        v_rel,
        v_rel_half,
        omega_rel: i.omega - j.omega,
        inv_inertia_sum: i.inv_inertia + j.inv_inertia,
    };
    (input, li, lj)
}

/// Per-contact state carried between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactHistory {
    /// Tangential spring ξ (m).
    pub xi: DVec3,
    /// JKR contact made and not yet broken.
    pub bonded: bool,
    /// The tangential spring stuck at the last step (false: it slid, or the contact is
    /// new); see [`tangential::mindlin`].
    pub stuck: bool,
}

/// What a contact exerts on element i (j gets the opposite force).
#[derive(Clone, Copy, Debug)]
pub struct ContactOutput {
    /// Total force on i (N).
    pub force: DVec3,
    /// The tangential part of it, for the torque r × F_t (N).
    pub tangential: DVec3,
    /// Rolling-resistance torque on i (j gets −torque) (N·m).
    pub rolling_torque: DVec3,
    /// Elastic normal force F_n,el (N), for diagnostics.
    pub elastic_normal: f64,
    /// Net normal force magnitude along −n (N): repulsive positive.
    pub normal: f64,
    /// The larger of the two dashpot coefficients, max(c_n, c_t) (N·s/m): a bound on the
    /// damping the contact applies along any direction, for the fibres' implicit damping
    /// (see `bodies::Fibres::kick`).
    pub damping: f64,
}

/// Whether [`resolve`] finds the pair in contact, without evaluating any law: δ > 0
/// without cohesion; with it, δ ≥ 0 or a bonded contact (`bonded`: the history's flag)
/// short of the pull-off distance δ_c. For measurements that count contacts.
#[inline]
pub fn touching(overlap: f64, r_eff: f64, p: &PairParams, model: ContactModel, bonded: bool) -> bool {
    if model.cohesion && p.work_of_adhesion > 0.0 {
        overlap >= 0.0 || (bonded && overlap >= cohesion::critical_overlap(r_eff, p.e_star, p.work_of_adhesion))
    } else {
        overlap > 0.0
    }
}

/// Applies every law to one contact. Returns `None` (and clears `hist`) when the pair is
/// not in contact: δ ≤ 0 without cohesion, or beyond δ_c / never touched with cohesion.
#[inline]
pub fn resolve(
    input: &ContactInput,
    p: &PairParams,
    model: ContactModel,
    dt: f64,
    hist: &mut ContactHistory,
) -> Option<ContactOutput> {
    let cohesive = model.cohesion && p.work_of_adhesion > 0.0;
    let (el, adhesion) = if cohesive {
        if input.overlap >= 0.0 {
            hist.bonded = true;
        }
        if !hist.bonded {
            *hist = ContactHistory::default();
            return None;
        }
        match cohesion::jkr_contact_radius(input.overlap, input.r_eff, p.e_star, p.work_of_adhesion) {
            Some(a) => (
                normal::hertz_at_radius(p.e_star, input.r_eff, a),
                cohesion::adhesion_force(a, p.e_star, p.work_of_adhesion),
            ),
            None => {
                *hist = ContactHistory::default();
                return None;
            }
        }
    } else {
        if input.overlap <= 0.0 {
            *hist = ContactHistory::default();
            return None;
        }
        (normal::hertz(p.e_star, input.r_eff, input.overlap), 0.0)
    };
    let n = input.normal;
    let v_n = input.v_rel.dot(n);
    let c_n = normal::damping_coefficient(p.beta, el.stiffness_n_m, input.m_eff);
    let mut repulsive = el.elastic_force_n + c_n * v_n;
    if model.clip_normal && repulsive < 0.0 {
        repulsive = 0.0;
    }
    let f_n = repulsive - adhesion;

    let v_t = input.v_rel - n * v_n;
    let v_t_half = input.v_rel_half - n * input.v_rel_half.dot(n);
    let s_t = 8.0 * p.g_star * el.contact_radius_m;
    let c_t = normal::damping_coefficient(p.beta, s_t, input.m_eff);
    let t = tangential::mindlin(
        hist.xi,
        hist.stuck,
        n,
        v_t_half,
        v_t,
        dt,
        s_t,
        c_t,
        p.friction * el.elastic_force_n,
    );
    hist.xi = t.xi;
    hist.stuck = !t.sliding;

    let rolling_torque = if model.rolling && p.rolling_friction > 0.0 {
        rolling::rolling_torque(
            input.omega_rel,
            n,
            p.rolling_friction,
            el.elastic_force_n,
            input.r_eff,
            input.inv_inertia_sum,
            dt,
        )
    } else {
        DVec3::ZERO
    };
    Some(ContactOutput {
        force: -n * f_n + t.force,
        tangential: t.force,
        rolling_torque,
        elastic_normal: el.elastic_force_n,
        normal: f_n,
        damping: c_n.max(c_t),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pair_input` against the pair's geometry done by hand: the normal, the overlap, R*,
    /// m*, lever arms that meet at one contact point, and the relative velocity of the two
    /// surfaces there, from each body's motion (at the end of the step and at the half
    /// step), the relative spin and ΣI⁻¹. Values of order one and unequal, so a sign, an
    /// operand or a swapped side shows.
    #[test]
    fn the_pair_input_is_the_contact_point_geometry_and_kinematics() {
        let i = PairSide {
            radius: 0.6,
            mass: 2.0,
            inv_inertia: 0.3,
            vel: DVec3::new(0.4, -0.1, 0.2),
            omega: DVec3::new(0.5, 1.5, -0.7),
            vel_half: DVec3::new(-0.2, 0.3, 0.1),
            omega_half: DVec3::new(1.1, -0.4, 0.9),
        };
        let j = PairSide {
            radius: 0.9,
            mass: 3.0,
            inv_inertia: 0.7,
            vel: DVec3::new(-0.3, 0.25, 0.6),
            omega: DVec3::new(-0.8, 0.2, 1.3),
            vel_half: DVec3::new(0.7, -0.6, 0.35),
            omega_half: DVec3::new(0.15, 0.95, -1.2),
        };
        let (ci, cj) = (DVec3::new(0.1, 0.2, 0.3), DVec3::new(0.9, 0.6, 1.1));
        let d = cj - ci;
        let dist = d.length();
        let (input, li, lj) = pair_input(&i, &j, d, dist);
        let close =
            |a: f64, b: f64, what: &str| assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{what}: {a} against {b}");
        let n = d / dist;
        assert!((input.normal - n).length() < 1e-15, "the normal points from i to j");
        let overlap = 1.5 - dist;
        close(input.overlap, overlap, "δ = r_i + r_j − |d|");
        close(input.r_eff, 0.6 * 0.9 / 1.5, "R*");
        close(input.m_eff, 2.0 * 3.0 / 5.0, "m*");
        close(input.inv_inertia_sum, 1.0, "ΣI⁻¹");
        // The contact point halves the overlap: r_i − δ/2 from i's centre along n, and the
        // same point r_j − δ/2 from j's centre along −n.
        close(li, 0.6 - 0.5 * overlap, "l_i");
        close(lj, 0.9 - 0.5 * overlap, "l_j");
        let (pi, pj) = (ci + n * li, cj - n * lj);
        assert!((pi - pj).length() < 1e-14, "one contact point: {pi} and {pj}");
        // Surface velocities at that point, v + ω × (p − c), i's minus j's.
        let at = |s: &PairSide, c: DVec3, half: bool| {
            let (v, w) = if half {
                (s.vel_half, s.omega_half)
            } else {
                (s.vel, s.omega)
            };
            v + w.cross(pi - c)
        };
        for (got, half) in [(input.v_rel, false), (input.v_rel_half, true)] {
            let want = at(&i, ci, half) - at(&j, cj, half);
            assert!(
                (got - want).length() < 1e-14,
                "v_rel (half step {half}): {got} against {want}"
            );
        }
        assert!((input.omega_rel - (i.omega - j.omega)).length() < 1e-15, "ω_i − ω_j");
    }

    /// `touching` is `resolve`'s test of contact: the same answer for overlaps on both
    /// sides of 0 and of the pull-off distance, bonded or not, with and without cohesion.
    #[test]
    fn touching_agrees_with_resolve() {
        let r_eff = 1e-5;
        for work in [0.0, 0.38e-3] {
            let p = PairParams {
                e_star: 1.4e7,
                g_star: 5e6,
                beta: -0.2,
                friction: 0.3,
                rolling_friction: 0.01,
                work_of_adhesion: work,
            };
            let dc = if work > 0.0 {
                cohesion::critical_overlap(r_eff, p.e_star, work)
            } else {
                -1e-8
            };
            for cohesion in [false, true] {
                let model = ContactModel {
                    cohesion,
                    rolling: true,
                    clip_normal: false,
                };
                for overlap in [
                    1e-7,
                    1e-12,
                    0.0,
                    -1e-12,
                    0.5 * dc,
                    dc * (1.0 - 1e-9),
                    dc * (1.0 + 1e-9),
                    2.0 * dc,
                ] {
                    for bonded in [false, true] {
                        let input = ContactInput {
                            normal: DVec3::Z,
                            overlap,
                            r_eff,
                            m_eff: 1e-12,
                            v_rel: DVec3::new(1e-3, 0.0, -1e-3),
                            v_rel_half: DVec3::new(1e-3, 0.0, -1e-3),
                            omega_rel: DVec3::ZERO,
                            inv_inertia_sum: 1e18,
                        };
                        let mut h = ContactHistory {
                            bonded,
                            ..Default::default()
                        };
                        let want = resolve(&input, &p, model, 1e-8, &mut h).is_some();
                        assert_eq!(
                            touching(overlap, r_eff, &p, model, bonded),
                            want,
                            "W {work}, cohesion {cohesion}, δ {overlap:e}, bonded {bonded}"
                        );
                    }
                }
            }
        }
    }
}

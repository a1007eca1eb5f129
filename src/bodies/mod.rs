//! Rigid multi-sphere bodies: short carbon fibres (SPEC §3).
//!
//! A fibre is a straight chain of equal spheres along its body z axis. Its mass and inertia
//! are those of the union of the spheres ([`inertia`]). A fibre is axisymmetric, so its free
//! rotation is that of a symmetric top, which has an exact solution: the axis precesses
//! about the (fixed) angular momentum L at |L|/I₁ while the body turns about its own axis
//! at L₃(1/I₃ − 1/I₁). Rotation is integrated as kick (torque changes L) – exact free
//! rotation over Δt – kick, the splitting of Dullweber, Leimkuhler & McLachlan (1997) with
//! the free part solved exactly: it keeps |L| and the kinetic energy to rounding in
//! torque-free motion, for any aspect ratio (I₃ ≈ I₁/200 at 180 µm), where an explicit
//! Euler-equation update would need a step set by the fast axial spin.

pub mod inertia;

use crate::particles::Wrench;
use glam::{DQuat, DVec3};
use rayon::prelude::*;

/// Struct-of-arrays state of every fibre. Index = the `body` value of its elements.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Fibres {
    /// Run the per-fibre passes on the calling thread only (set by the simulation when its
    /// step is too small to split between threads).
    pub(crate) serial: bool,
    /// Centre of mass (m).
    pub com: Vec<DVec3>,
    /// Velocity of the centre of mass (m/s).
    pub vel: Vec<DVec3>,
    /// Angular momentum about the centre of mass, space frame (kg·m²/s).
    pub ang_mom: Vec<DVec3>,
    /// Angular velocity, space frame (rad/s), derived from L and the orientation.
    pub omega: Vec<DVec3>,
    /// Orientation: body → world; the fibre axis is the body z axis.
    pub quat: Vec<DQuat>,
    /// Mass (kg).
    pub mass: Vec<f64>,
    /// Transverse principal moment I₁ = I₂ (kg·m²).
    pub inertia_transverse: Vec<f64>,
    /// Axial principal moment I₃ (kg·m²).
    pub inertia_axial: Vec<f64>,
    /// Index of the first element (elements of a fibre are contiguous, in axial order).
    pub first: Vec<u32>,
    /// Number of elements.
    pub count: Vec<u32>,
    /// Net force and torque about the centre of mass of the current step.
    pub wrench: Vec<Wrench>,
    /// Velocity predicted to the end of the step (see `sim`).
    pub vel_pred: Vec<DVec3>,
    /// Angular velocity predicted to the end of the step.
    pub omega_pred: Vec<DVec3>,
    /// Angular momentum predicted to the end of the step (kg·m²/s): the p of the kick's
    /// damping correction.
    pub ang_mom_pred: Vec<DVec3>,
    /// Bounds on the contact damping rates of the last force pass (1/s): translation
    /// Σc/m, spin about the axis Σc R²/I₃, turning about a transverse axis
    /// Σc (|s| + R)²/I₁ (c = max(c_n, c_t) of each contact of an element at axial offset s).
    pub damping_rate: Vec<[f64; 3]>,
    /// Half the distance between the end element centres (m).
    pub half_extent_m: Vec<f64>,
    /// Frozen by the active region (not integrated, velocities zero).
    pub frozen: Vec<bool>,
}

/// Space-frame fibre axis of an orientation.
#[inline]
pub fn axis(q: DQuat) -> DVec3 {
    q * DVec3::Z
}

/// ω = I⁻¹L for a symmetric top: L/I₁ + (1/I₃ − 1/I₁)(L·a)a.
#[inline]
pub fn omega_of(l: DVec3, q: DQuat, i1: f64, i3: f64) -> DVec3 {
    let a = axis(q);
    l / i1 + a * ((1.0 / i3 - 1.0 / i1) * l.dot(a))
}

/// Exact torque-free rotation of a symmetric top over `dt`.
#[inline]
pub fn rotate_free(q: DQuat, l: DVec3, i1: f64, i3: f64, dt: f64) -> DQuat {
    let lm = l.length();
    if lm == 0.0 {
        return q;
    }
    let about_l = DQuat::from_axis_angle(l / lm, lm * dt / i1);
    let l3 = l.dot(axis(q));
    let about_axis = DQuat::from_rotation_z((1.0 / i3 - 1.0 / i1) * l3 * dt);
    (about_l * q * about_axis).normalize()
}

impl Fibres {
    /// Number of fibres.
    pub fn len(&self) -> usize {
        self.com.len()
    }

    /// True when there is no fibre.
    pub fn is_empty(&self) -> bool {
        self.com.is_empty()
    }

    /// First half kick, drift, exact free rotation and prediction (see `sim`); the wrench
    /// is the one [`Fibres::kick`] left, with its damping correction.
    pub fn advance(&mut self, g: DVec3, dt: f64) {
        let half = 0.5 * dt;
        let n = self.len();
        let (i1s, i3s, mass, wrench, frozen) = (
            &self.inertia_transverse,
            &self.inertia_axial,
            &self.mass,
            &self.wrench,
            &self.frozen,
        );
        self.com
            .par_iter_mut()
            .zip(self.vel.par_iter_mut())
            .zip(self.ang_mom.par_iter_mut())
            .zip(self.quat.par_iter_mut())
            .zip(self.omega.par_iter_mut())
            .zip(
                self.vel_pred
                    .par_iter_mut()
                    .zip(self.omega_pred.par_iter_mut())
                    .zip(self.ang_mom_pred.par_iter_mut()),
            )
            .enumerate()
            .with_min_len(if self.serial { usize::MAX } else { 256 })
            .for_each(|(b, (((((com, v), l), q), w), ((vp, wp), lp)))| {
                if frozen[b] {
                    *vp = DVec3::ZERO;
                    *wp = DVec3::ZERO;
                    *lp = DVec3::ZERO;
                    return;
                }
                let (i1, i3) = (i1s[b], i3s[b]);
                let dv = (wrench[b].force / mass[b] + g) * half;
                let dl = wrench[b].torque * half;
                *v += dv;
                *l += dl;
                *com += *v * dt;
                *q = rotate_free(*q, *l, i1, i3, dt);
                *w = omega_of(*l, *q, i1, i3);
                *vp = *v + dv;
                *lp = *l + dl;
                *wp = omega_of(*lp, *q, i1, i3);
            });
        debug_assert_eq!(n, self.len());
    }

    /// Second half kick from the step's wrench, with the contact damping taken implicitly
    /// where it has to be.
    ///
    /// The dashpots saw the velocity p predicted to the end of the step (v_{n+½} + ½Δt a_n,
    /// see `sim`), so the damping is explicit, and that is unstable once a body's damping
    /// rate γ passes about 1/Δt. A fibre's contacts all damp the same rigid body and each
    /// carries the whole fibre's mass in its m* (SPEC §4), so γ grows with the number of
    /// loaded elements: a fibre pressed into the substrate under the roller reached γΔt ≈ 1.3
    /// at 0.25 Δt_R and blew up (tests/hard_cases.rs, case 5). With the fibre's damping rates
    /// γ from this pass, the kick solves v_{n+1} = v_{n+½} + ½Δt (a(p) − γ' (v_{n+1} − p))
    /// — the damping linearised about p and evaluated at the end-of-step velocity:
    /// v_{n+1} = (v_{n+½} + ½Δt (a(p) + γ' p)) / (1 + ½Δt γ'), translation with γ_v, spin
    /// and transverse turning (in angular momentum) with their own rates — and leaves the
    /// corrected wrench F − mγ'(v_{n+1} − p) for the next first half kick. For pure damping
    /// this is the trapezoidal rule, stable for every γΔt. γ' = θ γ with
    /// θ = clamp(2γΔt − 1, 0, 1): below γΔt = ½ the kick is the explicit one, bit for bit,
    /// and keeps its accuracy (a 10-element fibre dropped flat rebounds with 0.0444 of its
    /// speed at 0.25 Δt_R either way, converged 0.0537; at 0.4 Δt_R 0.0423 against 0.0424).
    pub fn kick(&mut self, g: DVec3, half: f64) {
        let dt = 2.0 * half;
        let (i1s, i3s, mass, quat, frozen, rates, vps, lps) = (
            &self.inertia_transverse,
            &self.inertia_axial,
            &self.mass,
            &self.quat,
            &self.frozen,
            &self.damping_rate,
            &self.vel_pred,
            &self.ang_mom_pred,
        );
        self.vel
            .par_iter_mut()
            .zip(self.ang_mom.par_iter_mut())
            .zip(self.omega.par_iter_mut())
            .zip(self.wrench.par_iter_mut())
            .enumerate()
            .with_min_len(if self.serial { usize::MAX } else { 256 })
            .for_each(|(b, (((v, l), w), wr))| {
                if frozen[b] {
                    return;
                }
                let [gv, ga, gt] = rates[b].map(|g| implicit_share(g * dt) * g);
                if gv > 0.0 {
                    let vp = vps[b];
                    let nv = (*v + (wr.force / mass[b] + g) * half + vp * (half * gv)) / (1.0 + half * gv);
                    wr.force -= (nv - vp) * (mass[b] * gv);
                    *v = nv;
                } else {
                    *v += (wr.force / mass[b] + g) * half;
                }
                if ga > 0.0 || gt > 0.0 {
                    let a = axis(quat[b]);
                    let lp = lps[b];
                    let explicit = *l + wr.torque * half;
                    let (e_ax, p_ax) = (explicit.dot(a), lp.dot(a));
                    let ax = (e_ax + p_ax * (half * ga)) / (1.0 + half * ga);
                    let tr = ((explicit - a * e_ax) + (lp - a * p_ax) * (half * gt)) / (1.0 + half * gt);
                    let nl = a * ax + tr;
                    let d = nl - lp;
                    let d_ax = a * d.dot(a);
                    wr.torque -= d_ax * ga + (d - d_ax) * gt;
                    *l = nl;
                } else {
                    *l += wr.torque * half;
                }
                *w = omega_of(*l, quat[b], i1s[b], i3s[b]);
            });
    }

    /// Sums the element wrenches of each unfrozen fibre (in element order) into the fibre's
    /// force and its torque about the centre of mass, and turns the elements' summed dashpot
    /// coefficients (`element_damping`, N·s/m) into the fibre's damping rates. A frozen
    /// fibre's are not used until it wakes, and [`Fibres::gather_fibres`] makes them then.
    pub fn gather(&mut self, el: ElementLoads) {
        let (first, count, com, frozen) = (&self.first, &self.count, &self.com, &self.frozen);
        let (mass, i1s, i3s) = (&self.mass, &self.inertia_transverse, &self.inertia_axial);
        self.wrench
            .par_iter_mut()
            .zip(self.damping_rate.par_iter_mut())
            .enumerate()
            .with_min_len(if self.serial { usize::MAX } else { 256 })
            .for_each(|(b, (w, rate))| {
                if !frozen[b] {
                    (*w, *rate) = gathered(b, first, count, com, mass, i1s, i3s, &el);
                }
            });
    }

    /// [`Fibres::gather`] for the listed fibres only, frozen or not (a fibre woken between
    /// steps gets what the last step's gather would have given it).
    pub fn gather_fibres(&mut self, fibres: &[usize], el: ElementLoads) {
        for &b in fibres {
            let (w, r) = gathered(
                b,
                &self.first,
                &self.count,
                &self.com,
                &self.mass,
                &self.inertia_transverse,
                &self.inertia_axial,
                &el,
            );
            self.wrench[b] = w;
            self.damping_rate[b] = r;
        }
    }

    /// Keeps the fibres with `keep[b]`; returns the new index of each old fibre (u32::MAX
    /// for removed ones).
    pub fn retain(&mut self, keep: &[bool]) -> Vec<u32> {
        fn apply<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let old = std::mem::take(v);
            *v = old.into_iter().zip(keep).filter(|(_, k)| **k).map(|(x, _)| x).collect();
        }
        apply(&mut self.com, keep);
        apply(&mut self.vel, keep);
        apply(&mut self.ang_mom, keep);
        apply(&mut self.omega, keep);
        apply(&mut self.quat, keep);
        apply(&mut self.mass, keep);
        apply(&mut self.inertia_transverse, keep);
        apply(&mut self.inertia_axial, keep);
        apply(&mut self.first, keep);
        apply(&mut self.count, keep);
        apply(&mut self.wrench, keep);
        apply(&mut self.vel_pred, keep);
        apply(&mut self.omega_pred, keep);
        apply(&mut self.ang_mom_pred, keep);
        apply(&mut self.damping_rate, keep);
        apply(&mut self.half_extent_m, keep);
        apply(&mut self.frozen, keep);
        let mut next = 0u32;
        keep.iter()
            .map(|&k| {
                if k {
                    next += 1;
                    next - 1
                } else {
                    u32::MAX
                }
            })
            .collect()
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.com.capacity() * (24 * 8 + 32 + 8 * 4 + 8 + 48 + 24)
    }
}

/// The elements' loads a fibre's wrench is summed from (all indexed by element).
#[derive(Clone, Copy)]
pub struct ElementLoads<'a> {
    /// Element wrenches of the last force pass.
    pub wrench: &'a [Wrench],
    /// Element positions.
    pub pos: &'a [DVec3],
    /// Summed dashpot coefficients per element (N·s/m).
    pub damping: &'a [f64],
    /// Axial offsets from the fibre's centre (m).
    pub offset: &'a [f64],
    /// Radii (m).
    pub radius: &'a [f64],
}

/// Fibre `b`'s wrench and damping rates from its elements' loads (in element order).
#[allow(clippy::too_many_arguments)]
#[inline]
fn gathered(
    b: usize,
    first: &[u32],
    count: &[u32],
    com: &[DVec3],
    mass: &[f64],
    i1s: &[f64],
    i3s: &[f64],
    el: &ElementLoads,
) -> (Wrench, [f64; 3]) {
    let mut acc = Wrench::default();
    let (mut c, mut d_ax, mut d_tr) = (0.0, 0.0, 0.0);
    let f0 = first[b] as usize;
    for i in f0..f0 + count[b] as usize {
        let ew = el.wrench[i];
        acc.force += ew.force;
        acc.torque += (el.pos[i] - com[b]).cross(ew.force) + ew.torque;
        let d = el.damping[i];
        if d > 0.0 {
            let r = el.radius[i];
            let arm = el.offset[i].abs() + r;
            c += d;
            d_ax += d * r * r;
            d_tr += d * arm * arm;
        }
    }
    (acc, [c / mass[b], d_ax / i3s[b], d_tr / i1s[b]])
}

/// The share of a fibre's contact damping taken implicitly at a damping rate × Δt of
/// `gamma_dt`: none up to γΔt = ½, all from γΔt = 1, linear between (the explicit
/// prediction of the damped velocity holds for γΔt well below 1, see the kick).
#[inline]
pub fn implicit_share(gamma_dt: f64) -> f64 {
    (2.0 * gamma_dt - 1.0).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    //! The fibres' integrator against closed forms: the half kicks (explicit, and the
    //! trapezoidal damping of a stiffly damped fibre), the drift, the exact free rotation
    //! and the gathering of element loads. Numbers are of order one and none is 1, so a
    //! factor or an operand swapped shows.

    use super::*;

    const DT: f64 = 0.01;
    const G: DVec3 = DVec3::new(0.0, 0.0, -9.81);

    fn close(a: DVec3, b: DVec3, what: &str) {
        let err = (a - b).length();
        assert!(
            err <= 1e-12 * b.length().max(1e-300),
            "{what}: {a} against {b} (error {err:e})"
        );
    }

    fn bits(v: DVec3) -> [u64; 3] {
        v.to_array().map(f64::to_bits)
    }

    /// Fibre 0 moving and turning about a tilted axis; fibre 1 frozen, with values that
    /// must not change.
    fn two_fibres() -> Fibres {
        let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let moving = Wrench {
            force: DVec3::new(1.5, -0.5, 2.0),
            torque: DVec3::new(-0.3, 0.1, 0.25),
        };
        let frozen = Wrench {
            force: DVec3::new(7.0, 8.0, 9.0),
            torque: DVec3::new(0.7, 0.8, 0.9),
        };
        let l = DVec3::new(0.05, 0.2, -0.1);
        Fibres {
            serial: true,
            com: vec![DVec3::new(0.1, -0.2, 0.3), DVec3::new(1.0, 1.0, 1.0)],
            vel: vec![DVec3::new(0.4, -0.3, 0.2), DVec3::ZERO],
            ang_mom: vec![l, DVec3::ZERO],
            omega: vec![omega_of(l, q, 3.0, 0.4), DVec3::ZERO],
            quat: vec![q, DQuat::IDENTITY],
            mass: vec![2.5, 1.5],
            inertia_transverse: vec![3.0, 2.0],
            inertia_axial: vec![0.4, 0.3],
            first: vec![0, 3],
            count: vec![3, 2],
            wrench: vec![moving, frozen],
            vel_pred: vec![DVec3::new(0.35, -0.25, 0.3), DVec3::new(5.0, 5.0, 5.0)],
            omega_pred: vec![DVec3::ZERO, DVec3::new(5.0, 5.0, 5.0)],
            ang_mom_pred: vec![DVec3::new(0.06, 0.18, -0.12), DVec3::new(5.0, 5.0, 5.0)],
            damping_rate: vec![[0.0; 3], [500.0; 3]],
            half_extent_m: vec![0.1, 0.1],
            frozen: vec![false, true],
        }
    }

    /// The frozen fibre 1's state, whole (neither kick nor gather may touch it).
    fn frozen_state(f: &Fibres) -> String {
        format!(
            "{:?} {:?} {:?} {:?} {:?} {:?}",
            f.com[1], f.vel[1], f.ang_mom[1], f.omega[1], f.quat[1], f.wrench[1]
        )
    }

    #[test]
    fn the_implicit_share_is_zero_to_one_half_then_linear_to_one() {
        for (gamma_dt, share) in [
            (0.0, 0.0),
            (0.3, 0.0),
            (0.5, 0.0),
            (0.6, 0.2),
            (0.75, 0.5),
            (1.0, 1.0),
            (4.0, 1.0),
        ] {
            assert!((implicit_share(gamma_dt) - share).abs() < 1e-15, "θ({gamma_dt})");
        }
    }

    #[test]
    fn omega_of_divides_by_i3_along_the_axis_and_by_i1_across_it() {
        let q = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.2).normalize(), 1.1);
        let (a, (i1, i3)) = (axis(q), (3.0, 0.4));
        assert!((a - q * DVec3::Z).length() < 1e-15 && (a.length() - 1.0).abs() < 1e-15);
        let across = a.cross(DVec3::X).normalize() * 0.7;
        close(omega_of(a * 0.9, q, i1, i3), a * (0.9 / i3), "L along the axis");
        close(omega_of(across, q, i1, i3), across / i1, "L across the axis");
        close(
            omega_of(a * 0.9 + across, q, i1, i3),
            a * (0.9 / i3) + across / i1,
            "the sum",
        );
    }

    #[test]
    fn free_rotation_spins_the_axis_about_itself_and_turns_it_about_l() {
        let q = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.2).normalize(), 1.1);
        let (a, (i1, i3), dt) = (axis(q), (3.0, 0.4), 0.05);
        // L along the axis: the axis stays; the body turns about it at |L|/I₃.
        let spun = rotate_free(q, a * 0.9, i1, i3, dt);
        close(axis(spun), a, "axis under a pure spin");
        let side = a.any_orthonormal_vector();
        let turned = spun * (q.inverse() * side);
        let expected = DQuat::from_axis_angle(a, 0.9 / i3 * dt) * side;
        close(turned, expected, "a body-fixed vector under a pure spin");
        // L across the axis: the axis turns about L at |L|/I₁ (no spin: L₃ = 0).
        let l = a.cross(DVec3::X).normalize() * 0.7;
        let tumbled = rotate_free(q, l, i1, i3, dt);
        close(
            axis(tumbled),
            DQuat::from_axis_angle(l.normalize(), 0.7 / i1 * dt) * a,
            "axis under a pure tumble",
        );
        // Zero L: the orientation is returned as it is.
        assert_eq!(rotate_free(q, DVec3::ZERO, i1, i3, dt), q);
        // A general L keeps |L|, L·a and the unit norm (the precession is exact).
        let l = a * 0.4 + l;
        let r = rotate_free(q, l, i1, i3, dt);
        assert!((r.length() - 1.0).abs() < 1e-15);
        assert!((l.dot(axis(r)) - l.dot(a)).abs() < 1e-15, "L·a kept");
    }

    #[test]
    fn advance_is_a_half_kick_a_drift_and_the_predicted_end_of_step() {
        let mut f = two_fibres();
        let before = f.clone();
        let frozen_before = frozen_state(&f);
        f.advance(G, DT);
        let (m, w) = (before.mass[0], before.wrench[0]);
        let dv = (w.force / m + G) * (0.5 * DT);
        let v_half = before.vel[0] + dv;
        close(f.vel[0], v_half, "v_{n+1/2}");
        close(f.com[0], before.com[0] + v_half * DT, "x_{n+1}");
        let l_half = before.ang_mom[0] + w.torque * (0.5 * DT);
        close(f.ang_mom[0], l_half, "L_{n+1/2}");
        let q = rotate_free(before.quat[0], l_half, 3.0, 0.4, DT);
        assert!(f.quat[0].dot(q) > 1.0 - 1e-15, "the free rotation with L_(n+1/2)");
        close(f.omega[0], omega_of(l_half, q, 3.0, 0.4), "ω from L_{n+1/2}");
        // The prediction to the end of the step adds the same half kick again.
        close(f.vel_pred[0], before.vel[0] + dv * 2.0, "predicted v");
        close(f.ang_mom_pred[0], l_half + w.torque * (0.5 * DT), "predicted L");
        close(f.omega_pred[0], omega_of(f.ang_mom_pred[0], q, 3.0, 0.4), "predicted ω");
        // The frozen fibre does not move, and predicts no motion.
        assert_eq!(frozen_state(&f), frozen_before);
        assert_eq!([f.vel_pred[1], f.omega_pred[1], f.ang_mom_pred[1]], [DVec3::ZERO; 3]);
    }

    #[test]
    fn a_lightly_damped_fibre_is_kicked_explicitly_to_the_bit() {
        // γΔt ≤ ½ in every rate: no implicit share, the explicit half kick bit for bit.
        let mut f = two_fibres();
        f.damping_rate[0] = [40.0, 50.0, 30.0];
        let before = f.clone();
        let frozen_before = frozen_state(&f);
        f.kick(G, 0.5 * DT);
        let w = before.wrench[0];
        assert_eq!(
            bits(f.vel[0]),
            bits(before.vel[0] + (w.force / before.mass[0] + G) * (0.5 * DT))
        );
        assert_eq!(bits(f.ang_mom[0]), bits(before.ang_mom[0] + w.torque * (0.5 * DT)));
        assert_eq!(bits(f.omega[0]), bits(omega_of(f.ang_mom[0], f.quat[0], 3.0, 0.4)));
        assert_eq!(f.wrench[0], w, "no damping correction");
        assert_eq!(frozen_state(&f), frozen_before);
    }

    #[test]
    fn a_fibre_without_implicit_damping_is_kicked_explicitly_to_the_bit_at_any_orientation() {
        // Zero rates, and rates below γΔt = ½: the kick must not split L into its axial and
        // transverse parts and add them back (that rounds), whatever the axis and L.
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for case in 0..200 {
            let mut f = two_fibres();
            let axis_dir = DVec3::new(next(), next(), next()) + DVec3::splat(1e-3);
            f.quat[0] = DQuat::from_axis_angle(axis_dir.normalize(), 3.0 * next());
            f.ang_mom[0] = DVec3::new(next(), next(), next()) * 10f64.powf(2.0 * next());
            f.wrench[0].torque = DVec3::new(next(), next(), next());
            f.damping_rate[0] = if case % 2 == 0 {
                [0.0; 3]
            } else {
                [45.0 * next().abs(); 3]
            };
            let before = f.clone();
            f.kick(G, 0.5 * DT);
            let explicit = before.ang_mom[0] + before.wrench[0].torque * (0.5 * DT);
            assert_eq!(bits(f.ang_mom[0]), bits(explicit), "case {case}: L");
            assert_eq!(f.wrench[0], before.wrench[0], "case {case}: no correction");
        }
    }

    /// The fibre's wrench as the force pass leaves it when its contacts are dashpots at the
    /// predicted velocities (rates γ = [translation, spin, transverse turning]) plus an
    /// external force.
    fn damped(f: &mut Fibres, gamma: [f64; 3], external: DVec3) {
        let (a, p, lp) = (axis(f.quat[0]), f.vel_pred[0], f.ang_mom_pred[0]);
        let lp_ax = a * lp.dot(a);
        f.damping_rate[0] = gamma;
        f.wrench[0] = Wrench {
            force: external - p * (f.mass[0] * gamma[0]),
            torque: -(lp_ax * gamma[1] + (lp - lp_ax) * gamma[2]),
        };
    }

    #[test]
    fn a_stiffly_damped_fibre_is_kicked_by_the_trapezoidal_rule() {
        // γΔt ≥ 1 in every rate (θ = 1), distinct rates for translation, spin and turning.
        let gamma = [150.0, 230.0, 120.0];
        let external = DVec3::new(0.8, -1.2, 0.4);
        let mut f = two_fibres();
        damped(&mut f, gamma, external);
        let before = f.clone();
        let frozen_before = frozen_state(&f);
        let half = 0.5 * DT;
        f.kick(G, half);
        // Closed form: v_{n+1} = v_{n+½} + ½Δt (F_ext/m + g − γ v_{n+1}).
        let m = before.mass[0];
        let v1 = (before.vel[0] + (external / m + G) * half) / (1.0 + half * gamma[0]);
        close(f.vel[0], v1, "v_{n+1}");
        // ... and L_{n+1} = L_{n+½} − ½Δt γ L_{n+1}, with the axial and transverse rates.
        let a = axis(before.quat[0]);
        let lh = before.ang_mom[0];
        let lh_ax = a * lh.dot(a);
        let l1 = lh_ax / (1.0 + half * gamma[1]) + (lh - lh_ax) / (1.0 + half * gamma[2]);
        close(f.ang_mom[0], l1, "L_{n+1}");
        close(f.omega[0], omega_of(l1, before.quat[0], 3.0, 0.4), "ω_{n+1}");
        // The wrench left for the next first half kick is the dashpots' at the end of the
        // step: F_ext − m γ v_{n+1}, −γ L_{n+1} per component.
        close(f.wrench[0].force, external - v1 * (m * gamma[0]), "corrected force");
        let l1_ax = a * l1.dot(a);
        close(
            f.wrench[0].torque,
            -(l1_ax * gamma[1] + (l1 - l1_ax) * gamma[2]),
            "corrected torque",
        );
        assert_eq!(frozen_state(&f), frozen_before);
    }

    #[test]
    fn between_the_limits_the_kick_takes_the_implicit_share_of_the_damping() {
        // γΔt = 0.75: θ = ½, so γ' = γ/2 is implicit; the explicit rest stays in a(p).
        for (gamma, which) in [([75.0, 0.0, 0.0], 0), ([0.0, 75.0, 0.0], 1), ([0.0, 0.0, 75.0], 2)] {
            let mut f = two_fibres();
            damped(&mut f, gamma, DVec3::ZERO);
            let before = f.clone();
            let half = 0.5 * DT;
            f.kick(DVec3::ZERO, half);
            let g1 = 0.5 * gamma[which];
            let a = axis(before.quat[0]);
            match which {
                0 => {
                    let (vh, p) = (before.vel[0], before.vel_pred[0]);
                    let v1 = (vh + p * (half * (g1 - gamma[0]))) / (1.0 + half * g1);
                    close(f.vel[0], v1, "v_{n+1}");
                    close(
                        f.ang_mom[0],
                        before.ang_mom[0] + before.wrench[0].torque * half,
                        "L explicit",
                    );
                }
                _ => {
                    let (lh, lp) = (before.ang_mom[0], before.ang_mom_pred[0]);
                    let part = |v: DVec3| if which == 1 { a * v.dot(a) } else { v - a * v.dot(a) };
                    let other = |v: DVec3| v - part(v);
                    let expected = (part(lh) + part(lp) * (half * (g1 - gamma[which]))) / (1.0 + half * g1) + other(lh);
                    close(f.ang_mom[0], expected, "L_{n+1}");
                    close(
                        f.vel[0],
                        before.vel[0] + before.wrench[0].force / before.mass[0] * half,
                        "v explicit",
                    );
                }
            }
        }
    }

    /// Element wrenches, positions, dashpot sums, axial offsets and radii.
    type Loads = (Vec<Wrench>, Vec<DVec3>, Vec<f64>, Vec<f64>, Vec<f64>);

    /// Fibre 0's three elements, then fibre 1's two.
    fn loads() -> Loads {
        let wrench = vec![
            Wrench {
                force: DVec3::new(1.0, 0.5, -2.0),
                torque: DVec3::new(0.1, 0.0, 0.3),
            },
            Wrench::default(),
            Wrench {
                force: DVec3::new(-0.5, 1.5, 0.25),
                torque: DVec3::new(0.0, -0.2, 0.0),
            },
            Wrench {
                force: DVec3::new(3.0, 3.0, 3.0),
                torque: DVec3::new(1.0, 1.0, 1.0),
            },
            Wrench {
                force: DVec3::new(-3.0, 2.0, 1.0),
                torque: DVec3::ZERO,
            },
        ];
        let pos = vec![
            DVec3::new(0.1, -0.2, 0.1),
            DVec3::new(0.1, -0.2, 0.3),
            DVec3::new(0.1, -0.2, 0.5),
            DVec3::new(1.0, 1.0, 0.9),
            DVec3::new(1.0, 1.0, 1.1),
        ];
        let damping = vec![0.6, 0.0, 0.9, 0.5, 0.5];
        let offset = vec![-0.2, 0.0, 0.2, -0.1, 0.1];
        let radius = vec![0.05, 0.05, 0.05, 0.04, 0.04];
        (wrench, pos, damping, offset, radius)
    }

    #[test]
    fn a_fibre_gathers_its_elements_force_torque_about_the_centre_and_damping_rates() {
        let (wrench, pos, damping, offset, radius) = loads();
        let el = ElementLoads {
            wrench: &wrench,
            pos: &pos,
            damping: &damping,
            offset: &offset,
            radius: &radius,
        };
        let mut f = two_fibres();
        let frozen_before = frozen_state(&f);
        f.gather(el);
        let c = f.com[0];
        let force: DVec3 = wrench[..3].iter().map(|w| w.force).sum();
        let torque: DVec3 = (0..3)
            .map(|i| (pos[i] - c).cross(wrench[i].force) + wrench[i].torque)
            .sum();
        close(f.wrench[0].force, force, "Σ F");
        close(f.wrench[0].torque, torque, "Σ (r × F + τ) about the centre");
        // Σc/m; Σc R²/I₃; Σc (|s| + R)²/I₁ (the middle element carries no dashpot).
        let expected = [
            (0.6 + 0.9) / 2.5,
            (0.6 + 0.9) * 0.05 * 0.05 / 0.4,
            (0.6 * 0.25 * 0.25 + 0.9 * 0.25 * 0.25) / 3.0,
        ];
        for (k, (got, want)) in f.damping_rate[0].iter().zip(expected).enumerate() {
            assert!((got - want).abs() <= 1e-14 * want, "rate {k}: {got} against {want}");
        }
        // The frozen fibre keeps its wrench and rates; `gather_fibres` makes them.
        assert_eq!(frozen_state(&f), frozen_before);
        assert_eq!(f.damping_rate[1], [500.0; 3]);
        f.gather_fibres(&[1], el);
        let c1 = f.com[1];
        let torque1: DVec3 = (3..5)
            .map(|i| (pos[i] - c1).cross(wrench[i].force) + wrench[i].torque)
            .sum();
        close(f.wrench[1].force, DVec3::new(0.0, 5.0, 4.0), "fibre 1's Σ F");
        close(f.wrench[1].torque, torque1, "fibre 1's torque");
        let r1 = f.damping_rate[1];
        assert!((r1[0] - 1.0 / 1.5).abs() < 1e-14 && (r1[1] - 1.0 * 0.04 * 0.04 / 0.3).abs() < 1e-14);
        assert!((r1[2] - 1.0 * 0.14 * 0.14 / 2.0).abs() < 1e-14);
    }
}

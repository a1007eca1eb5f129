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

/// θ(γΔt) = clamp(2γΔt − 1, 0, 1): the share of a fibre's contact damping that the second
/// half kick takes implicitly (see [`Fibres::kick`]).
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

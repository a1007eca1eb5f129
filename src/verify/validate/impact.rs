//! Two-body impacts run through the full engine: Hertz closed forms (SPEC §8), the Chung &
//! Ooi (2011) benchmark tests 1–8, and restitution.
//!
//! Sources: C. M. Chung & J. Y. Ooi, "Benchmark tests for verifying discrete element
//! modelling codes at particle impact level", Granular Matter 13:643–656 (2011), tests 1–8,
//! with the materials of spreadscope's issue #2 (which follows that paper's Table 1); the
//! Kratos DEM benchmark descriptions of the same tests. Rigid-body impact theory for the
//! gross-sliding regime: the friction impulse is μ times the normal impulse m*(1+e)v_n,
//! opposite to the slip (e.g. Brach, "Mechanical Impact Dynamics", 1991). Outside gross
//! sliding the reference is the converged solution of the same ODE (the same engine at
//! 32–64× smaller steps), and each quantity is judged by its own size: the stick regime
//! needs 0.1 Δt_R for ≤ 4 %; at the default 0.2 Δt_R it is within 8 % (see
//! [`STICK_SLIP_TOL_DEFAULT_STEP`]).

use super::Check;
use crate::contact::ContactModel;
use crate::material::{rayleigh_time_step, Material, WallMaterial};
use crate::sim::{SimConfig, Simulation};
use crate::walls::WallShape;
use glam::DVec3;
use std::f64::consts::PI;

pub use crate::contact::normal::HERTZ_DURATION_INTEGRAL;

/// A named bulk material for the benchmark tests.
pub fn material(e: f64, nu: f64, rho: f64, restitution: f64, friction: f64) -> Material {
    Material {
        density_kg_m3: rho,
        youngs_modulus_pa: e,
        poisson_ratio: nu,
        restitution,
        friction,
        rolling_friction: 0.0,
        work_of_adhesion_j_m2: 0.0,
    }
}

/// SPEC §2's simulated PA12 (E = 23 MPa).
pub fn pa12() -> Material {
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

/// A rigid wall (1/E = 0) with friction factor 1.
pub fn rigid_wall() -> WallMaterial {
    WallMaterial {
        material: material(f64::INFINITY, 0.3, 1.0, 1.0, 0.0),
        friction_factor: 1.0,
        work_of_adhesion_j_m2: 0.0,
    }
}

/// SPEC §2's steel wall, simulated (E = 2.1 GPa).
pub fn steel_wall(friction_factor: f64) -> WallMaterial {
    WallMaterial {
        material: material(2.1e9, 0.3, 7800.0, 1.0, 0.0),
        friction_factor,
        work_of_adhesion_j_m2: 0.0,
    }
}

/// One two-body impact: sphere A against sphere B, or against a wall when `b` is None.
#[derive(Clone, Debug)]
pub struct Impact {
    /// Sphere A's material and radius.
    pub a: (Material, f64),
    /// Sphere B (placed at +x of A), or None for the substrate plane below A.
    pub b: Option<(Material, f64)>,
    /// Wall material when `b` is None.
    pub wall: WallMaterial,
    /// Initial velocities and spins of A and B.
    pub v_a: DVec3,
    /// Velocity of B.
    pub v_b: DVec3,
    /// Spin of A.
    pub w_a: DVec3,
    /// Spin of B.
    pub w_b: DVec3,
    /// Δt as a fraction of the Rayleigh step.
    pub dt_fraction: f64,
    /// Laws.
    pub model: ContactModel,
}

/// What an impact produced.
#[derive(Clone, Copy, Debug, Default)]
pub struct ImpactResult {
    /// Contact duration, start and end interpolated within the step (s).
    pub duration_s: f64,
    /// Peak overlap, parabola through the three largest samples (m).
    pub max_overlap_m: f64,
    /// Peak normal force, likewise (N).
    pub max_force_n: f64,
    /// Velocities and spins after the impact.
    pub v_a: DVec3,
    /// Velocity of B after.
    pub v_b: DVec3,
    /// Spin of A after.
    pub w_a: DVec3,
    /// Spin of B after.
    pub w_b: DVec3,
    /// The step used (s).
    pub dt_s: f64,
}

fn parabola_peak(y0: f64, y1: f64, y2: f64) -> f64 {
    let den = y0 - 2.0 * y1 + y2;
    if den >= 0.0 {
        return y1.max(y0).max(y2);
    }
    y1 - (y2 - y0).powi(2) / (8.0 * den)
}

impl Impact {
    /// A sphere–sphere head-on impact along x at relative speed `v_rel`.
    pub fn pair(a: (Material, f64), b: (Material, f64), v_rel: f64) -> Impact {
        Impact {
            a,
            b: Some(b),
            wall: rigid_wall(),
            v_a: DVec3::new(0.5 * v_rel, 0.0, 0.0),
            v_b: DVec3::new(-0.5 * v_rel, 0.0, 0.0),
            w_a: DVec3::ZERO,
            w_b: DVec3::ZERO,
            dt_fraction: 0.2,
            model: ContactModel::PLAIN,
        }
    }

    /// A sphere falling on the plane z = 0 with velocity (v_t, 0, −v_n).
    pub fn on_wall(a: (Material, f64), wall: WallMaterial, v_n: f64, v_t: f64) -> Impact {
        Impact {
            a,
            b: None,
            wall,
            v_a: DVec3::new(v_t, 0.0, -v_n),
            v_b: DVec3::ZERO,
            w_a: DVec3::ZERO,
            w_b: DVec3::ZERO,
            dt_fraction: 0.2,
            model: ContactModel::PLAIN,
        }
    }

    /// Runs the impact through [`Simulation`].
    pub fn run(&self) -> ImpactResult {
        let (ma, ra) = self.a;
        let mut species = vec![ma];
        let mut dt_r = rayleigh_time_step(ra, &ma);
        if let Some((mb, rb)) = self.b {
            species.push(mb);
            dt_r = dt_r.min(rayleigh_time_step(rb, &mb));
        }
        let dt = self.dt_fraction * dt_r;
        let approach = match self.b {
            Some(_) => (self.v_a - self.v_b).x,
            None => -self.v_a.z,
        };
        let gap = 3.37 * approach * dt;
        let cfg = SimConfig {
            dt_s: dt,
            gravity_m_s2: DVec3::ZERO,
            model: self.model,
            skin_m: 0.05 * ra,
            ..SimConfig::default()
        };
        let Ok(mut sim) = Simulation::new(cfg, species, &[]) else {
            return ImpactResult::default();
        };
        let setup = |sim: &mut Simulation| -> Result<(u32, Option<u32>), crate::SimError> {
            match self.b {
                Some((_, rb)) => {
                    let ta = sim.add_sphere(DVec3::new(-ra - 0.5 * gap, 0.0, 0.0), self.v_a, self.w_a, ra, 0)?;
                    let tb = sim.add_sphere(DVec3::new(rb + 0.5 * gap, 0.0, 0.0), self.v_b, self.w_b, rb, 1)?;
                    Ok((ta, Some(tb)))
                }
                None => {
                    sim.add_wall(WallShape::Substrate, self.wall.clone())?;
                    let ta = sim.add_sphere(DVec3::new(0.0, 0.0, ra + gap), self.v_a, self.w_a, ra, 0)?;
                    Ok((ta, None))
                }
            }
        };
        let Ok((ta, tb)) = setup(&mut sim) else {
            return ImpactResult::default();
        };
        let rb = self.b.map(|b| b.1).unwrap_or(0.0);
        let sample = |sim: &mut Simulation| -> (f64, f64) {
            let ia = sim.tag_index_of(ta);
            let ib = tb.map(|t| sim.tag_index_of(t));
            let e = &sim.elements;
            match ib {
                Some(ib) => (ra + rb - (e.pos[ib].x - e.pos[ia].x), -e.wrench[ia].force.x),
                None => (ra - e.pos[ia].z, e.wrench[ia].force.z),
            }
        };
        let mut overlaps: Vec<f64> = Vec::new();
        let mut forces: Vec<f64> = Vec::new();
        let mut ended = false;
        let mut extra = 0;
        let t_guess = crate::contact::normal::hertz_contact_duration(
            0.5 * ma.density_kg_m3 * 4.0 / 3.0 * PI * ra.powi(3),
            0.5 * ra,
            ma.youngs_modulus_pa / 2.0,
            approach,
        );
        let max_steps = (50.0 * t_guess / dt) as usize + 1000;
        let s0 = sample(&mut sim);
        overlaps.push(s0.0);
        forces.push(s0.1);
        while overlaps.len() < max_steps {
            if sim.step().is_err() {
                break;
            }
            let s = sample(&mut sim);
            overlaps.push(s.0);
            forces.push(s.1);
            let touched = overlaps.iter().any(|&o| o > 0.0);
            if touched && s.0 <= 0.0 {
                ended = true;
            }
            if ended {
                extra += 1;
                if extra > 3 {
                    break;
                }
            }
        }
        let mut r = ImpactResult {
            dt_s: dt,
            ..ImpactResult::default()
        };
        if let Some(k0) = overlaps.iter().position(|&o| o > 0.0) {
            let k1 = overlaps[k0..]
                .iter()
                .position(|&o| o <= 0.0)
                .map(|k| k + k0)
                .unwrap_or(overlaps.len() - 1);
            let t_start = (k0 - 1) as f64 * dt + dt * (-overlaps[k0 - 1]) / (overlaps[k0] - overlaps[k0 - 1]);
            let t_end = (k1 - 1) as f64 * dt + dt * overlaps[k1 - 1] / (overlaps[k1 - 1] - overlaps[k1]);
            r.duration_s = t_end - t_start;
            let peak = |v: &[f64]| {
                let (km, _) = v.iter().enumerate().fold(
                    (0, f64::NEG_INFINITY),
                    |(bk, bv), (k, &x)| {
                        if x > bv {
                            (k, x)
                        } else {
                            (bk, bv)
                        }
                    },
                );
                if km == 0 || km + 1 >= v.len() {
                    v[km]
                } else {
                    parabola_peak(v[km - 1], v[km], v[km + 1])
                }
            };
            r.max_overlap_m = peak(&overlaps);
            r.max_force_n = peak(&forces);
        }
        let ia = sim.tag_index_of(ta);
        r.v_a = sim.elements.vel[ia];
        r.w_a = sim.elements.omega[ia];
        if let Some(tb) = tb {
            let ib = sim.tag_index_of(tb);
            r.v_b = sim.elements.vel[ib];
            r.w_b = sim.elements.omega[ib];
        }
        r
    }

    /// m*, R*, E* of the impact and its normal approach speed.
    pub fn effective(&self) -> (f64, f64, f64, f64) {
        let (ma, ra) = self.a;
        let mass_a = ma.density_kg_m3 * 4.0 / 3.0 * PI * ra.powi(3);
        match self.b {
            Some((mb, rb)) => {
                let mass_b = mb.density_kg_m3 * 4.0 / 3.0 * PI * rb.powi(3);
                let e_star = 1.0 / (ma.normal_compliance() + mb.normal_compliance());
                (
                    mass_a * mass_b / (mass_a + mass_b),
                    ra * rb / (ra + rb),
                    e_star,
                    (self.v_a - self.v_b).x,
                )
            }
            None => {
                let e_star = 1.0 / (ma.normal_compliance() + self.wall.material.normal_compliance());
                (mass_a, ra, e_star, -self.v_a.z)
            }
        }
    }

    /// Rigid-body prediction in gross sliding: (v_a, w_a, v_b, w_b) after, and whether the
    /// impact is in gross sliding (the slip does not reverse).
    pub fn gross_sliding_theory(&self) -> (DVec3, DVec3, DVec3, DVec3, bool) {
        let (ma, ra) = self.a;
        let m_a = ma.density_kg_m3 * 4.0 / 3.0 * PI * ra.powi(3);
        let i_a = 0.4 * m_a * ra * ra;
        let (m_star, _, _, vn) = self.effective();
        let e = match self.b {
            Some((mb, _)) => (ma.restitution * mb.restitution).sqrt(),
            None => ma.restitution,
        };
        let (n, mu, m_b, i_b, rb) = match self.b {
            Some((mb, rb)) => {
                let m_b = mb.density_kg_m3 * 4.0 / 3.0 * PI * rb.powi(3);
                (
                    DVec3::X,
                    0.5 * (ma.friction + mb.friction),
                    m_b,
                    0.4 * m_b * rb * rb,
                    rb,
                )
            }
            None => (
                DVec3::NEG_Z,
                self.wall.friction_factor * ma.friction,
                f64::INFINITY,
                f64::INFINITY,
                0.0,
            ),
        };
        let p_n = m_star * (1.0 + e) * vn;
        let slip_full = (self.v_a + self.w_a.cross(n * ra)) - (self.v_b + self.w_b.cross(-n * rb));
        let slip = slip_full - n * n.dot(slip_full);
        let s = slip.length();
        let dir = if s > 0.0 { slip / s } else { DVec3::ZERO };
        let j = -dir * (mu * p_n);
        let va = self.v_a - n * (p_n / m_a) + j / m_a;
        let wa = self.w_a + (n * ra).cross(j) / i_a;
        let (vb, wb) = if self.b.is_some() {
            (self.v_b + n * (p_n / m_b) - j / m_b, self.w_b + (n * rb).cross(j) / i_b)
        } else {
            (DVec3::ZERO, DVec3::ZERO)
        };
        let compliance = 1.0 / m_a
            + ra * ra / i_a
            + if self.b.is_some() {
                1.0 / m_b + rb * rb / i_b
            } else {
                0.0
            };
        let du = mu * p_n * compliance;
        (va, wa, vb, wb, s >= du)
    }
}

impl Simulation {
    /// Index of a tag that is known to exist (0 if not).
    pub fn tag_index_of(&mut self, tag: u32) -> usize {
        self.index_of(tag).unwrap_or(0)
    }
}

/// Hertz closed forms (SPEC §8) and second-order convergence, sphere–sphere and sphere–wall.
pub fn hertz_checks() -> Vec<Check> {
    let mut m = pa12();
    m.restitution = 1.0;
    let cases = [
        ("sphere-sphere", Impact::pair((m, 25e-6), (m, 20e-6), 1.0)),
        ("sphere-wall", Impact::on_wall((m, 25e-6), steel_wall(1.0), 1.0, 0.0)),
    ];
    let mut out = Vec::new();
    for (name, imp) in cases {
        out.extend(closed_form_checks(&format!("hertz {name}"), &imp, 0.01));
        let (m_star, r_star, e_star, v0) = imp.effective();
        let t_exact =
            2.0 * HERTZ_DURATION_INTEGRAL * crate::contact::normal::hertz_max_overlap(m_star, r_star, e_star, v0) / v0;
        let err = |f: f64| {
            let mut i = imp.clone();
            i.dt_fraction = f;
            (i.run().duration_s - t_exact).abs() / t_exact
        };
        let (e1, e2) = (err(0.2), err(0.1));
        out.push(Check::rel(
            format!("hertz {name} duration error ratio dt/(dt/2) (second order: 4)"),
            e1 / e2,
            4.0,
            0.35,
        ));
    }
    out
}

fn closed_form_checks(name: &str, imp: &Impact, tol: f64) -> Vec<Check> {
    let r = imp.run();
    let (m_star, r_star, e_star, v0) = imp.effective();
    let dmax = crate::contact::normal::hertz_max_overlap(m_star, r_star, e_star, v0);
    let tc = crate::contact::normal::hertz_contact_duration(m_star, r_star, e_star, v0);
    let fmax = 4.0 / 3.0 * e_star * r_star.sqrt() * dmax.powf(1.5);
    vec![
        Check::rel(format!("{name}: contact duration (s)"), r.duration_s, tc, tol),
        Check::rel(format!("{name}: peak overlap (m)"), r.max_overlap_m, dmax, tol),
        Check::rel(format!("{name}: peak force (N)"), r.max_force_n, fmax, tol),
    ]
}

/// Chung & Ooi tests 1–3: elastic normal impacts and restitution.
pub fn chung_ooi_normal() -> Vec<Check> {
    let glass = material(4.8e10, 0.20, 2800.0, 1.0, 0.0);
    let limestone = material(2.0e10, 0.25, 2500.0, 1.0, 0.0);
    let al_alloy = material(7.0e10, 0.30, 2699.0, 1.0, 0.0);
    let mg_alloy = material(4.0e10, 0.35, 1800.0, 1.0, 0.0);
    let mut out = Vec::new();
    for (n, m) in [("glass", glass), ("limestone", limestone)] {
        out.extend(closed_form_checks(
            &format!("C&O 1 {n} sphere-sphere ±10 m/s"),
            &Impact::pair((m, 0.01), (m, 0.01), 20.0),
            0.01,
        ));
    }
    for (n, m) in [("Al alloy", al_alloy), ("Mg alloy", mg_alloy)] {
        out.extend(closed_form_checks(
            &format!("C&O 2 {n} sphere-plane 0.2 m/s"),
            &Impact::on_wall((m, 0.1), rigid_wall(), 0.2, 0.0),
            0.01,
        ));
    }
    for (n, rho, e_mod, nu) in [("Al oxide", 4000.0, 3.8e11, 0.23), ("cast iron", 7000.0, 1.0e11, 0.25)] {
        for e in [0.2, 0.4, 0.6, 0.8, 1.0] {
            let m = material(e_mod, nu, rho, e, 0.0);
            out.extend(restitution_pair(
                &format!("C&O 3 {n}"),
                &Impact::on_wall((m, 2.5e-3), rigid_wall(), 3.9, 0.0),
                e,
                3.9,
            ));
        }
    }
    out
}

/// Step fraction at which the restitution *model* is checked: the numerical error there
/// is below 0.05 % (measured: it falls from ~1–4 % at 0.2 Δt_R to 0.05 % at 0.0125 Δt_R).
const FINE_FRACTION: f64 = 0.01;
/// Numerical error of the restitution allowed at the default step 0.2 Δt_R. The damping
/// c_n ∝ δ^{1/4} is not smooth at δ = 0, so Verlet converges between first and second order
/// at contact start and end; at ~14 steps per contact the error is 1–4 % (priced in the
/// accuracy report).
const DEFAULT_STEP_TOL: f64 = 0.05;

fn restitution_pair(name: &str, imp: &Impact, want: f64, v0: f64) -> Vec<Check> {
    let coarse = imp.run().v_a.z / v0;
    let fine = at_step(imp, FINE_FRACTION / imp.dt_fraction).v_a.z / v0;
    vec![
        Check::rel(
            format!("{name} e_in={} model (Δt = {FINE_FRACTION} Δt_R)", imp.a.0.restitution),
            fine,
            want,
            0.005,
        ),
        Check::rel(
            format!("{name} e_in={} at the default step", imp.a.0.restitution),
            coarse,
            want,
            DEFAULT_STEP_TOL,
        ),
    ]
}

/// Relative tolerance of post-impact velocities and spins against the converged solution
/// outside gross sliding, each judged by its own size (with the floor [`VELOCITY_FLOOR`]),
/// at the step the stick regime needs, [`STICK_STEP`] Δt_R. Measured after the stick–slip
/// rule of `contact::tangential::mindlin`: ≤ 1 % at 0.1 Δt_R over C&O 4–8 except the ω·R
/// of C&O 4 at 5° (0.8–1.5 % of the impact speed): 2.0 % (Al oxide, where the reference
/// itself scatters by 3 %, [`REFERENCE_SPREAD`]) and 3.8 % (Al alloy).
const STICK_SLIP_TOL: f64 = 0.05;
/// The step fraction the stick regime needs for [`STICK_SLIP_TOL`].
const STICK_STEP: f64 = 0.1;
/// The same comparison at the default step 0.2 Δt_R: the small spin changes of C&O 4 at 5°
/// and C&O 6 at ωR/v_n = 0.3 (ω·R after: 1–2 % of the impact speed) come out 7.3–8.1 % off
/// there (C&O 6 second order: 0.7 % at 0.1 Δt_R); every other quantity ≤ 1 %. Before
/// the stick–slip rule C&O 5 at v_t/v_n = 0.04 lost 99 % of its spin change at this step.
const STICK_SLIP_TOL_DEFAULT_STEP: f64 = 0.10;
/// Relative tolerance in gross sliding against the rigid-body impulse theory (which has no
/// contact compliance: the engine's finite contact duration shifts values by < 1 %).
const GROSS_SLIDING_TOL: f64 = 0.02;
/// Floor under the size of a velocity (or ω·R) that is judged relatively, as a fraction of
/// the impact speed: 0.1 %, small against every nonzero quantity of these cases (≥ 0.8 %
/// of the speed).
const VELOCITY_FLOOR: f64 = 1e-3;
/// The converged solution: the mean of the same engine at these fractions of the default
/// step (so 1/640 … 1/320 Δt_R).
const REFERENCE_STEPS: [f64; 3] = [1.0 / 32.0, 1.0 / 48.0, 1.0 / 64.0];
/// Allowed scatter (max − min over the mean, relative, with the floor) of the reference
/// runs. Where an unloading dashpot meets the Coulomb limit, SPEC §4's reset (ξ = −F_t/S_t
/// with the limited force) makes a saw-tooth in the force, of amplitude c_t|v_t| and a
/// period far below any practical step, which no step resolves: there (C&O 4 at 5°) the
/// reference scatters by 3 % in ω·R; elsewhere by ≤ 0.7 %.
const REFERENCE_SPREAD: f64 = 0.04;

/// Post-impact values of `imp` at a step `factor` times its own.
fn at_step(imp: &Impact, factor: f64) -> ImpactResult {
    let mut i = imp.clone();
    i.dt_fraction *= factor;
    i.run()
}

/// The post-impact values an oblique check compares: (label, value) from a result.
fn oblique_values(imp: &Impact, r: &ImpactResult, radius: f64) -> Vec<(&'static str, f64)> {
    let mut v = vec![("v_t after", r.v_a.x), ("ω·R after", r.w_a.y * radius)];
    if imp.b.is_some() {
        v.push(("B v_z after", r.v_b.z));
        v.push(("B ω·R after", r.w_b.y * radius));
        v.push(("A v_z after", r.v_a.z));
    }
    v
}

fn oblique_checks(name: &str, imp: &Impact, scale: f64, r: f64) -> Vec<Check> {
    let got = oblique_values(imp, &imp.run(), r);
    let floor = VELOCITY_FLOOR * scale;
    let (va, wa, vb, wb, sliding) = imp.gross_sliding_theory();
    if sliding {
        let theory = ImpactResult {
            v_a: va,
            w_a: wa,
            v_b: vb,
            w_b: wb,
            ..ImpactResult::default()
        };
        let want = oblique_values(imp, &theory, r);
        return got
            .iter()
            .zip(want)
            .map(|(&(label, m), (_, e))| {
                Check::rel_floor(format!("{name} {label} (theory)"), m, e, floor, GROSS_SLIDING_TOL)
            })
            .collect();
    }
    let refs: Vec<Vec<(&str, f64)>> = REFERENCE_STEPS
        .iter()
        .map(|&f| oblique_values(imp, &at_step(imp, f), r))
        .collect();
    let finer = oblique_values(imp, &at_step(imp, STICK_STEP / imp.dt_fraction), r);
    let mut out = Vec::new();
    let mut spread: f64 = 0.0;
    for (k, (&(label, m), (_, m_fine))) in got.iter().zip(finer).enumerate() {
        let vals: Vec<f64> = refs.iter().map(|r| r[k].1).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        spread = spread.max((hi - lo) / mean.abs().max(floor));
        out.push(Check::rel_floor(
            format!("{name} {label} at {STICK_STEP} Δt_R (converged)"),
            m_fine,
            mean,
            floor,
            STICK_SLIP_TOL,
        ));
        out.push(Check::rel_floor(
            format!("{name} {label} at the default step (converged)"),
            m,
            mean,
            floor,
            STICK_SLIP_TOL_DEFAULT_STEP,
        ));
    }
    out.push(Check::bound(
        format!("{name} reference scatter over Δt/32, Δt/48, Δt/64 (relative)"),
        spread,
        REFERENCE_SPREAD,
    ));
    out
}

/// Chung & Ooi tests 4–6: oblique sphere–plane impacts (rates relative to the impact speed).
pub fn chung_ooi_oblique() -> Vec<Check> {
    let al_oxide = material(3.8e11, 0.23, 4000.0, 0.98, 0.092);
    let al_alloy = material(7.0e10, 0.30, 2699.0, 0.98, 0.092);
    let r = 2.5e-3;
    let mut out = Vec::new();
    for (n, m) in [("Al oxide", al_oxide), ("Al alloy", al_alloy)] {
        for deg in [5.0f64, 15.0, 25.0, 35.0, 45.0, 55.0, 65.0, 75.0, 85.0] {
            let a = deg.to_radians();
            let imp = Impact::on_wall((m, r), rigid_wall(), 3.9 * a.cos(), 3.9 * a.sin());
            out.extend(oblique_checks(&format!("C&O 4 {n} {deg}°"), &imp, 3.9, r));
        }
    }
    for vt in [0.2, 1.0, 2.0, 5.0, 10.0] {
        let imp = Impact::on_wall((al_oxide, r), rigid_wall(), 5.0, vt);
        out.extend(oblique_checks(
            &format!("C&O 5 v_n=5 v_t={vt}"),
            &imp,
            5.0f64.hypot(vt),
            r,
        ));
    }
    for ratio in [0.3, 1.0, 2.0, 4.0] {
        let mut imp = Impact::on_wall((al_oxide, r), rigid_wall(), 3.9, 0.0);
        imp.w_a = DVec3::new(0.0, ratio * 3.9 / r, 0.0);
        out.extend(oblique_checks(&format!("C&O 6 v_n=3.9 ωR/v_n={ratio}"), &imp, 3.9, r));
    }
    out
}

/// Chung & Ooi tests 7–8: two spheres with spins.
pub fn chung_ooi_pairs() -> Vec<Check> {
    let al_oxide = material(3.8e11, 0.23, 4000.0, 0.98, 0.092);
    let r = 2.5e-3;
    let v = 0.2;
    let mut out = Vec::new();
    // 7a: opposite spins about y: the surfaces move together at the contact (no slip).
    let mut imp = Impact::pair((al_oxide, r), (al_oxide, r), 2.0 * v);
    let w = 5.0 * v / r;
    imp.w_a = DVec3::new(0.0, w, 0.0);
    imp.w_b = DVec3::new(0.0, -w, 0.0);
    let got = imp.run();
    out.push(Check::rel(
        "C&O 7 opposite spins: A spin kept (no slip)",
        got.w_a.y,
        w,
        1e-9,
    ));
    out.push(Check::rel(
        "C&O 7 opposite spins: B spin kept (no slip)",
        got.w_b.y,
        -w,
        1e-9,
    ));
    // 7b: equal spins: the surfaces slide against each other.
    for ratio in [0.5, 5.0] {
        let mut imp = Impact::pair((al_oxide, r), (al_oxide, r), 2.0 * v);
        imp.w_a = DVec3::new(0.0, ratio * v / r, 0.0);
        imp.w_b = imp.w_a;
        out.extend(oblique_checks(&format!("C&O 7 equal spins ωR/v={ratio}"), &imp, v, r));
    }
    // 8: a spinning sphere striking a resting one.
    for ratio in [0.5, 5.0] {
        let mut imp = Impact::pair((al_oxide, r), (al_oxide, r), 2.0 * v);
        imp.v_a = DVec3::new(2.0 * v, 0.0, 0.0);
        imp.v_b = DVec3::ZERO;
        imp.w_a = DVec3::new(0.0, ratio * 2.0 * v / r, 0.0);
        out.extend(oblique_checks(&format!("C&O 8 striker ωR/v={ratio}"), &imp, 2.0 * v, r));
    }
    out
}

/// Restitution of the damped Hertz law against a steel wall, unclipped and clipped (SPEC §4).
pub fn restitution_checks() -> Vec<Check> {
    let mut out = Vec::new();
    for e in [0.1, 0.3, 0.5, 0.8, 0.95] {
        let mut m = pa12();
        m.restitution = e;
        out.extend(restitution_pair(
            "restitution unclipped",
            &Impact::on_wall((m, 25e-6), steel_wall(1.0), 0.5, 0.0),
            e,
            0.5,
        ));
    }
    for (e, want) in [(0.1, 0.253), (0.5, 0.550), (0.9, 0.902)] {
        let mut m = pa12();
        m.restitution = e;
        let mut imp = Impact::on_wall((m, 25e-6), steel_wall(1.0), 0.5, 0.0);
        imp.model.clip_normal = true;
        out.extend(restitution_pair("restitution clipped (SPEC §4)", &imp, want, 0.5));
    }
    out
}

//! Verification cases beyond two-body impacts: tangential damping, JKR, rolling, sliding,
//! energy conservation of an elastic gas, thread-count determinism.

use super::impact::{pa12, steel_wall};
use super::Check;
use crate::contact::{cohesion, ContactModel};
use crate::material::{damping_beta, effective_shear_modulus, effective_youngs_modulus, rayleigh_time_step, Material};
use crate::rng::Rng;
use crate::sim::{SimConfig, Simulation};
use crate::verify::bench::SettleCase;
use crate::walls::WallShape;
use glam::DVec3;
use std::f64::consts::PI;

const G: f64 = 9.81;

fn mass(m: &Material, r: f64) -> f64 {
    m.density_kg_m3 * 4.0 / 3.0 * PI * r.powi(3)
}

/// A sphere resting on the substrate at its static Hertz overlap, with gravity.
fn resting_sphere(
    m: Material,
    r: f64,
    friction_factor: f64,
    model: ContactModel,
    v: DVec3,
    w: DVec3,
) -> (Simulation, u32) {
    let wall = steel_wall(friction_factor);
    let e_star = effective_youngs_modulus(&m, &wall.material);
    let delta0 = (3.0 * mass(&m, r) * G / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let cfg = SimConfig {
        dt_s: 0.2 * rayleigh_time_step(r, &m),
        gravity_m_s2: DVec3::new(0.0, 0.0, -G),
        model,
        skin_m: 0.05 * r,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid test scene");
    sim.add_wall(WallShape::Substrate, wall).expect("wall");
    let tag = sim
        .add_sphere(DVec3::new(0.0, 0.0, r - delta0), v, w, r, 0)
        .expect("sphere");
    sim.prepare().expect("prepare");
    (sim, tag)
}

/// Item 4: a resting sphere given a small tangential kick: the slip u = v_x − ω_y R rings
/// with the damped frequency of the linearised spring and decays with the logarithmic
/// decrement 2πζ/√(1−ζ²), ζ = −√(5/6) β √(7/2). The decrement does not depend on the
/// tangential stiffness; the period does: T = 2π / (ω₀ √(1−ζ²)), ω₀² = S_t (1/m + l²/I),
/// with S_t = 8 G* a at the static Hertz radius a = √(R δ₀) and the lever l = R − δ₀/2
/// (the rolling-coupled effective mass, 2m/7 for l = R). A factor 2 in S_t moves it 29 %.
pub fn tangential_damping() -> Vec<Check> {
    let mut m = pa12();
    m.friction = 1.0;
    m.restitution = 0.5;
    let r = 25e-6;
    let model = ContactModel::PLAIN;
    let (mut sim, tag) = resting_sphere(m, r, 1.0, model, DVec3::new(1e-5, 0.0, 0.0), DVec3::ZERO);
    let dt = sim.cfg.dt_s;
    let mut u = Vec::new();
    for _ in 0..2000 {
        sim.step().expect("step");
        let i = sim.tag_index_of(tag);
        u.push(sim.elements.vel[i].x - sim.elements.omega[i].y * r);
    }
    // Successive positive peaks of the slip (parabola-refined value and step index).
    let mut peaks = Vec::new();
    let mut at = Vec::new();
    for k in 1..u.len() - 1 {
        if u[k] > 0.0 && u[k] >= u[k - 1] && u[k] > u[k + 1] {
            let den = u[k - 1] - 2.0 * u[k] + u[k + 1];
            peaks.push(u[k] - (u[k + 1] - u[k - 1]).powi(2) / (8.0 * den));
            at.push(k as f64 + 0.5 * (u[k - 1] - u[k + 1]) / den);
        }
    }
    let zeta = -(5.0f64 / 6.0).sqrt() * damping_beta(0.5) * 3.5f64.sqrt();
    let expected = 2.0 * PI * zeta / (1.0 - zeta * zeta).sqrt();
    let measured = if peaks.len() >= 2 {
        (peaks[0] / peaks[1]).ln()
    } else {
        f64::NAN
    };
    let wall = steel_wall(1.0);
    let mass = mass(&m, r);
    let delta0 = (3.0 * mass * G / (4.0 * effective_youngs_modulus(&m, &wall.material) * r.sqrt())).powf(2.0 / 3.0);
    let s_t = 8.0 * effective_shear_modulus(&m, &wall.material) * (r * delta0).sqrt();
    let lever = r - 0.5 * delta0;
    let omega0 = (s_t * (1.0 / mass + lever * lever / (0.4 * mass * r * r))).sqrt();
    let period = 2.0 * PI / (omega0 * (1.0 - zeta * zeta).sqrt());
    let measured_period = if at.len() >= 3 {
        (at[2] - at[0]) / 2.0 * dt
    } else {
        f64::NAN
    };
    vec![
        Check::holds(
            "tangential damping: slip oscillation decays (2 later peaks lower)",
            peaks.len() >= 3 && peaks[2] < peaks[1] && peaks[1] < peaks[0],
        ),
        Check::rel(
            "tangential damping: log decrement of the slip",
            measured,
            expected,
            0.05,
        ),
        // Verlet's period error at ~80 steps per period is (ωΔt)²/24 ≈ 3e-4.
        Check::rel(
            "tangential stiffness: slip period (s) = 2π/(ω₀√(1−ζ²)), S_t = 8G*a",
            measured_period,
            period,
            0.005,
        ),
    ]
}

/// Item 5: JKR pull-off (3/2)πWR* and separation at δ_c, each within 1 %, by pulling a
/// very heavy sphere (displacement control) slowly off a fixed one, undamped (e = 1).
pub fn jkr_checks() -> Vec<Check> {
    let mut m = pa12();
    m.restitution = 1.0;
    let r = 25e-6;
    let mut heavy = m;
    heavy.density_kg_m3 *= 1e8;
    let model = ContactModel {
        cohesion: true,
        rolling: false,
        clip_normal: false,
    };
    let dt = 0.2 * rayleigh_time_step(r, &m);
    let e_star = effective_youngs_modulus(&m, &m);
    let r_eff = 0.5 * r;
    let w = m.work_of_adhesion_j_m2;
    let dc = cohesion::critical_overlap(r_eff, e_star, w);
    let speed = dc.abs() / (4000.0 * dt);
    let cfg = SimConfig {
        dt_s: dt,
        gravity_m_s2: DVec3::ZERO,
        model,
        skin_m: 0.05 * r,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(cfg, vec![m, heavy], &[]).expect("valid");
    sim.add_fixed_sphere(DVec3::ZERO, r, 0).expect("fixed");
    let start = 0.2 * dc.abs();
    let tag = sim
        .add_sphere(
            DVec3::new(2.0 * r - start, 0.0, 0.0),
            DVec3::new(speed, 0.0, 0.0),
            DVec3::ZERO,
            r,
            1,
        )
        .expect("sphere");
    sim.prepare().expect("prepare");
    let (mut f_min, mut last_bonded_overlap) = (f64::INFINITY, f64::NAN);
    for _ in 0..20_000 {
        sim.step().expect("step");
        let i = sim.tag_index_of(tag);
        let f = sim.elements.wrench[i].force.x; // > 0 pushes away: repulsive
        let overlap = 2.0 * r - sim.elements.pos[i].x;
        if f != 0.0 {
            f_min = f_min.min(f);
            last_bonded_overlap = overlap;
        } else if overlap < dc {
            break;
        }
    }
    vec![
        Check::rel(
            "JKR pull-off force (N)",
            -f_min,
            cohesion::pull_off_force(r_eff, w),
            0.01,
        ),
        Check::rel("JKR separation overlap δ_c (m)", last_bonded_overlap, dc, 0.01),
    ]
}

/// Item 6: rolling resistance decelerates a rolling sphere at (5/7) μ_r g, and it stops
/// without reversing.
pub fn rolling_checks() -> Vec<Check> {
    let m = pa12();
    let r = 25e-6;
    let v0 = 2e-3;
    let model = ContactModel {
        cohesion: false,
        rolling: true,
        clip_normal: false,
    };
    let (mut sim, tag) = resting_sphere(m, r, 2.0, model, DVec3::new(v0, 0.0, 0.0), DVec3::new(0.0, v0 / r, 0.0));
    let dt = sim.cfg.dt_s;
    let expected = 5.0 / 7.0 * m.rolling_friction * G;
    let t_stop = v0 / expected;
    let steps = (1.3 * t_stop / dt) as usize;
    let (mut ts, mut vs) = (Vec::new(), Vec::new());
    let mut min_v = f64::INFINITY;
    let mut min_w = f64::INFINITY;
    for k in 0..steps {
        sim.step().expect("step");
        let i = sim.tag_index_of(tag);
        let v = sim.elements.vel[i].x;
        let t = (k + 1) as f64 * dt;
        if t > 0.1 * t_stop && t < 0.8 * t_stop {
            ts.push(t);
            vs.push(v);
        }
        min_v = min_v.min(v);
        min_w = min_w.min(sim.elements.omega[i].y);
    }
    let i = sim.tag_index_of(tag);
    let slope = fit_slope(&ts, &vs);
    vec![
        Check::rel("rolling deceleration (m/s²) = (5/7) μ_r g", -slope, expected, 0.01),
        Check::bound(
            "rolling: speed after stopping / v0",
            sim.elements.vel[i].x.abs() / v0,
            1e-3,
        ),
        Check::bound(
            "rolling: most negative speed / v0 (no reversal)",
            (-min_v).max(0.0) / v0,
            1e-3,
        ),
        Check::bound(
            "rolling: most negative spin·R / v0 (no reversal)",
            (-min_w * r).max(0.0) / v0,
            1e-3,
        ),
    ]
}

fn fit_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Item 7: a sphere launched sliding without spin decelerates at μ g and rolls on at 5/7 of
/// its initial speed.
pub fn sliding_checks() -> Vec<Check> {
    let m = pa12();
    let r = 25e-6;
    let v0 = 0.05;
    let model = ContactModel::PLAIN;
    let (mut sim, tag) = resting_sphere(m, r, 2.0, model, DVec3::new(v0, 0.0, 0.0), DVec3::ZERO);
    let mu = 2.0 * m.friction;
    let dt = sim.cfg.dt_s;
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let steps = (1.5 * t_roll / dt) as usize;
    let (mut ts, mut vs) = (Vec::new(), Vec::new());
    for k in 0..steps {
        sim.step().expect("step");
        let t = (k + 1) as f64 * dt;
        if t > 0.1 * t_roll && t < 0.8 * t_roll {
            let i = sim.tag_index_of(tag);
            ts.push(t);
            vs.push(sim.elements.vel[i].x);
        }
    }
    let i = sim.tag_index_of(tag);
    let e = &sim.elements;
    vec![
        Check::rel("sliding deceleration (m/s²) = μ g", -fit_slope(&ts, &vs), mu * G, 0.01),
        Check::rel(
            "sliding: rolling speed = 5/7 v0 (m/s)",
            e.vel[i].x,
            5.0 / 7.0 * v0,
            0.01,
        ),
        Check::scaled(
            "sliding: rolls without slip (v − ωR)/v0",
            e.vel[i].x - e.omega[i].y * r,
            0.0,
            v0,
            1e-3,
        ),
    ]
}

/// A sphere held to the substrate by JKR adhesion, launched sliding: the Coulomb limit is
/// μ F_n,el (SPEC §4), the *elastic* normal force, which at the JKR equilibrium under the
/// weight P is P + √(8πW E* a³) with a from 4E*a³/(3R) − √(8πW E* a³) = P. With W set so
/// that the pull-off is about the weight, the deceleration μ F_n,el/m is ~3 μg: a limit on
/// the net normal force (P, so μg) is off by a factor 3.
pub fn cohesive_sliding_checks() -> Vec<Check> {
    let mut m = pa12();
    m.restitution = 0.5;
    let r = 25e-6;
    let weight = mass(&m, r) * G;
    let mut wall = steel_wall(2.0);
    // Pull-off (3/2)πWR equal to the weight.
    wall.work_of_adhesion_j_m2 = weight / (1.5 * PI * r);
    let w = wall.work_of_adhesion_j_m2;
    let e_star = effective_youngs_modulus(&m, &wall.material);
    let net = |a: f64| 4.0 * e_star * a.powi(3) / (3.0 * r) - (8.0 * PI * w * e_star * a.powi(3)).sqrt();
    // Bisection for the loaded branch (net rises through P above its minimum).
    let (mut lo, mut hi) = (0.0, 1e-5);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if net(mid) < weight || mid < (9.0 * PI * w * r * r / (8.0 * e_star)).cbrt() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let a = 0.5 * (lo + hi);
    let f_el = weight + (8.0 * PI * w * e_star * a.powi(3)).sqrt();
    let delta = a * a / r - (2.0 * PI * w * a / e_star).sqrt();
    let model = ContactModel {
        cohesion: true,
        rolling: false,
        clip_normal: false,
    };
    let cfg = SimConfig {
        dt_s: 0.2 * rayleigh_time_step(r, &m),
        gravity_m_s2: DVec3::new(0.0, 0.0, -G),
        model,
        skin_m: 0.05 * r,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid test scene");
    sim.add_wall(WallShape::Substrate, wall).expect("wall");
    // Placed at the equilibrium overlap (δ ≥ 0 there, which makes the bond at once).
    let tag = sim
        .add_sphere(DVec3::new(0.0, 0.0, r - delta.max(0.0)), DVec3::ZERO, DVec3::ZERO, r, 0)
        .expect("sphere");
    sim.prepare().expect("prepare");
    sim.run(5000).expect("settle");
    let i = sim.tag_index_of(tag);
    let settled_overlap = r - sim.elements().pos[i].z;
    let v0 = 0.01;
    sim.elements_mut().vel[i].x = v0;
    let mu = 2.0 * m.friction;
    let decel = mu * f_el / mass(&m, r);
    let dt = sim.cfg.dt_s;
    let t_roll = 2.0 * v0 / (7.0 * decel);
    let (mut ts, mut vs) = (Vec::new(), Vec::new());
    for k in 0..(0.8 * t_roll / dt) as usize {
        sim.step().expect("step");
        let t = (k + 1) as f64 * dt;
        if t > 0.1 * t_roll {
            let i = sim.tag_index_of(tag);
            ts.push(t);
            vs.push(sim.elements.vel[i].x);
        }
    }
    vec![
        Check::rel(
            "cohesive sliding: JKR equilibrium overlap (m)",
            settled_overlap,
            delta,
            0.01,
        ),
        Check::rel(
            "cohesive sliding: deceleration = μ F_n,el/m, F_n,el = P + √(8πWE*a³) (m/s²)",
            -fit_slope(&ts, &vs),
            decel,
            0.01,
        ),
    ]
}

/// Item 8: a frictionless elastic gas of 1000 spheres in a periodic box: total energy
/// (elastic counted) drifts by < 1e-4 over ≥ 20 collisions per sphere at Δt = 0.1 Δt_R.
/// The Hertz force is not smooth at contact start (F ∝ δ^{3/2}), so each collision leaves
/// a small energy error that does not average out; at the default 0.2 Δt_R the drift is
/// ~1.6e-4 (reported beside it with its own bound).
pub fn energy_checks() -> Vec<Check> {
    let mut out = gas_drift(0.1, 1e-4);
    out.extend(gas_drift(0.2, 3e-4));
    out
}

/// The elastic gas of [`energy_checks`]: relative energy drift at the end and its worst
/// value during the run, collisions per sphere, and the element-steps it took.
#[derive(Clone, Copy, Debug)]
pub struct GasDrift {
    /// |E_end − E_0| / E_0.
    pub end: f64,
    /// max over the run of |E(t) − E_0| / E_0 (sampled every 50 steps).
    pub worst: f64,
    /// Distinct collisions per sphere.
    pub collisions_per_sphere: f64,
    /// Spheres × steps.
    pub element_steps: f64,
}

/// A frictionless elastic gas of `side³` PA12 spheres (d 30–70 µm, 2 m/s, periodic box at 80
/// µm spacing, gravity off) run at `dt_fraction` Δt_R until `collisions` per sphere.
pub fn gas_drift_run(dt_fraction: f64, side: usize, collisions: usize) -> GasDrift {
    let mut m = pa12();
    m.restitution = 1.0;
    m.friction = 0.0;
    m.rolling_friction = 0.0;
    let spacing = 80e-6;
    let len = side as f64 * spacing;
    let cfg = SimConfig {
        dt_s: dt_fraction * rayleigh_time_step(15e-6, &m),
        gravity_m_s2: DVec3::ZERO,
        model: ContactModel::PLAIN,
        periodic: [true; 3],
        box_lo_m: DVec3::ZERO,
        box_len_m: DVec3::splat(len),
        skin_m: 3e-6,
        threads: 2,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid");
    let mut rng = Rng::new(11);
    for k in 0..side * side * side {
        let c = DVec3::new(
            (k % side) as f64,
            ((k / side) % side) as f64,
            (k / (side * side)) as f64,
        ) * spacing
            + DVec3::splat(0.5 * spacing);
        let d = rng.range(30e-6, 70e-6);
        sim.add_sphere(c, rng.unit_vector() * 2.0, DVec3::ZERO, 0.5 * d, 0)
            .expect("sphere");
    }
    sim.prepare().expect("prepare");
    let e0 = sim.energies().total();
    let mut worst: f64 = 0.0;
    let mut prev: Vec<u64> = Vec::new();
    let mut seen = 0usize;
    let n = sim.elements.len();
    let mut steps = 0u64;
    while seen < collisions * n && steps < 200_000 {
        sim.step().expect("step");
        steps += 1;
        let now = contacting_pairs(&sim);
        seen += now.iter().filter(|p| prev.binary_search(p).is_err()).count();
        prev = now;
        if steps.is_multiple_of(50) {
            worst = worst.max(((sim.energies().total() - e0) / e0).abs());
        }
    }
    let end = ((sim.energies().total() - e0) / e0).abs();
    GasDrift {
        end,
        worst: worst.max(end),
        collisions_per_sphere: seen as f64 / n as f64,
        element_steps: (n as u64 * steps) as f64,
    }
}

fn gas_drift(dt_fraction: f64, bound: f64) -> Vec<Check> {
    let g = gas_drift_run(dt_fraction, 10, 20);
    vec![
        Check::rel(
            format!("energy gas Δt={dt_fraction}Δt_R: collisions per sphere ≥ 20"),
            g.collisions_per_sphere.min(20.0),
            20.0,
            0.0,
        ),
        Check::bound(
            format!("energy gas Δt={dt_fraction}Δt_R: |E_end − E_0| / E_0"),
            g.end,
            bound,
        ),
        Check::bound(
            format!("energy gas Δt={dt_fraction}Δt_R: max |E(t) − E_0| / E_0"),
            g.worst,
            bound,
        ),
    ]
}

fn contacting_pairs(sim: &Simulation) -> Vec<u64> {
    let nl = sim.neighbours();
    let ov = sim.contact_overlaps();
    let tags = &sim.elements.tag;
    let mut out = Vec::new();
    for i in 0..sim.elements.len() {
        for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
            if ov[k] > 0.0 {
                let (a, b) = (tags[i] as u64, tags[nl.other[k] as usize] as u64);
                out.push(a.min(b) << 32 | a.max(b));
            }
        }
    }
    out.sort_unstable();
    out
}

/// Item 9: a 5 000-sphere pour gives one state hash for 1, 2, 3 and 7 threads, and twice.
pub fn determinism_checks() -> Vec<Check> {
    let hash = |threads: usize| -> (u64, usize) {
        let case = SettleCase {
            n: 5000,
            threads,
            cohesion: true,
            velocity_jitter_m_s: 0.2,
            seed: 5,
            fibre_mass_fraction: 0.0,
            // Split every step over the threads, however small (the path checked here).
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("bench case");
        sim.run(400).expect("run");
        (sim.state_hash(), sim.active_threads())
    };
    let (h1, t1) = hash(1);
    let mut out = vec![Check::holds("determinism: 1 thread used", t1 == 1)];
    for t in [2, 3, 7] {
        let (h, used) = hash(t);
        // The threads the steps ran on, not the pool's size: a box too small to split
        // would compare one thread with itself.
        out.push(Check::holds(
            format!("determinism: {t} threads used (pool of {t})"),
            used == t,
        ));
        out.push(Check::holds(
            format!("determinism: hash with {t} threads equals 1 thread"),
            h == h1,
        ));
    }
    let (again, _) = hash(2);
    out.push(Check::holds(
        "determinism: repeated run gives the same hash",
        again == h1,
    ));
    out
}

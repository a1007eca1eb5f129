//! Verification of rigid multi-sphere fibres (issue #3): mass properties of the union,
//! torque-free tumbling, resting, sliding, impact theory, fibre–fibre contacts, determinism.

use super::impact::{pa12, steel_wall};
use super::Check;
use crate::bodies::inertia::{quadrature, union_properties};
use crate::bodies::{axis, omega_of};
use crate::contact::ContactModel;
use crate::material::{effective_youngs_modulus, rayleigh_time_step, Material};
use crate::sim::{SimConfig, Simulation};
use crate::verify::bench::{cf_default, SettleCase};
use crate::walls::WallShape;
use glam::DVec3;
use std::f64::consts::PI;

const G: f64 = 9.81;
const R: f64 = 5e-6;

/// Volume, axial and transverse inertia for n = 2…36 and s = D/4, D/2, D against quadrature
/// (worst relative error per spacing), and the simulation's fibre mass.
pub fn mass_properties() -> Vec<Check> {
    let mut out = Vec::new();
    for (label, s) in [("D/4", 0.5 * R), ("D/2", R), ("D", 2.0 * R)] {
        let mut worst = [0.0f64; 3];
        for n in 2..=36 {
            let p = union_properties(n, R, s);
            let q = quadrature(n, R, s, 20_000);
            for (w, (a, b)) in worst.iter_mut().zip([
                (p.volume_m3, q.volume_m3),
                (p.axial_m5, q.axial_m5),
                (p.transverse_m5, q.transverse_m5),
            ]) {
                *w = w.max((a - b).abs() / b);
            }
        }
        out.push(Check::bound(
            format!("fibre union s={label}, n=2..36: worst volume error"),
            worst[0],
            1e-3,
        ));
        out.push(Check::bound(
            format!("fibre union s={label}, n=2..36: worst axial inertia error"),
            worst[1],
            1e-3,
        ));
        out.push(Check::bound(
            format!("fibre union s={label}, n=2..36: worst transverse inertia error"),
            worst[2],
            1e-3,
        ));
    }
    // s = D/2: the SPEC's closed form n·V − (n−1)·V_lens; s = D: touching spheres.
    let n = 21;
    let v_sphere = 4.0 / 3.0 * PI * R.powi(3);
    let closed = n as f64 * v_sphere - (n - 1) as f64 * crate::bodies::inertia::lens_volume(R, R);
    out.push(Check::rel(
        "fibre volume n=21 s=D/2 vs n·V − (n−1)·V_lens",
        union_properties(n, R, R).volume_m3,
        closed,
        1e-12,
    ));
    let touching_axial = n as f64 * 0.4 * v_sphere * R * R;
    out.push(Check::rel(
        "fibre axial inertia n=21 s=D vs n·(2/5)m r²",
        union_properties(n, R, 2.0 * R).axial_m5,
        touching_axial,
        1e-12,
    ));
    let cf = cf_default();
    let mut sim = Simulation::new(SimConfig::default(), vec![cf], &[]).expect("valid");
    let b = sim
        .add_fibre(DVec3::ZERO, DVec3::X, DVec3::ZERO, DVec3::ZERO, n, R, R, 0)
        .expect("fibre") as usize;
    out.push(Check::rel(
        "fibre mass in the simulation = ρ V",
        sim.fibres.mass[b],
        cf.density_kg_m3 * closed,
        1e-12,
    ));
    out
}

/// A configuration without gravity or walls, Hertz–Mindlin only.
fn free_config(dt: f64, skin: f64) -> SimConfig {
    SimConfig {
        dt_s: dt,
        gravity_m_s2: DVec3::ZERO,
        model: ContactModel::PLAIN,
        skin_m: skin,
        ..SimConfig::default()
    }
}

fn free_fibre_sim(dt: f64, m: Material) -> Simulation {
    Simulation::new(free_config(dt, 2e-6), vec![m], &[]).expect("valid")
}

/// Torque-free tumbling of a 180 µm fibre at ω·Δt = 1e-3 for 1e6 steps.
pub fn tumbling() -> Vec<Check> {
    let cf = cf_default();
    let dt = 0.2 * rayleigh_time_step(R, &cf);
    let w0 = 1e-3 / dt;
    let mut out = Vec::new();
    for (label, omega) in [
        ("mainly axial", DVec3::new(0.05 * w0, 0.0, w0)),
        ("mainly transverse", DVec3::new(w0, 0.0, 0.1 * w0)),
    ] {
        let mut sim = free_fibre_sim(dt, cf);
        // Fibre axis along z at the start, so body and space frames coincide.
        let b = sim
            .add_fibre(DVec3::ZERO, DVec3::Z, DVec3::ZERO, omega, 35, R, R, 0)
            .expect("fibre") as usize;
        sim.prepare().expect("prepare");
        let (i1, i3) = (sim.fibres.inertia_transverse[b], sim.fibres.inertia_axial[b]);
        let l0 = sim.fibres.ang_mom[b];
        let ke = |s: &Simulation| 0.5 * s.fibres.ang_mom[b].dot(s.fibres.omega[b]);
        let k0 = ke(&sim);
        let lhat = l0.normalize();
        let (mut body_angle, mut space_angle) = (0.0, 0.0);
        let body_phase = |s: &Simulation| {
            let wb = s.fibres.quat[b].inverse() * s.fibres.omega[b];
            wb.y.atan2(wb.x)
        };
        let space_phase = |s: &Simulation| {
            let a = axis(s.fibres.quat[b]);
            let perp = a - lhat * a.dot(lhat);
            let e1 = if lhat.cross(DVec3::X).length() > 0.1 {
                lhat.cross(DVec3::X).normalize()
            } else {
                lhat.cross(DVec3::Y).normalize()
            };
            let e2 = lhat.cross(e1);
            perp.dot(e2).atan2(perp.dot(e1))
        };
        let unwrap = |d: f64| (d + PI).rem_euclid(2.0 * PI) - PI;
        let (mut pb, mut ps) = (body_phase(&sim), space_phase(&sim));
        let (mut worst_k, mut worst_l): (f64, f64) = (0.0, 0.0);
        let steps = 1_000_000u64;
        let mut k = 0u64;
        sim.run_with(steps, |sim| {
            k += 1;
            if k.is_multiple_of(16) {
                let (nb, ns) = (body_phase(sim), space_phase(sim));
                body_angle += unwrap(nb - pb);
                space_angle += unwrap(ns - ps);
                pb = nb;
                ps = ns;
                worst_k = worst_k.max(((ke(sim) - k0) / k0).abs());
                worst_l = worst_l.max((sim.fibres.ang_mom[b] - l0).length() / l0.length());
            }
            true
        })
        .expect("run");
        let t = steps as f64 * dt;
        let w3 = omega_of(l0, sim.fibres.quat[b], i1, i3).dot(axis(sim.fibres.quat[b]));
        let big_omega = w3 * (i3 - i1) / i1;
        out.push(Check::bound(
            format!("tumbling {label}: max |ΔKE|/KE over 1e6 steps"),
            worst_k,
            1e-6,
        ));
        out.push(Check::bound(
            format!("tumbling {label}: max |ΔL|/|L| over 1e6 steps"),
            worst_l,
            1e-6,
        ));
        out.push(Check::rel(
            format!("tumbling {label}: body-frame precession Ω = ω₃(I₃−I₁)/I₁ (rad/s)"),
            body_angle / t,
            big_omega,
            0.005,
        ));
        out.push(Check::rel(
            format!("tumbling {label}: space-frame precession |L|/I₁ (rad/s)"),
            space_angle / t,
            l0.length() / i1,
            0.005,
        ));
    }
    out
}

/// CF density with PA12's simulated modulus (SPEC §6's modulus cap), so the resting and
/// sliding cases run in ~1e5 steps.
fn capped_cf() -> Material {
    let mut m = cf_default();
    m.youngs_modulus_pa = pa12().youngs_modulus_pa;
    m.work_of_adhesion_j_m2 = 0.0;
    m
}

fn on_substrate(m: Material, model: ContactModel) -> Simulation {
    let cfg = SimConfig {
        dt_s: 0.2 * rayleigh_time_step(R, &m),
        gravity_m_s2: DVec3::new(0.0, 0.0, -G),
        model,
        skin_m: 1e-6,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid");
    sim.add_wall(WallShape::Substrate, steel_wall(2.0)).expect("wall");
    sim
}

/// One tipping run of [`tipping`]: |ω| and the time when the axis' tilt first falls to
/// `theta_at`, interpolated between steps, and the largest slip speed of the pivot element
/// on the way (m/s).
fn tip(dt_fraction: f64, theta0: f64, theta_at: f64) -> (f64, f64, f64, Simulation, usize) {
    let mut m = capped_cf();
    m.restitution = 0.99;
    m.friction = 1.0;
    let cfg = SimConfig {
        dt_s: dt_fraction * rayleigh_time_step(R, &m),
        gravity_m_s2: DVec3::new(0.0, 0.0, -G),
        model: ContactModel::PLAIN,
        skin_m: 1e-6,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid");
    sim.add_wall(WallShape::Substrate, steel_wall(2.0)).expect("wall");
    let n = 17;
    let half = 0.5 * (n as f64 - 1.0) * R;
    let a = DVec3::new(theta0.cos(), 0.0, theta0.sin());
    // The lower end element just touching the plane.
    let b = sim
        .add_fibre(
            DVec3::new(0.0, 0.0, R + half * theta0.sin()),
            a,
            DVec3::ZERO,
            DVec3::ZERO,
            n,
            R,
            R,
            0,
        )
        .expect("fibre") as usize;
    sim.prepare().expect("prepare");
    let tilt = |sim: &Simulation| axis(sim.fibres.quat[b]).z.asin();
    let (mut prev_t, mut prev_th, mut prev_w) = (0.0, tilt(&sim), 0.0);
    let mut slip: f64 = 0.0;
    let dt = sim.cfg.dt_s;
    for k in 1..5_000_000u64 {
        sim.step().expect("step");
        let (t, th, w) = (k as f64 * dt, tilt(&sim), sim.fibres.omega[b].length());
        let first = sim.fibres.first[b] as usize;
        let e = sim.elements();
        let v_contact = e.vel[first] + sim.fibres.omega[b].cross(DVec3::new(0.0, 0.0, -R));
        slip = slip.max(v_contact.x.abs());
        if th <= theta_at {
            let f = (prev_th - theta_at) / (prev_th - th);
            return (prev_w + f * (w - prev_w), prev_t + f * (t - prev_t), slip, sim, b);
        }
        (prev_t, prev_th, prev_w) = (t, th, w);
    }
    (f64::NAN, f64::NAN, slip, sim, b)
}

/// A fibre standing tilted at 30° on one end tips over under gravity, its end element
/// rolling without slip on the plane: rotation under a torque, where the integrator is not
/// exact (the torque-free rows are). |ω| when the tilt reaches 15° against the converged
/// solution (the same engine at Δt/8) at the step the presets use (0.2 Δt_R) and 0.1
/// Δt_R, and against the rigid-body closed form from energy, ½(I_cm + m d²)ω² =
/// m g h (sin θ₀ − sin θ), with d the distance from the contact point to the centre of mass
/// (the end element rolls, so the contact point is the instantaneous centre).
pub fn tipping() -> Vec<Check> {
    let (theta0, theta) = (30f64.to_radians(), 15f64.to_radians());
    let (w_ref, t_ref, _, sim, b) = tip(0.2 / 8.0, theta0, theta);
    let (w_02, t_02, slip, _, _) = tip(0.2, theta0, theta);
    let (w_01, _, _, _, _) = tip(0.1, theta0, theta);
    let f = &sim.fibres;
    let (mass, h, i_cm) = (f.mass[b], f.half_extent_m[b], f.inertia_transverse[b]);
    let d2 = (h * theta.cos()).powi(2) + (R + h * theta.sin()).powi(2);
    let closed = (2.0 * mass * G * h * (theta0.sin() - theta.sin()) / (i_cm + mass * d2)).sqrt();
    vec![
        // Measured: 5e-7 at both steps (the tipping takes ~4e4 steps of 0.2 Δt_R).
        Check::rel(
            "fibre tipping: |ω| at 15° at 0.2 Δt_R vs converged (Δt/8)",
            w_02,
            w_ref,
            1e-5,
        ),
        Check::rel(
            "fibre tipping: |ω| at 15° at 0.1 Δt_R vs converged (Δt/8)",
            w_01,
            w_ref,
            1e-5,
        ),
        Check::rel(
            "fibre tipping: time to 15° at 0.2 Δt_R vs converged (Δt/8)",
            t_02,
            t_ref,
            1e-5,
        ),
        // The contact is compliant and damped (e = 0.99): the rigid closed form is the model
        // limit, not the same equations (measured 1.9e-4).
        Check::rel(
            "fibre tipping: converged |ω| at 15° vs rigid-body energy closed form",
            w_ref,
            closed,
            2e-3,
        ),
        // Measured 2.3e-3 (the contact's tangential compliance).
        Check::bound(
            "fibre tipping: pivot slip speed / |ω|h (rolls without slip)",
            slip / (closed * h),
            0.01,
        ),
    ]
}

/// A tilted fibre dropped on the substrate comes to rest flat; its energy never rises.
pub fn resting() -> Vec<Check> {
    let m = capped_cf();
    let mut sim = on_substrate(
        m,
        ContactModel {
            cohesion: false,
            rolling: true,
            clip_normal: false,
        },
    );
    let n = 9;
    let tilt = 20f64.to_radians();
    let half = 0.5 * (n as f64 - 1.0) * R;
    let a = DVec3::new(tilt.cos(), 0.0, tilt.sin());
    let b = sim
        .add_fibre(
            DVec3::new(0.0, 0.0, R + 0.5e-6 + half * tilt.sin()),
            a,
            DVec3::ZERO,
            DVec3::ZERO,
            n,
            R,
            R,
            0,
        )
        .expect("fibre") as usize;
    sim.prepare().expect("prepare");
    let e0 = sim.energies().total();
    let mut worst_rise: f64 = 0.0;
    let scale = sim.fibres.mass[b] * G * half * tilt.sin();
    for k in 0..400_000 {
        sim.step().expect("step");
        if k % 100 == 0 {
            worst_rise = worst_rise.max((sim.energies().total() - e0) / scale);
            let speed = sim.fibres.vel[b].length() + sim.fibres.omega[b].length() * half;
            if k > 10_000 && speed < 1e-6 {
                break;
            }
        }
    }
    let az = axis(sim.fibres.quat[b]).z.abs();
    vec![
        Check::bound("fibre dropped tilted: |a_z| at rest (lying flat)", az, 1e-3),
        Check::bound(
            "fibre dropped tilted: energy rise / (m g Δh) (never above the initial)",
            worst_rise.max(0.0),
            1e-4,
        ),
        Check::bound(
            "fibre dropped tilted: speed at rest (m/s)",
            sim.fibres.vel[b].length(),
            1e-5,
        ),
    ]
}

fn flat_fibre(sim: &mut Simulation, m: &Material, n: usize, vel: DVec3) -> usize {
    let mass = m.density_kg_m3 * union_properties(n, R, R).volume_m3;
    let e_star = effective_youngs_modulus(m, &steel_wall(1.0).material);
    let delta = (3.0 * mass * G / (n as f64 * 4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let b = sim
        .add_fibre(DVec3::new(0.0, 0.0, R - delta), DVec3::X, vel, DVec3::ZERO, n, R, R, 0)
        .expect("fibre");
    sim.prepare().expect("prepare");
    b as usize
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    sxy / x.iter().map(|a| (a - mx).powi(2)).sum::<f64>()
}

/// Sliding along the axis decelerates at μ g; sliding sideways ends rolling about the axis at
/// v₀ m r²/(I₃ + m r²) (rigid-body theory).
pub fn sliding() -> Vec<Check> {
    let m = capped_cf();
    let model = ContactModel::PLAIN;
    let mu = 2.0 * m.friction;
    let v0 = 0.01;
    let mut sim = on_substrate(m, model);
    let b = flat_fibre(&mut sim, &m, 13, DVec3::new(v0, 0.0, 0.0));
    let dt = sim.cfg.dt_s;
    let t_stop = v0 / (mu * G);
    let (mut ts, mut vs) = (Vec::new(), Vec::new());
    for k in 0..(0.8 * t_stop / dt) as usize {
        sim.step().expect("step");
        let t = (k + 1) as f64 * dt;
        if t > 0.1 * t_stop {
            ts.push(t);
            vs.push(sim.fibres.vel[b].x);
        }
    }
    let mut out = vec![Check::rel(
        "fibre sliding along its axis: deceleration = μ g (m/s²)",
        -slope(&ts, &vs),
        mu * G,
        0.01,
    )];
    let mut sim = on_substrate(m, model);
    let b = flat_fibre(&mut sim, &m, 13, DVec3::new(0.0, v0, 0.0));
    let (mass, i3) = (sim.fibres.mass[b], sim.fibres.inertia_axial[b]);
    let t_roll = v0 / (mu * G);
    sim.run((1.5 * t_roll / dt) as u64).expect("run");
    let want = v0 * mass * R * R / (i3 + mass * R * R);
    out.push(Check::rel(
        "fibre sliding sideways: rolling speed v₀ m r²/(I₃ + m r²) (m/s)",
        sim.fibres.vel[b].y,
        want,
        0.01,
    ));
    out
}

/// A free fibre struck off-centre by a sphere (elastic, frictionless): rigid-body impact
/// theory for the fibre's velocity and spin and the sphere's rebound.
pub fn struck() -> Vec<Check> {
    let mut cf = cf_default();
    cf.restitution = 1.0;
    cf.friction = 0.0;
    let mut sphere = pa12();
    sphere.restitution = 1.0;
    sphere.friction = 0.0;
    let dt = 0.2 * rayleigh_time_step(R, &cf);
    let cfg = free_config(dt, 1e-6);
    let mut sim = Simulation::new(cfg, vec![cf, sphere], &[]).expect("valid");
    let n = 25;
    let b = sim
        .add_fibre(DVec3::ZERO, DVec3::X, DVec3::ZERO, DVec3::ZERO, n, R, R, 0)
        .expect("fibre") as usize;
    let d = 8.0 * R; // element 20 of 25 sits at +8 spacings from the centre
    let rs = 15e-6;
    let v = 0.2;
    let tag = sim
        .add_sphere(
            DVec3::new(d, 0.0, R + rs + 0.3e-6),
            DVec3::new(0.0, 0.0, -v),
            DVec3::ZERO,
            rs,
            1,
        )
        .expect("sphere");
    sim.prepare().expect("prepare");
    let (mf, i1) = (sim.fibres.mass[b], sim.fibres.inertia_transverse[b]);
    let ms = sphere.density_kg_m3 * 4.0 / 3.0 * PI * rs.powi(3);
    sim.run(20_000).expect("run");
    let p = 2.0 * v / (1.0 / ms + 1.0 / mf + d * d / i1);
    let i = sim.tag_index_of(tag);
    vec![
        Check::scaled(
            "fibre struck off-centre: fibre v_z",
            sim.fibres.vel[b].z,
            -p / mf,
            v,
            0.01,
        ),
        Check::scaled(
            "fibre struck off-centre: fibre ω_y·d",
            sim.fibres.omega[b].y * d,
            p * d / i1 * d,
            v,
            0.01,
        ),
        Check::scaled(
            "fibre struck off-centre: sphere v_z",
            sim.elements.vel[i].z,
            -v + p / ms,
            v,
            0.01,
        ),
    ]
}

/// Two parallel fibres pressed together: the total force is the sum of the n element
/// contacts' Hertz forces; crossing fibres pressed on the substrate stay finite.
pub fn fibre_pairs() -> Vec<Check> {
    let cf = capped_cf();
    let mut sim = free_fibre_sim(0.2 * rayleigh_time_step(R, &cf), cf);
    let n = 9;
    let delta = 0.05 * R;
    let a = sim
        .add_fibre(DVec3::ZERO, DVec3::X, DVec3::ZERO, DVec3::ZERO, n, R, R, 0)
        .expect("a") as usize;
    sim.add_fibre(
        DVec3::new(0.0, 2.0 * R - delta, 0.0),
        DVec3::X,
        DVec3::ZERO,
        DVec3::ZERO,
        n,
        R,
        R,
        0,
    )
    .expect("b");
    sim.prepare().expect("prepare");
    let e_star = effective_youngs_modulus(&cf, &cf);
    let each = 4.0 / 3.0 * e_star * (0.5 * R).sqrt() * delta.powf(1.5);
    let mut out = vec![Check::rel(
        "parallel fibres: summed force = n × Hertz (N)",
        -sim.fibres.wrench[a].force.y,
        n as f64 * each,
        1e-9,
    )];

    // Crossing fibres: the top one falls at 0.5 m/s across the bottom one, resting on the
    // substrate. No blow-up: states finite, overlap within 1.2× the Hertz peak of a single
    // element pair with m* = m/2 (the bottom fibre is also held by the substrate, which only
    // lowers the peak), energy never above the initial.
    let mut sim = on_substrate(
        cf,
        ContactModel {
            cohesion: false,
            rolling: true,
            clip_normal: false,
        },
    );
    sim.add_fibre(DVec3::new(0.0, 0.0, R), DVec3::X, DVec3::ZERO, DVec3::ZERO, 15, R, R, 0)
        .expect("a");
    let v = 0.5;
    let top = sim
        .add_fibre(
            DVec3::new(0.0, 0.0, 3.0 * R + 0.2e-6),
            DVec3::Y,
            DVec3::new(0.0, 0.0, -v),
            DVec3::ZERO,
            15,
            R,
            R,
            0,
        )
        .expect("b") as usize;
    sim.prepare().expect("prepare");
    let e0 = sim.energies().total();
    let m_star = 0.5 * sim.fibres.mass[top];
    let peak = crate::contact::normal::hertz_max_overlap(m_star, 0.5 * R, e_star, v);
    let mut finite = true;
    let (mut worst_overlap, mut worst_rise): (f64, f64) = (0.0, 0.0);
    for k in 0..20_000 {
        sim.step().expect("step");
        finite &= sim.elements.pos.iter().chain(&sim.elements.vel).all(|v| v.is_finite());
        worst_overlap = worst_overlap.max(sim.contact_overlaps().into_iter().fold(0.0, f64::max));
        if k % 20 == 0 {
            worst_rise = worst_rise.max((sim.energies().total() - e0) / e0.abs());
        }
    }
    out.push(Check::holds("crossing fibres: every state finite", finite));
    out.push(Check::rel(
        "crossing fibres: max overlap / Hertz peak of one element pair",
        worst_overlap / peak,
        1.0,
        0.2,
    ));
    out.push(Check::bound(
        "crossing fibres: energy rise / initial energy",
        worst_rise.max(0.0),
        1e-6,
    ));
    out
}

/// The same pour with fibres gives one state hash for 1, 2 and 7 threads.
pub fn determinism() -> Vec<Check> {
    let hash = |n: usize, steps: u64, threads: usize| {
        let case = SettleCase {
            n,
            threads,
            cohesion: true,
            velocity_jitter_m_s: 0.2,
            seed: 9,
            fibre_mass_fraction: 0.3,
            // Split every step over the threads, however small (the path checked here).
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        sim.run(steps).expect("run");
        (sim.state_hash(), sim.active_threads(), sim.fibres.len())
    };
    let mut out = Vec::new();
    // Boxes of ≥ 2 slabs per thread (3 000 spheres with fibres by 30 % of the mass: 1.5e5
    // elements, 2 owners; 6 000: 3.1e5, 3 owners): the threads the steps ran on are
    // asserted, not the pool's size.
    for (n, steps, t) in [(3000, 200, 2), (6000, 100, 3)] {
        let (h1, _, nf) = hash(n, steps, 1);
        out.push(Check::holds(
            format!("fibre determinism: the {n}-sphere pour has fibres"),
            nf > 0,
        ));
        let (h, used, _) = hash(n, steps, t);
        out.push(Check::holds(
            format!("fibre determinism: {t} threads used (pool of {t}, {n} spheres)"),
            used == t,
        ));
        out.push(Check::holds(
            format!("fibre determinism: {t} threads equal 1 thread ({n} spheres)"),
            h == h1,
        ));
    }
    out
}

//! Hard cases (issue #7): scenes at the edges of the model that must stay green.
//!
//! Every case runs with 1 and with 2 threads and asserts, on both runs:
//! - every position, velocity and spin stays finite (the library watchdog,
//!   `Simulation::check_health`, is called every `every` steps with limits loose enough
//!   that only garbage trips it: 100 m/s, overlap 2.5 × the smaller radius);
//! - the energy balance: KE + PE + elastic ≤ E(0) + W_walls + tol · scale, where W_walls
//!   is the work the walls did on the elements (`Simulation::wall_work_j`, a trapezoidal
//!   sum of F·v_surface + M_roll·ω_wall over the steps) and scale = |E(0)| + max |W_walls|.
//!   The contact laws only dissipate, so the excess is the integration error (velocity
//!   Verlet at ≤ 0.25 Δt_R: a few 1e-3 of the energy in a contact at e = 0.99, less with
//!   damping) plus the trapezoidal error of the work sum; tol is stated per case;
//! - the deepest overlap stays below a stated fraction of the smaller radius;
//! - the state hashes of the 1- and 2-thread runs are equal.
//!
//! Materials are the `quick` preset's simulated ones (E/1000, W/1000, CF modulus capped at
//! PA12's), so the time steps are those of the tested presets. Element-step budgets are
//! given per test (the whole file: about 3e7 element-steps with both thread counts).
//! Run `cargo test --release --test hard_cases -- --nocapture` to see the figures.

use glam::DVec3;
use spreadscope::contact::{cohesion, ContactModel};
use spreadscope::material::{effective_youngs_modulus, rayleigh_time_step, Material, WallMaterial};
use spreadscope::scene::{overrides::apply_sets, presets, Scene};
use spreadscope::sim::HealthLimits;
use spreadscope::spread::SpreadRun;
use spreadscope::walls::{Roller, WallShape};
use spreadscope::{SimConfig, SimError, Simulation};
use std::f64::consts::PI;

const ROLLER_R: f64 = 5e-3;
const V_ROLLER: f64 = 0.15;
const OMEGA: f64 = 4.8 * PI;
const FIBRE_R: f64 = 5e-6;
const FIBRE_S: f64 = 10e-6;

fn quick() -> Scene {
    presets::preset("quick").expect("quick preset")
}

/// The quick preset's simulated species [PA12, CF], wall material and contact model.
struct Mats {
    pa: Material,
    cf: Material,
    wall: Material,
    model: ContactModel,
    dt_fraction: f64,
    skin: f64,
}

fn mats() -> Mats {
    let s = quick();
    let [pa, cf] = s.simulated_species();
    Mats {
        pa,
        cf,
        wall: s.simulated_wall(),
        model: ContactModel {
            cohesion: s.physics.cohesion,
            rolling: s.physics.rolling_resistance,
            clip_normal: s.physics.clip_normal_force,
        },
        dt_fraction: s.physics.dt_fraction,
        skin: s.physics.skin_um * 1e-6,
    }
}

impl Mats {
    fn substrate(&self) -> WallMaterial {
        WallMaterial {
            material: self.wall,
            friction_factor: 2.0,
            work_of_adhesion_j_m2: 0.0,
        }
    }
    fn roller_wall(&self) -> WallMaterial {
        WallMaterial {
            material: self.wall,
            friction_factor: 0.5,
            work_of_adhesion_j_m2: 0.0,
        }
    }
    /// Δt = the preset's fraction of the smallest Rayleigh step (r_min of each species).
    fn dt(&self, r_pa: f64, with_fibres: bool) -> f64 {
        let mut t = rayleigh_time_step(r_pa, &self.pa);
        if with_fibres {
            t = t.min(rayleigh_time_step(FIBRE_R, &self.cf));
        }
        self.dt_fraction * t
    }
    fn cfg(&self, dt: f64, threads: usize) -> SimConfig {
        SimConfig {
            dt_s: dt,
            gravity_m_s2: DVec3::new(0.0, 0.0, -9.81),
            model: self.model,
            skin_m: self.skin,
            threads,
            ..SimConfig::default()
        }
    }
}

fn roller(x: f64, gap: f64, v: DVec3, omega_y: f64) -> WallShape {
    WallShape::Roller(Roller {
        centre_x_m: x,
        centre_z_m: gap + ROLLER_R,
        radius_m: ROLLER_R,
        velocity_m_s: v,
        omega_y_rad_s: omega_y,
        angle_rad: 0.0,
    })
}

/// Roller axis x such that its front surface at height `z` lies at `x_front`.
fn roller_x_for_front(x_front: f64, z: f64, gap: f64) -> f64 {
    let dz = gap + ROLLER_R - z;
    x_front - (ROLLER_R * ROLLER_R - dz * dz).max(0.0).sqrt()
}

/// Figures of one run.
#[derive(Clone, Debug)]
struct Trace {
    hash: u64,
    steps: u64,
    elements: usize,
    max_overlap: f64,
    /// max over the checks of E(t) − E(0) − W(t) (J).
    max_excess_j: f64,
    /// |E(0)| + max |W(t)| (J).
    scale_j: f64,
    max_speed: f64,
    work_j: f64,
}

impl Trace {
    fn excess_rel(&self) -> f64 {
        if self.scale_j > 0.0 {
            self.max_excess_j / self.scale_j
        } else {
            self.max_excess_j
        }
    }
}

/// Limits that only garbage trips: the cases themselves assert the physical bounds.
fn loose() -> HealthLimits {
    HealthLimits {
        max_speed_m_s: 100.0,
        max_overlap_fraction: 2.5,
        energy_margin_fraction: f64::INFINITY,
    }
}

/// Runs `steps` steps in chunks of `every`, checking health and recording the figures;
/// `each` sees the simulation after every chunk (and may steer it) and `extra` adds
/// energy (J) the bookkeeping leaves out (e.g. JKR surface energy) to the allowance.
fn trace(
    sim: &mut Simulation,
    steps: u64,
    every: u64,
    mut each: impl FnMut(&mut Simulation),
    extra: impl Fn(&Simulation) -> f64,
) -> Result<Trace, SimError> {
    sim.prepare()?;
    let e0 = sim.initial_energy_j;
    let mut t = Trace {
        hash: 0,
        steps: 0,
        elements: sim.elements().len(),
        max_overlap: sim.max_overlap_fraction(),
        max_excess_j: f64::NEG_INFINITY,
        scale_j: e0.abs(),
        max_speed: 0.0,
        work_j: 0.0,
    };
    let mut done = 0;
    while done < steps {
        let n = every.min(steps - done);
        sim.run(n)?;
        done += n;
        sim.check_health(&loose())?;
        each(sim);
        let w: f64 = sim.wall_work_j.iter().sum();
        let excess = sim.energies().total() - e0 - w - extra(sim);
        t.max_excess_j = t.max_excess_j.max(excess);
        t.scale_j = t
            .scale_j
            .max(e0.abs() + sim.wall_work_j.iter().map(|x| x.abs()).sum::<f64>());
        t.max_overlap = t.max_overlap.max(sim.max_overlap_fraction());
        t.max_speed = sim
            .elements()
            .vel
            .iter()
            .map(|v| v.length())
            .fold(t.max_speed, f64::max);
        t.work_j = w;
    }
    if steps == 0 {
        t.max_excess_j = sim.energies().total() - e0;
    }
    for i in 0..sim.elements().len() {
        assert!(
            sim.elements().pos[i].is_finite()
                && sim.elements().vel[i].is_finite()
                && sim.elements().omega[i].is_finite(),
            "element {} not finite",
            sim.elements().tag[i]
        );
    }
    t.steps = sim.steps;
    t.hash = sim.state_hash();
    Ok(t)
}

/// Runs `build(threads)` with 1 and 2 threads, asserts equal hashes and the bounds; prints
/// the figures. Returns the 1-thread trace.
#[allow(clippy::too_many_arguments)]
fn both(
    name: &str,
    build: impl Fn(usize) -> Simulation,
    steps: u64,
    every: u64,
    overlap_bound: f64,
    energy_tol: f64,
    each: impl Fn(&mut Simulation) + Copy,
    extra: impl Fn(&Simulation) -> f64 + Copy,
) -> Trace {
    let mut s1 = build(1);
    let t1 = trace(&mut s1, steps, every, each, extra).unwrap_or_else(|e| panic!("{name}, 1 thread: {e}"));
    let mut s2 = build(2);
    // Split every step, however small: below min_work_per_thread the pool would run the
    // steps on one thread and the comparison could not fail.
    s2.set_min_work_per_thread(0);
    let t2 = trace(&mut s2, steps, every, each, extra).unwrap_or_else(|e| panic!("{name}, 2 threads: {e}"));
    // A scene of fewer than 4 slabs (one fibre, one element) cannot split: there the
    // comparison only shows that the pool changes nothing, and the line below says so.
    let slabs = s2.slab_count();
    let split = if slabs >= 4 {
        assert_eq!(
            s2.active_threads(),
            2,
            "{name}: {slabs} slabs, but the 2-thread run did not split its steps over 2 threads"
        );
        "split over 2 threads".to_string()
    } else {
        format!("NOT split ({slabs} slabs): the 2-thread run ran on one thread")
    };
    println!("HARD {name}: 2-thread run {split}");
    println!(
        "HARD {name}: {} elements, {} steps; max overlap/r = {:.4} (bound {overlap_bound}); energy excess = {:.3e} J = {:.2e} of scale {:.3e} J (tol {energy_tol:.0e}); wall work {:.3e} J; max speed {:.3} m/s; hash 1t {:016x} 2t {:016x} {}",
        t1.elements,
        t1.steps,
        t1.max_overlap,
        t1.max_excess_j,
        t1.excess_rel(),
        t1.scale_j,
        t1.work_j,
        t1.max_speed,
        t1.hash,
        t2.hash,
        if t1.hash == t2.hash { "equal" } else { "DIFFERENT" }
    );
    assert_eq!(t1.hash, t2.hash, "{name}: 1- and 2-thread states differ");
    assert!(
        t1.max_overlap < overlap_bound,
        "{name}: max overlap/r {} ≥ {overlap_bound}",
        t1.max_overlap
    );
    assert!(
        t1.excess_rel() <= energy_tol,
        "{name}: energy excess {:.3e} of the scale > {energy_tol:.0e}",
        t1.excess_rel()
    );
    t1
}

fn nothing(_: &mut Simulation) {}
fn no_extra(_: &Simulation) -> f64 {
    0.0
}

// ---------------------------------------------------------------------------------------
// 1. A 180 µm fibre wedged across the 100 µm gap under the roller at 150 mm/s, 4.8π rad/s.
// The rigid fibre jams between roller and substrate before it turns flat and passes under:
// its end contacts are squeezed to ~0.77 of the radius (stable, < 0.02 m/s). The bound is
// one radius: the element's centre never reaches the wall's surface (no tunnelling).
// Budget: 18 elements × ~3.6e4 steps × 2 threads × 2 patterns ≈ 2.6e6 element-steps.

fn wedged_fibre(omega_y: f64, threads: usize) -> Simulation {
    let m = mats();
    let gap = 100e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), threads), vec![m.pa, m.cf], &[]).expect("sim");
    // Leaning back towards the roller at 40°, its lower end just above the substrate: the
    // roller meets the upper end first and drives the fibre into the gap.
    let th = 40f64.to_radians();
    let axis = DVec3::new(-th.cos(), 0.0, th.sin());
    let half = 0.5 * 17.0 * FIBRE_S;
    let com = DVec3::new(0.0, 0.0, FIBRE_R + 0.5e-6 + half * th.sin());
    let top = com + axis * half;
    let x0 = roller_x_for_front(top.x - FIBRE_R - 10e-6, top.z, gap);
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    sim.add_wall(
        roller(x0, gap, DVec3::new(V_ROLLER, 0.0, 0.0), omega_y),
        m.roller_wall(),
    )
    .expect("roller");
    sim.add_fibre(com, axis, DVec3::ZERO, DVec3::ZERO, 18, FIBRE_R, FIBRE_S, 1)
        .expect("fibre");
    sim
}

fn wedged_steps() -> u64 {
    let m = mats();
    // The roller travels from first touch to 0.3 mm past the fibre: ~1.0 mm.
    (1.0e-3 / V_ROLLER / m.dt(15e-6, true)) as u64
}

#[test]
fn case01_fibre_wedged_in_the_gap_forward() {
    both(
        "1 fibre wedged, forward",
        |t| wedged_fibre(OMEGA, t),
        wedged_steps(),
        500,
        1.0,
        2e-2,
        nothing,
        no_extra,
    );
}

#[test]
fn case01_fibre_wedged_in_the_gap_counter() {
    both(
        "1 fibre wedged, counter",
        |t| wedged_fibre(-OMEGA, t),
        wedged_steps(),
        500,
        1.0,
        2e-2,
        nothing,
        no_extra,
    );
}

// ---------------------------------------------------------------------------------------
// 2. Insertion with overlaps of up to 30 % of a radius, resolved by `relax_overlaps`.
// Budget: 19 elements (+ a 10-element fibre) × ~1e4 steps × 2 (+ 1 unrelaxed) ≈ 1e6.

fn overlapping(threads: usize) -> Simulation {
    let m = mats();
    let r = 20e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(r, true), threads), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    let s = 1.7 * r; // neighbours overlap by 0.3 r; the bottom layer the substrate by 0.3 r
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..3 {
                let p = DVec3::new(i as f64 * s, j as f64 * s, 0.7 * r + k as f64 * s);
                sim.add_sphere(p, DVec3::ZERO, DVec3::ZERO, r, 0).expect("sphere");
            }
        }
    }
    // A fibre lying across the top layer, sunk 30 % of its radius into it.
    let z = 0.7 * r + s + r + 0.7 * FIBRE_R;
    lying_fibre(&mut sim, DVec3::new(s, s, z), DVec3::X);
    sim
}

#[test]
fn case02_insertion_with_overlaps_is_resolved_slowly() {
    let cap = 0.1;
    let run = |threads: usize| -> (Simulation, u64, f64) {
        let mut sim = overlapping(threads);
        sim.prepare().expect("prepare");
        let initial = sim.max_overlap_fraction();
        let n = sim.relax_overlaps(cap, 50_000).expect("relaxed");
        (sim, n, initial)
    };
    // Without the relaxation the stored elastic energy comes out as speed: the explosion.
    let mut raw = overlapping(1);
    raw.prepare().expect("prepare");
    let mut raw_speed: f64 = 0.0;
    for _ in 0..200 {
        raw.run(10).expect("run");
        raw_speed = raw.elements().vel.iter().map(|v| v.length()).fold(raw_speed, f64::max);
    }
    let (mut a, na, initial) = run(1);
    let (mut b, nb, _) = run(2);
    assert_eq!(na, nb);
    assert!(initial > 0.29 && initial < 0.31, "inserted overlap {initial}");
    let e0 = a.initial_energy_j;
    // Then free (uncapped) motion: the separation speed must stay at most 0.2 m/s.
    let ta = trace(&mut a, 6000, 200, nothing, no_extra).expect("1 thread");
    let tb = trace(&mut b, 6000, 200, nothing, no_extra).expect("2 threads");
    let excess = (ta.max_excess_j.max(a.energies().total() - e0)) / e0.abs();
    println!(
        "HARD 2 insertion overlaps: initial overlap/r = {initial:.3}; relaxed in {na} steps (cap {cap} m/s); after: max overlap/r = {:.4}, max speed {:.4} m/s (unrelaxed run: {raw_speed:.3} m/s); energy excess {:.2e} of E0 = {e0:.3e} J; hash 1t {:016x} 2t {:016x}",
        ta.max_overlap, ta.max_speed, excess, ta.hash, tb.hash
    );
    assert_eq!(ta.hash, tb.hash);
    assert!(ta.max_speed <= 0.2, "separation speed {} m/s", ta.max_speed);
    assert!(ta.max_overlap < 0.31, "overlap grew: {}", ta.max_overlap);
    // Capping only removes energy; the free part's integration error is ≪ 1e-3 of E0.
    assert!(excess <= 1e-3, "energy excess {excess:.3e}");
}

// ---------------------------------------------------------------------------------------
// 3. e = 0.01 and 0.99; μ_s = 0 and 1: a small mixed pile thrown onto the substrate.
// Budget: 52 elements × ~8e3 steps × 2 threads × 4 variants ≈ 3.3e6 element-steps.

fn thrown_pile(restitution: f64, friction: f64, threads: usize) -> Simulation {
    let mut m = mats();
    for s in [&mut m.pa, &mut m.cf] {
        s.restitution = restitution;
        s.friction = friction;
    }
    let mut sim =
        Simulation::new(m.cfg(m.dt(15e-6, true), threads), vec![m.pa, m.cf], &[(0, 1, friction)]).expect("sim");
    let mut sub = m.substrate();
    sub.friction_factor = 1.0;
    sim.add_wall(WallShape::Substrate, sub).expect("wall");
    let v = DVec3::new(0.05, 0.0, -0.3);
    let mut k = 0u32;
    for z in 0..3 {
        for y in 0..3 {
            for x in 0..3 {
                k += 1;
                let r = 15e-6 + 20e-6 * ((k * 7919 % 101) as f64 / 100.0);
                let p = DVec3::new(x as f64 * 75e-6, y as f64 * 75e-6, 40e-6 + z as f64 * 75e-6);
                sim.add_sphere(p, v, DVec3::ZERO, r, 0).expect("sphere");
            }
        }
    }
    for (c, a) in [
        (DVec3::new(37e-6, 40e-6, 260e-6), DVec3::new(1.0, 0.3, 0.2)),
        (DVec3::new(110e-6, 110e-6, 262e-6), DVec3::new(-0.2, 1.0, -0.5)),
    ] {
        sim.add_fibre(c, a, v, DVec3::new(0.0, 300.0, 0.0), 12, FIBRE_R, FIBRE_S, 1)
            .expect("fibre");
    }
    sim
}

fn pile_steps() -> u64 {
    let m = mats();
    (1.6e-3 / m.dt(15e-6, true)) as u64
}

#[test]
fn case03_restitution_0_01() {
    both(
        "3 e = 0.01",
        |t| thrown_pile(0.01, 0.3, t),
        pile_steps(),
        400,
        0.25,
        1e-3,
        nothing,
        no_extra,
    );
}

#[test]
fn case03_restitution_0_99() {
    both(
        "3 e = 0.99",
        |t| thrown_pile(0.99, 0.3, t),
        pile_steps(),
        400,
        0.25,
        1e-2,
        nothing,
        no_extra,
    );
}

#[test]
fn case03_friction_0() {
    both(
        "3 mu_s = 0",
        |t| thrown_pile(0.8, 0.0, t),
        pile_steps(),
        400,
        0.25,
        1e-2,
        nothing,
        no_extra,
    );
}

#[test]
fn case03_friction_1() {
    both(
        "3 mu_s = 1",
        |t| thrown_pile(0.8, 1.0, t),
        pile_steps(),
        400,
        0.25,
        1e-2,
        nothing,
        no_extra,
    );
}

// ---------------------------------------------------------------------------------------
// 4. Δt = 0.9 Δt_R on a shortened quick scene: warns; stays stable or stops with a
// diagnostic naming element and step. Budget: ~600 elements × 6000 steps × 2 ≈ 7e6.

fn small_quick(sets: &[&str]) -> Scene {
    let mut all: Vec<String> = vec![
        "powder.pile_length_mm=0.15".into(),
        "domain.length_mm=0.3".into(),
        "domain.bed_margin_mm=0.05".into(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    apply_sets(&quick(), &all).expect("valid overrides")
}

#[test]
fn case04_dt_fraction_0_9_warns_and_is_stable_or_stopped() {
    let outcome = |threads: usize| {
        let mut run = SpreadRun::generate(small_quick(&["physics.dt_fraction=0.9"]), threads).expect("generates");
        assert!(
            run.warnings
                .iter()
                .any(|w| w.contains("dt_fraction") && w.contains("0.9")),
            "no Δt warning: {:?}",
            run.warnings
        );
        let n = run.sim.elements().len();
        let r = run.advance(6000);
        (r.map(|_| run.sim.state_hash()), run, n)
    };
    let (a, run_a, n) = outcome(1);
    let (b, _, _) = outcome(2);
    let fig = |r: &Result<u64, SimError>| match r {
        Ok(h) => format!("stable, hash {h:016x}"),
        Err(e) => format!("stopped: {e}"),
    };
    println!("HARD 4 dt_fraction 0.9: {n} elements: 1t {}; 2t {}", fig(&a), fig(&b));
    match (&a, &b) {
        (Ok(ha), Ok(hb)) => {
            assert_eq!(ha, hb);
            let e = &run_a.sim.elements();
            assert!((0..e.len()).all(|i| e.pos[i].is_finite() && e.vel[i].is_finite()));
            let worst = run_a.sim.max_overlap_fraction();
            println!("HARD 4: max overlap/r at the end {worst:.4}");
            assert!(worst < 0.5);
        }
        (
            Err(SimError::Blowup {
                step, element, cause, ..
            }),
            Err(SimError::Blowup {
                step: s2, element: e2, ..
            }),
        ) => {
            assert_eq!((step, element), (s2, e2), "the diagnostic depends on the thread count");
            assert!(*step > 0 && !cause.is_empty());
            assert!(run_a.sim.elements().tag.contains(element), "no element {element}");
        }
        _ => panic!("1 and 2 threads disagree: {} / {}", fig(&a), fig(&b)),
    }
}

// ---------------------------------------------------------------------------------------
// 5. A 5 µm gap, smaller than every element: the roller scrapes, nothing tunnels through the
// substrate or the roller. Budget: 24 elements × 7.05e4 steps × 3 runs ≈ 5e6 element-steps.
//
// With rigid walls and friction the roller cannot only scrape: an element wedged in the nip
// is held by the substrate's friction (μ = 0.6 ≫ tan α, α = 3–9° the nip angle for
// D = 10–70 µm), so the roller pushes it ahead while it squeezes it, and in the end passes
// over it with both contacts overlapping by at least (2r − g)/2 — 0.93 r for the 35 µm
// sphere, 0.5 r for a fibre element. (With friction × 0.01 the same scene only scrapes:
// max overlap 0.04 r.) So the bound is 0.95 r: every centre stays outside both walls.
// Under that squeeze a fibre's contact damping reached γΔt ≈ 1.3 and the explicit velocity
// prediction blew up (5e7 m/s at step 16 750); the fibres' prediction now takes the damping
// implicitly where γΔt > ½ (`bodies::Fibres::advance`, `fibre_pressed_by_the_roller_...`).

fn scraped(threads: usize) -> Simulation {
    let m = mats();
    let gap = 5e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), threads), vec![m.pa, m.cf], &[]).expect("sim");
    let x0 = roller_x_for_front(-10e-6, 30e-6, gap);
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    sim.add_wall(roller(x0, gap, DVec3::new(V_ROLLER, 0.0, 0.0), OMEGA), m.roller_wall())
        .expect("roller");
    for (k, r) in [15e-6, 20e-6, 35e-6, 25e-6].iter().enumerate() {
        sim.add_sphere(
            DVec3::new(*r + k as f64 * 80e-6, 0.0, *r),
            DVec3::ZERO,
            DVec3::ZERO,
            *r,
            0,
        )
        .expect("sphere");
    }
    // One fibre across the roller's path (along y), one along it.
    lying_fibre(&mut sim, DVec3::new(60e-6, 100e-6, FIBRE_R), DVec3::Y);
    lying_fibre(&mut sim, DVec3::new(200e-6, -100e-6, FIBRE_R), DVec3::X);
    sim
}

/// A 10-element CF fibre at rest, centre `c`, along `axis`.
fn lying_fibre(sim: &mut Simulation, c: DVec3, axis: DVec3) {
    sim.add_fibre(c, axis, DVec3::ZERO, DVec3::ZERO, 10, FIBRE_R, FIBRE_S, 1)
        .expect("fibre");
}

/// Asserts that no element's centre lies below the substrate or inside the roller.
fn nothing_tunnels(sim: &mut Simulation) {
    let Some(WallShape::Roller(r)) = sim.wall_shape(1).copied() else {
        return;
    };
    let e = &sim.elements();
    for i in 0..e.len() {
        let p = e.pos[i];
        let to_axis = DVec3::new(p.x - r.centre_x_m, 0.0, p.z - r.centre_z_m).length();
        assert!(
            p.z > 0.0 && to_axis > r.radius_m,
            "element {} at {p:?} tunnelled (roller axis x = {}, z = {})",
            e.tag[i],
            r.centre_x_m,
            r.centre_z_m
        );
    }
}

#[test]
fn case05_gap_smaller_than_every_element_scrapes() {
    let m = mats();
    // 2 mm of travel: the roller reaches every element and has passed the last one.
    let steps = (2.0e-3 / V_ROLLER / m.dt(15e-6, true)) as u64;
    both("5 gap 5 um", scraped, steps, 50, 0.95, 2e-2, nothing_tunnels, no_extra);
    // Scraping: each sphere is pushed ahead before the roller passes over it.
    let mut sim = scraped(1);
    sim.prepare().expect("prepare");
    let start: Vec<DVec3> = sim.elements().pos.clone();
    let mut pushed = vec![0.0f64; start.len()];
    let mut passed = vec![false; start.len()];
    let mut done = 0;
    while done < steps {
        sim.run(50).expect("run");
        done += 50;
        let Some(WallShape::Roller(r)) = sim.wall_shape(1).copied() else {
            unreachable!()
        };
        let e = &sim.elements();
        for i in 0..e.len() {
            let k = e.tag[i] as usize;
            if e.pos[i].x < r.centre_x_m {
                passed[k] = true;
            } else {
                pushed[k] = pushed[k].max(e.pos[i].x - start[k].x);
            }
        }
    }
    let spheres: Vec<String> = (0..4).map(|k| format!("{:.0} µm", pushed[k] * 1e6)).collect();
    println!(
        "HARD 5 gap 5 um: pushed ahead before being passed: spheres {spheres:?}; elements passed under: {} of {}",
        passed.iter().filter(|p| **p).count(),
        passed.len()
    );
    for (k, &p) in pushed.iter().enumerate().take(4) {
        assert!(p > 10e-6, "sphere {k} was not pushed ahead: {p:.2e} m");
    }
}

/// A 10-element CF fibre lying on the substrate across the roller's path, pressed by the
/// roller lowered onto it (at 20 mm/s to a 5 µm gap, then held there, spinning): the loaded
/// contacts damp the fibre's spin at γΔt > 1, beyond the explicit prediction's limit (≈ 1).
/// Asserts that this damping rate was reached (so the implicit branch ran), stability, the
/// energy bound, the overlap bound 0.55 r (the squeeze is (2r − g)/2 = 0.5 r per side) and
/// thread independence. Budget: 10 elements × 2e4 steps × 2 ≈ 4e5 element-steps.
#[test]
fn fibre_pressed_by_the_roller_stays_stable() {
    let m = mats();
    let dt = m.dt(15e-6, true);
    let build = |threads: usize| {
        let mut sim = Simulation::new(m.cfg(dt, threads), vec![m.pa, m.cf], &[]).expect("sim");
        sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
        let mut r = roller(0.0, 12e-6, DVec3::new(0.0, 0.0, -0.02), OMEGA);
        if let WallShape::Roller(r) = &mut r {
            r.centre_x_m = -2e-6;
        }
        sim.add_wall(r, m.roller_wall()).expect("roller");
        lying_fibre(&mut sim, DVec3::new(0.0, 0.0, FIBRE_R), DVec3::Y);
        sim
    };
    let stop_at = 7e-6 / 0.02;
    let hold = |sim: &mut Simulation| {
        if sim.time_s >= stop_at {
            if let Some(WallShape::Roller(r)) = sim.wall_shape_mut(1) {
                r.velocity_m_s = DVec3::ZERO;
            }
        }
    };
    let steps = 20_000;
    both("5b fibre pressed", build, steps, 20, 0.55, 2e-2, hold, no_extra);
    let mut sim = build(1);
    sim.prepare().expect("prepare");
    let mut worst: f64 = 0.0;
    for _ in 0..steps / 20 {
        sim.run(20).expect("run");
        hold(&mut sim);
        worst = sim.fibres.damping_rate[0].iter().fold(worst, |w, g| w.max(g * dt));
    }
    println!("HARD 5b fibre pressed: largest damping rate γΔt = {worst:.2}");
    assert!(worst > 1.0, "the test no longer reaches γΔt > 1 ({worst:.2})");
}

// ---------------------------------------------------------------------------------------
// 6. A cohesive agglomerate (W × 100) thrown against the substrate.
// Budget: 27 elements × ~1.7e3 steps × 2 ≈ 1e5 element-steps.

fn agglomerate(threads: usize) -> Simulation {
    let mut m = mats();
    m.pa.work_of_adhesion_j_m2 *= 100.0;
    m.model.cohesion = true;
    let r = 20e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(r, false), threads), vec![m.pa, m.cf], &[]).expect("sim");
    let mut sub = m.substrate();
    sub.work_of_adhesion_j_m2 = m.pa.work_of_adhesion_j_m2;
    sim.add_wall(WallShape::Substrate, sub).expect("wall");
    let s = 2.0 * r - 0.2e-6;
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                let p = DVec3::new(i as f64 * s, j as f64 * s, r + 2e-6 + k as f64 * s);
                sim.add_sphere(p, DVec3::new(0.2, 0.0, -1.0), DVec3::ZERO, r, 0)
                    .expect("sphere");
            }
        }
    }
    sim
}

/// The JKR surface energy the bookkeeping leaves out (energies() counts the Hertz part):
/// at most W π a² per contact, with a the JKR contact radius at the deepest overlap; the
/// counted energy may rise by that much as contacts form.
fn jkr_allowance(sim: &Simulation) -> f64 {
    let m = mats();
    let r = 20e-6;
    let w = m.pa.work_of_adhesion_j_m2 * 100.0;
    let e_star = effective_youngs_modulus(&m.pa, &m.pa).min(effective_youngs_modulus(&m.pa, &m.wall));
    let deepest = (sim.max_overlap_fraction() * r).max(0.0);
    let a = cohesion::jkr_contact_radius(deepest, r, e_star, w).unwrap_or(0.0);
    let walls = sim.elements().pos.iter().filter(|p| p.z < r + 1e-6).count();
    (sim.contact_count() + walls) as f64 * w * PI * a * a
}

#[test]
fn case06_cohesive_agglomerate_thrown_at_the_substrate() {
    let m = mats();
    let steps = (1.0e-3 / m.dt(20e-6, false)) as u64;
    both(
        "6 agglomerate W x100",
        agglomerate,
        steps,
        50,
        0.25,
        1e-2,
        nothing,
        jkr_allowance,
    );
}

// ---------------------------------------------------------------------------------------
// 7a. Two fibres exactly coincident and parallel, and two coincident spheres: the contact
// normal is undefined (zero distance). Budget: 2 × 10 + 2 elements × 3000 steps × 2.

fn coincident(threads: usize) -> Simulation {
    let m = mats();
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), threads), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    for _ in 0..2 {
        lying_fibre(&mut sim, DVec3::new(0.0, 0.0, 20e-6), DVec3::X);
    }
    for _ in 0..2 {
        sim.add_sphere(DVec3::new(300e-6, 0.0, 40e-6), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
            .expect("sphere");
    }
    sim
}

#[test]
fn case07_coincident_fibres_and_spheres() {
    // Coincident elements start at overlap 2 (centre distance 0); the bound is that it does
    // not grow past that, and the energy (which counts that overlap's Hertz energy) is not
    // released as an explosion.
    let t = both(
        "7 coincident",
        coincident,
        3000,
        100,
        2.0 + 1e-9,
        1e-3,
        nothing,
        no_extra,
    );
    assert!(
        t.max_speed < 1.0,
        "coincident elements flew apart at {} m/s",
        t.max_speed
    );
}

// 7b. Elements exactly on the periodic boundary (x and y periodic): at the lower edge, at the
// upper edge (= the lower after wrapping) and a hair below the lower edge, touching across
// it. Budget: 6 elements × 4000 steps × 2.

fn on_boundary(threads: usize) -> Simulation {
    let m = mats();
    let len = 200e-6;
    let mut cfg = m.cfg(m.dt(15e-6, false), threads);
    cfg.periodic = [true, true, false];
    cfg.box_len_m = DVec3::new(len, len, 1.0);
    let mut sim = Simulation::new(cfg, vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    let r = 20e-6;
    for p in [
        DVec3::new(0.0, 0.0, r),
        DVec3::new(len, 100e-6, r),
        DVec3::new(-1e-300, len - 2.0 * r + 2e-6, r),
        DVec3::new(100e-6, -f64::MIN_POSITIVE, r),
        DVec3::new(100e-6, len - 2.0 * r + 1e-6, r + 5e-6),
    ] {
        sim.add_sphere(p, DVec3::ZERO, DVec3::ZERO, r, 0).expect("sphere");
    }
    sim
}

#[test]
fn case07_elements_on_the_periodic_boundary() {
    let m = mats();
    let t = both(
        "7 periodic boundary",
        on_boundary,
        4000,
        100,
        0.25,
        1e-3,
        nothing,
        no_extra,
    );
    let mut sim = on_boundary(1);
    sim.prepare().expect("prepare");
    // The pairs across the boundary were found (they overlap by 1–2 µm).
    assert!(
        sim.contact_count() >= 2,
        "contacts across the boundary: {}",
        sim.contact_count()
    );
    let _ = (m, t);
}

// ---------------------------------------------------------------------------------------
// 8. A dense bed compressed by the roller lowered onto it (periodic in y).
// Budget: 160 elements × ~2e3 steps × 2 ≈ 6.4e5 element-steps.

fn compressed_bed(threads: usize) -> Simulation {
    let m = mats();
    let r = 20e-6;
    let s = 2.0 * r + 0.5e-6;
    let ny = 5;
    let mut cfg = m.cfg(m.dt(r, false), threads);
    // Periodic in x too: the bed (8 × 5 × 4) lies wholly under the roller's footprint and
    // cannot spill sideways, so lowering the roller compresses it.
    cfg.periodic = [true, true, false];
    cfg.box_len_m = DVec3::new(8.0 * s, ny as f64 * s, 1.0);
    let mut sim = Simulation::new(cfg, vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    let layers = 4;
    let top = bed_top();
    let gap = top + 2e-6;
    sim.add_wall(roller(4.0 * s, gap, DVec3::new(0.0, 0.0, -0.02), 0.0), m.roller_wall())
        .expect("roller");
    for k in 0..layers {
        // Alternate layers shifted by half a spacing (x and y) and stacked so that each sphere
        // touches the four below it (body-centred, 0.05 µm apart): a dense, staggered bed.
        let off = if k % 2 == 1 { 0.5 * s } else { 0.0 };
        for j in 0..ny {
            for i in 0..8 {
                let p = DVec3::new(
                    i as f64 * s + off,
                    j as f64 * s + off,
                    r + k as f64 * layer_dz() + 0.2e-6,
                );
                sim.add_sphere(p, DVec3::ZERO, DVec3::ZERO, r, 0).expect("sphere");
            }
        }
    }
    sim
}

/// Height between the bed's layers (m).
fn layer_dz() -> f64 {
    let (r, s): (f64, f64) = (20e-6, 40.5e-6);
    (4.0 * r * r - 0.5 * s * s).sqrt() + 0.05e-6
}

/// Top of the 4-layer bed (m).
fn bed_top() -> f64 {
    20e-6 + 3.0 * layer_dz() + 20e-6 + 0.2e-6
}

/// Stops lowering the roller once its lowest line is half a radius into the bed.
fn hold_roller_at_depth(sim: &mut Simulation) {
    let r = 20e-6;
    let top = bed_top();
    if let Some(WallShape::Roller(rl)) = sim.wall_shape_mut(1) {
        if rl.lowest_z_m() <= top - 0.5 * r {
            rl.velocity_m_s = DVec3::ZERO;
        }
    }
}

#[test]
fn case08_dense_bed_compressed_by_the_roller() {
    let m = mats();
    let dt = m.dt(20e-6, false);
    // 12 µm of travel at 20 mm/s, then as long again holding.
    let steps = (2.0 * 12e-6 / 0.02 / dt) as u64;
    let t = both(
        "8 compressed bed",
        compressed_bed,
        steps,
        20,
        0.25,
        2e-2,
        hold_roller_at_depth,
        no_extra,
    );
    assert!(t.work_j > 0.0, "the roller did no work on the bed");
}

// ---------------------------------------------------------------------------------------
// 9. A long (180 µm) fibre spinning at 1e5 rad/s about its transverse axis: in free flight
// (tips at 9 m/s), and lying on the substrate spinning about the vertical.
// Budget: 18 elements × 4000 steps × 2 × 2 ≈ 3e5 element-steps.

fn spinning(on_substrate: bool, threads: usize) -> Simulation {
    let m = mats();
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), threads), vec![m.pa, m.cf], &[]).expect("sim");
    let (com, w) = if on_substrate {
        sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
        (DVec3::new(0.0, 0.0, FIBRE_R), DVec3::new(0.0, 0.0, 1e5))
    } else {
        (DVec3::new(0.0, 0.0, 1e-3), DVec3::new(0.0, 1e5, 0.0))
    };
    sim.add_fibre(com, DVec3::X, DVec3::ZERO, w, 18, FIBRE_R, FIBRE_S, 1)
        .expect("fibre");
    sim
}

#[test]
fn case09_long_fibre_spinning_free() {
    let t = both(
        "9 spinning fibre, free",
        |t| spinning(false, t),
        4000,
        100,
        0.25,
        1e-9,
        nothing,
        no_extra,
    );
    let mut sim = spinning(false, 1);
    let l0 = {
        sim.prepare().expect("prepare");
        sim.fibres.ang_mom[0]
    };
    sim.run(4000).expect("run");
    let l1 = sim.fibres.ang_mom[0];
    println!("HARD 9 free: |ΔL|/|L| = {:.2e}", (l1 - l0).length() / l0.length());
    assert!((l1 - l0).length() <= 1e-12 * l0.length(), "angular momentum drifted");
    let _ = t;
}

#[test]
fn case09_long_fibre_spinning_on_the_substrate() {
    both(
        "9 spinning fibre, on substrate",
        |t| spinning(true, t),
        4000,
        100,
        0.25,
        1e-3,
        nothing,
        no_extra,
    );
}

// ---------------------------------------------------------------------------------------
// 10. A scene of one element and one of none. Budget: 2 × 5000 element-steps.

fn tiny(n: usize, threads: usize) -> Simulation {
    let m = mats();
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, false), threads), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    sim.add_wall(
        roller(-1e-3, 100e-6, DVec3::new(V_ROLLER, 0.0, 0.0), OMEGA),
        m.roller_wall(),
    )
    .expect("roller");
    for _ in 0..n {
        sim.add_sphere(DVec3::new(0.0, 0.0, 40e-6), DVec3::ZERO, DVec3::ZERO, 25e-6, 0)
            .expect("sphere");
    }
    sim
}

#[test]
fn case10_one_element() {
    both(
        "10 one element",
        |t| tiny(1, t),
        5000,
        100,
        0.25,
        1e-3,
        nothing,
        no_extra,
    );
}

#[test]
fn case10_no_element() {
    let t = both("10 no element", |t| tiny(0, t), 5000, 100, 0.25, 0.0, nothing, no_extra);
    assert_eq!(t.elements, 0);
    assert_eq!(t.max_excess_j, 0.0);
}

// ---------------------------------------------------------------------------------------
// The watchdog: each cause names the element, the step and the contact.

fn two_spheres(overlap_fraction: f64, v: DVec3, z: f64) -> Simulation {
    let m = mats();
    let r = 20e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(r, false), 1), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    sim.add_sphere(DVec3::new(0.0, 0.0, z), DVec3::ZERO, DVec3::ZERO, r, 0)
        .expect("a");
    sim.add_sphere(
        DVec3::new(2.0 * r * (1.0 - 0.5 * overlap_fraction), 0.0, z),
        v,
        DVec3::ZERO,
        r,
        0,
    )
    .expect("b");
    sim.prepare().expect("prepare");
    sim
}

fn blowup(r: Result<(), SimError>) -> (u64, u32, Option<String>, String, String) {
    match r {
        Err(e @ SimError::Blowup { .. }) => {
            let text = e.to_string();
            let SimError::Blowup {
                step,
                element,
                contact,
                cause,
            } = e
            else {
                unreachable!()
            };
            (step, element, contact, cause, text)
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
}

#[test]
fn watchdog_names_element_step_and_contact() {
    let limits = HealthLimits::default();
    // Overlap: 1.2 of the radius between the two spheres (the default limit is 1).
    // (checked before the first step: the pair flies apart within a few steps)
    let sim = two_spheres(1.2, DVec3::ZERO, 100e-6);
    let (step, element, contact, cause, text) = blowup(sim.check_health(&limits));
    println!("HARD watchdog overlap: {text}");
    assert_eq!(step, 0);
    assert!(element <= 1 && cause.contains("overlap"), "{text}");
    assert_eq!(
        contact.as_deref(),
        Some(if element == 0 { "element 1" } else { "element 0" })
    );
    assert!(
        text.contains("step 0") && text.contains(&format!("element {element}")) && text.contains("in contact with")
    );
    // Speed: 500 m/s.
    let sim = two_spheres(-0.5, DVec3::new(500.0, 0.0, 0.0), 100e-6);
    let (_, element, _, cause, text) = blowup(sim.check_health(&limits));
    assert_eq!(element, 1, "{text}");
    assert!(cause.contains("speed"), "{text}");
    // Tunnelling: a centre below the substrate plane.
    let sim = two_spheres(-0.5, DVec3::ZERO, -1e-6);
    let (_, _, contact, cause, text) = blowup(sim.check_health(&limits));
    assert!(cause.contains("tunnelled"), "{text}");
    assert_eq!(contact.as_deref(), Some("the substrate"));
    // Energy: a sphere given energy from nowhere after the start.
    let mut sim = two_spheres(-0.5, DVec3::ZERO, 100e-6);
    sim.run(1).expect("run");
    let i = sim.index_of(1).expect("b");
    sim.elements_mut().vel[i] = DVec3::new(0.0, 0.0, 5.0);
    let (_, element, _, cause, text) = blowup(sim.check_health(&limits));
    println!("HARD watchdog energy: {text}");
    assert!(cause.contains("energy") && element == 1, "{text}");
    // Non-finite.
    sim.elements_mut().pos[i].x = f64::NAN;
    let (_, element, _, cause, text) = blowup(sim.check_health(&limits));
    assert!(cause.contains("non-finite") && element == 1, "{text}");
    // And a healthy pair passes.
    let sim = two_spheres(0.01, DVec3::ZERO, 100e-6);
    sim.check_health(&limits).expect("healthy");
}

#[test]
fn watchdog_stops_a_spreading_run_with_exit_diagnostic() {
    // The scene's overlap limit, lowered so far that the first landing trips it.
    let mut run = SpreadRun::generate(
        small_quick(&["physics.max_overlap_fraction=0.001", "physics.on_wall_jam=stop"]),
        1,
    )
    .expect("generates");
    let mut err = None;
    for _ in 0..200 {
        match run.advance(2000) {
            Ok(_) => {}
            Err(e) => {
                err = Some(e);
                break;
            }
        }
    }
    let e = err.expect("the watchdog fired");
    let text = e.to_string();
    println!("HARD watchdog spreading: {text}");
    assert!(matches!(e, SimError::Blowup { contact: Some(_), .. }), "{text}");
    assert!(!e.is_bad_input());
    assert!(text.contains("overlap") && text.contains("limit of 0.001"), "{text}");
}

#[test]
fn the_jam_rule_removes_a_body_pressed_into_a_wall_in_a_spreading_run_and_counts_it() {
    // A free sphere of a settling `quick` pile moved to below the plate: the rule (run by
    // `advance` before the watchdog at every chunk) removes it, names it in a warning and
    // counts it, summary.json reports it, and the run goes on; with `stop` the watchdog
    // stops the run on the same state.
    for rule in ["remove", "stop"] {
        let mut run =
            SpreadRun::generate(small_quick(&[&format!("physics.on_wall_jam={rule}")]), 1).expect("generates");
        run.advance(2000).expect("settles");
        let e = run.sim.elements();
        let i = (0..e.len())
            .find(|&i| e.body[i] == spreadscope::particles::NO_BODY && e.inv_mass[i] > 0.0)
            .expect("a free sphere");
        let (mass, tag) = (e.mass[i], e.tag[i]);
        run.sim.elements_mut().pos[i].z = -0.5e-6;
        let n = run.sim.elements().len();
        if rule == "stop" {
            run.remove_jammed();
            assert_eq!(run.sim.elements().len(), n, "stop removes nothing");
            let text = run.advance(1).expect_err("the watchdog stops it").to_string();
            assert!(
                text.contains(&format!("element {tag}")) && text.contains("the substrate"),
                "{text}"
            );
            continue;
        }
        run.remove_jammed();
        assert_eq!((run.jammed.spheres, run.jammed.fibres), (1, 0));
        assert_eq!(run.jammed.mass_kg, mass);
        assert_eq!(run.sim.elements().len(), n - 1);
        let line = run.warnings.last().expect("a warning");
        assert!(
            line.contains(&format!("PA12 sphere {tag}"))
                && line.contains("the substrate")
                && line.contains("removed as jammed"),
            "{line}"
        );
        run.advance(2000).expect("the run goes on");
        let dir = std::env::temp_dir().join(format!("spreadscope-jam-{}", std::process::id()));
        run.write_outputs(&dir, 0.0).expect("outputs");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("json");
        assert_eq!(s["removed_jammed"]["pa12"], 1, "{}", s["removed_jammed"]);
        assert_eq!(s["removed_jammed"]["fibres"], 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

// ---------------------------------------------------------------------------------------
// Bodies pressed into a wall past the overlap limit (the `study` seed-4 stops of
// 2026-12-17: a 170 µm fibre standing as a strut between the plate and the roller's front
// face, held upright by the heap around it, its top element's overlap growing with the
// roller's travel until its centre passed into the roller; docs/study.md). The watchdog
// stops a run on such a state; `Simulation::remove_jams` (what
// `physics.on_wall_jam = "remove"` calls before the watchdog) takes out exactly those
// bodies, whole, counted by mass, and the state passes the watchdog again.

fn pressed_into_walls() -> Simulation {
    let m = mats();
    let gap = 100e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), 1), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    // A fibre lying ahead of the roller, its rear element's centre just inside the roller's
    // front surface (which is shallow there: the rest of the fibre, ahead, overlaps less).
    let half = 0.5 * 9.0 * FIBRE_S;
    let com = DVec3::new(0.0, 0.0, 150e-6);
    let rear = com - DVec3::X * half;
    let x0 = roller_x_for_front(rear.x + 0.2 * FIBRE_R, rear.z, gap);
    sim.add_wall(roller(x0, gap, DVec3::new(0.1, 0.0, 0.0), -2.4 * PI), m.roller_wall())
        .expect("roller");
    sim.add_fibre(com, DVec3::X, DVec3::ZERO, DVec3::ZERO, 10, FIBRE_R, FIBRE_S, 1)
        .expect("fibre");
    // Ahead of the roller: a sphere with its centre just below the plate, one resting on
    // it (overlap 0.1 r: kept), one out of reach of both walls.
    sim.add_sphere(DVec3::new(1.0e-3, 0.0, -0.5e-6), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim.add_sphere(DVec3::new(1.2e-3, 0.0, 18e-6), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim.add_sphere(DVec3::new(1.5e-3, 0.0, 300e-6), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim
}

#[test]
fn bodies_pressed_into_walls_stop_the_watchdog_or_are_removed_whole_as_jammed() {
    let limits = HealthLimits::default();
    let mut sim = pressed_into_walls();
    sim.prepare().expect("prepare");
    let text = sim
        .check_health(&limits)
        .expect_err("the watchdog stops on it")
        .to_string();
    assert!(text.contains("tunnelled") || text.contains("overlap"), "{text}");
    let fibre_mass = sim.fibres.mass[0];
    let sphere_mass = sim.elements().mass[10];
    let (r, lines) = sim.remove_jams(limits.max_overlap_fraction);
    assert_eq!((r.fibres, r.spheres), (1, 1), "{lines:?}");
    let want = fibre_mass + sphere_mass;
    assert!((r.mass_kg - want).abs() <= 1e-12 * want, "{} vs {want}", r.mass_kg);
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(
        lines.iter().any(|l| l.contains("fibre") && l.contains("the roller")),
        "{lines:?}"
    );
    assert!(
        lines
            .iter()
            .any(|l| l.contains("PA12 sphere") && l.contains("the substrate")),
        "{lines:?}"
    );
    assert!(lines.iter().all(|l| l.contains("removed as jammed")), "{lines:?}");
    // The two others stay (the resting one overlaps the plate by 0.1 r only), and the run
    // goes on healthy.
    assert_eq!(sim.elements().len(), 2);
    sim.check_health(&limits).expect("healthy after the removal");
    sim.run(100).expect("the run goes on");
    sim.check_health(&limits).expect("healthy");
    // A limit above every overlap removes nothing.
    let mut sim = pressed_into_walls();
    sim.prepare().expect("prepare");
    let (r, lines) = sim.remove_jams(2.0);
    assert_eq!((r.fibres, r.spheres, lines.len()), (0, 0, 0));
}

// ---------------------------------------------------------------------------------------
// Two bodies pressed into each other past the overlap limit in the roller's nip (the
// `study` stops at 50 mm/s forward, |ω| ≥ 2.4π, seed 1, 2026-12-18: fibres and spheres of
// the heap 0.1–0.5 mm ahead of the roller's axis, pressed by the descending front face
// until an element's centre reached its partner's surface; docs/watchdog.md). The
// watchdog stops on such a pair; `Simulation::remove_jams` takes out the body of the
// smaller element, and leaves the same pair outside the nip to the watchdog.

fn pressed_pairs() -> Simulation {
    let m = mats();
    let gap = 100e-6;
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), 1), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    sim.add_wall(roller(0.0, gap, DVec3::new(0.1, 0.0, 0.0), -2.4 * PI), m.roller_wall())
        .expect("roller");
    // In the nip (0.5 mm ahead of the axis, under the front face, 125 µm above the plate;
    // the nip ends where that is 2 × 100 µm, 0.995 mm from the axis): a 20 µm and a 15 µm
    // sphere whose centres are 0.8 × 15 µm apart (overlap 1.53 of the smaller radius).
    let z = 60e-6;
    sim.add_sphere(DVec3::new(0.5e-3, 0.0, z), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim.add_sphere(DVec3::new(0.5e-3 + 12e-6, 0.0, z), DVec3::ZERO, DVec3::ZERO, 15e-6, 0)
        .expect("sphere");
    // In the nip, equal spheres behind the axis (the higher tag goes), and a fibre crossing
    // a sphere 0.9 mm ahead.
    sim.add_sphere(DVec3::new(-0.7e-3, 0.0, z), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim.add_sphere(DVec3::new(-0.7e-3 + 15e-6, 0.0, z), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim.add_fibre(
        DVec3::new(0.9e-3, 0.0, z),
        DVec3::Y,
        DVec3::ZERO,
        DVec3::ZERO,
        10,
        FIBRE_R,
        FIBRE_S,
        1,
    )
    .expect("fibre");
    sim.add_sphere(DVec3::new(0.9e-3 + 17e-6, 0.0, z), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    sim
}

#[test]
fn bodies_pressed_into_each_other_under_the_roller_are_removed_and_elsewhere_stop_the_run() {
    let limits = HealthLimits::default();
    let mut sim = pressed_pairs();
    sim.prepare().expect("prepare");
    let text = sim
        .check_health(&limits)
        .expect_err("the watchdog stops on it")
        .to_string();
    assert!(text.contains("overlap") && text.contains("partner"), "{text}");
    let mass_of = |sim: &Simulation, tag: u32| {
        let i = sim.elements().tag.iter().position(|&t| t == tag).expect("tag");
        sim.elements().mass[i]
    };
    let (small, equal) = (mass_of(&sim, 1), mass_of(&sim, 3));
    let fibre = sim.fibres.mass[0];
    let (r, lines) = sim.remove_jams(limits.max_overlap_fraction);
    assert_eq!((r.spheres, r.fibres), (2, 1), "{lines:?}");
    let want = small + equal + fibre;
    assert!((r.mass_kg - want).abs() <= 1e-12 * want, "{} vs {want}", r.mass_kg);
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains("of the smaller radius into") && l.contains("removed as jammed")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.contains("PA12 sphere 1 (30.0 µm across)")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.contains("PA12 sphere 3 (40.0 µm across)")),
        "{lines:?}"
    );
    assert!(lines.iter().any(|l| l.starts_with("step 0: fibre")), "{lines:?}");
    // Left: the larger sphere of the first pair, the lower tag of the equal pair and the
    // sphere the fibre crossed (the fibre is the smaller element).
    let mut after = sim.elements().tag.clone();
    after.sort_unstable();
    assert_eq!(after, vec![0, 2, 14]);
    sim.check_health(&limits).expect("healthy after the removal");

    // The same pair outside the nip — 1.1 mm ahead of the axis (the roller 221 µm above the
    // plate there) and 6 mm ahead (beyond the roller) — is not removed, so the watchdog
    // still stops the run on it.
    let m = mats();
    let mut sim = Simulation::new(m.cfg(m.dt(15e-6, true), 1), vec![m.pa, m.cf], &[]).expect("sim");
    sim.add_wall(WallShape::Substrate, m.substrate()).expect("wall");
    sim.add_wall(
        roller(0.0, 100e-6, DVec3::new(0.1, 0.0, 0.0), -2.4 * PI),
        m.roller_wall(),
    )
    .expect("roller");
    for x in [1.1e-3, 6.0e-3] {
        sim.add_sphere(DVec3::new(x, 0.0, 60e-6), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
            .expect("sphere");
        sim.add_sphere(DVec3::new(x + 12e-6, 0.0, 60e-6), DVec3::ZERO, DVec3::ZERO, 15e-6, 0)
            .expect("sphere");
    }
    sim.prepare().expect("prepare");
    let (r, lines) = sim.remove_jams(limits.max_overlap_fraction);
    assert_eq!((r.spheres, r.fibres, lines.len()), (0, 0, 0), "{lines:?}");
    sim.check_health(&limits)
        .expect_err("outside the nip the watchdog stops");
    // A limit above every overlap removes nothing.
    let mut sim = pressed_pairs();
    sim.prepare().expect("prepare");
    let (r, lines) = sim.remove_jams(2.0);
    assert_eq!((r.spheres, r.fibres, lines.len()), (0, 0, 0), "{lines:?}");
}

//! Engine behaviour outside the verification suite: input validation, periodic images,
//! history surviving re-sorting, a check that the validation can fail.

use glam::DVec3;
use spreadscope::contact::ContactModel;
use spreadscope::material::Material;
use spreadscope::verify::validate::impact::pa12;
use spreadscope::{SimConfig, SimError, Simulation};

fn cfg() -> SimConfig {
    SimConfig {
        dt_s: 1e-7,
        skin_m: 2e-6,
        gravity_m_s2: DVec3::ZERO,
        ..SimConfig::default()
    }
}

fn field_of(e: SimError) -> String {
    match e {
        SimError::InvalidParameter { field, .. } => field,
        other => panic!("expected InvalidParameter, got {other}"),
    }
}

#[test]
fn bad_material_values_name_the_field() {
    let mut m = pa12();
    m.poisson_ratio = 0.7;
    let err = Simulation::new(cfg(), vec![m], &[]).err().expect("refused");
    assert_eq!(field_of(err), "materials[0].poisson_ratio");
    let mut m = pa12();
    m.youngs_modulus_pa = -1.0;
    assert_eq!(
        field_of(Simulation::new(cfg(), vec![m], &[]).err().expect("refused")),
        "materials[0].youngs_modulus_pa"
    );
    let mut m = pa12();
    m.restitution = 1.5;
    assert_eq!(
        field_of(Simulation::new(cfg(), vec![m], &[]).err().expect("refused")),
        "materials[0].restitution"
    );
    let mut c = cfg();
    c.dt_s = f64::NAN;
    assert_eq!(
        field_of(Simulation::new(c, vec![pa12()], &[]).err().expect("refused")),
        "time_step.dt_s"
    );
}

#[test]
fn bad_element_values_name_the_field() {
    let mut sim = Simulation::new(cfg(), vec![pa12()], &[]).expect("valid");
    let e = sim
        .add_sphere(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, -1.0, 0)
        .expect_err("refused");
    assert_eq!(field_of(e), "element.radius_m");
    let e = sim
        .add_sphere(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 1e-5, 3)
        .expect_err("refused");
    assert_eq!(field_of(e), "element.species");
}

#[test]
fn periodic_box_narrower_than_two_ranges_is_refused() {
    let mut c = cfg();
    c.periodic = [true, true, false];
    c.box_len_m = DVec3::new(1e-3, 60e-6, 1.0);
    let mut sim = Simulation::new(c, vec![pa12()], &[]).expect("valid");
    sim.add_sphere(DVec3::new(1e-4, 1e-5, 1e-4), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("sphere");
    assert_eq!(
        field_of(sim.prepare().expect_err("refused")),
        "domain.periodic_length[1]"
    );
}

/// Two spheres touching across the periodic x boundary repel each other through it.
#[test]
fn contact_through_the_periodic_boundary() {
    let mut c = cfg();
    c.periodic = [true, false, false];
    c.box_len_m = DVec3::new(400e-6, 1.0, 1.0);
    c.model = ContactModel::PLAIN;
    let mut sim = Simulation::new(c, vec![pa12()], &[]).expect("valid");
    let a = sim
        .add_sphere(DVec3::new(5e-6, 0.0, 0.0), DVec3::ZERO, DVec3::ZERO, 10e-6, 0)
        .expect("a");
    let b = sim
        .add_sphere(DVec3::new(400e-6 - 14e-6, 0.0, 0.0), DVec3::ZERO, DVec3::ZERO, 10e-6, 0)
        .expect("b");
    sim.prepare().expect("prepare");
    let (ia, ib) = (sim.index_of(a).expect("a"), sim.index_of(b).expect("b"));
    let fa = sim.elements().wrench[ia].force;
    let fb = sim.elements().wrench[ib].force;
    assert!(fa.x > 0.0, "a is pushed to +x, away from b's image at -x: {fa}");
    assert_eq!(fa, -fb);
}

/// An element exactly on the periodic boundary is wrapped and meets its neighbour.
#[test]
fn element_exactly_on_the_periodic_boundary() {
    let mut c = cfg();
    c.periodic = [true, true, false];
    c.box_len_m = DVec3::new(400e-6, 400e-6, 1.0);
    let mut sim = Simulation::new(c, vec![pa12()], &[]).expect("valid");
    let a = sim
        .add_sphere(DVec3::new(400e-6, 0.0, 50e-6), DVec3::ZERO, DVec3::ZERO, 10e-6, 0)
        .expect("a");
    sim.add_sphere(DVec3::new(19e-6, 0.0, 50e-6), DVec3::ZERO, DVec3::ZERO, 10e-6, 0)
        .expect("b");
    sim.prepare().expect("prepare");
    let ia = sim.index_of(a).expect("a");
    assert!(sim.elements().pos[ia].x >= 0.0 && sim.elements().pos[ia].x < 400e-6);
    assert!(sim.elements().wrench[ia].force.x < 0.0);
    sim.run(10).expect("runs");
    assert!(sim.elements().pos.iter().all(|p| p.is_finite()));
}

/// The tangential spring of a sustained contact survives neighbour rebuilds and re-sorting:
/// a sphere pressed on another under a sideways push keeps its spring across a forced
/// rebuild (a tiny skin forces one every step).
#[test]
fn history_survives_rebuilds() {
    let run = |skin: f64| {
        let mut c = cfg();
        c.skin_m = skin;
        c.dt_s = 2e-8;
        c.model = ContactModel::PLAIN;
        let mut sim = Simulation::new(c, vec![pa12()], &[]).expect("valid");
        sim.add_fixed_sphere(DVec3::ZERO, 20e-6, 0).expect("fixed");
        let t = sim
            .add_sphere(
                DVec3::new(0.0, 0.0, 39.9e-6),
                DVec3::new(1e-3, 0.0, 0.0),
                DVec3::ZERO,
                20e-6,
                0,
            )
            .expect("sphere");
        sim.run(200).expect("run");
        let i = sim.index_of(t).expect("tag");
        (sim.elements().vel[i], sim.neighbours().builds)
    };
    let (v_rare, builds_rare) = run(5e-6);
    let (v_often, builds_often) = run(1e-11);
    assert!(builds_often > builds_rare + 100, "{builds_often} vs {builds_rare}");
    assert_eq!(v_rare, v_often, "history lost or reordered across rebuilds");
}

/// The suite can fail: a deliberately wrong expectation is reported as failing.
#[test]
fn a_wrong_expectation_fails() {
    let c = spreadscope::verify::validate::Check::rel("x", 1.02, 1.0, 0.01);
    assert!(!c.pass);
    let m: Material = pa12();
    assert!(m.validate("m").is_ok());
}

/// After a removal the neighbour lists are stale until the next step: the read-only reports
/// (energies, overlaps, contact records, the deepest overlap) must not index them, and they
/// see the pairs again after that step.
#[test]
fn reports_between_a_removal_and_the_next_step_do_not_read_stale_lists() {
    let mut c = cfg();
    c.model = ContactModel::PLAIN;
    let mut sim = Simulation::new(c, vec![pa12()], &[]).expect("valid");
    // A pressed pair at x ≈ 0 and a loner far out at +x that will be removed.
    sim.add_sphere(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("a");
    sim.add_sphere(DVec3::new(39e-6, 0.0, 0.0), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("b");
    sim.add_sphere(DVec3::new(1e-3, 0.0, 0.0), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("c");
    sim.run(1).expect("run");
    assert!(sim.energies().elastic > 0.0);
    let removed = sim.remove_outside_x(-0.5e-3, 0.5e-3);
    assert_eq!(removed.spheres, 1);
    // Stale lists: reported without the pairs, and no panic.
    let _ = sim.energies();
    let _ = sim.contact_records();
    assert_eq!(sim.max_overlap_fraction(), 0.0);
    assert!(sim.contact_overlaps().iter().all(|&o| o == 0.0));
    sim.run(1).expect("run");
    assert!(sim.energies().elastic > 0.0, "pairs are back after the next step");
    assert!(sim.max_overlap_fraction() > 0.0);
    assert_eq!(sim.contact_records().len(), 1);
}

/// Contacts between two frozen bodies leave the neighbour list but stay in the force
/// network and the coordination count, with the force of the laws at their overlap (at
/// rest, no tangential history); once, not twice, also between freezing and the next build.
#[test]
fn frozen_contacts_stay_in_the_force_network() {
    let mut c = cfg();
    c.model = ContactModel::PLAIN;
    let mut sim = Simulation::new(c, vec![pa12()], &[]).expect("valid");
    sim.add_sphere(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("a");
    sim.add_sphere(DVec3::new(39e-6, 0.0, 0.0), DVec3::ZERO, DVec3::ZERO, 20e-6, 0)
        .expect("b");
    sim.prepare().expect("prepare");
    let live = sim.contact_records();
    assert_eq!(live.len(), 1);
    sim.set_frozen(&[0, 1], &[], true);
    assert_eq!(sim.contact_records().len(), 1, "counted twice before the next build");
    sim.run(3).expect("run");
    let frozen = sim.contact_records();
    assert_eq!(frozen.len(), 1, "the frozen pair left the force network");
    let (f0, f1) = (live[0].force_n, frozen[0].force_n);
    // At rest the pair's force is the elastic Hertz force at the same overlap.
    assert!((f1 - f0).abs() <= 1e-9 * f0, "{f0} vs {f1}");
}

/// `run_with` keeps the pool's other threads awake while it steps; a panic inside it must
/// still reach the caller (the helpers are released) and the pool must stay usable.
#[test]
fn a_panic_inside_a_multi_thread_run_reaches_the_caller() {
    let mut sim = Simulation::new(SimConfig { threads: 2, ..cfg() }, vec![pa12()], &[]).expect("sim");
    for k in 0..200 {
        let p = DVec3::new((k % 10) as f64 * 50e-6, (k / 10) as f64 * 50e-6, 30e-6);
        sim.add_sphere(p, DVec3::new(0.0, 0.0, -0.1), DVec3::ZERO, 20e-6, 0)
            .expect("sphere");
    }
    assert_eq!(sim.threads(), 2);
    let mut calls = 0;
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        sim.run_with(100, |_| {
            calls += 1;
            assert!(calls != 10, "stop here");
            true
        })
    }));
    assert!(caught.is_err(), "the panic was swallowed");
    assert_eq!(calls, 10);
    // The pool still runs steps afterwards.
    let before = sim.steps;
    sim.run(5).expect("run after the panic");
    assert_eq!(sim.steps, before + 5);
}

/// A step too small to split runs on one thread of a 2-thread pool, a large enough one on
/// both; `min_work_per_thread` = 0 splits the small one too, and the state stays the same
/// bit for bit whichever way it ran.
#[test]
fn small_steps_run_on_fewer_threads_with_the_same_results() {
    use spreadscope::verify::bench::SettleCase;
    let run = |n: usize, threads: usize, min_work: u64| {
        let case = SettleCase {
            n,
            threads,
            cohesion: false,
            velocity_jitter_m_s: 0.1,
            seed: 3,
            fibre_mass_fraction: 0.0,
            min_work_per_thread: min_work,
        };
        let mut sim = case.build().expect("case");
        sim.run(40).expect("run");
        (sim.state_hash(), sim.threads(), sim.active_threads())
    };
    let default = spreadscope::sim::MIN_WORK_PER_THREAD;
    let (h1, _, a1) = run(5000, 1, default);
    assert_eq!(a1, 1);
    let (h2, t2, a2) = run(5000, 2, default);
    assert_eq!((t2, a2), (2, 1), "5 000 spheres (~5 400 of work) are below 2 × 8 000");
    let (h3, _, a3) = run(5000, 2, 0);
    assert_eq!(a3, 2, "min_work_per_thread = 0 splits every step");
    assert_eq!(h1, h2);
    assert_eq!(h1, h3);
    let (_, _, big) = run(20000, 2, default);
    assert_eq!(big, 2, "20 000 spheres are split over both threads");
}

/// The step drifts the free spheres inside the force pass when the last kick predicted that
/// no rebuild is due, and in a pass of its own otherwise (`elements_mut` drops the
/// prediction, so every step takes the separate pass). Both ways must give the same state
/// bit for bit and rebuild the lists at the same steps, with spheres and fibres, on 1 and 3
/// threads: a wrong prediction would skip or add a rebuild, a wrong fused drift would
/// change the bits.
#[test]
fn the_drift_fused_into_the_force_pass_changes_nothing() {
    use spreadscope::verify::bench::SettleCase;
    let run = |threads: usize, fibres: f64, fused: bool| {
        let case = SettleCase {
            n: 3000,
            threads,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 5,
            fibre_mass_fraction: fibres,
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        let mut builds = Vec::new();
        for _ in 0..300 {
            if !fused {
                sim.elements_mut();
            }
            sim.step().expect("step");
            builds.push(sim.neighbours().builds);
        }
        (sim.state_hash(), builds)
    };
    for fibres in [0.0, 0.3] {
        let (h_sep, b_sep) = run(1, fibres, false);
        assert!(
            b_sep.last() > b_sep.first(),
            "the case must rebuild during the run (fibres {fibres})"
        );
        for threads in [1, 3] {
            let (h, b) = run(threads, fibres, true);
            assert_eq!(b, b_sep, "rebuild steps differ (fibres {fibres}, {threads} threads)");
            assert_eq!(h, h_sep, "state differs (fibres {fibres}, {threads} threads)");
        }
    }
}

//! The simulation: elements, walls, neighbour lists, the rayon pool and the time loop.
//!
//! Integration is velocity Verlet (kick–drift–kick): v ← v + ½Δt a_n; x ← x + Δt v; forces
//! at the new positions; v ← v + ½Δt a_{n+1}. It is second order and symplectic for the
//! conservative part of the laws. The dashpots and rolling resistance see the velocity
//! predicted to the end of the step, v_{n+½} + ½Δt a_n, not the half-step velocity: with
//! the half-step velocity the damping lags by ½Δt and the restitution of e = 0.1 came out
//! 18 % low at the default step. The tangential spring grows by the half-step slip (the
//! midpoint rule, as positions do); with the predicted slip it was first order.
//!
//! Files by stage: `build.rs` (walls, spheres, fibres added) → `rebuild.rs` (`prepare`,
//! the neighbour lists with their re-sort and history transfer, the team of threads) →
//! `step.rs` (one step's stages in order, `run`) with `forces.rs` (the force pass, its
//! fused drift and kick), `integrate.rs` (the free spheres' kick and drift arithmetic) and
//! `sync.rs` (fibres ↔ elements); `manage.rs` (removal, freezing), the read-only reports
//! `report.rs`, `energy.rs`, `health.rs`; `snapshot.rs` (checkpoints); `team.rs` (slab
//! owners, wavefront, the pool's helpers).

mod build;
mod energy;
pub(crate) mod forces;
mod health;
mod integrate;
mod manage;
mod rebuild;
mod report;
mod snapshot;
mod step;
mod sync;
mod team;

#[cfg(test)]
use step::advance;
use sync::{sync_fibre_elements, sync_fibre_velocities};

pub use manage::{BodyKind, BodyView, Removed};
pub use report::ContactRecord;
pub use snapshot::SimSnapshot;

pub use energy::Energies;
pub use health::HealthLimits;

use crate::bodies::{inertia::union_properties, Fibres};
use crate::contact::ContactModel;
use crate::error::SimError;
use crate::material::{rayleigh_time_step, Material, PairParams, PairTable, WallMaterial};
use crate::neighbours::grid::Space;
use crate::neighbours::{BuildInput, NeighbourList};
use crate::particles::{Elements, NO_BODY};
use crate::walls::WallShape;
use forces::{ElementView, PairPass};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Settings of a simulation that do not belong to one element (SI units).
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Time step Δt (s).
    pub dt_s: f64,
    /// Gravity (m/s²), (0, 0, −9.81) for the spreading case.
    pub gravity_m_s2: DVec3,
    /// Which laws are on.
    pub model: ContactModel,
    /// Periodic axes.
    pub periodic: [bool; 3],
    /// Lower corner of the periodic box (m); used on periodic axes.
    pub box_lo_m: DVec3,
    /// Lengths of the periodic box (m); used on periodic axes.
    pub box_len_m: DVec3,
    /// Verlet skin (m).
    pub skin_m: f64,
    /// Worker threads of the simulation's own rayon pool.
    pub threads: usize,
    /// Work (elements + neighbour-list pairs) each thread needs before a step is split
    /// for it ([`MIN_WORK_PER_THREAD`]); 0 splits every step over all the threads the
    /// slabs allow. Results do not depend on it, only the speed.
    pub min_work_per_thread: u64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt_s: 1e-8,
            gravity_m_s2: DVec3::new(0.0, 0.0, -9.81),
            model: ContactModel::default(),
            periodic: [false; 3],
            box_lo_m: DVec3::ZERO,
            box_len_m: DVec3::ONE,
            skin_m: 1e-6,
            threads: 1,
            min_work_per_thread: MIN_WORK_PER_THREAD,
        }
    }
}

/// A wall with its contact constants per species.
#[derive(Clone, Debug)]
pub struct Wall {
    /// Geometry and motion.
    pub shape: WallShape,
    /// Material and friction rule.
    pub material: WallMaterial,
}

/// A running DEM simulation.
pub struct Simulation {
    /// Configuration.
    pub cfg: SimConfig,
    /// Element state.
    pub(crate) elements: Elements,
    pub(crate) species: Vec<Material>,
    pub(crate) pairs: PairTable,
    pub(crate) walls: Vec<(WallShape, Vec<PairParams>)>,
    wall_materials: Vec<WallMaterial>,
    pub(crate) nl: NeighbourList,
    pool: std::sync::Arc<rayon::ThreadPool>,
    movable: Vec<bool>,
    /// Per element: false only when every wall history of it is the default (so the force
    /// pass may skip reading it while no wall is within reach). Set at each build, kept by
    /// the force pass.
    wall_touch: Vec<bool>,
    /// Per element: the summed dashpot coefficients of its contacts in the last force pass
    /// (N·s/m), written for fibre elements only and read by `Fibres::gather`; empty
    /// without fibres.
    fibre_damping: Vec<f64>,
    /// Indices at which `elements.wrench` (resp. `wrench_prev`) may be non-zero: the ones
    /// the force pass that wrote it handed out; `None` when unknown (after a build, which
    /// re-sorts them). Lets the pass zero only those of the buffer it reuses.
    wrench_nonzero: Option<Vec<u32>>,
    wrench_prev_nonzero: Option<Vec<u32>>,
    /// Per element: false only when `elements.wrench` is +0 there (set by the force pass
    /// where it writes; all true after a build). The kicks skip reading a +0 wrench and use
    /// the gravity increment it gives.
    wrench_mark: Vec<bool>,
    /// Which pool thread owns which slabs (for the drift and the force pass).
    team: team::Team,
    /// Work (elements + neighbour pairs) a thread needs before a step is split for it.
    min_work_per_thread: u64,
    /// Set while the step runs on one thread: the keep-awake helpers then sleep.
    helpers_idle: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// What the last force pass's kick predicted for the next step's drift of the free
    /// spheres; taken by that step, cleared by anything that changes the state between.
    next_drift: Option<NextDrift>,
    pub(crate) tag_index: Vec<u32>,
    pub(crate) next_tag: u32,
    pub(crate) ready: bool,
    /// Simulated time (s).
    pub time_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Force on each wall at the last step (N), in the order walls were added.
    pub wall_force_n: Vec<DVec3>,
    /// Power each wall delivers to the elements at the last step (W).
    pub wall_power_w: Vec<f64>,
    /// Work each wall has done on the elements since the simulation was created (J): the
    /// trapezoidal sum of `wall_power_w` over the steps. A fixed wall does none; a moving
    /// or turning roller puts energy in (or takes it out), so the energy balance is
    /// E(t) ≤ E(0) + Σ wall work (equal but for the dissipation in the contacts).
    pub wall_work_j: Vec<f64>,
    /// Total energy (kinetic + potential + elastic) when the first step's forces were
    /// computed (J), the reference of the watchdog's energy limit.
    pub initial_energy_j: f64,
    /// Where the wall-clock time went, accumulated since the start.
    pub timings: Timings,
    /// Rigid fibres; their elements are in `elements` with `body` = fibre index.
    pub fibres: Fibres,
}

/// The next drift of the free spheres, known at the end of a step: their second half kick
/// v_{n+1} = v_{n+½} + ½Δt a_{n+1} and the next step's first, v_{n+3/2} = v_{n+1} + ½Δt
/// a_{n+1}, add the same increment, so the kick can compute x_{n+1} + Δt v_{n+3/2} with the
/// drift's own arithmetic and say whether the lists will still hold. Valid only for the
/// step right after it, with the same Δt and g, and only while nothing else changes the
/// elements: `prepare`, [`Simulation::elements_mut`] and every internal change clear it.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
struct NextDrift {
    /// Largest squared displacement from the build positions the drift will give (m²).
    worst: f64,
    dt_s: f64,
    gravity_m_s2: DVec3,
}

/// Wall-clock seconds spent in each stage of the step.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Neighbour-list builds (sorting, grid, pair search, history transfer).
    pub rebuild_s: f64,
    /// The force pass: contact forces (particle–particle and walls), the free spheres'
    /// second half kick and, on steps that need no rebuild, their first half kick and
    /// drift (fused into it).
    pub forces_s: f64,
    /// The rest of the integration: the free spheres' drift on steps that rebuild, the
    /// fibres' drift, kick and element updates, the walls' motion.
    pub integrate_s: f64,
}

impl Timings {
    /// The time spent since `earlier` was read from the same run.
    pub fn minus(&self, earlier: &Timings) -> Timings {
        Timings {
            rebuild_s: self.rebuild_s - earlier.rebuild_s,
            forces_s: self.forces_s - earlier.forces_s,
            integrate_s: self.integrate_s - earlier.integrate_s,
        }
    }
}

impl Simulation {
    /// Creates an empty simulation. `friction_overrides` gives explicit pair μ_s values
    /// (species i, species j, μ).
    pub fn new(
        cfg: SimConfig,
        species: Vec<Material>,
        friction_overrides: &[(usize, usize, f64)],
    ) -> Result<Self, SimError> {
        for (k, m) in species.iter().enumerate() {
            m.validate(&format!("materials[{k}]"))?;
        }
        crate::error::check_positive("time_step.dt_s", cfg.dt_s, "s")?;
        crate::error::check_positive("neighbours.skin_m", cfg.skin_m, "m")?;
        let min_work_per_thread = cfg.min_work_per_thread;
        if cfg.threads == 0 || cfg.threads > 1024 {
            return Err(SimError::invalid(
                "threads",
                format!("{} must be in 1..=1024", cfg.threads),
            ));
        }
        for a in 0..3 {
            if cfg.periodic[a] {
                crate::error::check_positive(&format!("domain.periodic_length[{a}]"), cfg.box_len_m[a], "m")?;
            }
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.threads)
            .thread_name(|i| format!("spreadscope-sim-{i}"))
            .build()
            .map_err(|e| SimError::invalid("threads", format!("could not start {} threads: {e}", cfg.threads)))?;
        let pairs = PairTable::new(&species, friction_overrides);
        let pool = std::sync::Arc::new(pool);
        Ok(Simulation {
            cfg,
            elements: Elements::default(),
            species,
            pairs,
            walls: Vec::new(),
            wall_materials: Vec::new(),
            nl: NeighbourList::default(),
            pool,
            movable: Vec::new(),
            wall_touch: Vec::new(),
            fibre_damping: Vec::new(),
            wrench_nonzero: None,
            wrench_prev_nonzero: None,
            wrench_mark: Vec::new(),
            team: team::Team::default(),
            min_work_per_thread,
            helpers_idle: Default::default(),
            next_drift: None,
            tag_index: Vec::new(),
            next_tag: 0,
            ready: false,
            time_s: 0.0,
            steps: 0,
            wall_force_n: Vec::new(),
            wall_power_w: Vec::new(),
            wall_work_j: Vec::new(),
            initial_energy_j: 0.0,
            timings: Timings::default(),
            fibres: Fibres::default(),
        })
    }

    /// Threads in the simulation's own pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Species materials.
    pub fn species(&self) -> &[Material] {
        &self.species
    }

    /// The Rayleigh time step Δt_R (Eq. 7) over every element present (s); ∞ when empty.
    pub fn rayleigh_time_step(&self) -> f64 {
        let e = &self.elements;
        (0..e.len())
            .map(|i| rayleigh_time_step(e.radius[i], &self.species[e.material[i] as usize]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest element radius present (m).
    fn max_radius(&self) -> f64 {
        self.elements.radius.iter().copied().fold(0.0, f64::max)
    }

    /// The elements' state.
    pub fn elements(&self) -> &Elements {
        &self.elements
    }

    /// The elements' state, for changing it between steps. (The next step then integrates
    /// without the last step's prediction of the drift, see `NextDrift`.)
    pub fn elements_mut(&mut self) -> &mut Elements {
        self.next_drift = None;
        &mut self.elements
    }

    /// The neighbour list (for diagnostics and metrics).
    pub fn neighbours(&self) -> &NeighbourList {
        &self.nl
    }

    /// Number of walls.
    pub fn wall_count(&self) -> usize {
        self.walls.len()
    }

    /// Heap bytes held by the state, lists and history (not the thread pool).
    pub fn heap_bytes(&self) -> usize {
        self.elements.heap_bytes()
            + self.nl.heap_bytes()
            + self.movable.capacity()
            + self.wall_touch.capacity()
            + self.fibre_damping.capacity() * 8
            + self.wrench_mark.capacity()
            + [&self.wrench_nonzero, &self.wrench_prev_nonzero]
                .iter()
                .map(|l| l.as_ref().map_or(0, |l| l.capacity() * 4))
                .sum::<usize>()
            + self.tag_index.capacity() * 4
    }

    /// FNV-1a hash of every element's tag, position, velocity and angular velocity bits,
    /// in tag order: equal hashes mean bit-identical states.
    pub fn state_hash(&self) -> u64 {
        let e = &self.elements;
        let mut idx: Vec<usize> = (0..e.len()).collect();
        idx.sort_unstable_by_key(|&i| e.tag[i]);
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        for i in idx {
            eat(e.tag[i] as u64);
            for v in [e.pos[i], e.vel[i], e.omega[i]] {
                eat(v.x.to_bits());
                eat(v.y.to_bits());
                eat(v.z.to_bits());
            }
        }
        h
    }
}

/// Elements per parallel task of the integration passes: small enough that 2 threads split
/// 20 000 elements evenly (20 tasks; at 4096 the split was 3:2 and 2 threads ran the passes
/// slower than 1). Partitioning only: every element is integrated alone, so results do not
/// depend on it.
const CHUNK: usize = 1024;

/// Default work (elements + neighbour-list pairs) per thread below which a step runs on
/// fewer threads: on the settle benchmark one thread is as fast as two at ~10 000 elements
/// (5 000: 3.6e7 element-steps/s on 1 thread, 3.1e7 on 2) and two pay from ~20 000.
pub const MIN_WORK_PER_THREAD: u64 = 8000;

/// The larger of a running maximum of squared displacements and a new one (neither is NaN
/// for finite states; a NaN one is left out). A plain comparison: `f64::max`'s NaN handling
/// put four dependent instructions on the loop-carried path of the kick and drift loops.
#[inline(always)]
pub(crate) fn farther(worst: f64, d2: f64) -> f64 {
    if d2 > worst {
        d2
    } else {
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed sphere and frozen spheres and fibres stay at rest, to the bit, through the
    /// force pass's kick and fused drift and the fibres' passes, while free spheres and
    /// fibres fall around them (a fixed or frozen element's velocity is what the tangential
    /// spring of its contacts integrates, so a kick by gravity there is not harmless).
    #[test]
    fn fixed_and_frozen_elements_stay_at_rest() {
        let case = crate::verify::bench::SettleCase {
            n: 2000,
            threads: 2,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 3,
            fibre_mass_fraction: 0.3,
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        let fixed = sim
            .add_fixed_sphere(DVec3::new(1.0e-4, 1.2e-4, 25e-6), 20e-6, 0)
            .expect("fixed sphere");
        sim.run(20).expect("run");
        let e = &sim.elements;
        let spheres: Vec<usize> = (0..e.len())
            .filter(|&i| e.body[i] == NO_BODY && e.inv_mass[i] > 0.0 && i % 3 == 0)
            .collect();
        let fibres = [0, 2];
        assert!(spheres.len() > 100 && sim.fibres.len() > 2);
        sim.set_frozen(&spheres, &fibres, true);
        let e = &sim.elements;
        let resting = |i: usize| e.frozen[i] || e.tag[i] == fixed;
        let before: Vec<(u32, DVec3)> = (0..e.len())
            .filter(|&i| resting(i))
            .map(|i| (e.tag[i], e.pos[i]))
            .collect();
        sim.run(100).expect("run");
        let e = &sim.elements;
        let mut moving = 0;
        for i in 0..e.len() {
            if e.frozen[i] || e.tag[i] == fixed {
                assert_eq!(
                    (e.vel[i], e.omega[i]),
                    (DVec3::ZERO, DVec3::ZERO),
                    "element {} moves",
                    e.tag[i]
                );
            } else {
                moving += usize::from(e.vel[i] != DVec3::ZERO);
            }
        }
        for (tag, pos) in before {
            let i = sim.index_of(tag).expect("kept");
            assert_eq!(sim.elements.pos[i], pos, "element {tag} moved");
        }
        assert!(moving > 1000, "the free elements fall: {moving}");
    }

    /// Between steps, what observers read (reports, the explorer, checkpoints), a fibre
    /// element's state is its rigid fibre's at the end of the step, to the bit: x = c + a·s,
    /// v = v_c + ω × a·s, ω the fibre's (the second kick's velocities, not the half step's).
    #[test]
    fn between_steps_fibre_elements_carry_their_fibres_end_of_step_motion() {
        let case = crate::verify::bench::SettleCase {
            n: 1500,
            threads: 1,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 5,
            fibre_mass_fraction: 0.5,
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        // More elements than one of the sync's chunks (1 024), so that every chunk's offset counts.
        assert!(sim.elements.len() > 2 * 1024, "{} elements", sim.elements.len());
        // Set the fibres turning (they fall free at first).
        let f = &mut sim.fibres;
        for b in 0..f.len() {
            f.ang_mom[b] = DVec3::new(50.0, -30.0, 20.0 + b as f64) * f.inertia_transverse[b];
            f.omega[b] = crate::bodies::omega_of(f.ang_mom[b], f.quat[b], f.inertia_transverse[b], f.inertia_axial[b]);
        }
        let mut checked = 0;
        for _ in 0..30 {
            sim.step().expect("step");
            let (e, f) = (&sim.elements, &sim.fibres);
            for i in 0..e.len() {
                let b = e.body[i];
                if b == NO_BODY {
                    continue;
                }
                let b = b as usize;
                let r = crate::bodies::axis(f.quat[b]) * e.axial_offset_m[i];
                assert_eq!(e.pos[i], f.com[b] + r, "element {i}: position");
                assert_eq!(e.vel[i], f.vel[b] + f.omega[b].cross(r), "element {i}: velocity");
                assert_eq!(e.omega[i], f.omega[b], "element {i}: angular velocity");
                checked += usize::from(f.omega[b] != DVec3::ZERO);
            }
        }
        assert!(checked > 1000, "turning fibre elements checked: {checked}");
    }

    /// `run(n)` leaves out the fibre elements' end-of-step velocity writes of all but its
    /// last step (the next step overwrites them unread): the same state to the bit as n
    /// single steps, each observable, in chunks of any size, through rebuilds and contacts,
    /// and between runs the elements carry their fibres' end-of-step motion.
    #[test]
    fn a_run_gives_the_bits_of_its_steps_taken_one_by_one() {
        // Two copies of the shipped `default` pile (settled, with fibres), every body
        // integrated (no active region), the roller entering it.
        let ready = || {
            let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ui/assets/default_pile.json"))
                .expect("the shipped pile");
            let pile: crate::spread::PileState = serde_json::from_str(&text).expect("pile");
            let scene = crate::scene::overrides::apply_sets(
                &crate::scene::presets::default_scene(),
                &["active_region.enabled=false".to_string()],
            )
            .expect("scene");
            let mut r = crate::spread::SpreadRun::from_state(scene, pile, 1).expect("run");
            r.advance(300).expect("pass");
            r.sim
        };
        let (mut a, mut b) = (ready(), ready());
        let (steps, chunks) = (1200, [1, 499, 700]);
        let builds_before = a.neighbours().builds;
        for _ in 0..steps {
            a.step().expect("step");
        }
        for n in chunks {
            b.run(n).expect("run");
        }
        assert_eq!(chunks.iter().sum::<u64>(), steps);
        let builds = a.neighbours().builds - builds_before;
        let fibre_elements = a.elements.body.iter().filter(|&&k| k != NO_BODY).count();
        assert!(
            builds > 2 && a.contact_count() > 500 && fibre_elements > 500,
            "{builds} builds, {} contacts, {fibre_elements} fibre elements",
            a.contact_count()
        );
        // Every array by its Debug text (each f64 written to the bit), the first difference shown.
        let same = |x: String, y: String, what: &str| {
            let at = x
                .bytes()
                .zip(y.bytes())
                .position(|(p, q)| p != q)
                .unwrap_or(x.len().min(y.len()));
            let around = |t: &str| {
                t.get(at.saturating_sub(80)..(at + 80).min(t.len()))
                    .unwrap_or("")
                    .to_string()
            };
            assert!(
                x == y,
                "{what} differ at byte {at}: …{}… against …{}…",
                around(&x),
                around(&y)
            );
        };
        same(format!("{:?}", a.elements), format!("{:?}", b.elements), "elements");
        same(format!("{:?}", a.fibres), format!("{:?}", b.fibres), "fibres");
        let (e, f) = (&b.elements, &b.fibres);
        for i in (0..e.len()).filter(|&i| e.body[i] != NO_BODY) {
            let k = e.body[i] as usize;
            let r = crate::bodies::axis(f.quat[k]) * e.axial_offset_m[i];
            assert_eq!(e.vel[i], f.vel[k] + f.omega[k].cross(r), "element {i}: velocity");
        }
    }

    /// The fibre sync's largest squared displacement since the build (the rebuild decision
    /// for fibre elements) is the largest over every unfrozen fibre element, to the bit, in a
    /// scene with more fibre elements than one of the sync's chunks (1 024).
    #[test]
    fn the_fibre_sync_reports_the_largest_displacement_since_the_build() {
        let case = crate::verify::bench::SettleCase {
            n: 3000,
            threads: 1,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 9,
            fibre_mass_fraction: 0.6,
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        let fibre_elements = (0..sim.elements.len())
            .filter(|&i| sim.elements.body[i] != NO_BODY)
            .count();
        assert!(fibre_elements > 2 * 1024, "{fibre_elements} fibre elements");
        sim.set_frozen(&[], &[1, 3], true);
        for _ in 0..5 {
            sim.step().expect("step");
            let mut copy = sim.elements.clone();
            let reported = sync_fibre_elements(&mut copy, &sim.fibres, true);
            let e = &copy;
            let direct = (0..e.len())
                .filter(|&i| e.body[i] != NO_BODY && !sim.fibres.frozen[e.body[i] as usize])
                .map(|i| e.pos[i].distance_squared(e.ref_pos[i]))
                .fold(0.0, f64::max);
            assert!(direct > 0.0);
            assert_eq!(reported.to_bits(), direct.to_bits(), "step {}", sim.steps);
        }
    }

    /// The kick's prediction of the next drift is the displacement that drift gives, to
    /// the bit: after each step, the separate drift pass run on a copy of the state must
    /// return exactly the predicted largest squared displacement. (A prediction off by the
    /// ½Δt² a term would rarely change when the lists are rebuilt, so the rebuild steps
    /// alone would not show it.)
    #[test]
    fn the_kick_predicts_the_next_drift_exactly() {
        let case = crate::verify::bench::SettleCase {
            n: 2000,
            threads: 2,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 7,
            fibre_mass_fraction: 0.0,
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        let (g, dt) = (sim.cfg.gravity_m_s2, sim.cfg.dt_s);
        let mut nonzero = 0;
        for _ in 0..200 {
            sim.step().expect("step");
            let predicted = sim.next_drift.expect("a step leaves a prediction").worst;
            let mut copy = sim.elements.clone();
            let actual = sim.pool.install(|| {
                advance(
                    &mut copy,
                    &sim.movable,
                    &sim.wrench_mark,
                    g,
                    dt,
                    &sim.team,
                    &sim.nl.slab_bounds,
                )
            });
            assert_eq!(predicted.to_bits(), actual.to_bits(), "step {}", sim.steps);
            nonzero += usize::from(actual > 0.0);
        }
        assert!(nonzero > 150, "the spheres move: {nonzero} steps with a displacement");
    }

    /// The kick's prediction of the next drift holds only for the Δt and gravity it was
    /// made with. A step after either is changed (`cfg` is public) must decide its rebuild
    /// afresh, as a simulation whose prediction was dropped does (`elements_mut`): the
    /// change is large enough that the first step's drift leaves the skin, so a stale
    /// prediction would fuse the drift and skip the rebuild the lists need.
    #[test]
    fn a_changed_step_or_gravity_drops_the_drift_prediction() {
        let case = crate::verify::bench::SettleCase {
            n: 2000,
            threads: 1,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 3,
            fibre_mass_fraction: 0.0,
            min_work_per_thread: 0,
        };
        type Change = (&'static str, fn(&mut SimConfig));
        let changes: [Change; 2] = [
            ("Δt × 100", |c| c.dt_s *= 100.0),
            ("gravity × 1e8", |c| c.gravity_m_s2 *= 1e8),
        ];
        for (what, change) in changes {
            let (mut a, mut b) = (case.build().expect("case"), case.build().expect("case"));
            for _ in 0..20 {
                a.step().expect("step");
                b.step().expect("step");
            }
            assert!(a.next_drift.is_some(), "{what}: a step leaves a prediction");
            change(&mut a.cfg);
            change(&mut b.cfg);
            b.elements_mut();
            let builds = b.nl.builds;
            for k in 0..2 {
                a.step().expect("step");
                b.step().expect("step");
                assert_eq!(a.nl.builds, b.nl.builds, "{what}: builds after {} steps", k + 1);
                assert_eq!(a.state_hash(), b.state_hash(), "{what}: state after {} steps", k + 1);
            }
            assert!(
                b.nl.builds > builds,
                "{what}: the change is large enough to need a rebuild"
            );
        }
    }

    /// Each step moves the roller's axis by v·Δt and turns it by ω·Δt: after n steps its
    /// centre and angle are x₀ + n·v·Δt, z₀ + n·v_z·Δt and n·ω·Δt (to rounding), with a
    /// sphere in the box far from it.
    #[test]
    fn the_roller_moves_and_turns_by_its_velocities_each_step() {
        use crate::walls::Roller;
        let m = crate::verify::bench::pa12_default();
        let cfg = SimConfig {
            dt_s: 0.2 * rayleigh_time_step(15e-6, &m),
            ..SimConfig::default()
        };
        let dt = cfg.dt_s;
        let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid");
        let (x0, z0, v, omega) = (-3e-4, 1.2e-4, DVec3::new(0.1, 0.0, -0.02), -2.4 * std::f64::consts::PI);
        let roller = Roller {
            centre_x_m: x0,
            centre_z_m: z0,
            radius_m: 5e-5,
            velocity_m_s: v,
            omega_y_rad_s: omega,
            angle_rad: 0.0,
        };
        let k = sim
            .add_wall(
                WallShape::Roller(roller),
                crate::verify::validate::impact::steel_wall(1.0),
            )
            .expect("wall");
        sim.add_sphere(DVec3::new(4e-4, 0.0, 5e-4), DVec3::ZERO, DVec3::ZERO, 15e-6, 0)
            .expect("sphere");
        let n = 400;
        sim.run(n).expect("run");
        let Some(WallShape::Roller(r)) = sim.wall_shape(k) else {
            panic!("wall {k} is the roller");
        };
        let t = n as f64 * dt;
        let close = |a: f64, b: f64, what: &str| assert!((a - b).abs() <= 1e-9 * b.abs(), "{what}: {a} against {b}");
        close(r.centre_x_m, x0 + v.x * t, "axis x");
        close(r.centre_z_m, z0 + v.z * t, "axis z");
        close(r.angle_rad, omega * t, "angle");
        assert_eq!(sim.steps, n, "steps counted");
        close(sim.time_s, t, "simulated time");
    }

    /// The step's timers add up what the stages took: after a run that rebuilds, with
    /// fibres, each of them is positive and together they are no more than the run's wall
    /// time.
    #[test]
    fn the_stage_timers_sum_the_stages() {
        let case = crate::verify::bench::SettleCase {
            n: 1500,
            threads: 1,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 2,
            fibre_mass_fraction: 0.3,
            min_work_per_thread: 0,
        };
        let mut sim = case.build().expect("case");
        sim.step().expect("step");
        let (before, builds) = (sim.timings, sim.nl.builds);
        let t0 = std::time::Instant::now();
        sim.run(200).expect("run");
        let wall = t0.elapsed().as_secs_f64();
        assert!(sim.nl.builds > builds, "the run rebuilds");
        let t = sim.timings.minus(&before);
        for (what, s) in [
            ("rebuild", t.rebuild_s),
            ("forces", t.forces_s),
            ("integrate", t.integrate_s),
        ] {
            assert!(s > 0.0, "{what}: {s} s");
        }
        let sum = t.rebuild_s + t.forces_s + t.integrate_s;
        assert!(sum <= wall, "the stages' {sum} s against the run's {wall} s");
    }

    /// A roller translating at v into a sphere at rest, head on, without gravity, damping
    /// or friction, sends it off at 2v (an elastic bounce off a wall of infinite mass), and
    /// the work it reports, the trapezoidal sum of its power, is the sphere's kinetic energy
    /// ½m(2v)².
    #[test]
    fn a_moving_roller_does_the_work_it_gives_a_sphere() {
        use crate::walls::Roller;
        let mut m = crate::verify::validate::impact::pa12();
        (m.restitution, m.friction, m.rolling_friction, m.work_of_adhesion_j_m2) = (1.0, 0.0, 0.0, 0.0);
        let cfg = SimConfig {
            dt_s: 0.2 * rayleigh_time_step(15e-6, &m),
            gravity_m_s2: DVec3::ZERO,
            model: ContactModel::PLAIN,
            ..SimConfig::default()
        };
        let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid");
        let (r_roller, r, v, z) = (5e-5, 15e-6, 0.05, 1e-4);
        let roller = Roller {
            centre_x_m: 0.0,
            centre_z_m: z,
            radius_m: r_roller,
            velocity_m_s: DVec3::new(v, 0.0, 0.0),
            omega_y_rad_s: 0.0,
            angle_rad: 0.0,
        };
        let k = sim
            .add_wall(WallShape::Roller(roller), crate::verify::validate::impact::rigid_wall())
            .expect("wall");
        sim.add_sphere(DVec3::new(r_roller + r + 1e-7, 0.0, z), DVec3::ZERO, DVec3::ZERO, r, 0)
            .expect("sphere");
        sim.run(600).expect("run");
        assert_eq!(sim.wall_force_n[k], DVec3::ZERO, "the contact is over");
        let (u, mass) = (sim.elements.vel[0], sim.elements.mass[0]);
        assert!(
            (u.x - 2.0 * v).abs() <= 1e-3 * v && u.y == 0.0 && u.z.abs() <= 1e-9 * v,
            "velocity {u}"
        );
        let kinetic = 0.5 * mass * u.length_squared();
        let work = sim.wall_work_j[k];
        assert!(
            (work - kinetic).abs() <= 1e-3 * kinetic,
            "work {work} J against ½mu² {kinetic} J"
        );
    }

    /// When only fibres move (every sphere frozen), it is the fibres' displacement alone
    /// that calls for a rebuild: a step that fuses the drift whenever the last kick allowed
    /// it must rebuild at the same steps and reach the same bits as one that never fuses
    /// (`elements_mut` before each step drops the prediction).
    #[test]
    fn the_fibres_alone_decide_a_rebuild_when_the_spheres_are_still() {
        let case = crate::verify::bench::SettleCase {
            n: 1500,
            threads: 1,
            cohesion: true,
            velocity_jitter_m_s: 0.3,
            seed: 4,
            fibre_mass_fraction: 0.5,
            min_work_per_thread: 0,
        };
        let run = |fused: bool| {
            let mut sim = case.build().expect("case");
            let spheres: Vec<usize> = (0..sim.elements.len())
                .filter(|&i| sim.elements.body[i] == NO_BODY)
                .collect();
            assert!(!spheres.is_empty() && !sim.fibres.is_empty());
            sim.set_frozen(&spheres, &[], true);
            let mut builds = Vec::new();
            for _ in 0..300 {
                if !fused {
                    sim.elements_mut();
                }
                sim.step().expect("step");
                builds.push(sim.nl.builds);
            }
            (sim.state_hash(), builds)
        };
        let (h_sep, b_sep) = run(false);
        assert!(b_sep.last() > b_sep.first(), "the fibres' motion rebuilds the lists");
        let (h, b) = run(true);
        assert_eq!(b, b_sep, "rebuild steps");
        assert_eq!(h, h_sep, "state");
    }

    /// The torques a pair contact puts on its two spheres: for equal spheres the levers are
    /// equal, so half the difference of the torques is the rolling couple on i,
    /// −μ_r F_el R* ω̂_t (F_el = 4/3 E* √R* δ^{3/2}; below the cap here), and their sum is
    /// 2 (n l) × F_t with l = r − δ/2 and F_t the tangential part of the force on i.
    #[test]
    fn a_pair_contact_gives_each_sphere_its_lever_torque_and_opposite_rolling_couples() {
        let m = crate::verify::validate::impact::pa12();
        let cfg = SimConfig {
            dt_s: 0.2 * rayleigh_time_step(15e-6, &m),
            gravity_m_s2: DVec3::ZERO,
            model: ContactModel {
                cohesion: false,
                rolling: true,
                clip_normal: false,
            },
            ..SimConfig::default()
        };
        let mut sim = Simulation::new(cfg, vec![m], &[]).expect("valid");
        let (r, delta) = (15e-6, 1e-7);
        sim.add_sphere(
            DVec3::ZERO,
            DVec3::new(0.0, 0.01, 0.0),
            DVec3::new(0.0, 500.0, 20.0),
            r,
            0,
        )
        .expect("sphere");
        sim.add_sphere(DVec3::new(2.0 * r - delta, 0.0, 0.0), DVec3::ZERO, DVec3::ZERO, r, 0)
            .expect("sphere");
        sim.prepare().expect("prepare");
        let e = &sim.elements;
        let (i, j) = if e.pos[0].x == 0.0 { (0, 1) } else { (1, 0) };
        let (wi, wj) = (e.wrench[i], e.wrench[j]);
        let p = sim.pairs.get(0, 0);
        let r_eff = 0.5 * r;
        let f_el = 4.0 / 3.0 * p.e_star * r_eff.sqrt() * delta.powf(1.5);
        // ω_i − ω_j = (0, 500, 20) with n = x̂: its tangential part is (0, 500, 20).
        let w_t = DVec3::new(0.0, 500.0, 20.0);
        let rolling = -w_t.normalize() * (p.rolling_friction * f_el * r_eff);
        let half_diff = 0.5 * (wi.torque - wj.torque);
        assert!(
            (half_diff - rolling).length() <= 1e-9 * rolling.length(),
            "rolling couple on i {half_diff} against {rolling}"
        );
        let n = DVec3::X;
        let f_t = wi.force - n * n.dot(wi.force);
        assert!(f_t.length() > 0.0, "the spin and slide give a tangential force");
        let levers = 2.0 * (n * (r - 0.5 * delta)).cross(f_t);
        assert!(
            (wi.torque + wj.torque - levers).length() <= 1e-9 * levers.length(),
            "lever torques {} against {levers}",
            wi.torque + wj.torque
        );
        assert_eq!(wi.force, -wj.force, "equal and opposite forces");
    }
}

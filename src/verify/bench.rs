//! `spreadscope bench settle`: the throughput case of issue #2.
//!
//! N PA12 spheres (diameters uniform in 30–70 µm) on a jittered simple-cubic lattice of
//! spacing 72 µm over a square periodic x–y footprint of round(√(N/10)) cells a side, lowest
//! plane at z = 36.5 µm, all moving down at 0.2 m/s onto a substrate of the same material
//! and friction; Δt = 0.2 Δt_R for R = 15 µm.
//!
//! With `--fibre-mass-fraction F`, carbon fibres (D_f = 10 µm, lengths uniform in
//! 40–180 µm, elements spaced D_f/2, orientations uniform on the sphere) are added until
//! they hold the fraction F of the total mass, on a jittered lattice of 190 µm cells above
//! the spheres; the time step then follows the fibre elements (0.2 Δt_R for R = 5 µm, CF).

use crate::contact::ContactModel;
use crate::error::SimError;
use crate::material::{rayleigh_time_step, Material, WallMaterial};
use crate::rng::Rng;
use crate::sim::{SimConfig, Simulation};
use crate::walls::WallShape;
use glam::DVec3;
use serde::Serialize;
use std::time::Instant;

/// Parameters of the settle benchmark.
#[derive(Clone, Debug)]
pub struct SettleCase {
    /// Number of PA12 spheres.
    pub n: usize,
    /// Worker threads.
    pub threads: usize,
    /// JKR cohesion on (W = 0.38 mJ/m², simulated) between particles and with the substrate.
    pub cohesion: bool,
    /// Random velocity added to the 0.2 m/s fall, per component (m/s); 0 in the benchmark.
    pub velocity_jitter_m_s: f64,
    /// Seed of the lattice jitter and diameters.
    pub seed: u64,
    /// Fraction of the total mass in carbon fibres (0: spheres only; 0.3: the paper's mix).
    pub fibre_mass_fraction: f64,
    /// See [`SimConfig::min_work_per_thread`].
    pub min_work_per_thread: u64,
}

/// SPEC §2's simulated carbon fibre (E = 2.3 GPa).
pub fn cf_default() -> Material {
    Material {
        density_kg_m3: 1760.0,
        youngs_modulus_pa: 2.3e9,
        poisson_ratio: 0.3,
        restitution: 0.5,
        friction: 0.45,
        rolling_friction: 0.01,
        work_of_adhesion_j_m2: 0.32e-3,
    }
}

/// Fibre diameter D_f (m).
pub const FIBRE_DIAMETER_M: f64 = 10e-6;
/// Lattice cell of the fibres (m): the longest fibre plus a diameter.
const FIBRE_CELL_M: f64 = 190e-6;

/// SPEC §2's simulated PA12.
pub fn pa12_default() -> Material {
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

/// Lattice spacing of the case (m).
pub const SPACING_M: f64 = 72e-6;

impl SettleCase {
    /// Builds the simulation of the case.
    pub fn build(&self) -> Result<Simulation, SimError> {
        if self.n == 0 {
            return Err(SimError::invalid("--n", "must be at least 1"));
        }
        crate::error::check_range("--fibre-mass-fraction", self.fibre_mass_fraction, 0.0, 0.95, "")?;
        let pa12 = pa12_default();
        let cf = cf_default();
        let with_fibres = self.fibre_mass_fraction > 0.0;
        let side = (((self.n as f64) / 10.0).sqrt().round() as usize).max(3);
        let len = (side as f64 * SPACING_M).max(if with_fibres { 2.0 * FIBRE_CELL_M } else { 0.0 });
        let dt = if with_fibres {
            rayleigh_time_step(0.5 * FIBRE_DIAMETER_M, &cf)
        } else {
            rayleigh_time_step(15e-6, &pa12)
        };
        let cfg = SimConfig {
            dt_s: 0.2 * dt,
            gravity_m_s2: DVec3::new(0.0, 0.0, -9.81),
            model: ContactModel {
                cohesion: self.cohesion,
                rolling: true,
                clip_normal: false,
            },
            periodic: [true, true, false],
            box_lo_m: DVec3::ZERO,
            box_len_m: DVec3::new(len, len, 1.0),
            skin_m: if with_fibres { 1e-6 } else { 3e-6 },
            threads: self.threads,
            min_work_per_thread: self.min_work_per_thread,
        };
        let mut sim = Simulation::new(cfg, vec![pa12, cf], &[(0, 1, 0.4)])?;
        let wall = WallMaterial {
            material: pa12,
            friction_factor: 1.0,
            work_of_adhesion_j_m2: if self.cohesion { pa12.work_of_adhesion_j_m2 } else { 0.0 },
        };
        sim.add_wall(WallShape::Substrate, wall)?;
        let mut rng = Rng::new(self.seed);
        for k in 0..self.n {
            let (ix, iy, iz) = (k % side, (k / side) % side, k / (side * side));
            let d = rng.range(30e-6, 70e-6);
            let slack = 0.5 * (SPACING_M - d);
            let jitter = DVec3::new(
                rng.range(-slack, slack),
                rng.range(-slack, slack),
                rng.range(-slack, slack),
            );
            let centre = DVec3::new(
                (ix as f64 + 0.5) * SPACING_M,
                (iy as f64 + 0.5) * SPACING_M,
                36.5e-6 + iz as f64 * SPACING_M,
            );
            let j = self.velocity_jitter_m_s;
            let vel = DVec3::new(rng.range(-j, j), rng.range(-j, j), -0.2 + rng.range(-j, j));
            sim.add_sphere(centre + jitter, vel, DVec3::ZERO, 0.5 * d, 0)?;
        }
        if with_fibres {
            let sphere_mass: f64 = sim.elements.mass.iter().sum();
            let target = sphere_mass * self.fibre_mass_fraction / (1.0 - self.fibre_mass_fraction);
            let z0 = 36.5e-6 + (self.n.div_ceil(side * side)) as f64 * SPACING_M + 0.5 * FIBRE_CELL_M;
            let cells = ((len / FIBRE_CELL_M).floor() as usize).max(1);
            let cell = len / cells as f64;
            let (mut fibre_mass, mut k) = (0.0, 0usize);
            let spacing = 0.5 * FIBRE_DIAMETER_M;
            while fibre_mass < target {
                let (ix, iy, iz) = (k % cells, (k / cells) % cells, k / (cells * cells));
                let length = rng.range(40e-6, 180e-6);
                let n = crate::bodies::inertia::elements_for_length(length, FIBRE_DIAMETER_M, spacing);
                let span = (n - 1) as f64 * spacing + FIBRE_DIAMETER_M;
                let slack = 0.5 * (cell.min(FIBRE_CELL_M) - span).max(0.0);
                let c = DVec3::new(
                    (ix as f64 + 0.5) * cell,
                    (iy as f64 + 0.5) * cell,
                    z0 + iz as f64 * FIBRE_CELL_M,
                ) + DVec3::new(
                    rng.range(-slack, slack),
                    rng.range(-slack, slack),
                    rng.range(-slack, slack),
                );
                let j = self.velocity_jitter_m_s;
                let vel = DVec3::new(rng.range(-j, j), rng.range(-j, j), -0.2 + rng.range(-j, j));
                let axis = rng.unit_vector();
                let b = sim.add_fibre(c, axis, vel, DVec3::ZERO, n, 0.5 * FIBRE_DIAMETER_M, spacing, 1)?;
                fibre_mass += sim.fibres.mass[b as usize];
                k += 1;
            }
        }
        sim.prepare()?;
        Ok(sim)
    }
}

/// What `bench settle --json` prints (INTERFACE.md), plus memory figures.
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    /// Elements simulated.
    pub elements: usize,
    /// Steps timed.
    pub steps: u64,
    /// Threads of the pool.
    pub threads: usize,
    /// Threads the steps ran on at the end (fewer than `threads` when each would get less
    /// than `--min-work-per-thread`).
    pub threads_used: usize,
    /// Wall-clock time of the timed steps (s).
    pub wall_s: f64,
    /// elements × steps / wall_s.
    pub element_steps_per_s: f64,
    /// 2 × particle–particle contacts / elements at the end (walls excluded).
    pub contacts_per_element: f64,
    /// Neighbour-list entries (pairs within r_i + r_j + skin, walls excluded) / elements at
    /// the end: what the force pass tests each step.
    pub neighbour_pairs_per_element: f64,
    /// Height of the centre of mass at the end (m).
    pub centre_of_mass_z_m: f64,
    /// Heap bytes per element held by state, neighbour lists and history at the end.
    pub heap_bytes_per_element: f64,
    /// Neighbour-list builds during the timed steps.
    pub neighbour_builds: u64,
    /// Simulated time step (s).
    pub dt_s: f64,
    /// Fibres in the case.
    pub fibres: usize,
    /// Total powder mass (kg), for the cost per unit of powder mass.
    pub powder_mass_kg: f64,
    /// Where the time went.
    pub timings: crate::sim::Timings,
    /// The first and second half of the steps, timed apart (INTERFACE.md `phases`).
    pub phases: BenchPhases,
}

/// A settle run's two halves, as the LIGGGHTS harness splits them.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct BenchPhases {
    /// The first half of the steps (the pour: spheres falling, few contacts).
    pub pour: BenchHalf,
    /// The second half (the bed forming and dense: 1–2 contacts per element at its end on
    /// the 60 000-step case), the work a pile and a roller pass do.
    pub dense: BenchHalf,
}

/// One half of a settle run's timed steps (`bench settle --json`: `pour`, `dense`).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct BenchHalf {
    /// Steps in this half.
    pub steps: u64,
    /// Wall-clock time of these steps (s).
    pub wall_s: f64,
    /// elements × steps / wall_s.
    pub element_steps_per_s: f64,
    /// 2 × particle–particle contacts / elements at the end of the half.
    pub contacts_per_element: f64,
    /// Neighbour-list builds during the half.
    pub neighbour_builds: u64,
    /// Where the half's time went.
    pub timings: crate::sim::Timings,
}

/// Runs `steps` steps of the case and times them (the build is not timed).
pub fn run_settle(
    case: &SettleCase,
    steps: u64,
    mut progress: impl FnMut(u64) + Send,
) -> Result<BenchResult, SimError> {
    let mut sim = case.build()?;
    let builds0 = sim.neighbours().builds;
    sim.timings = Default::default();
    // Each half's steps in one hand-over to the pool (as `Simulation::run`), not one per
    // step: a hand-over wakes a pool thread and costs tens of µs on a busy machine.
    progress(0);
    let mut s = 0u64;
    let mut halves = [BenchHalf::default(); 2];
    let first = steps / 2;
    let mut t_half = Instant::now();
    for (k, half_steps) in [first, steps - first].into_iter().enumerate() {
        let builds = sim.neighbours().builds;
        let timings = sim.timings;
        sim.run_with(half_steps, |_| {
            s += 1;
            if s.is_multiple_of(64) {
                progress(s);
            }
            true
        })?;
        let wall = t_half.elapsed().as_secs_f64();
        let n = sim.elements.len().max(1) as f64;
        halves[k] = BenchHalf {
            steps: half_steps,
            wall_s: wall,
            element_steps_per_s: n * half_steps as f64 / wall.max(1e-12),
            contacts_per_element: 2.0 * sim.contact_count() as f64 / n,
            neighbour_builds: sim.neighbours().builds - builds,
            timings: sim.timings.minus(&timings),
        };
        // The count between the halves is not timed, in either half or the whole.
        t_half = Instant::now();
    }
    let wall_s = halves[0].wall_s + halves[1].wall_s;
    let n = sim.elements.len();
    let contacts = sim.contact_count();
    let e = &sim.elements;
    let (mut mz, mut m) = (0.0, 0.0);
    for i in 0..n {
        if e.body[i] == crate::particles::NO_BODY {
            mz += e.mass[i] * e.pos[i].z;
            m += e.mass[i];
        }
    }
    for b in 0..sim.fibres.len() {
        mz += sim.fibres.mass[b] * sim.fibres.com[b].z;
        m += sim.fibres.mass[b];
    }
    Ok(BenchResult {
        elements: n,
        steps,
        threads: sim.threads(),
        wall_s,
        element_steps_per_s: n as f64 * steps as f64 / wall_s.max(1e-12),
        threads_used: sim.active_threads(),
        contacts_per_element: 2.0 * contacts as f64 / n.max(1) as f64,
        neighbour_pairs_per_element: sim.neighbours().len() as f64 / n.max(1) as f64,
        centre_of_mass_z_m: if m > 0.0 { mz / m } else { 0.0 },
        heap_bytes_per_element: sim.heap_bytes() as f64 / n.max(1) as f64,
        neighbour_builds: sim.neighbours().builds - builds0,
        dt_s: sim.cfg.dt_s,
        fibres: sim.fibres.len(),
        powder_mass_kg: m,
        timings: sim.timings,
        phases: BenchPhases {
            pour: halves[0],
            dense: halves[1],
        },
    })
}

/// Writes the case's initial state as a LAMMPS/LIGGGHTS data file (atom_style granular:
/// id type diameter density x y z, SI units), so an established code can run the same case
/// beside spreadscope (`benches/liggghts_settle.sh`). Spheres only.
pub fn write_lammps_data(sim: &Simulation, path: &std::path::Path) -> Result<(), SimError> {
    use std::fmt::Write as _;
    let e = &sim.elements;
    let len = sim.cfg.box_len_m;
    let top = e.pos.iter().map(|p| p.z).fold(0.0, f64::max) + 1e-3;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "spreadscope bench settle case\n\n{} atoms\n1 atom types\n",
        e.len()
    );
    let _ = writeln!(
        out,
        "0 {:.9e} xlo xhi\n0 {:.9e} ylo yhi\n0 {:.9e} zlo zhi\n\nAtoms\n",
        len.x, len.y, top
    );
    let mut idx: Vec<usize> = (0..e.len()).collect();
    idx.sort_by_key(|&i| e.tag[i]);
    for (k, &i) in idx.iter().enumerate() {
        let rho = sim.species()[e.material[i] as usize].density_kg_m3;
        let p = e.pos[i];
        let _ = writeln!(
            out,
            "{} 1 {:.9e} {} {:.9e} {:.9e} {:.9e}",
            k + 1,
            2.0 * e.radius[i],
            rho,
            p.x,
            p.y,
            p.z
        );
    }
    std::fs::write(path, out).map_err(|source| SimError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// What `bench spread` measured: `ms` of simulated roller pass from a settled pile.
#[derive(Clone, Debug, Serialize)]
pub struct SpreadBench {
    /// Elements at the end.
    pub elements: usize,
    /// Steps timed.
    pub steps: u64,
    /// Threads of the pool.
    pub threads: usize,
    /// Threads the steps ran on at the end (see `physics.min_work_per_thread`).
    pub threads_used: usize,
    /// Wall time of the pass (s), measurements included.
    pub wall_s: f64,
    /// Simulated time (ms).
    pub simulated_ms: f64,
    /// Simulated ms per wall s.
    pub sim_ms_per_wall_s: f64,
    /// Element-steps of integrated (not frozen, not fixed) elements per wall s.
    pub element_steps_per_s: f64,
    /// Element-steps of every element per wall s (frozen ones included).
    pub all_element_steps_per_s: f64,
    /// 2 × particle–particle contacts / elements at the end.
    pub contacts_per_element: f64,
    /// Δt (s).
    pub dt_s: f64,
    /// Where the wall time went (s): neighbour builds, the force pass, the rest of the
    /// integration, and measurements with everything else.
    pub timings: SpreadTimings,
    /// Wall time to generate and settle the pile, when it was not loaded (s).
    pub settle_wall_s: Option<f64>,
}

/// The split of [`SpreadBench::wall_s`].
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SpreadTimings {
    /// Neighbour-list builds.
    pub neighbour_builds_s: f64,
    /// The force pass.
    pub contact_forces_s: f64,
    /// The rest of the integration.
    pub integration_s: f64,
    /// Sampling, freezing, removal and everything else.
    pub measurements_and_rest_s: f64,
    /// Of `measurements_and_rest_s`, the measurements alone: the watchdog, sampling,
    /// freezing, removal (the rest is the step's own untimed work and the loop).
    pub measurements_s: f64,
    /// `measurements_s` / wall time.
    pub measurements_fraction: f64,
}

/// Times `ms` of the roller pass of `run` (which must have finished settling), or up to the
/// end of the pass if that comes first.
pub fn run_spread(
    run: &mut crate::spread::SpreadRun,
    ms: f64,
    settle_wall_s: Option<f64>,
    mut progress: impl FnMut(f64),
) -> Result<SpreadBench, SimError> {
    use crate::spread::Stage;
    if !(ms.is_finite() && ms > 0.0) {
        return Err(SimError::invalid(
            "--ms",
            format!("{ms} must be a positive number of ms"),
        ));
    }
    let t_end = run.sim.time_s + ms * 1e-3;
    let (steps0, es0, active0, sim_t0) = (run.steps, run.element_steps, run.active_element_steps, run.sim.time_s);
    let timings0 = run.sim.timings;
    let measure0 = run.measure_s;
    let start = Instant::now();
    while run.stage != Stage::Done && run.sim.time_s < t_end {
        let left = ((t_end - run.sim.time_s) / run.sim.cfg.dt_s).ceil().max(1.0) as u64;
        run.advance(left.min(2000))?;
        progress((run.sim.time_s - sim_t0) / (ms * 1e-3));
    }
    let wall_s = start.elapsed().as_secs_f64();
    let t = run.sim.timings;
    let (rb, fo, it) = (
        t.rebuild_s - timings0.rebuild_s,
        t.forces_s - timings0.forces_s,
        t.integrate_s - timings0.integrate_s,
    );
    let n = run.sim.elements().len();
    let simulated_ms = (run.sim.time_s - sim_t0) * 1e3;
    Ok(SpreadBench {
        elements: n,
        steps: run.steps - steps0,
        threads: run.sim.threads(),
        threads_used: run.sim.active_threads(),
        wall_s,
        simulated_ms,
        sim_ms_per_wall_s: simulated_ms / wall_s.max(1e-12),
        element_steps_per_s: (run.active_element_steps - active0) / wall_s.max(1e-12),
        all_element_steps_per_s: (run.element_steps - es0) / wall_s.max(1e-12),
        contacts_per_element: 2.0 * run.sim.contact_count() as f64 / n.max(1) as f64,
        dt_s: run.sim.cfg.dt_s,
        timings: SpreadTimings {
            neighbour_builds_s: rb,
            contact_forces_s: fo,
            integration_s: it,
            measurements_and_rest_s: (wall_s - rb - fo - it).max(0.0),
            measurements_s: run.measure_s - measure0,
            measurements_fraction: (run.measure_s - measure0) / wall_s.max(1e-12),
        },
        settle_wall_s,
    })
}

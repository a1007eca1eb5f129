//! The simulation: elements, walls, neighbour lists, the rayon pool and the time loop.
//!
//! Integration is velocity Verlet (kick–drift–kick): v ← v + ½Δt a_n; x ← x + Δt v; forces
//! at the new positions; v ← v + ½Δt a_{n+1}. It is second order and symplectic for the
//! conservative part of the laws. The dashpots and rolling resistance see the velocity
//! predicted to the end of the step, v_{n+½} + ½Δt a_n, not the half-step velocity: with
//! the half-step velocity the damping lags by ½Δt and the restitution of e = 0.1 came out
//! 18 % low at the default step. The tangential spring grows by the half-step slip (the
//! midpoint rule, as positions do); with the predicted slip it was first order.

mod energy;
pub(crate) mod forces;
mod health;
mod integrate;
mod manage;
mod report;
mod snapshot;
mod team;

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

    /// Adds a wall (before the first step). Returns its index.
    pub fn add_wall(&mut self, shape: WallShape, material: WallMaterial) -> Result<usize, SimError> {
        if !self.elements.is_empty() {
            return Err(SimError::invalid("walls", "walls must be added before elements"));
        }
        material.validate(&format!("walls[{}]", self.walls.len()))?;
        let params = material.pair_params(&self.species);
        self.walls.push((shape, params));
        self.wall_materials.push(material);
        self.ready = false;
        Ok(self.walls.len() - 1)
    }

    /// The shape of wall `k` (e.g. to move the roller).
    pub fn wall_shape(&self, k: usize) -> Option<&WallShape> {
        self.walls.get(k).map(|w| &w.0)
    }

    /// Mutable shape of wall `k`.
    pub fn wall_shape_mut(&mut self, k: usize) -> Option<&mut WallShape> {
        self.walls.get_mut(k).map(|w| &mut w.0)
    }

    /// Adds a free sphere; returns its stable tag.
    pub fn add_sphere(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        omega: DVec3,
        radius: f64,
        species: u16,
    ) -> Result<u32, SimError> {
        let m = self.sphere_material(radius, species, pos)?;
        let mass = m.density_kg_m3 * 4.0 / 3.0 * PI * radius.powi(3);
        let inertia = 0.4 * mass * radius * radius;
        Ok(self.push_element(
            pos,
            vel,
            omega,
            radius,
            mass,
            1.0 / mass,
            1.0 / inertia,
            species,
            NO_BODY,
        ))
    }

    /// Adds a fixed sphere (a contact partner that never moves, e.g. a frozen substrate layer).
    pub fn add_fixed_sphere(&mut self, pos: DVec3, radius: f64, species: u16) -> Result<u32, SimError> {
        self.sphere_material(radius, species, pos)?;
        Ok(self.push_element(
            pos,
            DVec3::ZERO,
            DVec3::ZERO,
            radius,
            f64::INFINITY,
            0.0,
            0.0,
            species,
            NO_BODY,
        ))
    }

    /// Adds a rigid fibre of `n` elements of radius `radius` with centre spacing `spacing`,
    /// centred at `com` along `axis_dir`; returns its index (the elements' `body`).
    #[allow(clippy::too_many_arguments)]
    pub fn add_fibre(
        &mut self,
        com: DVec3,
        axis_dir: DVec3,
        vel: DVec3,
        omega: DVec3,
        n: usize,
        radius: f64,
        spacing: f64,
        species: u16,
    ) -> Result<u32, SimError> {
        let m = self.sphere_material(radius, species, com)?;
        crate::error::check_positive("fibre.spacing_m", spacing, "m")?;
        if n == 0 || n > 100_000 {
            return Err(SimError::invalid(
                "fibre.elements",
                format!("{n} must be in 1..=100000"),
            ));
        }
        let len = axis_dir.length();
        if !(len.is_finite() && len > 0.0) {
            return Err(SimError::invalid("fibre.axis", "must be a finite non-zero vector"));
        }
        let a = axis_dir / len;
        let props = union_properties(n, radius, spacing);
        let mass = m.density_kg_m3 * props.volume_m3;
        let (i1, i3) = (m.density_kg_m3 * props.transverse_m5, m.density_kg_m3 * props.axial_m5);
        let q = glam::DQuat::from_rotation_arc(DVec3::Z, a);
        let b = self.fibres.len() as u32;
        let f = &mut self.fibres;
        let l = {
            // L = I ω with I = I₁(1 − aaᵀ) + I₃ aaᵀ.
            let w_ax = a * omega.dot(a);
            (omega - w_ax) * i1 + w_ax * i3
        };
        f.com.push(com);
        f.vel.push(vel);
        f.ang_mom.push(l);
        f.omega.push(crate::bodies::omega_of(l, q, i1, i3));
        f.quat.push(q);
        f.mass.push(mass);
        f.inertia_transverse.push(i1);
        f.inertia_axial.push(i3);
        f.first.push(self.elements.len() as u32);
        f.count.push(n as u32);
        f.wrench.push(Default::default());
        f.vel_pred.push(vel);
        f.omega_pred.push(omega);
        f.ang_mom_pred.push(l);
        f.damping_rate.push([0.0; 3]);
        f.half_extent_m.push(0.5 * (n as f64 - 1.0) * spacing);
        f.frozen.push(false);
        for k in 0..n {
            let off = (k as f64 - 0.5 * (n as f64 - 1.0)) * spacing;
            let r = a * off;
            self.push_element(
                com + r,
                vel + omega.cross(r),
                omega,
                radius,
                mass,
                0.0,
                1.0 / i3,
                species,
                b,
            );
            if let Some(o) = self.elements.axial_offset_m.last_mut() {
                *o = off;
            }
        }
        Ok(b)
    }

    fn sphere_material(&self, radius: f64, species: u16, pos: DVec3) -> Result<Material, SimError> {
        crate::error::check_positive("element.radius_m", radius, "m")?;
        if !pos.is_finite() {
            return Err(SimError::invalid("element.position_m", "must be finite"));
        }
        self.species.get(species as usize).copied().ok_or_else(|| {
            SimError::invalid(
                "element.species",
                format!("{species} is not one of the {} species", self.species.len()),
            )
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn push_element(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        omega: DVec3,
        radius: f64,
        mass: f64,
        inv_mass: f64,
        inv_inertia: f64,
        species: u16,
        body: u32,
    ) -> u32 {
        let tag = self.next_tag;
        self.next_tag += 1;
        self.elements.push(
            pos,
            vel,
            omega,
            radius,
            mass,
            inv_mass,
            inv_inertia,
            species,
            tag,
            body,
            self.walls.len(),
        );
        self.ready = false;
        tag
    }

    /// Index of the element with stable tag `tag`, if present.
    pub fn index_of(&mut self, tag: u32) -> Option<usize> {
        if !self.ready {
            self.prepare().ok()?;
        }
        self.tag_index
            .get(tag as usize)
            .copied()
            .filter(|&i| i != u32::MAX)
            .map(|i| i as usize)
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

    /// True when the neighbour lists describe the elements present. Between a removal and the
    /// next step (or before the first) they do not: the read-only reports (energies,
    /// overlaps, contacts, the watchdog) then leave the pairs out instead of indexing stale
    /// lists.
    pub(crate) fn lists_current(&self) -> bool {
        self.nl.pending.is_none() && self.nl.row_start.len() == self.elements.len() + 1
    }

    /// Sorts elements, builds neighbour lists and computes the initial forces.
    pub fn prepare(&mut self) -> Result<(), SimError> {
        let pool = self.pool.clone();
        pool.install(|| self.prepare_in_pool())
    }

    fn prepare_in_pool(&mut self) -> Result<(), SimError> {
        self.next_drift = None;
        let range = 2.0 * self.max_radius() + self.cfg.skin_m;
        let longest = self.fibres.half_extent_m.iter().copied().fold(0.0, f64::max);
        // Unique minimum images need two interaction ranges; a fibre must not reach its own
        // image: the longest fibre (2·half extent + D) + D + skin (SPEC §6).
        let e = &self.elements;
        let fibre_d = 2.0
            * (0..e.len())
                .filter(|&i| e.body[i] != NO_BODY)
                .map(|i| e.radius[i])
                .fold(0.0, f64::max);
        let need = (2.0 * range).max(2.0 * longest + 2.0 * fibre_d + self.cfg.skin_m);
        for a in 0..3 {
            if self.cfg.periodic[a] && self.cfg.box_len_m[a] < need && !self.elements.is_empty() {
                return Err(SimError::invalid(
                    format!("domain.periodic_length[{a}]"),
                    format!(
                        "{:.6e} m is too short: it must be at least {:.6e} m (twice the interaction range, and the longest fibre + its diameter + the skin) so that no element meets its own periodic image",
                        self.cfg.box_len_m[a], need
                    ),
                ));
            }
        }
        sync_fibre_elements(&mut self.elements, &self.fibres, true);
        // Timed as a build: mid-run, every freeze or wake of the active region and every
        // removal ends in one.
        let t = std::time::Instant::now();
        self.rebuild();
        self.timings.rebuild_s += t.elapsed().as_secs_f64();
        // Forces are computed here only before the first step: mid-run (after freezing or
        // removal) the last step's forces stand, since evaluating the laws again would add
        // a second Δt of slip to every tangential spring.
        if self.steps == 0 {
            self.compute_forces(true, false);
            let e = &self.elements;
            self.fibres.gather(e.loads(&self.fibre_damping));
            self.wall_work_j = vec![0.0; self.walls.len()];
            self.initial_energy_j = self.energies().total();
        }
        self.ready = true;
        Ok(())
    }

    pub(crate) fn space(&self) -> Space {
        Space {
            lo: self.cfg.box_lo_m,
            len: self.cfg.box_len_m,
            periodic: self.cfg.periodic,
        }
    }

    /// Wraps periodic coordinates, re-sorts elements by slab and cell, rebuilds the list.
    fn rebuild(&mut self) {
        let space = self.space();
        let n = self.elements.len();
        let wrap = |p: &mut DVec3| {
            for a in 0..3 {
                if space.periodic[a] {
                    p[a] = crate::neighbours::grid::wrap_coordinate(p[a], space.lo[a], space.len[a]);
                }
            }
        };
        let e = &mut self.elements;
        for (p, b) in e.pos.iter_mut().zip(&e.body) {
            if *b == NO_BODY {
                wrap(p);
            }
        }
        self.fibres.com.iter_mut().for_each(wrap);
        sync_fibre_elements(e, &self.fibres, false);
        let fibres = &self.fibres;
        let reference = |i: usize| {
            if e.body[i] == NO_BODY {
                e.pos[i]
            } else {
                fibres.com[e.body[i] as usize]
            }
        };
        let extent = fibres.half_extent_m.iter().copied().fold(0.0, f64::max);
        let range = 2.0 * e.radius.iter().copied().fold(0.0, f64::max) + self.cfg.skin_m;
        // A slab is one interaction range plus both bodies' extents wide, so that every pair
        // joins the same or adjacent slabs even though bodies are placed by their centre.
        let width = (range + 2.0 * extent).max(1e-12);
        let (x0, slabs) = if space.periodic[0] {
            let mut s = ((space.len.x / width).floor() as usize).max(1);
            if s > 1 && s % 2 == 1 {
                s -= 1;
            }
            (space.lo.x, s)
        } else {
            let (lo, hi) = (0..n).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), i| {
                let x = reference(i).x;
                (l.min(x), h.max(x))
            });
            if n == 0 {
                (0.0, 1)
            } else {
                (lo, (((hi - lo) / width).floor() as usize + 1).max(1))
            }
        };
        let slab_w = if space.periodic[0] {
            space.len.x / slabs as f64
        } else {
            width
        };
        use crate::neighbours::grid::floor_i64;
        let slab_of = |x: f64| (floor_i64((x - x0) / slab_w).max(0) as usize).min(slabs - 1) as u32;
        // Locality key inside a slab: a coarse cell of the interaction range, y-major.
        let cell_key = |p: DVec3| {
            let cy = (floor_i64(p.y / width) & 0xFFFFF) as u64;
            let cz = (floor_i64(p.z / width) & 0xFFFFF) as u64;
            let cx = (floor_i64(p.x / width) & 0xFFFFF) as u64;
            (cy << 40) | (cz << 20) | cx
        };
        // Bodies stay contiguous and in axial (tag) order: group by body, then tag.
        let mut order: Vec<(u32, u64, u64, u32, u32)> = (0..n)
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| {
                let p = reference(i);
                let group = if e.body[i] == NO_BODY {
                    e.tag[i] as u64
                } else {
                    (1 << 32) | e.body[i] as u64
                };
                (slab_of(p.x), cell_key(p), group, e.tag[i], i as u32)
            })
            .collect();
        order.par_sort_unstable();
        let perm: Vec<u32> = order.iter().map(|o| o.4).collect();
        let slab: Vec<u32> = order.iter().map(|o| o.0).collect();
        let old_tags = e.tag.clone();
        // History rows are indexed by the old order: map them before permuting.
        e.permute(&perm, self.walls.len());
        let old_tags_of_rows = old_tags;
        self.tag_index = vec![u32::MAX; self.next_tag as usize];
        for (i, &t) in e.tag.iter().enumerate() {
            self.tag_index[t as usize] = i as u32;
        }
        for i in (0..n).rev() {
            if e.body[i] != NO_BODY {
                self.fibres.first[e.body[i] as usize] = i as u32;
            }
        }
        self.movable = (0..n)
            .map(|i| (e.inv_mass[i] > 0.0 || e.body[i] != NO_BODY) && !e.frozen[i])
            .collect();
        let nw = self.walls.len();
        self.wall_touch = if nw == 0 {
            vec![false; n]
        } else {
            e.wall_hist
                .chunks_exact(nw)
                .map(|h| h.iter().any(|h| *h != crate::contact::ContactHistory::default()))
                .collect()
        };
        self.wrench_nonzero = None;
        self.wrench_prev_nonzero = None;
        self.wrench_mark = vec![true; n];
        let fixed: Vec<bool> = self.movable.iter().map(|m| !m).collect();
        let input = BuildInput {
            pos: &e.pos,
            radius: &e.radius,
            tag: &e.tag,
            body: &e.body,
            fixed: &fixed,
            slab: &slab,
            slabs,
            space,
            skin: self.cfg.skin_m,
        };
        let nl = &mut self.nl;
        self.pool.install(|| nl.rebuild(&input, &old_tags_of_rows));
        e.ref_pos.clone_from(&e.pos);
        self.update_team();
    }

    /// Shares the slabs among the pool's threads by work (elements + neighbour pairs), on
    /// fewer threads when the step is too small to split (see [`MIN_WORK_PER_THREAD`]).
    fn update_team(&mut self) {
        let (bounds, rows) = (&self.nl.slab_bounds, &self.nl.row_start);
        if bounds.len() < 2 || rows.len() != self.elements.len() + 1 {
            return;
        }
        let threads = self.pool.current_num_threads();
        self.team = team::Team::balanced(threads, bounds.len() - 1, self.min_work_per_thread, |s| {
            let (a, b) = (bounds[s], bounds[s + 1]);
            (b - a) as u64 + (rows[b] - rows[a]) as u64
        });
        let serial = self.team.owners() == 1;
        self.fibres.serial = serial;
        self.helpers_idle.store(serial, std::sync::atomic::Ordering::Release);
    }

    /// Work (elements + neighbour-list pairs) each thread needs before a step is split for
    /// it ([`MIN_WORK_PER_THREAD`] by default); 0 splits every step over all the threads
    /// the slabs allow (the determinism checks use it). Results do not depend on it.
    pub fn set_min_work_per_thread(&mut self, work: u64) {
        self.min_work_per_thread = work;
        self.update_team();
    }

    /// Slabs of the current neighbour list (the units the threads share; a step splits over
    /// at most half as many threads).
    pub fn slab_count(&self) -> usize {
        self.nl.slab_bounds.len().saturating_sub(1)
    }

    /// Threads the step now runs on (at most [`Simulation::threads`]).
    pub fn active_threads(&self) -> usize {
        self.team.owners()
    }

    /// Computes the step's forces into `wrench` (the wrench before moves to `wrench_prev`).
    /// `stored`: the predicted velocities are the stored ones (before the first step);
    /// otherwise a free sphere's are recomputed from `wrench_prev` as `advance` did.
    fn compute_forces(&mut self, stored: bool, drift: bool) {
        // The whole of it is timed (its set-up clears per-element arrays too).
        let t0 = std::time::Instant::now();
        let shifts = self.space().shift_table();
        let e = &mut self.elements;
        std::mem::swap(&mut e.wrench, &mut e.wrench_prev);
        std::mem::swap(&mut self.wrench_nonzero, &mut self.wrench_prev_nonzero);
        let nonzero = self.wrench_nonzero.take();
        let view = ElementView {
            ref_pos: &e.ref_pos,
            dt: self.cfg.dt_s,
            vel_pred: &e.vel_pred,
            omega_pred: &e.omega_pred,
            fibre_omega_pred: &self.fibres.omega_pred,
            stored,
            wrench_prev: &e.wrench_prev,
            inv_mass: &e.inv_mass,
            body: &e.body,
            movable: &self.movable,
            g: self.cfg.gravity_m_s2,
            half: 0.5 * self.cfg.dt_s,
            radius: &e.radius,
            mass: &e.mass,
            inv_inertia: &e.inv_inertia,
            material: &e.material,
        };
        let pass = PairPass {
            view,
            pairs: &self.pairs,
            model: self.cfg.model,
            dt: self.cfg.dt_s,
            shifts,
            walls: &self.walls,
            margin: self.cfg.skin_m,
            movable: &self.movable,
            drift_limit: 0.25 * self.cfg.skin_m * self.cfg.skin_m,
        };
        let nl = &mut self.nl;
        let n = e.pos.len();
        let wrench = &mut e.wrench;
        let (pos, vel, omega) = (&mut e.pos, &mut e.vel, &mut e.omega);
        let wall_hist = &mut e.wall_hist;
        if self.wall_touch.len() != n {
            self.wall_touch = vec![true; n];
        }
        let wall_touch = &mut self.wall_touch;
        let damping = &mut self.fibre_damping;
        if self.fibres.is_empty() {
            damping.clear();
        } else if damping.len() != n {
            *damping = vec![0.0; n];
        } else {
            damping.fill(0.0);
        }
        // The marks described the buffer now in `wrench_prev`: clear them; the pass sets
        // those of the wrenches it writes.
        let mark = &mut self.wrench_mark;
        // (With the drift fused in, they describe the wrenches it integrates with: each
        // first-phase task clears those of its range after drifting it.)
        match &self.wrench_prev_nonzero {
            _ if drift => debug_assert_eq!(mark.len(), n),
            Some(old) if mark.len() == n => old.iter().for_each(|&k| mark[k as usize] = false),
            _ => *mark = vec![false; n],
        }
        let (loads, written, next_worst) = self.pool.install(|| {
            let arrays = forces::ForceArrays {
                wrench,
                pos,
                vel,
                omega,
                mark,
                damping,
                wall_hist,
                wall_touch,
            };
            let run = forces::PassRun {
                kick: !stored,
                drift,
                team: &self.team,
                nonzero,
            };
            forces::contact_forces(&pass, nl, arrays, run)
        });
        self.next_drift = (!stored).then_some(NextDrift {
            worst: next_worst,
            dt_s: self.cfg.dt_s,
            gravity_m_s2: self.cfg.gravity_m_s2,
        });
        self.wrench_nonzero = Some(written);
        self.wall_force_n = loads.iter().map(|l| l.force).collect();
        self.wall_power_w = loads.iter().map(|l| l.power).collect();
        self.timings.forces_s += t0.elapsed().as_secs_f64();
    }

    /// Advances one time step (all of it inside one hand-over to the simulation's pool).
    pub fn step(&mut self) -> Result<(), SimError> {
        if !self.ready {
            self.prepare()?;
        }
        let pool = self.pool.clone();
        pool.install(|| self.step_in_pool());
        Ok(())
    }

    fn step_in_pool(&mut self) {
        let t_start = std::time::Instant::now();
        let dt = self.cfg.dt_s;
        let g = self.cfg.gravity_m_s2;
        let half = 0.5 * dt;
        let skin_half2 = 0.25 * self.cfg.skin_m * self.cfg.skin_m;
        // The last kick's prediction of the free spheres' drift, if nothing has touched the
        // state or the step since (see `NextDrift`).
        let predicted = self
            .next_drift
            .take()
            .filter(|p| p.dt_s == dt && p.gravity_m_s2 == g && self.wrench_mark.len() == self.elements.len())
            .map(|p| p.worst);
        let e = &mut self.elements;
        let fibres = &mut self.fibres;
        // Fibres and free spheres are integrated independently (disjoint elements), fibres
        // first so that the spheres' drift can wait for the force pass.
        let fibre_worst = if fibres.is_empty() {
            0.0
        } else {
            self.pool.install(|| {
                fibres.advance(g, dt);
                sync_fibre_elements(e, fibres, true)
            })
        };
        // Fused: no rebuild is due, so the force pass drifts the spheres itself, each slab
        // just before its forces. (A pass without slabs has no elements to drift.)
        let fuse =
            predicted.is_some_and(|w| w <= skin_half2) && fibre_worst <= skin_half2 && self.nl.slab_bounds.len() >= 2;
        let mut needs_rebuild = false;
        if !fuse {
            let movable = &self.movable;
            if self.wrench_mark.len() != e.len() {
                self.wrench_mark = vec![true; e.len()];
            }
            let mark = &self.wrench_mark;
            let (team, slab_bounds) = (&self.team, &self.nl.slab_bounds);
            let spheres = self
                .pool
                .install(|| advance(e, movable, mark, g, dt, team, slab_bounds));
            needs_rebuild = spheres.max(fibre_worst) > skin_half2;
        }
        for w in self.walls.iter_mut() {
            if let WallShape::Roller(r) = &mut w.0 {
                r.centre_x_m += r.velocity_m_s.x * dt;
                r.centre_z_m += r.velocity_m_s.z * dt;
                r.angle_rad += r.omega_y_rad_s * dt;
            }
        }
        self.timings.integrate_s += t_start.elapsed().as_secs_f64();
        if needs_rebuild {
            let t = std::time::Instant::now();
            self.rebuild();
            self.timings.rebuild_s += t.elapsed().as_secs_f64();
        }
        let power_before = std::mem::take(&mut self.wall_power_w);
        self.compute_forces(false, fuse);
        self.wall_work_j.resize(self.walls.len(), 0.0);
        for ((w, p0), p1) in self.wall_work_j.iter_mut().zip(&power_before).zip(&self.wall_power_w) {
            *w += 0.5 * (p0 + p1) * dt;
        }
        let t_kick = std::time::Instant::now();
        if !self.fibres.is_empty() {
            // Free spheres were kicked in the force pass; fibres need their whole wrench.
            let e = &mut self.elements;
            let fibres = &mut self.fibres;
            let damping = &self.fibre_damping;
            self.pool.install(|| {
                fibres.gather(e.loads(damping));
                fibres.kick(g, half);
                sync_fibre_velocities(e, fibres);
            });
        }
        self.timings.integrate_s += t_kick.elapsed().as_secs_f64();
        self.time_s += dt;
        self.steps += 1;
    }

    /// Advances `n` steps, all inside one hand-over to the pool.
    pub fn run(&mut self, n: u64) -> Result<(), SimError> {
        self.run_with(n, |_| true).map(|_| ())
    }

    /// Advances up to `max_steps` steps inside one hand-over to the pool, calling `observe`
    /// after each; stops early when it returns false. Returns the steps taken.
    pub fn run_with<F>(&mut self, max_steps: u64, mut observe: F) -> Result<u64, SimError>
    where
        F: FnMut(&mut Simulation) -> bool + Send,
    {
        if !self.ready {
            self.prepare()?;
        }
        let pool = self.pool.clone();
        Ok(pool.install(|| {
            let step_serial = self.helpers_idle.clone();
            keep_team_awake(pool.current_num_threads(), &step_serial, || {
                for k in 0..max_steps {
                    self.step_in_pool();
                    if !observe(self) {
                        return k + 1;
                    }
                }
                max_steps
            })
        }))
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

/// Runs `f` on the calling pool thread while the pool's other threads stay awake.
///
/// A step is a handful of short parallel regions (50–150 µs each at 20 000 elements). Between
/// them rayon's idle workers go to sleep, and waking one costs about as much as a region
/// (futex wake-ups are slow in a virtual machine): with 2 threads every phase ran at the
/// 1-thread speed or below. Here each other thread runs a job that keeps taking pool work
/// (`rayon::yield_now`) and spins briefly when there is none, yielding its core to the OS
/// scheduler between spins so an oversubscribed machine is not starved. Only the schedule
/// changes: the work split and every sum are the same, so results stay bit-identical.
///
/// Spinning helpers take cores from anything else that runs: when the simulations running
/// `run_with` in this process together want more threads than the machine has (tests or
/// sweeps in parallel), the helpers are left out and rayon's own sleeping is kept (two
/// 2-thread runs side by side on 2 cores: 5.0–5.4e7 element-steps/s in total without helpers,
/// 4.5–4.9e7 with them).
fn keep_team_awake<R: Send>(
    threads: usize,
    step_serial: &std::sync::atomic::AtomicBool,
    f: impl FnOnce() -> R + Send,
) -> R {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    /// Threads of the pools now inside `run_with`, over every simulation of the process.
    static BUSY: AtomicUsize = AtomicUsize::new(0);
    struct Busy(usize);
    impl Drop for Busy {
        fn drop(&mut self) {
            BUSY.fetch_sub(self.0, Ordering::AcqRel);
        }
    }
    let before = BUSY.fetch_add(threads, Ordering::AcqRel);
    let _busy = Busy(threads);
    if threads < 2 {
        return f();
    }
    // Read once: the query reads cgroup files, and this runs every few hundred steps.
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |c| c.get()));
    if before + threads > cores {
        return f();
    }
    let done = AtomicBool::new(false);
    let started = AtomicUsize::new(0);
    rayon::scope(|s| {
        for _ in 1..threads {
            s.spawn(|_| {
                started.fetch_add(1, Ordering::AcqRel);
                let mut idle = 0u32;
                while !done.load(Ordering::Acquire) {
                    match rayon::yield_now() {
                        Some(rayon::Yield::Executed) => idle = 0,
                        _ if step_serial.load(Ordering::Acquire) => {
                            // The step runs on one thread: leave the core to others (the
                            // calling thread runs any job not taken, so nothing waits). A
                            // short nap costs the running thread: at 5 000 elements with
                            // 200 µs naps a 2-thread pool ran 10–20 % below 1 thread; with
                            // 2 ms as fast.
                            std::thread::sleep(std::time::Duration::from_millis(2));
                        }
                        _ => {
                            idle += 1;
                            if idle.is_multiple_of(64) {
                                std::thread::yield_now();
                            } else {
                                std::hint::spin_loop();
                            }
                        }
                    }
                }
            });
        }
        // The helpers must be running elsewhere before `f` forks: a helper popped by this
        // thread while it waits inside a join would never return.
        while started.load(Ordering::Acquire) < threads - 1 {
            std::thread::yield_now();
        }
        // Release the helpers also when `f` panics, so the panic reaches the caller.
        struct Release<'a>(&'a AtomicBool);
        impl Drop for Release<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let _release = Release(&done);
        f()
    })
}

/// First half kick and drift of free spheres, fused in one pass: v ← v + ½Δt a_n;
/// x ← x + Δt v. (Their prediction v + ½Δt a_n is recomputed by the force pass from
/// `wrench_prev`, with this arithmetic.) Returns the largest squared displacement since the
/// last neighbour build.
///
/// Chunks go to the thread that owns their first element's slab (`team`, see `team.rs`).
fn advance(
    e: &mut Elements,
    movable: &[bool],
    mark: &[bool],
    g: DVec3,
    dt: f64,
    team: &team::Team,
    slab_bounds: &[usize],
) -> f64 {
    let half = 0.5 * dt;
    // What a +0 wrench gives: (+0·(1/m) + g)·½Δt, and +0 for the angular increment.
    let dv0 = integrate::gravity_increment(g, half);
    let chunks: Vec<_> = e
        .pos
        .chunks_mut(CHUNK)
        .zip(e.vel.chunks_mut(CHUNK))
        .zip(e.omega.chunks_mut(CHUNK))
        .collect();
    let slab_of = |c: usize| slab_bounds.partition_point(|&b| b <= c * CHUNK).saturating_sub(1);
    let queues = team.queues(chunks.len(), slab_of);
    let (body, wrench, inv_mass, inv_inertia, ref_pos) = (&e.body, &e.wrench, &e.inv_mass, &e.inv_inertia, &e.ref_pos);
    team::run_owned(&queues, chunks, |c, ((pos, vel), omega)| {
        let base = c * CHUNK;
        let len = pos.len();
        let r = base..base + len;
        // Same-length slices, so the loop indexes them without bounds checks.
        let (body, movable, wrench) = (&body[r.clone()], &movable[r.clone()], &wrench[r.clone()]);
        let mark = &mark[r.clone()];
        let (inv_mass, inv_inertia, ref_pos) = (&inv_mass[r.clone()], &inv_inertia[r.clone()], &ref_pos[r]);
        let (vel, omega) = (&mut vel[..len], &mut omega[..len]);
        let mut worst: f64 = 0.0;
        for k in 0..len {
            if body[k] != NO_BODY || !movable[k] {
                continue;
            }
            let (dv, dw) = if mark[k] {
                integrate::kick_increment(&wrench[k], inv_mass[k], inv_inertia[k], g, half)
            } else {
                (dv0, DVec3::ZERO)
            };
            let v = vel[k] + dv;
            let w = omega[k] + dw;
            let p = integrate::drift(pos[k], v, dt);
            vel[k] = v;
            omega[k] = w;
            pos[k] = p;
            worst = farther(worst, p.distance_squared(ref_pos[k]));
        }
        worst
    })
    .into_iter()
    .fold(0.0, f64::max)
}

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

/// Writes fibre elements' state from their fibres: position c + a·offset, velocity
/// v + ω × r, angular velocity ω; with `with_pred`, also the predicted velocity (the
/// predicted ω stays the fibre's). Returns the largest squared displacement of a fibre
/// element since the last build.
fn sync_fibre_elements(e: &mut Elements, f: &Fibres, with_pred: bool) -> f64 {
    if f.is_empty() {
        return 0.0;
    }
    let (body, offset, ref_pos) = (&e.body, &e.axial_offset_m, &e.ref_pos);
    e.pos
        .par_chunks_mut(CHUNK)
        .zip(e.vel.par_chunks_mut(CHUNK))
        .zip(e.omega.par_chunks_mut(CHUNK))
        .zip(e.vel_pred.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(if f.serial { usize::MAX } else { 1 })
        .map(|(c, (((pos, vel), omega), vp))| {
            let mut worst: f64 = 0.0;
            fibre_arms(f, body, offset, c * CHUNK, pos.len(), |k, b, r| {
                let i = c * CHUNK + k;
                pos[k] = f.com[b] + r;
                vel[k] = f.vel[b] + f.omega[b].cross(r);
                omega[k] = f.omega[b];
                if with_pred {
                    // (The predicted ω is the fibre's: the force pass reads it there.)
                    vp[k] = f.vel_pred[b] + f.omega_pred[b].cross(r);
                }
                worst = farther(worst, pos[k].distance_squared(ref_pos[i]));
            });
            worst
        })
        .reduce(|| 0.0, f64::max)
}

/// Calls `each(k, b, r)` for the elements of unfrozen fibres among `first..first + len` (k
/// from 0): b their fibre, r = a·offset their arm from its centre of mass. A fibre's elements are
/// contiguous, so its axis a is computed once per run of them.
#[inline]
fn fibre_arms(
    f: &Fibres,
    body: &[u32],
    offset: &[f64],
    first: usize,
    len: usize,
    mut each: impl FnMut(usize, usize, DVec3),
) {
    let (mut last, mut a) = (NO_BODY, DVec3::ZERO);
    for k in 0..len {
        let i = first + k;
        let b = body[i];
        // A frozen fibre's elements hold what a sync would write: their place from the last
        // sync before the freeze (the fibre has not moved since) and zero velocities
        // (`set_frozen` writes them).
        if b == NO_BODY || f.frozen[b as usize] {
            continue;
        }
        if b != last {
            (last, a) = (b, crate::bodies::axis(f.quat[b as usize]));
        }
        each(k, b as usize, a * offset[i]);
    }
}

/// After the fibres' second half kick: writes their elements' velocities and angular
/// velocities only (positions have not changed since `sync_fibre_elements`; the same
/// r = a·offset gives the same bits).
fn sync_fibre_velocities(e: &mut Elements, f: &Fibres) {
    if f.is_empty() {
        return;
    }
    let (body, offset) = (&e.body, &e.axial_offset_m);
    e.vel
        .par_chunks_mut(CHUNK)
        .zip(e.omega.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(if f.serial { usize::MAX } else { 1 })
        .for_each(|(c, (vel, omega))| {
            fibre_arms(f, body, offset, c * CHUNK, vel.len(), |k, b, r| {
                vel[k] = f.vel[b] + f.omega[b].cross(r);
                omega[k] = f.omega[b];
            });
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kick's prediction of the next drift is the displacement that drift gives, to
    /// the bit: after each step, the separate drift pass run on a copy of the state must
    /// return exactly the predicted largest squared displacement. (A prediction off by the
    /// ½Δt² a term would rarely change when the lists are rebuilt, so the rebuild steps
    /// alone would not show it.)
    #[test]
    fn the_kick_predicts_the_next_drift_exactly() {
        let case = crate::bench::SettleCase {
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
}

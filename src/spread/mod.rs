//! The spreading case end to end: powder generation, pile settling, the roller pass, and
//! every measurement of SPEC §7 along the way.
//!
//! Stages: `Settling` (gravity, roller at rest) until the kinetic energy per body falls
//! below the scene's threshold; then the settled pile is captured as a [`PileState`] and the
//! simulation is rebuilt from it, so a run that saved its pile and a run started from that
//! file spread from the same state bit for bit; `Spreading` until the roller's lowest line
//! passes the end of the bed; `Done`.

pub mod checkpoint;
pub mod frame;
pub mod output;
pub mod powder;
pub mod state;
pub mod vtk;

use crate::contact::ContactModel;
use crate::error::SimError;
use crate::material::{rayleigh_time_step, WallMaterial};
use crate::metrics::{coordination, packing, Bins, BodySample, FlowTracker};
use crate::particles::NO_BODY;
use crate::rng::Rng;
use crate::scene::{JamRule, Layout, Scene, TimeStepRule};
use crate::sim::{BodyKind, HealthLimits, Removed, SimConfig, Simulation};
use crate::walls::{Roller, WallShape};
use glam::DVec3;
pub use powder::BodySpec;
pub use state::PileState;

/// Wall indices.
pub const SUBSTRATE: usize = 0;
/// The roller's wall index.
pub const ROLLER: usize = 1;

/// Stage of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Stage {
    /// The pile settles under gravity.
    Settling,
    /// The roller moves.
    Spreading,
    /// The roller has passed the bed.
    Done,
    /// The roller has passed the bed and stopped there; the bed runs on until the step
    /// `until_step` (`roller.rest_after_ms`), then the run is done. (Last, so that the
    /// other stages keep their numbers in a checkpoint.)
    Resting {
        /// The step (`Simulation::steps`) at which the run ends.
        until_step: u64,
    },
}

impl Stage {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Settling => "settling",
            Stage::Spreading => "spreading",
            Stage::Done => "done",
            Stage::Resting { .. } => "resting",
        }
    }
}

/// The bed laid so far must be this many of the largest PA12 diameters long before its
/// packing density is reported in `timeseries.csv`.
pub const MIN_BED_DIAMETERS: f64 = 2.0;

/// One row of `timeseries.csv`.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct TimeRow {
    /// Simulated time (s).
    pub time_s: f64,
    /// Roller lowest-line x (m).
    pub roller_x_m: f64,
    /// Packing density of the bed laid so far (NaN while it is shorter than
    /// [`MIN_BED_DIAMETERS`] large diameters).
    pub packing_density: f64,
    /// Coordination number in the region of interest.
    pub coordination: f64,
    /// Mass flow into the bed over the last interval (kg/s).
    pub mass_flow_kg_s: f64,
    /// Kinetic energy of the powder (J).
    pub kinetic_energy_j: f64,
    /// Particle–particle contacts.
    pub contacts: usize,
}

/// A spreading run.
pub struct SpreadRun {
    /// The scene.
    pub scene: Scene,
    /// Its derived geometry.
    pub layout: Layout,
    /// The simulation.
    pub sim: Simulation,
    /// Current stage.
    pub stage: Stage,
    /// Warnings to show the user (e.g. a large Δt fraction).
    pub warnings: Vec<String>,
    /// The settled pile, captured at the end of settling (or loaded).
    pub pile: Option<PileState>,
    /// Bodies generated: (spheres, fibres, mass kg).
    pub generated: (usize, usize, f64),
    /// Removed so far (left the domain in x).
    pub removed: Removed,
    /// Removed as jammed against a wall or another body under the roller
    /// (`physics.on_wall_jam = "remove"`), and one line per such body (also among the
    /// warnings).
    pub jammed: Removed,
    /// Rows of `timeseries.csv`.
    pub timeseries: Vec<TimeRow>,
    /// Flow and deposition tracking.
    pub flow: FlowTracker,
    /// u_x on the x'–z grid (mass-weighted, time-averaged).
    pub ux_field: Bins,
    /// u_x in the h×h×h boxes along x' in the gap.
    pub profile: Bins,
    /// Height of the bed's reference plane (m): 0 on the plate, the frozen layer's mean top.
    pub z_ref_m: f64,
    threads: usize,
    spread_start_s: f64,
    samples: u64,
    crossed_in_row: f64,
    /// Element-steps taken (for throughput).
    pub element_steps: f64,
    /// Element-steps of integrated (not frozen, not fixed) elements: the work the active
    /// region saves, counted deterministically.
    pub active_element_steps: f64,
    /// Wall time of the measurements between chunks of steps (s): the watchdog, sampling,
    /// freezing, removal and settle checks.
    pub measure_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Where the run came from, for `summary.json` (set by the caller).
    pub provenance: Provenance,
    /// The ParaView time series being written, if any (set by the caller; frames at the
    /// spreading samples once each interval has passed, and at the end).
    pub vtk: Option<vtk::VtkSeries>,
}

/// Where a run came from: written into `summary.json` so that a set of runs can be traced.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// The command line.
    pub command: String,
    /// The `--set` list, in order.
    pub sets: Vec<String>,
    /// The state file the run started from.
    pub from_state: Option<String>,
    /// Its SHA-256 (hex).
    pub from_state_sha256: Option<String>,
    /// Each resumption from a checkpoint (`run --resume`): the step and simulated time it
    /// continued from and its command line.
    #[serde(default)]
    pub resumed: Vec<String>,
}

impl Provenance {
    /// The provenance of a run started from the state file `path` (read again to hash it).
    pub fn from_file(
        command: String,
        sets: Vec<String>,
        path: Option<&std::path::Path>,
    ) -> Result<Provenance, SimError> {
        let (from_state, from_state_sha256) = match path {
            Some(p) => {
                let bytes = std::fs::read(p).map_err(|source| SimError::Io {
                    path: p.display().to_string(),
                    source,
                })?;
                (Some(p.display().to_string()), Some(state::sha256_hex(&bytes)))
            }
            None => (None, None),
        };
        Ok(Provenance {
            command,
            sets,
            from_state,
            from_state_sha256,
            resumed: Vec::new(),
        })
    }
}

impl SpreadRun {
    /// Generates the powder of `scene` and starts settling.
    pub fn generate(scene: Scene, threads: usize) -> Result<SpreadRun, SimError> {
        scene.validate()?;
        let layout = scene.layout()?;
        let species = scene.simulated_species();
        let bodies = powder::generate(&scene, &layout, [species[0].density_kg_m3, species[1].density_kg_m3])?;
        let mut run = SpreadRun::empty(scene, layout, threads)?;
        let (mut ns, mut nf, mut m) = (0, 0, 0.0);
        for b in &bodies {
            match *b {
                BodySpec::Sphere { centre, radius } => {
                    let tag = run.sim.add_sphere(centre, DVec3::ZERO, DVec3::ZERO, radius, 0)?;
                    m += run.sim.elements.mass[tag as usize];
                    ns += 1;
                }
                BodySpec::Fibre {
                    centre,
                    axis,
                    n,
                    radius,
                    spacing,
                } => {
                    let f = run
                        .sim
                        .add_fibre(centre, axis, DVec3::ZERO, DVec3::ZERO, n, radius, spacing, 1)?;
                    m += run.sim.fibres.mass[f as usize];
                    nf += 1;
                }
            }
        }
        run.generated = (ns, nf, m);
        run.finish_setup()?;
        Ok(run)
    }

    /// Starts spreading from a saved pile.
    pub fn from_state(scene: Scene, pile: PileState, threads: usize) -> Result<SpreadRun, SimError> {
        scene.validate()?;
        let layout = scene.layout()?;
        let mut run = SpreadRun::empty(scene, layout, threads)?;
        run.generated = pile.generated;
        run.removed = Removed {
            spheres: pile.removed.0,
            fibres: pile.removed.1,
            mass_kg: pile.removed.2,
            rear_mass_kg: pile.removed_rear_mass_kg,
        };
        pile.restore(&mut run.sim)?;
        run.sim.time_s = pile.time_s;
        run.pile = Some(pile);
        run.finish_setup()?;
        run.start_spreading();
        Ok(run)
    }

    fn empty(scene: Scene, layout: Layout, threads: usize) -> Result<SpreadRun, SimError> {
        let species = scene.simulated_species();
        let p = &scene.physics;
        // Δt from the Rayleigh step of the smallest element of each species present.
        let r_pa12 = 0.5 * scene.powder.pa12_diameter_min_um * 1e-6;
        let mut dt_r = rayleigh_time_step(r_pa12, &species[0]);
        if scene.powder.fibres {
            dt_r = dt_r.min(rayleigh_time_step(
                0.5 * scene.powder.fibre_diameter_um * 1e-6,
                &species[1],
            ));
        }
        let mut warnings = Vec::new();
        if p.time_step == TimeStepRule::Rayleigh && p.dt_fraction > 0.4 {
            warnings.push(format!(
                "physics.dt_fraction = {} is above 0.4: contacts are resolved in few steps and the run may be inaccurate or unstable",
                p.dt_fraction
            ));
        }
        let dt_s = match p.time_step {
            TimeStepRule::Rayleigh => p.dt_fraction * dt_r,
            TimeStepRule::ContactTime => {
                let t_c = scene.shortest_contact_time_s().ok_or_else(|| {
                    SimError::invalid(
                        "physics.impact_speed_m_s",
                        "0 with a roller that neither moves nor turns: give the impact speed the contact-time step is sized for",
                    )
                })?;
                let dt = t_c / p.steps_per_contact;
                if dt > 0.4 * dt_r {
                    warnings.push(format!(
                        "physics.time_step = \"contact_time\" gives Δt = {dt:.3e} s, {:.2} of the Rayleigh step (above 0.4: shear waves are resolved in few steps; the run may be inaccurate or unstable)",
                        dt / dt_r
                    ));
                }
                dt
            }
        };
        let cfg = SimConfig {
            dt_s,
            gravity_m_s2: DVec3::new(0.0, 0.0, -p.gravity_m_s2),
            model: ContactModel {
                cohesion: p.cohesion,
                rolling: p.rolling_resistance,
                clip_normal: p.clip_normal_force,
            },
            periodic: [false, true, false],
            box_lo_m: DVec3::ZERO,
            box_len_m: DVec3::new(1.0, layout.width_m, 1.0),
            skin_m: p.skin_um * 1e-6,
            threads,
            min_work_per_thread: p.min_work_per_thread,
        };
        let mut sim = Simulation::new(cfg, species.to_vec(), &[(0, 1, scene.materials.pair_friction)])?;
        let wall = scene.simulated_wall();
        let substrate_w = scene.substrate.work_of_adhesion_mj_m2 * 1e-3 * scene.work_scale();
        sim.add_wall(
            WallShape::Substrate,
            WallMaterial {
                material: wall,
                friction_factor: scene.substrate.friction_factor,
                work_of_adhesion_j_m2: substrate_w,
            },
        )?;
        let r = scene.roller.radius_mm * 1e-3;
        let mut z_ref = 0.0;
        let mut pending_layer = Vec::new();
        if scene.substrate.kind == crate::scene::SubstrateKind::Particles {
            pending_layer = rough_layer(&scene, &layout);
            z_ref = pending_layer.iter().map(|(_, r)| 2.0 * r).sum::<f64>() / pending_layer.len().max(1) as f64;
        }
        sim.add_wall(
            WallShape::Roller(Roller {
                centre_x_m: layout.roller_x0_m,
                centre_z_m: z_ref + layout.gap_m + r,
                radius_m: r,
                velocity_m_s: DVec3::ZERO,
                omega_y_rad_s: 0.0,
                angle_rad: 0.0,
            }),
            WallMaterial {
                material: wall,
                friction_factor: scene.roller.friction_factor,
                work_of_adhesion_j_m2: 0.0,
            },
        )?;
        for (c, radius) in pending_layer {
            sim.add_fixed_sphere(c, radius, 0)?;
        }
        let o = &scene.output;
        let bin = o.ux_bin_um * 1e-6;
        let (x_lo, x_hi) = (o.roi_x_min_mm * 1e-3, o.roi_x_max_mm * 1e-3);
        let nz = ((layout.gap_m + 2.0 * r).min(1.0e-3) / bin).ceil().max(1.0) as usize;
        let ux_field = Bins::new(
            (x_lo, z_ref),
            (bin, bin),
            ((((x_hi - x_lo) / bin).ceil() as usize).max(1), nz),
        );
        let h = layout.gap_m.max(1e-6);
        let profile = Bins::new((x_lo, z_ref), (h, h), ((((x_hi - x_lo) / h).ceil() as usize).max(1), 1));
        Ok(SpreadRun {
            scene,
            layout,
            sim,
            stage: Stage::Settling,
            warnings,
            pile: None,
            generated: (0, 0, 0.0),
            removed: Removed::default(),
            jammed: Removed::default(),
            timeseries: Vec::new(),
            flow: FlowTracker::default(),
            ux_field,
            profile,
            z_ref_m: z_ref,
            threads,
            spread_start_s: 0.0,
            samples: 0,
            crossed_in_row: 0.0,
            element_steps: 0.0,
            active_element_steps: 0.0,
            measure_s: 0.0,
            steps: 0,
            provenance: Provenance::default(),
            vtk: None,
        })
    }

    fn finish_setup(&mut self) -> Result<(), SimError> {
        self.sim.prepare()
    }

    /// The roller x from which a time series row reports the packing density: the bed
    /// behind the roller (less the margins at both ends) is [`MIN_BED_DIAMETERS`] large
    /// diameters long. Before, `packing_density` is NaN (written empty).
    pub fn packing_reported_from_x_m(&self) -> f64 {
        let l = &self.layout;
        l.bed_x0_m + 2.0 * l.bed_margin_m + MIN_BED_DIAMETERS * self.scene.powder.pa12_diameter_max_um * 1e-6
    }

    /// Roller state (lowest-line x, velocity, ω_y).
    pub fn roller(&self) -> Roller {
        match self.sim.wall_shape(ROLLER) {
            Some(WallShape::Roller(r)) => *r,
            _ => Roller {
                centre_x_m: 0.0,
                centre_z_m: 0.0,
                radius_m: 0.0,
                velocity_m_s: DVec3::ZERO,
                omega_y_rad_s: 0.0,
                angle_rad: 0.0,
            },
        }
    }

    /// Sets the roller's translation speed (mm/s), pattern and |ω| (rad/s) now (explorer);
    /// `none` with |ω| > 0 is refused.
    pub fn set_roller_motion(
        &mut self,
        speed_mm_s: f64,
        pattern: crate::scene::Pattern,
        omega_rad_s: f64,
    ) -> Result<(), SimError> {
        crate::error::check_range("roller.speed_mm_s", speed_mm_s, 0.0, 1e5, "mm/s")?;
        crate::error::check_range("roller.omega_rad_s", omega_rad_s, 0.0, 1e5, "rad/s")?;
        if pattern == crate::scene::Pattern::None && omega_rad_s > 0.0 {
            return Err(SimError::invalid(
                "roller.omega_rad_s",
                "a non-rotating roller needs |ω| = 0",
            ));
        }
        self.scene.roller.speed_mm_s = speed_mm_s;
        self.scene.roller.omega_rad_s = omega_rad_s;
        self.scene.roller.pattern = pattern;
        if self.stage == Stage::Spreading {
            let (v, w) = (self.scene.roller_velocity_m_s(), self.scene.roller_omega_y());
            if let Some(WallShape::Roller(r)) = self.sim.wall_shape_mut(ROLLER) {
                r.velocity_m_s = v;
                r.omega_y_rad_s = w;
            }
        }
        Ok(())
    }

    /// Top of the settled powder (m).
    fn powder_top(&self) -> f64 {
        let e = &self.sim.elements;
        (0..e.len())
            .filter(|&i| e.inv_mass[i] > 0.0 || e.body[i] != NO_BODY)
            .map(|i| e.pos[i].z + e.radius[i])
            .fold(0.0, f64::max)
    }

    fn start_spreading(&mut self) {
        let v = self.scene.roller_velocity_m_s();
        let w = self.scene.roller_omega_y();
        // Move the roller up to the settled pile: its surface just clear of the powder top
        // (or of the pile's rear edge), so it does not travel far over empty substrate.
        let top = self.powder_top().min(self.layout.pile_top_m);
        let rear = {
            let e = &self.sim.elements;
            (0..e.len())
                .filter(|&i| e.inv_mass[i] > 0.0 || e.body[i] != NO_BODY)
                .map(|i| e.pos[i].x - e.radius[i])
                .fold(0.0, f64::min)
        };
        let x0 = (rear - self.scene.roller_front_m(top) - 20e-6).max(self.layout.roller_x0_m);
        if let Some(WallShape::Roller(r)) = self.sim.wall_shape_mut(ROLLER) {
            r.centre_x_m = x0;
            r.velocity_m_s = v;
            r.omega_y_rad_s = w;
        }
        self.stage = Stage::Spreading;
        self.spread_start_s = self.sim.time_s;
    }

    /// Bodies as the metrics see them (fixed substrate particles excluded).
    pub fn body_samples(&self) -> Vec<BodySample> {
        self.sim
            .bodies()
            .into_iter()
            .filter(|b| !matches!(b.kind, BodyKind::Fixed(_)))
            .map(|b| BodySample {
                key: b.key,
                com: b.com,
                vel: b.vel,
                mass: b.mass,
                volume: b.volume,
            })
            .collect()
    }

    /// Body-key pairs of the current particle–particle contacts (fixed particles excluded).
    pub fn contact_body_pairs(&self) -> Vec<(u32, u32)> {
        let e = &self.sim.elements;
        let key = |i: usize| {
            let b = e.body[i];
            if b == NO_BODY {
                e.tag[i]
            } else {
                e.tag[self.sim.fibres.first[b as usize] as usize]
            }
        };
        self.sim
            .contact_records()
            .iter()
            .filter(|c| e.inv_mass[c.elements.0] > 0.0 || e.body[c.elements.0] != NO_BODY)
            .filter(|c| e.inv_mass[c.elements.1] > 0.0 || e.body[c.elements.1] != NO_BODY)
            .map(|c| (key(c.elements.0), key(c.elements.1)))
            .collect()
    }

    /// Advances up to `steps` steps (fewer at a stage change); returns the steps taken.
    pub fn advance(&mut self, steps: u64) -> Result<u64, SimError> {
        if self.stage == Stage::Done {
            return Ok(0);
        }
        let mut taken = 0;
        while taken < steps && self.stage != Stage::Done {
            // Run in chunks up to the next sampling step. Samples fall on whole multiples of
            // a step count, so where a caller's budget cuts a chunk never moves them (a time
            // comparison could, by one step, through rounding of the accumulated time).
            let every = self.sample_every_steps();
            let since = self.sim.steps;
            let to_next = every - since % every;
            let chunk = to_next.min(steps - taken);
            let n = self.sim.elements.len() as f64;
            let active = self.sim.active_elements() as f64;
            self.sim.run(chunk)?;
            self.element_steps += n * chunk as f64;
            self.active_element_steps += active * chunk as f64;
            self.steps += chunk;
            taken += chunk;
            let (t0, builds0) = (std::time::Instant::now(), self.sim.timings.rebuild_s);
            self.remove_jammed();
            self.check_health()?;
            if self.sim.steps.is_multiple_of(every) {
                match self.stage {
                    Stage::Settling => self.settle_check()?,
                    _ => {
                        self.sample()?;
                        if let Some(mut v) = self.vtk.take() {
                            let done = self.stage == Stage::Done;
                            let written = v.offer(self, done);
                            self.vtk = Some(v);
                            written?;
                        }
                    }
                }
            }
            // (A build the measurements ask for counts as a build.)
            self.measure_s += t0.elapsed().as_secs_f64() - (self.sim.timings.rebuild_s - builds0);
        }
        Ok(taken)
    }

    /// Runs to the end, calling `progress` between chunks.
    pub fn run_to_end(&mut self, mut progress: impl FnMut(&SpreadRun)) -> Result<(), SimError> {
        while self.stage != Stage::Done {
            self.advance(2000)?;
            progress(self);
        }
        Ok(())
    }

    /// The watchdog of the spreading run ([`Simulation::check_health`]): 100 m/s (nothing
    /// in a spreading case moves this fast), the scene's overlap limit, and the total energy
    /// at most twice E(0) + the roller's work (a blow-up multiplies it; JKR surface energy,
    /// which the bookkeeping leaves out, is far smaller).
    fn check_health(&self) -> Result<(), SimError> {
        self.sim.check_health(&HealthLimits {
            max_speed_m_s: 100.0,
            max_overlap_fraction: self.scene.physics.max_overlap_fraction,
            energy_margin_fraction: 1.0,
        })
    }

    /// Removes the bodies that left the domain in x and counts them. A removal leaves the
    /// neighbour lists stale until the next step rebuilds them (see [`SpreadRun::sample`]).
    fn remove_escaped(&mut self) -> Result<(), SimError> {
        let r = self
            .sim
            .remove_outside_x(self.layout.roller_x0_m - 0.5e-3, self.layout.length_m);
        self.removed.spheres += r.spheres;
        self.removed.fibres += r.fibres;
        self.removed.mass_kg += r.mass_kg;
        self.removed.rear_mass_kg += r.rear_mass_kg;
        Ok(())
    }

    /// `physics.on_wall_jam = "remove"`: takes out every body pressed into a wall past
    /// `physics.max_overlap_fraction` of its radius, or into another body past that
    /// fraction of the smaller radius in the roller's nip (before the watchdog would
    /// stop the run on it; [`Simulation::remove_jams`]), counts it in `jammed` and warns,
    /// naming it. A removal leaves the lists stale
    /// until the next step rebuilds them, as [`SpreadRun::remove_escaped`]'s does.
    pub fn remove_jammed(&mut self) {
        let p = &self.scene.physics;
        if p.on_wall_jam != JamRule::Remove {
            return;
        }
        let (j, lines) = self.sim.remove_jams(p.max_overlap_fraction);
        self.jammed.spheres += j.spheres;
        self.jammed.fibres += j.fibres;
        self.jammed.mass_kg += j.mass_kg;
        self.warnings.extend(lines);
    }

    fn settle_check(&mut self) -> Result<(), SimError> {
        self.remove_escaped()?;
        let bodies = self.body_samples();
        let ke: f64 = bodies
            .iter()
            .map(|b| 0.5 * b.mass * b.vel.length_squared())
            .sum::<f64>()
            + (0..self.sim.fibres.len())
                .map(|b| 0.5 * self.sim.fibres.ang_mom[b].dot(self.sim.fibres.omega[b]))
                .sum::<f64>();
        let per_body = ke / bodies.len().max(1) as f64;
        // Not before the powder at the top of the box could have fallen to the substrate.
        let fall = (2.0 * self.layout.pile_top_m / self.scene.physics.gravity_m_s2.max(1e-9)).sqrt();
        let settled = per_body < self.scene.powder.settle_kinetic_energy_per_body_j && self.sim.time_s >= fall;
        let timeout = self.sim.time_s >= self.scene.powder.settle_max_time_ms * 1e-3;
        if settled || timeout {
            if timeout && !settled {
                self.warnings.push(format!(
                    "the pile did not settle below {:.1e} J per body within {} ms (it has {:.1e}); spreading starts anyway",
                    self.scene.powder.settle_kinetic_energy_per_body_j, self.scene.powder.settle_max_time_ms, per_body
                ));
            }
            let removed = (self.removed.spheres, self.removed.fibres, self.removed.mass_kg);
            let pile = PileState::capture(
                &self.sim,
                &self.scene.name,
                self.scene.seed,
                self.generated,
                removed,
                self.removed.rear_mass_kg,
            );
            let warnings = std::mem::take(&mut self.warnings);
            let mut fresh = SpreadRun::from_state(self.scene.clone(), pile, self.threads)?;
            fresh.warnings = warnings;
            fresh.element_steps = self.element_steps;
            fresh.jammed = self.jammed;
            fresh.measure_s = self.measure_s;
            fresh.active_element_steps = self.active_element_steps;
            fresh.steps = self.steps;
            fresh.provenance = std::mem::take(&mut self.provenance);
            fresh.vtk = self.vtk.take();
            fresh.sim.timings = self.sim.timings;
            *self = fresh;
        }
        Ok(())
    }

    /// Steps between samples (flow, freezing; settle checks while settling): a tenth of the
    /// output interval while spreading, the whole interval while settling.
    fn sample_every_steps(&self) -> u64 {
        let t = if self.stage == Stage::Settling {
            self.scene.output.interval_ms * 1e-3
        } else {
            self.sample_dt()
        };
        ((t / self.sim.cfg.dt_s).round() as u64).max(1)
    }

    /// Seconds between flow samples: a tenth of the output interval.
    fn sample_dt(&self) -> f64 {
        0.1 * self.scene.output.interval_ms * 1e-3
    }

    fn sample(&mut self) -> Result<(), SimError> {
        self.remove_escaped()?;
        let t = self.sim.time_s;
        let roller = self.roller();
        let xr = roller.centre_x_m;
        let bodies = self.body_samples();
        let o = self.scene.output.clone();
        let crossed = self
            .flow
            .sample(t, &bodies, xr, o.rest_speed_mm_s * 1e-3, o.rest_window_ms * 1e-3);
        self.crossed_in_row += crossed;
        let h = self.layout.gap_m;
        let z_ref = self.z_ref_m;
        let width = self.layout.width_m;
        let (y0, y1) = (0.5 * (width - h).max(0.0), 0.5 * (width + h).min(2.0 * width));
        // The roller-frame fields average the pass only, not the bed at rest after it.
        if !matches!(self.stage, Stage::Resting { .. }) {
            for b in &bodies {
                let xp = b.com.x - xr;
                self.ux_field.add(xp, b.com.z, b.vel.x, b.mass);
                if b.com.z <= z_ref + h && b.com.y >= y0 && b.com.y < y1 {
                    self.profile.add(xp, b.com.z, b.vel.x, b.mass);
                }
            }
        }
        if self.scene.active_region.enabled {
            self.update_freezing(xr);
        }
        self.samples += 1;
        let rest_steps = self.rest_steps();
        let passed = self.stage == Stage::Spreading && xr >= self.layout.bed_x1_m;
        let last = match self.stage {
            Stage::Resting { until_step } => self.sim.steps >= until_step,
            _ => passed && rest_steps == 0,
        };
        let stop = passed && rest_steps > 0;
        if (self.samples % 10 == 1 || last || stop) && !self.sim.lists_current() {
            // A removal left the lists stale, and a row counts contacts: before, every row
            // at a removal read 0 contacts and 0 coordination. `prepare` mid-run rebuilds
            // the lists (no forces) as the next step would have, at the same state, so the
            // run is unchanged.
            self.sim.prepare()?;
        }
        if self.samples % 10 == 1 {
            self.record_row(&bodies, xr);
        }
        if stop {
            // The pass is over: its last row is written (as at the end of a run without a
            // rest, a second time when this sample is also a row sample), the roller stops
            // where it is and the bed runs on.
            self.record_row(&bodies, xr);
            if let Some(WallShape::Roller(r)) = self.sim.wall_shape_mut(ROLLER) {
                r.velocity_m_s = DVec3::ZERO;
                r.omega_y_rad_s = 0.0;
            }
            self.stage = Stage::Resting {
                until_step: self.sim.steps + rest_steps,
            };
        }
        if last {
            self.record_row(&bodies, xr);
            self.stage = Stage::Done;
        }
        Ok(())
    }

    /// The time-series rows of the pass: every row up to the first with the roller at the
    /// bed's end (all of them without a rest after the pass).
    pub fn pass_rows(&self) -> &[TimeRow] {
        let end = self.layout.bed_x1_m;
        match self.timeseries.iter().position(|r| r.roller_x_m >= end) {
            Some(k) => {
                let t = self.timeseries[k].time_s;
                let n = self.timeseries.iter().take_while(|r| r.time_s <= t).count();
                &self.timeseries[..n]
            }
            None => &self.timeseries,
        }
    }

    /// Steps of the rest after the pass (`roller.rest_after_ms`): whole sampling intervals,
    /// at least the time asked for, so that the run ends on a sample; 0 without a rest.
    fn rest_steps(&self) -> u64 {
        let rest_s = self.scene.roller.rest_after_ms * 1e-3;
        if rest_s <= 0.0 {
            return 0;
        }
        let every = self.sample_every_steps();
        let steps = (rest_s / self.sim.cfg.dt_s).round().max(1.0) as u64;
        steps.div_ceil(every) * every
    }

    fn record_row(&mut self, bodies: &[BodySample], xr: f64) {
        let t = self.sim.time_s;
        let prev_t = self.timeseries.last().map(|r| r.time_s).unwrap_or(self.spread_start_s);
        let l = &self.layout;
        let x_end = xr - l.bed_margin_m;
        let (rho, _) = packing(
            bodies,
            l.bed_x0_m + l.bed_margin_m,
            x_end,
            l.width_m,
            self.z_ref_m,
            l.gap_m,
            self.scene.reference_density(),
        );
        let pairs = self.contact_body_pairs();
        let roller = self.roller();
        let (x_lo, x_hi) = (
            self.scene.output.roi_x_min_mm * 1e-3,
            self.scene.output.roi_x_max_mm * 1e-3,
        );
        let z_ref = self.z_ref_m;
        let inside = |b: &BodySample| {
            let xp = b.com.x - xr;
            if xp < x_lo || xp > x_hi || b.com.z < z_ref {
                return false;
            }
            let dx = b.com.x - roller.centre_x_m;
            let surface = roller.centre_z_m - (roller.radius_m * roller.radius_m - dx * dx).max(0.0).sqrt();
            b.com.z <= surface
        };
        let coord = coordination(bodies, &pairs, inside);
        let ke: f64 = bodies.iter().map(|b| 0.5 * b.mass * b.vel.length_squared()).sum();
        let dt = (t - prev_t).max(1e-12);
        self.timeseries.push(TimeRow {
            time_s: t,
            roller_x_m: xr,
            // Only over a bed at least two large diameters long: over a sliver the ratio
            // means nothing (the first sample of `quick` read 1.08). NaN: written empty.
            packing_density: if xr >= self.packing_reported_from_x_m() {
                rho
            } else {
                f64::NAN
            },
            coordination: coord,
            mass_flow_kg_s: self.crossed_in_row / dt,
            kinetic_energy_j: ke,
            contacts: pairs.len(),
        });
        self.crossed_in_row = 0.0;
    }

    /// Active region: freeze resting bodies far behind the roller; wake frozen bodies that a
    /// moving body touches.
    fn update_freezing(&mut self, xr: f64) {
        let a = &self.scene.active_region;
        let (dist, rest) = (a.freeze_distance_mm * 1e-3, a.rest_speed_mm_s * 1e-3);
        // Ahead of the roller, a resting body freezes while the roller's front surface at the
        // body's top is more than two large diameters away, and wakes as the roller comes.
        let margin = 4.0 * self.scene.powder.pa12_diameter_max_um * 1e-6;
        let scene = &self.scene;
        let reach = |z_top: f64| scene.roller_front_m(z_top) + margin;
        let outside_at = |x: f64, z_top: f64| x < xr - dist || x > xr + reach(z_top);
        let e = &self.sim.elements;
        let f = &self.sim.fibres;
        let sphere_out = |i: usize| outside_at(e.pos[i].x, e.pos[i].z + e.radius[i]);
        let fibre_out = |b: usize| {
            outside_at(
                f.com[b].x,
                f.com[b].z + f.half_extent_m[b] + e.radius[f.first[b] as usize],
            )
        };
        let mut freeze_s = Vec::new();
        let mut freeze_f = Vec::new();
        for i in 0..e.len() {
            if e.body[i] == NO_BODY && e.inv_mass[i] > 0.0 && !e.frozen[i] && sphere_out(i) && e.vel[i].length() < rest
            {
                freeze_s.push(i);
            }
        }
        for b in 0..f.len() {
            if !f.frozen[b] && fibre_out(b) && f.vel[b].length() + f.omega[b].length() * f.half_extent_m[b] < rest {
                freeze_f.push(b);
            }
        }
        // Wake: frozen bodies inside the active region, or touched by a moving element.
        let mut wake_s: Vec<usize> = (0..e.len())
            .filter(|&i| e.frozen[i] && e.body[i] == NO_BODY && !sphere_out(i))
            .collect();
        let mut wake_f: Vec<usize> = (0..f.len()).filter(|&b| f.frozen[b] && !fibre_out(b)).collect();
        // Only a contact with a moving element can wake: the list's contacts, not the
        // frozen–frozen ones (a search over every frozen element, 34 % of `bench spread`'s
        // wall time on `quick` when it ran at every sample).
        for (i, j) in self.sim.listed_touching_pairs() {
            for (p, q) in [(i, j), (j, i)] {
                if e.frozen[p]
                    && !e.frozen[q]
                    && (e.inv_mass[q] > 0.0 || e.body[q] != NO_BODY)
                    && e.vel[q].length() >= rest
                {
                    if e.body[p] == NO_BODY {
                        wake_s.push(p);
                    } else {
                        wake_f.push(e.body[p] as usize);
                    }
                }
            }
        }
        wake_s.sort_unstable();
        wake_s.dedup();
        wake_f.sort_unstable();
        wake_f.dedup();
        self.sim.set_frozen(&wake_s, &wake_f, false);
        self.sim.set_frozen(&freeze_s, &freeze_f, true);
    }

    /// Fraction of the run done (0–1): settling counts as the first 10 %.
    pub fn progress(&self) -> f64 {
        match self.stage {
            Stage::Settling => 0.1 * (self.sim.time_s / (self.scene.powder.settle_max_time_ms * 1e-3)).min(1.0),
            Stage::Spreading => {
                let x = self.roller().centre_x_m;
                let x0 = self.layout.roller_x0_m;
                0.1 + 0.9 * (1.0 - self.rest_share()) * ((x - x0) / (self.layout.bed_x1_m - x0)).clamp(0.0, 1.0)
            }
            Stage::Resting { until_step } => {
                let total = self.rest_steps().max(1) as f64;
                let left = until_step.saturating_sub(self.sim.steps) as f64;
                1.0 - 0.9 * self.rest_share() * (left / total).clamp(0.0, 1.0)
            }
            Stage::Done => 1.0,
        }
    }

    /// The rest's share of the simulated time after settling (0 without a rest), the pass
    /// timed at the scene's roller speed.
    fn rest_share(&self) -> f64 {
        let rest_s = self.scene.roller.rest_after_ms * 1e-3;
        if rest_s <= 0.0 {
            return 0.0;
        }
        let v = self.scene.roller.speed_mm_s * 1e-3;
        let pass_s = if v > 0.0 {
            (self.layout.bed_x1_m - self.layout.roller_x0_m).max(0.0) / v
        } else {
            0.0
        };
        rest_s / (pass_s + rest_s)
    }

    /// Simulated seconds left to spread, at the current roller speed, and to rest after.
    pub fn remaining_spread_s(&self) -> f64 {
        let rest_s = self.rest_steps() as f64 * self.sim.cfg.dt_s;
        if let Stage::Resting { until_step } = self.stage {
            return until_step.saturating_sub(self.sim.steps) as f64 * self.sim.cfg.dt_s;
        }
        let r = self.roller();
        if r.velocity_m_s.x > 0.0 {
            (self.layout.bed_x1_m - r.centre_x_m).max(0.0) / r.velocity_m_s.x + rest_s
        } else {
            f64::INFINITY
        }
    }
}

/// A frozen monolayer of PA12 spheres resting on the plane, over the whole domain (SPEC §6's
/// rough substrate): random sequential placement in x–y, periodic in y.
fn rough_layer(scene: &Scene, layout: &Layout) -> Vec<(DVec3, f64)> {
    let mut rng = Rng::new(scene.seed ^ 0x5EED_1A7E);
    let (d0, d1) = (
        scene.powder.pa12_diameter_min_um * 1e-6,
        scene.powder.pa12_diameter_max_um * 1e-6,
    );
    let w = layout.width_m;
    let area = (layout.length_m + 0.2e-3 - layout.roller_x0_m) * w;
    let mut out: Vec<(DVec3, f64)> = Vec::new();
    let mut tries = 0;
    let mean_area = std::f64::consts::PI * 0.25 * (0.5 * (d0 + d1)).powi(2);
    let target = (0.5 * area / mean_area) as usize;
    while out.len() < target && tries < 50 * target + 1000 {
        tries += 1;
        let r = 0.5 * rng.range(d0, d1);
        let c = DVec3::new(
            rng.range(layout.roller_x0_m, layout.length_m + 0.2e-3),
            rng.range(0.0, w),
            r,
        );
        let free = out.iter().all(|(q, rq)| {
            let mut d = *q - c;
            d.y -= w * (d.y / w).round();
            d.x * d.x + d.y * d.y >= (r + rq) * (r + rq)
        });
        if free {
            out.push((c, r));
        }
    }
    out
}

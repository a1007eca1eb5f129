//! [`SyntheticSim`]: a stand-in [`LiveSim`] for developing and testing the explorer without
//! the engine: a few thousand soft PA12-sized spheres (linear spring, viscous damping and
//! friction, gravity, no cohesion, no fibres) settle into a pile and are swept by a roller
//! whose translation and rotation follow the UI's commands (SPEC §1 signs). It keeps one
//! core busy like the real run, but its numbers are qualitative only.

use std::time::{Duration, Instant};

use spreadscope::render::{ContactSegment, DomainBox, ElementData, RenderFrame, RollerPose, Species};

use super::live::{LiveSim, Opener, Pattern, SceneSource, SimCommand, SimStats, Snapshot};
use super::synthetic_grid::CellGrid;

/// The presets the synthetic opener knows, with their sphere counts.
pub const PRESETS: [(&str, usize); 3] = [("default", 2000), ("quick", 800), ("large", 5000)];

const DOMAIN_X_M: f64 = 6e-3;
const WIDTH_M: f64 = 0.4e-3;
const LAYER_M: f64 = 100e-6;
const ROLLER_R_M: f64 = 5e-3;
const ROLLER_START_X_M: f64 = 0.3e-3;
const ROLLER_END_X_M: f64 = 5.5e-3;
const DT_S: f64 = 2e-6;
const K_N_PER_M: f64 = 0.2;
const FRICTION: f64 = 0.5;
const DENSITY_KG_M3: f64 = 1010.0;
const SETTLE_S: f64 = 4e-3;
const PILE_END_X_M: f64 = 3.5e-3;
/// Spheres this far past the domain's end have fallen off it and are removed.
const SPILL_M: f64 = 0.3e-3;
const MAX_SPEED_MM_S: f64 = 1000.0;

/// An opener for the synthetic presets ([`PRESETS`]); files and states are refused.
pub fn opener() -> Opener {
    Box::new(|source: &SceneSource| match source {
        SceneSource::Preset(name) => match PRESETS.iter().find(|(n, _)| n == name) {
            Some((_, n)) => Ok(Box::new(SyntheticSim::new(*n, 1)) as Box<dyn LiveSim>),
            None => Err(format!(
                "unknown preset `{name}`; the synthetic stand-in has {}",
                PRESETS.map(|p| p.0).join(", ")
            )),
        },
        other => Err(format!(
            "the synthetic stand-in opens presets only, not {}",
            other.label()
        )),
    })
}

/// The names of the synthetic presets, for `ExplorerOptions::presets`.
pub fn preset_names() -> Vec<String> {
    PRESETS.iter().map(|(n, _)| (*n).to_owned()).collect()
}

/// The stand-in simulation (state in struct-of-arrays, SI units).
#[derive(Clone, Debug)]
pub struct SyntheticSim {
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    radius: Vec<f64>,
    mass: Vec<f64>,
    force: Vec<[f64; 3]>,
    coordination: Vec<u16>,
    grid: CellGrid,
    contacts: usize,
    time_s: f64,
    steps: u64,
    roller_x_m: f64,
    roller_angle_rad: f64,
    speed_m_s: f64,
    omega_abs_rad_s: f64,
    pattern: Pattern,
    stage: Stage,
    flow: (f64, f64, f64),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    Settling,
    Spreading,
    Done,
}

impl SyntheticSim {
    /// `n` spheres (diameters 30–70 µm) on a jittered lattice, layer by layer over
    /// x ∈ [0.5, 3.5] mm in front of the roller (minus what the roller would cut); `seed` picks the jitter. Forward-rotating, 100 mm/s, |ω| = 2.4π rad/s.
    pub fn new(n: usize, seed: u64) -> Self {
        let mut rng = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut unit = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut sim = Self::empty();
        let (pitch, x0, x1) = (72e-6, 0.5e-3, PILE_END_X_M);
        let (per_x, per_y) = (((x1 - x0) / pitch) as usize, (WIDTH_M / pitch) as usize);
        let (rx, rz) = (sim.roller_x_m, sim.roller_z_m());
        // Layer by layer from the substrate up, leaving out what the roller would cut.
        'fill: for iz in 0.. {
            for iy in 0..per_y {
                for ix in 0..per_x {
                    if sim.pos.len() == n || iz > 1000 {
                        break 'fill;
                    }
                    let jitter = |u: f64| (u - 0.5) * 0.2 * pitch;
                    let r = 0.5 * (30e-6 + 40e-6 * unit());
                    let p = [
                        x0 + (ix as f64 + 0.5) * pitch + jitter(unit()),
                        (iy as f64 + 0.5) * pitch + jitter(unit()),
                        36e-6 + iz as f64 * pitch + jitter(unit()).abs(),
                    ];
                    if (p[0] - rx).hypot(p[2] - rz) < ROLLER_R_M + r + 20e-6 {
                        continue;
                    }
                    sim.pos.push(p);
                    sim.vel.push([0.0; 3]);
                    sim.radius.push(r);
                    sim.mass
                        .push(DENSITY_KG_M3 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r);
                }
            }
        }
        sim.force = vec![[0.0; 3]; sim.pos.len()];
        sim.coordination = vec![0; sim.pos.len()];
        sim.grid.rebuild(&sim.pos);
        sim
    }

    /// Drops the spheres pushed off the far end of the domain (as the real run removes
    /// them); order is not kept.
    fn remove_spilled(&mut self) {
        let mut i = 0;
        while i < self.pos.len() {
            if self.pos[i][0] > DOMAIN_X_M + SPILL_M || self.pos[i][2] < -1e-3 {
                self.pos.swap_remove(i);
                self.vel.swap_remove(i);
                self.radius.swap_remove(i);
                self.mass.swap_remove(i);
                self.force.swap_remove(i);
                self.coordination.swap_remove(i);
            } else {
                i += 1;
            }
        }
    }

    fn empty() -> Self {
        Self {
            pos: Vec::new(),
            vel: Vec::new(),
            radius: Vec::new(),
            mass: Vec::new(),
            force: Vec::new(),
            coordination: Vec::new(),
            grid: CellGrid::new(0.0, DOMAIN_X_M, WIDTH_M, 1.0e-3, 72e-6),
            contacts: 0,
            time_s: 0.0,
            steps: 0,
            roller_x_m: ROLLER_START_X_M,
            roller_angle_rad: 0.0,
            speed_m_s: 0.1,
            omega_abs_rad_s: 2.4 * std::f64::consts::PI,
            pattern: Pattern::Forward,
            stage: Stage::Settling,
            flow: (0.0, 0.0, 0.0),
        }
    }

    fn omega_y(&self) -> f64 {
        self.pattern.sign() * self.omega_abs_rad_s
    }

    fn roller_z_m(&self) -> f64 {
        LAYER_M + ROLLER_R_M
    }

    /// One step: forces, symplectic Euler, roller motion, stage.
    fn step(&mut self) {
        // Removal first, so the grid always indexes the current arrays (snapshots use it).
        if self.steps.is_multiple_of(64) {
            self.remove_spilled();
        }
        self.grid.rebuild(&self.pos);
        self.forces();
        for i in 0..self.pos.len() {
            let inv_m = 1.0 / self.mass[i];
            for c in 0..3 {
                self.vel[i][c] += self.force[i][c] * inv_m * DT_S;
                self.pos[i][c] += self.vel[i][c] * DT_S;
            }
            self.pos[i][1] = self.pos[i][1].rem_euclid(WIDTH_M);
        }
        self.time_s += DT_S;
        self.steps += 1;

        match self.stage {
            Stage::Settling if self.time_s >= SETTLE_S => self.stage = Stage::Spreading,
            Stage::Spreading => {
                self.roller_x_m += self.speed_m_s * DT_S;
                self.roller_angle_rad += self.omega_y() * DT_S;
                if self.roller_x_m >= ROLLER_END_X_M {
                    self.stage = Stage::Done;
                }
            }
            _ => {}
        }
        if self.time_s - self.flow.0 >= 0.5e-3 {
            let m = self.mass_behind_kg();
            let (t0, m0, _) = self.flow;
            let rate = if t0 > 0.0 { (m - m0) / (self.time_s - t0) } else { 0.0 };
            self.flow = (self.time_s, m, rate);
        }
    }

    fn forces(&mut self) {
        let n = self.pos.len();
        let (rx, rz, omega) = (self.roller_x_m, self.roller_z_m(), self.omega_y());
        let v_roller = if self.stage == Stage::Spreading {
            self.speed_m_s
        } else {
            0.0
        };
        for i in 0..n {
            self.force[i] = [0.0, 0.0, -9.81 * self.mass[i]];
            self.coordination[i] = 0;
            // Substrate z = 0 up to the domain's end (rough: twice the friction), a wall at x = 0.
            let r = self.radius[i];
            if self.pos[i][0] < DOMAIN_X_M {
                let overlap = r - self.pos[i][2];
                wall(
                    &mut self.force[i],
                    &self.vel[i],
                    self.mass[i],
                    overlap,
                    [0.0, 0.0, 1.0],
                    [0.0; 3],
                    2.0,
                );
            }
            wall(
                &mut self.force[i],
                &self.vel[i],
                self.mass[i],
                r - self.pos[i][0],
                [1.0, 0.0, 0.0],
                [0.0; 3],
                1.0,
            );
            // Roller: ω × (p − c) = (ω_y dz, 0, −ω_y dx), plus the translation.
            let (dx, dz) = (self.pos[i][0] - rx, self.pos[i][2] - rz);
            let d = dx.hypot(dz);
            if d < ROLLER_R_M + r && d > 0.0 {
                let surface = [v_roller + omega * dz, 0.0, -omega * dx];
                let normal = [dx / d, 0.0, dz / d];
                let overlap = ROLLER_R_M + r - d;
                wall(
                    &mut self.force[i],
                    &self.vel[i],
                    self.mass[i],
                    overlap,
                    normal,
                    surface,
                    0.5,
                );
            }
        }
        let (pos, vel, radius, mass) = (&self.pos, &self.vel, &self.radius, &self.mass);
        let (force, coordination) = (&mut self.force, &mut self.coordination);
        let mut contacts = 0;
        self.grid.for_each_pair(
            pos,
            |i, j| radius[i] + radius[j],
            |i, j, d| {
                let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
                let n = d.map(|c| c / dist);
                let overlap = radius[i] + radius[j] - dist;
                let m_eff = mass[i] * mass[j] / (mass[i] + mass[j]);
                let dv: [f64; 3] = std::array::from_fn(|c| vel[j][c] - vel[i][c]);
                let f = contact_force(overlap, n, dv, m_eff, FRICTION);
                for c in 0..3 {
                    force[i][c] -= f[c];
                    force[j][c] += f[c];
                }
                coordination[i] = coordination[i].saturating_add(1);
                coordination[j] = coordination[j].saturating_add(1);
                contacts += 1;
            },
        );
        self.contacts = contacts;
    }

    fn mass_behind_kg(&self) -> f64 {
        (0..self.pos.len())
            .filter(|&i| self.pos[i][0] < self.roller_x_m && self.pos[i][2] < LAYER_M)
            .map(|i| self.mass[i])
            .sum()
    }

    fn stats(&self) -> SimStats {
        let rx = self.roller_x_m;
        let bed = (0.5e-3, rx - 0.3e-3);
        let packing = if bed.1 - bed.0 > 0.2e-3 {
            let solid: f64 = (0..self.pos.len())
                .filter(|&i| (bed.0..bed.1).contains(&self.pos[i][0]) && self.pos[i][2] < LAYER_M)
                .map(|i| self.mass[i] / DENSITY_KG_M3)
                .sum();
            solid / ((bed.1 - bed.0) * WIDTH_M * LAYER_M)
        } else {
            f64::NAN
        };
        let roi: Vec<usize> = (0..self.pos.len())
            .filter(|&i| (self.pos[i][0] - rx).abs() < 0.5e-3)
            .collect();
        let coordination = if roi.is_empty() {
            0.0
        } else {
            roi.iter().map(|&i| f64::from(self.coordination[i])).sum::<f64>() / roi.len() as f64
        };
        let kinetic: f64 = (0..self.pos.len())
            .map(|i| 0.5 * self.mass[i] * self.vel[i].iter().map(|v| v * v).sum::<f64>())
            .sum();
        SimStats {
            time_s: self.time_s,
            steps: self.steps,
            elements: self.pos.len(),
            contacts: self.contacts,
            stage: match self.stage {
                Stage::Settling => "settling",
                Stage::Spreading => "spreading",
                Stage::Done => "done",
            }
            .to_owned(),
            roller_x_m: rx,
            roller_v_m_s: if self.stage == Stage::Spreading {
                self.speed_m_s
            } else {
                0.0
            },
            roller_omega_y_rad_s: self.omega_y(),
            packing_density: packing,
            packing_from_x_m: 1.0e-3,
            coordination,
            mass_flow_mg_s: self.flow.2 * 1e6,
            kinetic_energy_j: kinetic,
        }
    }

    fn frame(&self) -> RenderFrame {
        let mut elements = ElementData::default();
        for i in 0..self.pos.len() {
            let p = self.pos[i].map(|c| c as f32);
            elements.push(p, self.radius[i] as f32, Species::Pa12, self.vel[i].map(|c| c as f32));
        }
        elements.coordination.clone_from(&self.coordination);
        let mut contacts = Vec::with_capacity(self.contacts);
        self.grid.for_each_pair(
            &self.pos,
            |i, j| self.radius[i] + self.radius[j],
            |i, j, d| {
                let overlap = self.radius[i] + self.radius[j] - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let a = self.pos[i];
                contacts.push(ContactSegment {
                    a_m: a.map(|c| c as f32),
                    b_m: std::array::from_fn(|c| (a[c] + d[c]) as f32),
                    force_n: (K_N_PER_M * overlap.max(0.0)) as f32,
                });
            },
        );
        RenderFrame {
            elements,
            contacts,
            roller: Some(RollerPose {
                centre_x_m: self.roller_x_m as f32,
                centre_z_m: self.roller_z_m() as f32,
                radius_m: ROLLER_R_M as f32,
                angle_rad: self.roller_angle_rad as f32,
            }),
            domain: DomainBox {
                x_min_m: 0.0,
                x_max_m: DOMAIN_X_M as f32,
                y_width_m: WIDTH_M as f32,
                layer_m: LAYER_M as f32,
            },
            time_s: self.time_s,
        }
    }
}

/// Linear spring–dashpot normal force with viscous friction capped by Coulomb, on the
/// element the normal `n` points away from (pass −F to the other); `dv` = v_other − v_self.
fn contact_force(overlap: f64, n: [f64; 3], dv: [f64; 3], m_eff: f64, mu: f64) -> [f64; 3] {
    let damping = 2.0 * 0.3 * (K_N_PER_M * m_eff).sqrt();
    let vn = dv[0] * n[0] + dv[1] * n[1] + dv[2] * n[2];
    let fn_ = (K_N_PER_M * overlap - damping * vn).max(0.0);
    let vt: [f64; 3] = std::array::from_fn(|c| dv[c] - vn * n[c]);
    let vt_len = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
    let ft = (2.0 * damping * vt_len).min(mu * fn_);
    let t = if vt_len > 0.0 { vt.map(|c| c / vt_len) } else { [0.0; 3] };
    // Repulsion pushes this element along −n; friction drags it along the relative slip.
    std::array::from_fn(|c| fn_ * n[c] - ft * t[c])
}

/// A wall contact with overlap `overlap` along the wall normal `normal` (pointing into the
/// element), moving at `surface`; friction scaled by `mu_scale`.
fn wall(
    force: &mut [f64; 3],
    vel: &[f64; 3],
    mass: f64,
    overlap: f64,
    normal: [f64; 3],
    surface: [f64; 3],
    mu_scale: f64,
) {
    if overlap <= 0.0 {
        return;
    }
    let dv: [f64; 3] = std::array::from_fn(|c| surface[c] - vel[c]);
    let f = contact_force(overlap, normal.map(|c| -c), dv, mass, FRICTION * mu_scale);
    for c in 0..3 {
        force[c] -= f[c];
    }
}

impl LiveSim for SyntheticSim {
    fn fork(&self) -> Result<Box<dyn LiveSim>, String> {
        Ok(Box::new(self.clone()))
    }

    fn advance(&mut self, budget: Duration) -> Result<(), String> {
        let started = Instant::now();
        loop {
            for _ in 0..4 {
                self.step();
            }
            if started.elapsed() >= budget {
                return Ok(());
            }
        }
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            frame: self.frame(),
            stats: self.stats(),
        }
    }

    fn apply(&mut self, cmd: &SimCommand) -> Result<(), String> {
        match *cmd {
            SimCommand::SetPattern(Pattern::None) if self.omega_abs_rad_s > 0.0 => Err(format!(
                "`none` with |ω| = {:.2}π rad/s > 0: set |ω| to 0 first",
                self.omega_abs_rad_s / std::f64::consts::PI
            )),
            SimCommand::SetPattern(p) => {
                self.pattern = p;
                Ok(())
            }
            SimCommand::SetSpeedMmS(v) if v.is_finite() && (0.0..=MAX_SPEED_MM_S).contains(&v) => {
                self.speed_m_s = v * 1e-3;
                Ok(())
            }
            SimCommand::SetSpeedMmS(v) => Err(format!("speed {v} mm/s: allowed 0 to {MAX_SPEED_MM_S} mm/s")),
            SimCommand::SetOmegaRadS(w) if !(w.is_finite() && w >= 0.0) => {
                Err(format!("|ω| = {w} rad/s: must be a finite value >= 0"))
            }
            SimCommand::SetOmegaRadS(w) if w > 0.0 && self.pattern == Pattern::None => {
                Err("`none` with |ω| > 0 is refused: pick forward or counter first".to_owned())
            }
            SimCommand::SetOmegaRadS(w) => {
                self.omega_abs_rad_s = w;
                Ok(())
            }
        }
    }

    fn shortcuts(&self) -> Vec<String> {
        vec![
            "synthetic stand-in, not the DEM model: linear springs (k = 0.2 N/m) and viscous friction; motion is qualitative".to_owned(),
            "no cohesion, no rolling resistance, no fibres: packing and coordination are not comparable with the paper".to_owned(),
            "time step 2 µs with no stability check: a roller faster than ~1 m/s lets spheres pass through it".to_owned(),
            "domain 6 mm × 0.4 mm (periodic in y): packing density of the laid bed fluctuates by ~±5 %".to_owned(),
        ]
    }
}

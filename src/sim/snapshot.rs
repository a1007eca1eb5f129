//! The whole evolving state of a [`Simulation`] between two steps, for checkpoints: every
//! element and fibre array, the neighbour list with its histories and its build
//! positions, the force pass's carried buffers (the last wrench, its marks, the dashpot
//! sums the fibres read, the drift prediction), the walls' motion and the clocks. Restored
//! into a simulation built from the same scene, the next steps are the uninterrupted
//! run's, bit for bit (what depends on the thread count — the pool, the slab owners — is
//! rebuilt for the restoring process's threads; results do not depend on it).

use super::{NextDrift, Simulation, Timings};
use crate::bodies::Fibres;
use crate::error::SimError;
use crate::neighbours::NeighbourList;
use crate::particles::Elements;
use crate::walls::{Roller, WallShape};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// See the module documentation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SimSnapshot {
    elements: Elements,
    nl: NeighbourList,
    fibres: Fibres,
    /// The roller's motion (position, angle, velocities), one per wall (`None`: a fixed
    /// wall).
    rollers: Vec<Option<Roller>>,
    movable: Vec<bool>,
    wall_touch: Vec<bool>,
    fibre_damping: Vec<f64>,
    wrench_nonzero: Option<Vec<u32>>,
    wrench_prev_nonzero: Option<Vec<u32>>,
    wrench_mark: Vec<bool>,
    next_drift: Option<NextDrift>,
    tag_index: Vec<u32>,
    next_tag: u32,
    ready: bool,
    time_s: f64,
    steps: u64,
    wall_force_n: Vec<DVec3>,
    wall_power_w: Vec<f64>,
    wall_work_j: Vec<f64>,
    initial_energy_j: f64,
    timings: Timings,
    dt_s: f64,
}

impl SimSnapshot {
    /// Elements held.
    pub fn elements(&self) -> usize {
        self.elements.len()
    }

    /// The snapshot without its wall-clock timers (the only part two runs in the same
    /// state can differ in), for comparing states.
    pub fn without_timings(mut self) -> Self {
        self.timings = Timings::default();
        self
    }
}

impl Simulation {
    /// The state to checkpoint (see [`SimSnapshot`]).
    pub fn snapshot(&self) -> SimSnapshot {
        SimSnapshot {
            elements: self.elements.clone(),
            nl: self.nl.clone(),
            fibres: self.fibres.clone(),
            rollers: self
                .walls
                .iter()
                .map(|(s, _)| match s {
                    WallShape::Roller(r) => Some(*r),
                    WallShape::Substrate => None,
                })
                .collect(),
            movable: self.movable.clone(),
            wall_touch: self.wall_touch.clone(),
            fibre_damping: self.fibre_damping.clone(),
            wrench_nonzero: self.wrench_nonzero.clone(),
            wrench_prev_nonzero: self.wrench_prev_nonzero.clone(),
            wrench_mark: self.wrench_mark.clone(),
            next_drift: self.next_drift,
            tag_index: self.tag_index.clone(),
            next_tag: self.next_tag,
            ready: self.ready,
            time_s: self.time_s,
            steps: self.steps,
            wall_force_n: self.wall_force_n.clone(),
            wall_power_w: self.wall_power_w.clone(),
            wall_work_j: self.wall_work_j.clone(),
            initial_energy_j: self.initial_energy_j,
            timings: self.timings,
            dt_s: self.cfg.dt_s,
        }
    }

    /// Replaces this simulation's state by `s`, taken from a simulation of the same scene
    /// (same species, walls and time step). Refuses, naming `what`, a snapshot that does
    /// not fit: another time step, other walls, or arrays of inconsistent lengths.
    pub fn restore_snapshot(&mut self, s: SimSnapshot, what: &str) -> Result<(), SimError> {
        let bad = |why: String| Err(SimError::invalid(what, why));
        if s.dt_s.to_bits() != self.cfg.dt_s.to_bits() {
            return bad(format!(
                "was written with Δt = {:e} s; this scene's is {:e} s",
                s.dt_s, self.cfg.dt_s
            ));
        }
        if s.rollers.len() != self.walls.len()
            || s.rollers
                .iter()
                .zip(&self.walls)
                .any(|(r, (w, _))| r.is_some() != matches!(w, WallShape::Roller(_)))
        {
            return bad("holds other walls than this scene's".into());
        }
        let e = &s.elements;
        let n = e.pos.len();
        let lens = [
            e.vel.len(),
            e.omega.len(),
            e.vel_pred.len(),
            e.omega_pred.len(),
            e.wrench.len(),
            e.wrench_prev.len(),
            e.radius.len(),
            e.mass.len(),
            e.inv_mass.len(),
            e.inv_inertia.len(),
            e.material.len(),
            e.tag.len(),
            e.body.len(),
            e.axial_offset_m.len(),
            e.frozen.len(),
            e.ref_pos.len(),
            s.movable.len(),
        ];
        let f = &s.fibres;
        let nf = f.com.len();
        let flens = [
            f.vel.len(),
            f.ang_mom.len(),
            f.omega.len(),
            f.quat.len(),
            f.mass.len(),
            f.inertia_transverse.len(),
            f.inertia_axial.len(),
            f.first.len(),
            f.count.len(),
            f.wrench.len(),
            f.vel_pred.len(),
            f.omega_pred.len(),
            f.ang_mom_pred.len(),
            f.damping_rate.len(),
            f.half_extent_m.len(),
            f.frozen.len(),
        ];
        let nl = &s.nl;
        let pairs = nl.other.len();
        // (A list left stale by a removal, `ready` false, is rebuilt before it is read.)
        let list_ok = !s.ready
            || ((nl.row_start.is_empty() || nl.row_start.len() == n + 1)
                && nl.row_start.last().is_none_or(|&r| r as usize == pairs)
                && nl.row_start.windows(2).all(|w| w[0] <= w[1])
                && nl.other.iter().all(|&o| (o as usize) < n)
                && nl.shift.len() == pairs
                && nl.hist.len() == pairs
                && nl.slab_bounds.iter().all(|&b| b <= n));
        let species = self.species.len();
        let elements_ok = lens.iter().all(|&l| l == n)
            && e.wall_hist.len() == n * self.walls.len()
            && e.material.iter().all(|&m| (m as usize) < species)
            && e.body
                .iter()
                .all(|&b| b == crate::particles::NO_BODY || (b as usize) < nf)
            && flens.iter().all(|&l| l == nf)
            && f.first
                .iter()
                .zip(&f.count)
                .all(|(&a, &c)| a as usize + c as usize <= n);
        let buffers_ok = [s.wall_touch.len(), s.wrench_mark.len()]
            .iter()
            .all(|&l| l == 0 || l == n)
            && (s.fibre_damping.is_empty() || s.fibre_damping.len() == n)
            && [&s.wrench_nonzero, &s.wrench_prev_nonzero]
                .iter()
                .all(|w| w.as_ref().is_none_or(|v| v.iter().all(|&k| (k as usize) < n)))
            && e.tag.iter().all(|&t| t < s.next_tag);
        if !(list_ok && elements_ok && buffers_ok) {
            return bad("is inconsistent (array lengths or indices do not agree); it is not a whole checkpoint".into());
        }
        for ((shape, _), r) in self.walls.iter_mut().zip(s.rollers) {
            if let (WallShape::Roller(mine), Some(r)) = (shape, r) {
                *mine = r;
            }
        }
        self.elements = s.elements;
        self.nl = s.nl;
        self.fibres = s.fibres;
        self.movable = s.movable;
        self.wall_touch = s.wall_touch;
        self.fibre_damping = s.fibre_damping;
        self.wrench_nonzero = s.wrench_nonzero;
        self.wrench_prev_nonzero = s.wrench_prev_nonzero;
        self.wrench_mark = s.wrench_mark;
        self.next_drift = s.next_drift;
        self.tag_index = s.tag_index;
        self.next_tag = s.next_tag;
        self.ready = s.ready;
        self.time_s = s.time_s;
        self.steps = s.steps;
        self.wall_force_n = s.wall_force_n;
        self.wall_power_w = s.wall_power_w;
        self.wall_work_j = s.wall_work_j;
        self.initial_energy_j = s.initial_energy_j;
        self.timings = s.timings;
        self.update_team();
        Ok(())
    }
}

//! Struct-of-arrays state of every contact element (a PA12 sphere, a fibre element, a
//! fixed substrate particle). All vectors have the same length and are permuted together
//! when elements are re-sorted for locality.

use crate::contact::ContactHistory;
use glam::DVec3;

/// `body` value of an element that is its own rigid body (a free sphere).
pub const NO_BODY: u32 = u32::MAX;

/// Force and torque accumulated on one element during a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force (N).
    pub force: DVec3,
    /// Torque about the element's centre (N·m).
    pub torque: DVec3,
}

/// Element state, struct of arrays.
#[derive(Clone, Debug, Default)]
pub struct Elements {
    /// Centre position (m).
    pub pos: Vec<DVec3>,
    /// Velocity of the centre (m/s).
    pub vel: Vec<DVec3>,
    /// Angular velocity (rad/s); a fibre element carries its fibre's.
    pub omega: Vec<DVec3>,
    /// Velocity predicted to the end of the step, v_{n+½} + ½Δt a_n: the velocity the
    /// velocity-dependent laws (damping, slip) see, which keeps them second order.
    pub vel_pred: Vec<DVec3>,
    /// Angular velocity predicted likewise (read for spheres; a fibre element's is its
    /// fibre's, `Fibres::omega_pred`, and is not copied here).
    pub omega_pred: Vec<DVec3>,
    /// Force and torque of the current step.
    pub wrench: Vec<Wrench>,
    /// The wrench of the step before (the force pass's second buffer: during the pass it
    /// holds a_n, from which a free sphere's predicted velocity is recomputed).
    pub wrench_prev: Vec<Wrench>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Mass used in m* (kg): the element's own for a sphere, the whole fibre's for a fibre
    /// element (SPEC §4), `f64::INFINITY` for a fixed element.
    pub mass: Vec<f64>,
    /// 1/m for integrating a free sphere (0 for a fixed element or a fibre element).
    pub inv_mass: Vec<f64>,
    /// 1/I about the centre for a free sphere; for a fibre element the largest principal
    /// inverse inertia of its fibre (used by the rolling limiter only); 0 when fixed.
    pub inv_inertia: Vec<f64>,
    /// Species index into the material table.
    pub material: Vec<u16>,
    /// Stable identity, unchanged by re-sorting.
    pub tag: Vec<u32>,
    /// Rigid body (fibre) the element belongs to, or [`NO_BODY`].
    pub body: Vec<u32>,
    /// Signed distance of a fibre element's centre from its fibre's centre of mass along the
    /// fibre axis (m); 0 for a sphere.
    pub axial_offset_m: Vec<f64>,
    /// Frozen by the active region: kept as a contact partner, not integrated (SPEC §6).
    pub frozen: Vec<bool>,
    /// Position at the last neighbour-list build (for the skin criterion).
    pub ref_pos: Vec<DVec3>,
    /// Contact history with each wall, `walls` entries per element, element-major.
    pub wall_hist: Vec<ContactHistory>,
}

impl Elements {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Keeps the elements with `keep[i]` (in order), dropping the others.
    pub fn retain(&mut self, keep: &[bool], walls: usize) {
        let order: Vec<u32> = (0..self.len() as u32).filter(|&i| keep[i as usize]).collect();
        self.permute(&order, walls);
    }

    /// Reorders every per-element array: new index k holds old index `order[k]`. The arrays
    /// are gathered in parallel on the rayon pool the caller runs in (the simulation calls
    /// it inside its own pool).
    pub fn permute(&mut self, order: &[u32], walls: usize) {
        use rayon::prelude::*;
        /// Below this many elements an array is gathered by one task.
        const MIN_LEN: usize = 4096;
        fn apply<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32]) {
            let old = std::mem::take(v);
            *v = order
                .par_iter()
                .with_min_len(MIN_LEN)
                .map(|&i| old[i as usize])
                .collect();
        }
        // One array after another, each gathered in parallel (in the pool the caller runs
        // in, the simulation's): only one old copy is alive at a time, so a build's peak
        // memory stays one array above the state.
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.omega, order);
        apply(&mut self.vel_pred, order);
        apply(&mut self.omega_pred, order);
        apply(&mut self.wrench, order);
        apply(&mut self.wrench_prev, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.material, order);
        apply(&mut self.tag, order);
        apply(&mut self.body, order);
        apply(&mut self.axial_offset_m, order);
        apply(&mut self.ref_pos, order);
        apply(&mut self.frozen, order);
        if walls > 0 {
            let old = std::mem::take(&mut self.wall_hist);
            self.wall_hist = (0..order.len() * walls)
                .into_par_iter()
                .with_min_len(MIN_LEN)
                .map(|k| old[order[k / walls] as usize * walls + k % walls])
                .collect();
        }
    }

    /// Appends one element (its wall history cleared).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        omega: DVec3,
        radius: f64,
        mass: f64,
        inv_mass: f64,
        inv_inertia: f64,
        material: u16,
        tag: u32,
        body: u32,
        walls: usize,
    ) {
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(omega);
        self.vel_pred.push(vel);
        self.omega_pred.push(omega);
        self.wrench.push(Wrench::default());
        self.wrench_prev.push(Wrench::default());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(inv_mass);
        self.inv_inertia.push(inv_inertia);
        self.material.push(material);
        self.tag.push(tag);
        self.body.push(body);
        self.axial_offset_m.push(0.0);
        self.ref_pos.push(pos);
        self.frozen.push(false);
        self.wall_hist
            .extend(std::iter::repeat_n(ContactHistory::default(), walls));
    }

    /// Heap bytes held by the arrays (capacity, not length).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.pos.capacity() * size_of::<DVec3>() * 6
            + self.wrench.capacity() * size_of::<Wrench>()
            + self.wrench_prev.capacity() * size_of::<Wrench>()
            + self.radius.capacity() * 8 * 5
            + self.material.capacity() * 2
            + self.tag.capacity() * 4 * 2
            + self.wall_hist.capacity() * size_of::<ContactHistory>()
    }
}

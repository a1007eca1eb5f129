//! Struct-of-arrays state of every contact element (a PA12 sphere, a fibre element, a
//! fixed substrate particle). All vectors have the same length and are permuted together
//! when elements are re-sorted for locality.

use crate::contact::ContactHistory;
use glam::DVec3;

/// `body` value of an element that is its own rigid body (a free sphere).
pub const NO_BODY: u32 = u32::MAX;

/// Force and torque accumulated on one element during a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wrench {
    /// Force (N).
    pub force: DVec3,
    /// Torque about the element's centre (N·m).
    pub torque: DVec3,
}

/// Element state, struct of arrays.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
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
    /// What a fibre's wrench is summed from: these elements' wrenches, positions, offsets
    /// and radii, with the force pass's per-element dashpot sums `damping`.
    pub fn loads<'a>(&'a self, damping: &'a [f64]) -> crate::bodies::ElementLoads<'a> {
        crate::bodies::ElementLoads {
            wrench: &self.wrench,
            pos: &self.pos,
            damping,
            offset: &self.axial_offset_m,
            radius: &self.radius,
        }
    }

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
    ///
    /// When `order` is a permutation that moves few elements (between two neighbour builds
    /// most elements keep their place in the slab and cell order: at 20 000 settling
    /// spheres 0–8 % move), only the moved entries are rewritten, in place: a permutation
    /// maps the moved positions onto themselves, so reading all their new values first and
    /// then writing them gives the same arrays as the full gather.
    pub fn permute(&mut self, order: &[u32], walls: usize) {
        use rayon::prelude::*;
        if order.len() == self.len() {
            let moved: Vec<u32> = order
                .par_iter()
                .with_min_len(GATHER_MIN_LEN)
                .enumerate()
                .filter(|&(k, &i)| k != i as usize)
                .map(|(k, _)| k as u32)
                .collect();
            // Past a quarter moved the full gather is as fast and leaves the arrays dense.
            if moved.len() * 4 <= order.len() {
                self.each_array(&Moved { order, moved: &moved });
                if walls > 0 {
                    let h = &mut self.wall_hist;
                    let new: Vec<ContactHistory> = moved
                        .iter()
                        .flat_map(|&k| {
                            let from = order[k as usize] as usize * walls;
                            h[from..from + walls].to_vec()
                        })
                        .collect();
                    for (&k, block) in moved.iter().zip(new.chunks_exact(walls)) {
                        let to = k as usize * walls;
                        h[to..to + walls].copy_from_slice(block);
                    }
                }
                return;
            }
        }
        // One array after another, each gathered in parallel (in the pool the caller runs
        // in, the simulation's): only one old copy is alive at a time, so a build's peak
        // memory stays one array above the state.
        self.each_array(&Gather(order));
        if walls > 0 {
            let old = std::mem::take(&mut self.wall_hist);
            self.wall_hist = (0..order.len() * walls)
                .into_par_iter()
                .with_min_len(GATHER_MIN_LEN)
                .map(|k| old[order[k / walls] as usize * walls + k % walls])
                .collect();
        }
    }

    /// Applies `op` to every per-element array with one entry per element (all but the
    /// wall histories).
    fn each_array(&mut self, op: &impl ArrayOp) {
        op.apply(&mut self.pos);
        op.apply(&mut self.vel);
        op.apply(&mut self.omega);
        op.apply(&mut self.vel_pred);
        op.apply(&mut self.omega_pred);
        op.apply(&mut self.wrench);
        op.apply(&mut self.wrench_prev);
        op.apply(&mut self.radius);
        op.apply(&mut self.mass);
        op.apply(&mut self.inv_mass);
        op.apply(&mut self.inv_inertia);
        op.apply(&mut self.material);
        op.apply(&mut self.tag);
        op.apply(&mut self.body);
        op.apply(&mut self.axial_offset_m);
        op.apply(&mut self.ref_pos);
        op.apply(&mut self.frozen);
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

/// Below this many elements an array is gathered by one task.
const GATHER_MIN_LEN: usize = 4096;

/// An operation done alike on each per-element array ([`Elements::each_array`]).
trait ArrayOp {
    fn apply<T: Copy + Send + Sync>(&self, v: &mut Vec<T>);
}

/// Reorders an array: new index k holds old index `order[k]` (gathered in parallel).
struct Gather<'a>(&'a [u32]);

impl ArrayOp for Gather<'_> {
    fn apply<T: Copy + Send + Sync>(&self, v: &mut Vec<T>) {
        use rayon::prelude::*;
        let old = std::mem::take(v);
        *v = self
            .0
            .par_iter()
            .with_min_len(GATHER_MIN_LEN)
            .map(|&i| old[i as usize])
            .collect();
    }
}

/// [`Gather`] for a permutation that moves only the positions in `moved`, in place: each
/// moved entry's new value is read before any is written.
struct Moved<'a> {
    order: &'a [u32],
    moved: &'a [u32],
}

impl ArrayOp for Moved<'_> {
    fn apply<T: Copy + Send + Sync>(&self, v: &mut Vec<T>) {
        let new: Vec<T> = self.moved.iter().map(|&k| v[self.order[k as usize] as usize]).collect();
        for (&k, x) in self.moved.iter().zip(new) {
            v[k as usize] = x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn elements(n: usize, walls: usize) -> Elements {
        let mut e = Elements::default();
        for k in 0..n {
            let x = k as f64;
            e.push(
                DVec3::new(x, 2.0 * x, 3.0 * x),
                DVec3::splat(-x),
                DVec3::splat(0.5 * x),
                1.0 + x,
                2.0 + x,
                1.0 / (2.0 + x),
                3.0 + x,
                (k % 3) as u16,
                k as u32,
                if k % 5 == 0 { NO_BODY } else { k as u32 / 5 },
                walls,
            );
            e.frozen[k] = k % 7 == 0;
            e.axial_offset_m[k] = 0.1 * x;
            for w in 0..walls {
                e.wall_hist[k * walls + w] = ContactHistory {
                    xi: DVec3::new(x, w as f64, 1.0),
                    bonded: (k + w) % 2 == 0,
                    stuck: (k + w) % 3 == 0,
                };
            }
        }
        e
    }

    /// The in-place path for a permutation that moves few elements and the full gather
    /// give the same arrays as a plain gather, for a permutation of a few swaps and
    /// 3-cycles (in place) and for a reversal (full gather).
    #[test]
    fn permute_in_place_and_gathered_match_a_plain_gather() {
        let (n, walls) = (1000, 2);
        let mut few: Vec<u32> = (0..n as u32).collect();
        few.swap(3, 997);
        few.swap(10, 11);
        // A 3-cycle 100 → 200 → 300 → 100.
        let (a, b, c) = (few[100], few[200], few[300]);
        few[100] = b;
        few[200] = c;
        few[300] = a;
        let reversed: Vec<u32> = (0..n as u32).rev().collect();
        for order in [few, reversed] {
            let before = elements(n, walls);
            let mut after = before.clone();
            after.permute(&order, walls);
            for (k, &i) in order.iter().enumerate() {
                let i = i as usize;
                assert_eq!(after.pos[k], before.pos[i]);
                assert_eq!(after.vel[k], before.vel[i]);
                assert_eq!(after.omega[k], before.omega[i]);
                assert_eq!(after.radius[k], before.radius[i]);
                assert_eq!(after.inv_mass[k], before.inv_mass[i]);
                assert_eq!(after.inv_inertia[k], before.inv_inertia[i]);
                assert_eq!(after.material[k], before.material[i]);
                assert_eq!(after.tag[k], before.tag[i]);
                assert_eq!(after.body[k], before.body[i]);
                assert_eq!(after.frozen[k], before.frozen[i]);
                assert_eq!(after.axial_offset_m[k], before.axial_offset_m[i]);
                assert_eq!(after.ref_pos[k], before.ref_pos[i]);
                for w in 0..walls {
                    assert_eq!(after.wall_hist[k * walls + w], before.wall_hist[i * walls + w]);
                }
            }
        }
    }
}

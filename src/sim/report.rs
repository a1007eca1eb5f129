//! The contact force network for output: every contact's elements, centres and |F|,
//! evaluated with the same laws as the step on a copy of the history (nothing changes).

use super::Simulation;
use crate::contact::{pair_input, resolve, ContactHistory, PairSide};
use crate::particles::NO_BODY;
use glam::DVec3;

/// One particle–particle contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactRecord {
    /// Element indices.
    pub elements: (usize, usize),
    /// Element tags.
    pub tags: (u32, u32),
    /// Centre of i and the periodic image of j nearest to it (m).
    pub centres: (DVec3, DVec3),
    /// |F| of the contact (N).
    pub force_n: f64,
    /// The force on the first element (N).
    pub force: DVec3,
    /// Unit normal from the first element's centre to the second's.
    pub normal: DVec3,
    /// Overlap (m; negative in a JKR neck past contact).
    pub overlap_m: f64,
}

impl Simulation {
    /// Every particle–particle contact of the current state: the neighbour list's, plus
    /// the contacts between two frozen bodies, which the list leaves out (they exert no
    /// force that changes anything): those are found geometrically and reported with the
    /// force of the laws at their overlap, at rest and without tangential history.
    pub fn contact_records(&self) -> Vec<ContactRecord> {
        let mut out = self.listed_contact_records();
        if self.lists_current() {
            self.frozen_contact_records(&mut out);
        }
        out
    }

    /// A frozen element of a body that can move (not a fixed sphere).
    fn frozen_body_element(&self, i: usize) -> bool {
        let e = &self.elements;
        e.frozen[i] && (e.inv_mass[i] > 0.0 || e.body[i] != NO_BODY)
    }

    /// Contacts between two frozen (not fixed) elements of different bodies, in the order
    /// of their element indices (i < j).
    ///
    /// A grid of cells two smallest radii wide, and each element looks for partners no
    /// larger than itself within twice its own radius: a fibre element (the many small
    /// ones) searches its 27 cells, a sphere a wider block. (With cells of the largest
    /// diameter every fibre element scanned hundreds of candidates, 6 % of a `quick` pass's
    /// wall time at one search per output row.)
    fn frozen_contact_records(&self, out: &mut Vec<ContactRecord>) {
        let e = &self.elements;
        let frozen: Vec<usize> = (0..e.len()).filter(|&i| self.frozen_body_element(i)).collect();
        if frozen.len() < 2 {
            return;
        }
        let space = self.space();
        let cell = 2.0 * frozen.iter().map(|&i| e.radius[i]).fold(f64::INFINITY, f64::min);
        // Periodic axes: a whole number of cells per period (at least 1), indices wrapped.
        let mut per_axis = [0i64; 3];
        let mut size = [cell; 3];
        for a in 0..3 {
            if space.periodic[a] {
                per_axis[a] = ((space.len[a] / cell).floor() as i64).max(1);
                size[a] = space.len[a] / per_axis[a] as f64;
            }
        }
        let key_of = |p: DVec3| -> [i64; 3] {
            let mut k = [0i64; 3];
            for a in 0..3 {
                if space.periodic[a] {
                    let x = (p[a] - space.lo[a]).rem_euclid(space.len[a]);
                    k[a] = ((x / size[a]).floor() as i64).clamp(0, per_axis[a] - 1);
                } else {
                    k[a] = (p[a] / size[a]).floor() as i64;
                }
            }
            k
        };
        // The frozen elements sorted by cell: a run of cells along z is one slice, found
        // by binary search.
        let mut keyed: Vec<([i64; 3], usize)> = frozen.iter().map(|&i| (key_of(e.pos[i]), i)).collect();
        keyed.sort_unstable();
        let run = |x: i64, y: i64, z0: i64, z1: i64| {
            let lo = keyed.partition_point(|k| k.0 < [x, y, z0]);
            let len = keyed[lo..].partition_point(|k| k.0 <= [x, y, z1]);
            keyed[lo..lo + len].iter().map(|k| k.1)
        };
        // The cells within m of c along axis a, each once, wrapped on a periodic axis.
        let along = |a: usize, c: i64, m: i64| -> Vec<i64> {
            if space.periodic[a] {
                if 2 * m + 1 >= per_axis[a] {
                    (0..per_axis[a]).collect()
                } else {
                    (c - m..=c + m).map(|x| x.rem_euclid(per_axis[a])).collect()
                }
            } else {
                (c - m..=c + m).collect()
            }
        };
        // Minimum image of a separation within one period (|d| < 3L/2 inside the box).
        let min_image = |mut d: DVec3| {
            for a in 0..3 {
                if space.periodic[a] {
                    let l = space.len[a];
                    if d[a] >= 0.5 * l {
                        d[a] -= l;
                    } else if d[a] <= -0.5 * l {
                        d[a] += l;
                    }
                }
            }
            d
        };
        let same_body = |i: usize, j: usize| e.body[i] != NO_BODY && e.body[i] == e.body[j];
        // Partner j of i is looked for from the larger of the two (ties: the lower index).
        let searches = |i: usize, j: usize| e.radius[j] < e.radius[i] || (e.radius[j] == e.radius[i] && j > i);
        let mut found: Vec<(usize, usize)> = Vec::new();
        for &i in &frozen {
            let k = key_of(e.pos[i]);
            let reach = 2.0 * e.radius[i];
            let m = |a: usize| (reach / size[a]).ceil() as i64;
            let (xs, ys) = (along(0, k[0], m(0)), along(1, k[1], m(1)));
            let zs: Vec<(i64, i64)> = if space.periodic[2] {
                along(2, k[2], m(2)).into_iter().map(|z| (z, z)).collect()
            } else {
                vec![(k[2] - m(2), k[2] + m(2))]
            };
            for &x in &xs {
                for &y in &ys {
                    for &(z0, z1) in &zs {
                        for j in run(x, y, z0, z1) {
                            if j == i || !searches(i, j) || same_body(i, j) {
                                continue;
                            }
                            let sum_r = e.radius[i] + e.radius[j];
                            let d = min_image(e.pos[j] - e.pos[i]);
                            // Far apart by a margin no rounding reaches: no square root.
                            if d.length_squared() <= 1.0001 * sum_r * sum_r {
                                found.push((i.min(j), i.max(j)));
                            }
                        }
                    }
                }
            }
        }
        found.sort_unstable();
        for (i, j) in found {
            let d = min_image(e.pos[j] - e.pos[i]);
            let dist = d.length();
            let sum_r = e.radius[i] + e.radius[j];
            if dist >= sum_r || dist == 0.0 {
                continue;
            }
            // Two frozen (or fixed) elements: at rest.
            let at_rest = |k: usize| PairSide::at_rest(e.radius[k], e.mass[k], e.inv_inertia[k]);
            let (input, _, _) = pair_input(&at_rest(i), &at_rest(j), d, dist);
            let p = self.pairs.get(e.material[i], e.material[j]);
            let mut h = ContactHistory::default();
            if let Some(o) = resolve(&input, p, self.cfg.model, self.cfg.dt_s, &mut h) {
                out.push(ContactRecord {
                    elements: (i, j),
                    tags: (e.tag[i], e.tag[j]),
                    centres: (e.pos[i], e.pos[i] + d),
                    force_n: o.force.length(),
                    force: o.force,
                    normal: input.normal,
                    overlap_m: input.overlap,
                });
            }
        }
    }

    /// Calls `f(i, j, k, pj, d, dist)` for every list entry k that may be a contact: not
    /// two frozen elements (reported by `frozen_contact_records`; the list drops them at
    /// its next build), overlapping or bonded; pj is j's image nearest i, d = pj − x_i.
    /// Nothing while the lists are stale.
    fn for_each_listed_candidate(&self, mut f: impl FnMut(usize, usize, usize, DVec3, DVec3, f64)) {
        let e = &self.elements;
        let shifts = self.space().shift_table();
        let nl = &self.nl;
        if !self.lists_current() {
            return;
        }
        for i in 0..e.len() {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.other[k] as usize;
                if self.frozen_body_element(i) && self.frozen_body_element(j) {
                    continue;
                }
                let pj = e.pos[j] + shifts[nl.shift[k] as usize];
                let d = pj - e.pos[i];
                let dist = d.length();
                if (dist >= e.radius[i] + e.radius[j] && !nl.hist[k].bonded) || dist == 0.0 {
                    continue;
                }
                f(i, j, k, pj, d, dist);
            }
        }
    }

    /// The element pairs of [`Simulation::listed_contact_records`], without their forces
    /// (the same pairs in the same order: [`crate::contact::touching`] is `resolve`'s test).
    pub fn listed_touching_pairs(&self) -> Vec<(usize, usize)> {
        let e = &self.elements;
        let mut out = Vec::new();
        self.for_each_listed_candidate(|i, j, k, _, _, dist| {
            let sum_r = e.radius[i] + e.radius[j];
            let p = self.pairs.get(e.material[i], e.material[j]);
            let (r_eff, bonded) = (e.radius[i] * e.radius[j] / sum_r, self.nl.hist[k].bonded);
            if crate::contact::touching(sum_r - dist, r_eff, p, self.cfg.model, bonded) {
                out.push((i, j));
            }
        });
        out
    }

    /// The contacts in the neighbour list: every contact the step evaluates (at least one
    /// element not frozen), without the frozen–frozen ones [`Simulation::contact_records`]
    /// adds by a search of its own. Empty while the lists are stale.
    pub fn listed_contact_records(&self) -> Vec<ContactRecord> {
        let e = &self.elements;
        let mut out = Vec::new();
        self.for_each_listed_candidate(|i, j, k, pj, d, dist| {
            let mut h = self.nl.hist[k];
            // The state between two steps: one velocity for both the step's end and its half.
            let side = |k: usize| PairSide {
                radius: e.radius[k],
                mass: e.mass[k],
                inv_inertia: e.inv_inertia[k],
                vel: e.vel[k],
                omega: e.omega[k],
                vel_half: e.vel[k],
                omega_half: e.omega[k],
            };
            let (input, _, _) = pair_input(&side(i), &side(j), d, dist);
            let (n, overlap) = (input.normal, input.overlap);
            let p = self.pairs.get(e.material[i], e.material[j]);
            if let Some(o) = resolve(&input, p, self.cfg.model, self.cfg.dt_s, &mut h) {
                out.push(ContactRecord {
                    elements: (i, j),
                    tags: (e.tag[i], e.tag[j]),
                    centres: (e.pos[i], pj),
                    force_n: o.force.length(),
                    force: o.force,
                    normal: n,
                    overlap_m: overlap,
                });
            }
        });
        out
    }
}

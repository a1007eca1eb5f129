//! The contact force network for output: every contact's elements, centres and |F|,
//! evaluated with the same laws as the step on a copy of the history (nothing changes).

use super::Simulation;
use crate::contact::{resolve, ContactHistory, ContactInput};
use crate::material::effective_mass;
use crate::particles::NO_BODY;
use glam::DVec3;
use std::collections::HashMap;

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

    /// Contacts between two frozen (not fixed) elements of different bodies.
    fn frozen_contact_records(&self, out: &mut Vec<ContactRecord>) {
        let e = &self.elements;
        let frozen: Vec<usize> = (0..e.len()).filter(|&i| self.frozen_body_element(i)).collect();
        if frozen.len() < 2 {
            return;
        }
        let space = self.space();
        let cell = 2.0 * frozen.iter().map(|&i| e.radius[i]).fold(0.0, f64::max);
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
        let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for &i in &frozen {
            cells.entry(key_of(e.pos[i])).or_default().push(i);
        }
        let same_body = |i: usize, j: usize| e.body[i] != NO_BODY && e.body[i] == e.body[j];
        let min_image = |mut d: DVec3| {
            for a in 0..3 {
                if space.periodic[a] {
                    d[a] -= space.len[a] * (d[a] / space.len[a]).round();
                }
            }
            d
        };
        for &i in &frozen {
            let k = key_of(e.pos[i]);
            let mut seen: Vec<[i64; 3]> = Vec::with_capacity(27);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let mut n = [k[0] + dx, k[1] + dy, k[2] + dz];
                        for a in 0..3 {
                            if space.periodic[a] {
                                n[a] = n[a].rem_euclid(per_axis[a]);
                            }
                        }
                        if seen.contains(&n) {
                            continue;
                        }
                        seen.push(n);
                        let Some(list) = cells.get(&n) else { continue };
                        for &j in list {
                            if j <= i || same_body(i, j) {
                                continue;
                            }
                            let d = min_image(e.pos[j] - e.pos[i]);
                            let dist = d.length();
                            let sum_r = e.radius[i] + e.radius[j];
                            if dist >= sum_r || dist == 0.0 {
                                continue;
                            }
                            let n = d / dist;
                            let input = ContactInput {
                                normal: n,
                                overlap: sum_r - dist,
                                r_eff: e.radius[i] * e.radius[j] / sum_r,
                                m_eff: effective_mass(e.mass[i], e.mass[j]),
                                v_rel: DVec3::ZERO,
                                v_rel_half: DVec3::ZERO,
                                omega_rel: DVec3::ZERO,
                                inv_inertia_sum: e.inv_inertia[i] + e.inv_inertia[j],
                            };
                            let p = self.pairs.get(e.material[i], e.material[j]);
                            let mut h = ContactHistory::default();
                            if let Some(o) = resolve(&input, p, self.cfg.model, self.cfg.dt_s, &mut h) {
                                out.push(ContactRecord {
                                    elements: (i, j),
                                    tags: (e.tag[i], e.tag[j]),
                                    centres: (e.pos[i], e.pos[i] + d),
                                    force_n: o.force.length(),
                                });
                            }
                        }
                    }
                }
            }
        }
    }

    /// The contacts in the neighbour list: every contact the step evaluates (at least one
    /// element not frozen), without the frozen–frozen ones [`Simulation::contact_records`]
    /// adds by a search of its own. Empty while the lists are stale.
    pub fn listed_contact_records(&self) -> Vec<ContactRecord> {
        let e = &self.elements;
        let shifts = self.space().shift_table();
        let nl = &self.nl;
        let mut out = Vec::new();
        if !self.lists_current() {
            return out;
        }
        for i in 0..e.len() {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.other[k] as usize;
                if self.frozen_body_element(i) && self.frozen_body_element(j) {
                    continue; // reported by `frozen_contact_records` (the list drops them at its next build)
                }
                let pj = e.pos[j] + shifts[nl.shift[k] as usize];
                let d = pj - e.pos[i];
                let dist = d.length();
                let sum_r = e.radius[i] + e.radius[j];
                let mut h = nl.hist[k];
                if (dist >= sum_r && !h.bonded) || dist == 0.0 {
                    continue;
                }
                let n = d / dist;
                let overlap = sum_r - dist;
                let (li, lj) = (e.radius[i] - 0.5 * overlap, e.radius[j] - 0.5 * overlap);
                let v_rel = (e.vel[i] + e.omega[i].cross(n * li)) - (e.vel[j] - e.omega[j].cross(n * lj));
                let input = ContactInput {
                    normal: n,
                    overlap,
                    r_eff: e.radius[i] * e.radius[j] / sum_r,
                    m_eff: effective_mass(e.mass[i], e.mass[j]),
                    v_rel,
                    v_rel_half: v_rel,
                    omega_rel: e.omega[i] - e.omega[j],
                    inv_inertia_sum: e.inv_inertia[i] + e.inv_inertia[j],
                };
                let p = self.pairs.get(e.material[i], e.material[j]);
                if let Some(o) = resolve(&input, p, self.cfg.model, self.cfg.dt_s, &mut h) {
                    out.push(ContactRecord {
                        elements: (i, j),
                        tags: (e.tag[i], e.tag[j]),
                        centres: (e.pos[i], pj),
                        force_n: o.force.length(),
                    });
                }
            }
        }
        out
    }
}

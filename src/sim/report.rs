//! The contact force network for output: every contact's elements, centres and |F|,
//! evaluated with the same laws as the step on a copy of the history (nothing changes).

use super::Simulation;
use crate::contact::{resolve, ContactInput};
use crate::material::effective_mass;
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
}

impl Simulation {
    /// Every particle–particle contact of the current state.
    pub fn contact_records(&self) -> Vec<ContactRecord> {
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

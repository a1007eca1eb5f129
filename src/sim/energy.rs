//! Energy bookkeeping: kinetic, potential and elastic energy of the current state.

use super::Simulation;
use crate::contact::normal::hertz_energy;
use crate::particles::NO_BODY;
use glam::DVec3;

/// Energies of the whole system (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// Translational kinetic energy ½mv².
    pub translational: f64,
    /// Rotational kinetic energy ½ω·Iω.
    pub rotational: f64,
    /// Gravitational potential energy −m g·x.
    pub potential: f64,
    /// Elastic energy in contacts: Hertz (8/15)E*√R*δ^{5/2} plus the tangential springs
    /// ½ S_t |ξ|². JKR contacts count their Hertz part only.
    pub elastic: f64,
}

impl Energies {
    /// Sum of every term.
    pub fn total(&self) -> f64 {
        self.translational + self.rotational + self.potential + self.elastic
    }
}

impl Simulation {
    /// Energies of the current state, summed in a fixed order.
    pub fn energies(&self) -> Energies {
        let e = &self.elements;
        let g = self.cfg.gravity_m_s2;
        let mut out = Energies::default();
        for i in 0..e.len() {
            if e.body[i] != NO_BODY || e.inv_mass[i] == 0.0 {
                continue;
            }
            let m = e.mass[i];
            out.translational += 0.5 * m * e.vel[i].length_squared();
            out.rotational += 0.5 * e.omega[i].length_squared() / e.inv_inertia[i];
            out.potential -= m * g.dot(e.pos[i]);
        }
        let f = &self.fibres;
        for b in 0..f.len() {
            out.translational += 0.5 * f.mass[b] * f.vel[b].length_squared();
            out.rotational += 0.5 * f.ang_mom[b].dot(f.omega[b]);
            out.potential -= f.mass[b] * g.dot(f.com[b]);
        }
        self.for_each_listed_overlap(|i, j, k, overlap| {
            let p = self.pairs.get(e.material[i], e.material[j]);
            let r_eff = e.radius[i] * e.radius[j] / (e.radius[i] + e.radius[j]);
            out.elastic += hertz_energy(p.e_star, r_eff, overlap);
            let s_t = 8.0 * p.g_star * (r_eff * overlap).sqrt();
            out.elastic += 0.5 * s_t * self.nl.hist[k].xi.length_squared();
        });
        let nw = self.walls.len();
        for i in 0..e.len() {
            for (w, (shape, params)) in self.walls.iter().enumerate() {
                if let Some(c) = shape.contact(e.pos[i], e.radius[i], 0.0) {
                    if c.overlap > 0.0 {
                        let p = &params[e.material[i] as usize];
                        out.elastic += hertz_energy(p.e_star, e.radius[i], c.overlap);
                        let s_t = 8.0 * p.g_star * (e.radius[i] * c.overlap).sqrt();
                        out.elastic += 0.5 * s_t * e.wall_hist[i * nw + w].xi.length_squared();
                    }
                }
            }
        }
        out
    }

    /// Calls `f(i, j, k, overlap)` for every neighbour-list entry k = (i, j) whose elements
    /// overlap (overlap > 0, m), in list order; nothing while the lists are stale
    /// ([`Simulation::lists_current`]).
    pub(crate) fn for_each_listed_overlap(&self, mut f: impl FnMut(usize, usize, usize, f64)) {
        if !self.lists_current() {
            return;
        }
        let e = &self.elements;
        let shifts = self.space().shift_table();
        let nl = &self.nl;
        for i in 0..e.len() {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.other[k] as usize;
                let d: DVec3 = e.pos[j] + shifts[nl.shift[k] as usize] - e.pos[i];
                let overlap = e.radius[i] + e.radius[j] - d.length();
                if overlap > 0.0 {
                    f(i, j, k, overlap);
                }
            }
        }
    }

    /// Number of element pairs in contact (overlap > 0 or a JKR contact in tension).
    pub fn contact_count(&self) -> usize {
        self.nl
            .hist
            .iter()
            .zip(self.contact_overlaps())
            .filter(|(h, o)| h.bonded || *o > 0.0)
            .count()
    }

    /// Overlap of every neighbour entry (m; negative when apart), in list order.
    pub fn contact_overlaps(&self) -> Vec<f64> {
        let e = &self.elements;
        let shifts = self.space().shift_table();
        let nl = &self.nl;
        let mut out = vec![0.0; nl.other.len()];
        if !self.lists_current() {
            return out;
        }
        for i in 0..e.len() {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.other[k] as usize;
                let d = e.pos[j] + shifts[nl.shift[k] as usize] - e.pos[i];
                out[k] = e.radius[i] + e.radius[j] - d.length();
            }
        }
        out
    }
}

impl std::ops::AddAssign for Energies {
    fn add_assign(&mut self, o: Energies) {
        self.translational += o.translational;
        self.rotational += o.rotational;
        self.potential += o.potential;
        self.elastic += o.elastic;
    }
}

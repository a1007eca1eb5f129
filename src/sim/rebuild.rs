//! The neighbour lists and the slabs: `prepare` (sort, build, first forces), the rebuild
//! with its re-sort and history transfer, and the team of threads the slabs are split over.

use super::*;

impl Simulation {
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

    pub(super) fn prepare_in_pool(&mut self) -> Result<(), SimError> {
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
    pub(super) fn rebuild(&mut self) {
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
    pub(super) fn update_team(&mut self) {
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
}

//! Managing bodies during a run: views of every body, freezing and waking (the active
//! region of SPEC §6), removal of bodies that leave the domain, history export and import.

use super::Simulation;
use crate::contact::ContactHistory;
use crate::neighbours::{pair_key, Canon};
use crate::particles::NO_BODY;
use glam::DVec3;

/// What a body is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyKind {
    /// A free PA12 sphere (element index).
    Sphere(usize),
    /// A fibre (fibre index).
    Fibre(usize),
    /// A fixed element (e.g. the frozen substrate layer), not counted as powder.
    Fixed(usize),
}

/// One body's state, for metrics.
#[derive(Clone, Copy, Debug)]
pub struct BodyView {
    /// Stable key: the tag of its (first) element.
    pub key: u32,
    /// What it is.
    pub kind: BodyKind,
    /// Centre of mass (m).
    pub com: DVec3,
    /// Velocity of the centre of mass (m/s).
    pub vel: DVec3,
    /// Mass (kg).
    pub mass: f64,
    /// Solid volume (m³).
    pub volume: f64,
    /// Frozen by the active region.
    pub frozen: bool,
}

/// Bodies and mass removed by [`Simulation::remove_outside_x`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Removed {
    /// PA12 spheres removed.
    pub spheres: usize,
    /// Fibres removed.
    pub fibres: usize,
    /// Their mass (kg).
    pub mass_kg: f64,
    /// The part of it removed at the low-x (rear) end (kg); the rest left at the far end.
    pub rear_mass_kg: f64,
}

impl Simulation {
    /// Every body, spheres in element order then fibres in fibre order.
    pub fn bodies(&self) -> Vec<BodyView> {
        let e = &self.elements;
        let mut out = Vec::with_capacity(e.len());
        for i in 0..e.len() {
            if e.body[i] != NO_BODY {
                continue;
            }
            let rho = self.species[e.material[i] as usize].density_kg_m3;
            let volume = 4.0 / 3.0 * std::f64::consts::PI * e.radius[i].powi(3);
            let fixed = e.inv_mass[i] == 0.0;
            out.push(BodyView {
                key: e.tag[i],
                kind: if fixed { BodyKind::Fixed(i) } else { BodyKind::Sphere(i) },
                com: e.pos[i],
                vel: e.vel[i],
                mass: if fixed { rho * volume } else { e.mass[i] },
                volume,
                frozen: e.frozen[i],
            });
        }
        let f = &self.fibres;
        for b in 0..f.len() {
            let first = f.first[b] as usize;
            let rho = self.species[e.material[first] as usize].density_kg_m3;
            out.push(BodyView {
                key: e.tag[first],
                kind: BodyKind::Fibre(b),
                com: f.com[b],
                vel: f.vel[b],
                mass: f.mass[b],
                volume: f.mass[b] / rho,
                frozen: f.frozen[b],
            });
        }
        out
    }

    /// Freezes (or wakes) spheres by element index and fibres by fibre index. Frozen bodies
    /// keep their place as contact partners, stop being integrated (velocities zeroed), and
    /// pairs of two frozen elements leave the neighbour list at the next step.
    pub fn set_frozen(&mut self, spheres: &[usize], fibres: &[usize], frozen: bool) {
        if spheres.is_empty() && fibres.is_empty() {
            return;
        }
        let e = &mut self.elements;
        for &i in spheres {
            e.frozen[i] = frozen;
            if frozen {
                e.vel[i] = DVec3::ZERO;
                e.omega[i] = DVec3::ZERO;
            }
        }
        if !frozen && self.fibre_damping.len() == self.elements.len() {
            // The wrench the last step's gather skipped while they were frozen. (Before the
            // first force pass there is none: `prepare` gathers every fibre then.)
            self.fibres
                .gather_fibres(fibres, self.elements.loads(&self.fibre_damping));
        }
        let e = &mut self.elements;
        let f = &mut self.fibres;
        for &b in fibres {
            f.frozen[b] = frozen;
            if frozen {
                f.vel[b] = DVec3::ZERO;
                f.ang_mom[b] = DVec3::ZERO;
                f.omega[b] = DVec3::ZERO;
            }
            let first = f.first[b] as usize;
            for i in first..first + f.count[b] as usize {
                e.frozen[i] = frozen;
                if frozen {
                    // What the element sync writes for a frozen fibre (zero velocities, the
                    // predicted one too): the sync then skips frozen fibres.
                    e.vel[i] = DVec3::ZERO;
                    e.omega[i] = DVec3::ZERO;
                    e.vel_pred[i] = DVec3::ZERO;
                }
            }
        }
        self.ready = false;
    }

    /// Removes every body whose centre of mass is outside [x_min, x_max] (whole fibres,
    /// never loose elements); returns what was removed. Contact history of the rest is kept.
    pub fn remove_outside_x(&mut self, x_min: f64, x_max: f64) -> Removed {
        let pool = self.pool.clone();
        pool.install(|| self.remove_outside_x_in_pool(x_min, x_max))
    }

    fn remove_outside_x_in_pool(&mut self, x_min: f64, x_max: f64) -> Removed {
        let out_of = |x: f64| x < x_min || x > x_max;
        let e = &self.elements;
        let f = &self.fibres;
        let drop_sphere: Vec<bool> = (0..e.len()).map(|i| out_of(e.pos[i].x)).collect();
        let drop_fibre: Vec<bool> = (0..f.len()).map(|b| out_of(f.com[b].x)).collect();
        self.remove_bodies(&drop_sphere, &drop_fibre, |x| x < x_min)
    }

    /// Removes every free body locked past the overlap limit: pressed into a wall by more
    /// than `limit` of its element's radius, or into another body by more than `limit` of
    /// the smaller radius in the roller's nip (below the roller where its clearance above
    /// the substrate is at most twice the gap: a force chain between the roller and the
    /// substrate, which SPEC §6's rigid bodies cannot escape by breaking or yielding; see
    /// `physics.on_wall_jam`). Of a pair,
    /// the body of the element with the smaller radius goes (equal radii: the lighter body,
    /// then the higher tag), or the other if that one is fixed or frozen. Returns what was
    /// removed and a line per body. Pairs are read from the neighbour lists, so none are
    /// checked while the lists are stale (as the watchdog's own overlap check).
    pub fn remove_jams(&mut self, limit: f64) -> (Removed, Vec<String>) {
        let e = &self.elements;
        let mut drop_sphere = vec![false; e.len()];
        let mut drop_fibre = vec![false; self.fibres.len()];
        let mut lines = Vec::new();
        let free = |i: usize| !e.frozen[i] && (e.body[i] != NO_BODY || e.inv_mass[i] > 0.0);
        // Element i's body as (is a fibre, index in drop_fibre or drop_sphere).
        let body_of = |i: usize| match e.body[i] {
            NO_BODY => (false, i),
            b => (true, b as usize),
        };
        // Marks element i's body; false if it was already marked.
        let mark = |i: usize, drop_sphere: &mut [bool], drop_fibre: &mut [bool]| match body_of(i) {
            (false, k) => !std::mem::replace(&mut drop_sphere[k], true),
            (true, b) => !std::mem::replace(&mut drop_fibre[b], true),
        };
        for i in 0..e.len() {
            if !free(i) {
                continue;
            }
            let Some((w, overlap)) = self.deepest_wall_overlap(i) else {
                continue;
            };
            if overlap <= limit * e.radius[i] || !mark(i, &mut drop_sphere, &mut drop_fibre) {
                continue;
            }
            lines.push(format!(
                "step {}: {} pressed {:.2} of its radius into {} at x = {:.4} mm, z = {:.1} µm: removed as jammed",
                self.steps,
                self.body_name(i),
                overlap / e.radius[i],
                self.wall_name(w),
                e.pos[i].x * 1e3,
                e.pos[i].z * 1e6
            ));
        }
        let reach = self.walls.iter().find_map(|(shape, _)| match shape {
            crate::walls::WallShape::Roller(r) => Some((r.centre_x_m, r.centre_z_m, r.radius_m)),
            crate::walls::WallShape::Substrate => None,
        });
        if let Some((axis_x, axis_z, radius)) = reach {
            // The nip: below the roller's surface where it is at most twice the gap above
            // the plate (|x − axis| ≤ √(2Rg − g²); a chain of two or three bodies spans it).
            let gap = axis_z - radius;
            let in_nip = |p: DVec3| {
                let dx = p.x - axis_x;
                if dx.abs() >= radius || gap <= 0.0 {
                    return false;
                }
                let surface = axis_z - (radius * radius - dx * dx).sqrt();
                surface <= 2.0 * gap && p.z < surface
            };
            let mut pairs = Vec::new();
            self.for_each_listed_overlap(|i, j, _, overlap| {
                let r = e.radius[i].min(e.radius[j]);
                if overlap > limit * r && in_nip(e.pos[i]) {
                    pairs.push((i, j, overlap / r));
                }
            });
            for (i, j, fraction) in pairs {
                // The body that goes: the smaller element's, then the lighter, then the
                // higher tag; the other if that one cannot be removed.
                let mass = |k: usize| match body_of(k) {
                    (false, k) => e.mass[k],
                    (true, b) => self.fibres.mass[b],
                };
                let first = if (e.radius[i], mass(i), std::cmp::Reverse(e.tag[i])).partial_cmp(&(
                    e.radius[j],
                    mass(j),
                    std::cmp::Reverse(e.tag[j]),
                )) == Some(std::cmp::Ordering::Greater)
                {
                    (j, i)
                } else {
                    (i, j)
                };
                let (gone, kept) = if free(first.0) {
                    first
                } else if free(first.1) {
                    (first.1, first.0)
                } else {
                    continue;
                };
                let taken = |k: usize| match body_of(k) {
                    (false, k) => drop_sphere[k],
                    (true, b) => drop_fibre[b],
                };
                if taken(i) || taken(j) {
                    continue; // one of the two already goes: the pair is undone
                }
                mark(gone, &mut drop_sphere, &mut drop_fibre);
                lines.push(format!(
                    "step {}: {} pressed {fraction:.2} of the smaller radius into {} at x = {:.4} mm, z = {:.1} µm, {:.3} mm from the roller's axis: removed as jammed",
                    self.steps,
                    self.body_name(gone),
                    self.body_name(kept),
                    e.pos[gone].x * 1e3,
                    e.pos[gone].z * 1e6,
                    (e.pos[gone].x - axis_x) * 1e3
                ));
            }
        }
        if lines.is_empty() {
            return (Removed::default(), lines);
        }
        let pool = self.pool.clone();
        let jammed = pool.install(|| self.remove_bodies(&drop_sphere, &drop_fibre, |_| false));
        (jammed, lines)
    }

    /// Element i's body in a warning: a PA12 sphere with its diameter, or a fibre with its
    /// length and the element.
    pub(super) fn body_name(&self, i: usize) -> String {
        let e = &self.elements;
        if e.body[i] == NO_BODY {
            format!("PA12 sphere {} ({:.1} µm across)", e.tag[i], 2e6 * e.radius[i])
        } else {
            let b = e.body[i] as usize;
            format!(
                "fibre {} ({:.0} µm long), its element {}",
                e.tag[self.fibres.first[b] as usize],
                2e6 * self.fibres.half_extent_m[b] + 2e6 * e.radius[i],
                e.tag[i]
            )
        }
    }

    /// Removes the free spheres with `drop_sphere[element]` and the fibres with
    /// `drop_fibre[fibre]` (fixed elements are never removed); `rear(x)` says whether a body
    /// whose centre of mass is at x counts as leaving at the rear end.
    fn remove_bodies(&mut self, drop_sphere: &[bool], drop_fibre: &[bool], rear: impl Fn(f64) -> bool) -> Removed {
        let mut removed = Removed::default();
        let e = &self.elements;
        let f = &self.fibres;
        let keep_fibre: Vec<bool> = drop_fibre.iter().map(|d| !d).collect();
        let mut keep: Vec<bool> = vec![true; e.len()];
        for i in 0..e.len() {
            if e.body[i] == NO_BODY {
                if drop_sphere[i] && e.inv_mass[i] > 0.0 {
                    keep[i] = false;
                    removed.spheres += 1;
                    removed.mass_kg += e.mass[i];
                    if rear(e.pos[i].x) {
                        removed.rear_mass_kg += e.mass[i];
                    }
                }
            } else if !keep_fibre[e.body[i] as usize] {
                keep[i] = false;
            }
        }
        for (b, k) in keep_fibre.iter().enumerate() {
            if !k {
                removed.fibres += 1;
                removed.mass_kg += f.mass[b];
                if rear(f.com[b].x) {
                    removed.rear_mass_kg += f.mass[b];
                }
            }
        }
        if removed.spheres == 0 && removed.fibres == 0 {
            return removed;
        }
        let (pairs, walls) = self.export_history();
        let nw = self.walls.len();
        self.elements.retain(&keep, nw);
        // The last force pass's dashpot sums stay aligned with the elements (a fibre woken
        // before the next pass is gathered from them).
        if self.fibre_damping.len() == keep.len() {
            let old = std::mem::take(&mut self.fibre_damping);
            self.fibre_damping = old
                .into_iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(d, _)| d)
                .collect();
        }
        let remap = self.fibres.retain(&keep_fibre);
        for b in &mut self.elements.body {
            if *b != NO_BODY {
                *b = remap[*b as usize];
            }
        }
        let e = &self.elements;
        let mut first_seen = vec![false; self.fibres.len()];
        for i in 0..e.len() {
            if e.body[i] != NO_BODY && !first_seen[e.body[i] as usize] {
                first_seen[e.body[i] as usize] = true;
                self.fibres.first[e.body[i] as usize] = i as u32;
            }
        }
        self.import_history(pairs, &walls);
        removed
    }

    /// Contact history: (pair key of the sorted tags, history as seen from the lower tag),
    /// sorted; and each element's wall histories as (tag, wall, history).
    pub fn export_history(&self) -> (Vec<Canon>, Vec<(u32, u8, ContactHistory)>) {
        let pairs = match &self.nl.pending {
            Some(p) => p.clone(),
            None => self.nl.canonical_history(&self.elements.tag),
        };
        let nw = self.walls.len();
        let e = &self.elements;
        let mut walls = Vec::new();
        for i in 0..e.len() {
            for w in 0..nw {
                let h = e.wall_hist[i * nw + w];
                if h != ContactHistory::default() {
                    walls.push((e.tag[i], w as u8, h));
                }
            }
        }
        (pairs, walls)
    }

    /// Sets the contact history from [`Simulation::export_history`]'s form (tags must match
    /// the elements present); it takes effect at the next neighbour build.
    pub fn import_history(&mut self, mut pairs: Vec<Canon>, walls: &[(u32, u8, ContactHistory)]) {
        pairs.sort_unstable_by_key(|c| c.0);
        self.nl.pending = Some(pairs);
        let nw = self.walls.len();
        let mut index = vec![u32::MAX; self.next_tag as usize];
        for (i, &t) in self.elements.tag.iter().enumerate() {
            index[t as usize] = i as u32;
        }
        for &(tag, w, h) in walls {
            if let Some(&i) = index.get(tag as usize) {
                if i != u32::MAX && (w as usize) < nw {
                    self.elements.wall_hist[i as usize * nw + w as usize] = h;
                }
            }
        }
        self.ready = false;
    }

    /// The sorted key of two element tags (see [`Simulation::export_history`]).
    pub fn history_key(a: u32, b: u32) -> u64 {
        pair_key(a, b).0
    }

    /// Index of the element with `tag` without preparing (usize::MAX... clamped to 0 when
    /// absent); valid between steps.
    pub fn index_of_tag_readonly(&self, tag: u32) -> usize {
        match self.tag_index.get(tag as usize) {
            Some(&i) if i != u32::MAX && (i as usize) < self.elements.len() => i as usize,
            _ => self.elements.tag.iter().position(|&t| t == tag).unwrap_or(0),
        }
    }

    /// Elements integrated each step (not fixed, not frozen).
    pub fn active_elements(&self) -> usize {
        let e = &self.elements;
        (0..e.len())
            .filter(|&i| (e.inv_mass[i] > 0.0 || e.body[i] != NO_BODY) && !e.frozen[i])
            .count()
    }

    /// The next tag that will be assigned.
    pub fn next_tag(&self) -> u32 {
        self.next_tag
    }
}

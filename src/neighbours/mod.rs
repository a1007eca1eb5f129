//! Verlet neighbour lists with per-contact history, owned by slabs for lock-free parallel
//! force accumulation.
//!
//! Elements are sorted by slab (a slab is an x-interval at least one interaction range plus
//! the largest body's extent wide), so every pair joins elements of the same or adjacent
//! slabs. Each pair is stored once, in the row of its *owner*: the element in the lower slab
//! (cyclically), or the lower index within a slab. The force pass then runs the tasks of
//! even slabs in parallel, and each odd slab's task once its two even neighbours are done;
//! a slab's task writes only to its own and the next slab's elements, so no two tasks that
//! may run at once touch the same element and every element's forces are summed in a fixed
//! order — bit-identical for any thread count.
//!
//! The list keeps every pair within r_i + r_j + skin and is rebuilt when an element has
//! moved more than skin/2 since the last build. Contact history (tangential spring, JKR
//! flag) lives beside each entry and is carried across rebuilds by the sorted pair of
//! stable element tags.

pub mod grid;

use crate::contact::ContactHistory;
use glam::DVec3;
use grid::{assign_levels, reverse_code, shift_code, Level, Space};
use rayon::prelude::*;

/// The half neighbour list in CSR form, with history and slab bounds.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct NeighbourList {
    /// Row i holds entries `row_start[i]..row_start[i+1]`.
    pub row_start: Vec<u32>,
    /// The other element of each entry.
    pub other: Vec<u32>,
    /// Periodic image code of each entry (see [`grid::shift_code`]).
    pub shift: Vec<u8>,
    /// Contact history of each entry, seen from the row's element.
    pub hist: Vec<ContactHistory>,
    /// Element index bounds of the slabs (length slabs + 1).
    pub slab_bounds: Vec<usize>,
    /// True when the last slab's pairs wrap to slab 0 (periodic x with ≥ 2 slabs).
    pub wraps: bool,
    /// Number of builds so far.
    pub builds: u64,
    /// History to use at the next build instead of the current rows' (after elements were
    /// removed or a state was loaded): sorted (pair key, history as seen from the lower tag).
    pub pending: Option<Vec<(u64, ContactHistory)>>,
    /// Largest number of cells per member for which a level's grid is dense
    /// ([`grid::DENSE_CELLS_PER_MEMBER`]; 0 keeps every level sparse, for tests).
    pub dense_cells_per_member: usize,
}

impl Default for NeighbourList {
    fn default() -> Self {
        NeighbourList {
            row_start: Vec::new(),
            other: Vec::new(),
            shift: Vec::new(),
            hist: Vec::new(),
            slab_bounds: Vec::new(),
            wraps: false,
            builds: 0,
            pending: None,
            dense_cells_per_member: grid::DENSE_CELLS_PER_MEMBER,
        }
    }
}

/// Inputs of a build that describe the elements (already sorted by slab).
pub struct BuildInput<'a> {
    /// Positions.
    pub pos: &'a [DVec3],
    /// Radii.
    pub radius: &'a [f64],
    /// Stable tags (for history transfer).
    pub tag: &'a [u32],
    /// Body of each element (elements of one body never pair).
    pub body: &'a [u32],
    /// Whether an element is fixed (two fixed elements never pair).
    pub fixed: &'a [bool],
    /// Slab of each element (non-decreasing).
    pub slab: &'a [u32],
    /// Number of slabs.
    pub slabs: usize,
    /// Periodic box.
    pub space: Space,
    /// Verlet skin (m).
    pub skin: f64,
}

/// A contact history entry keyed by its sorted pair of element tags.
pub type Canon = (u64, ContactHistory);

impl NeighbourList {
    /// Rebuilds the list for the (sorted) elements, carrying history over from the previous
    /// list, whose rows were indexed by `old_tags`.
    pub fn rebuild(&mut self, input: &BuildInput, old_tags: &[u32]) {
        let saved = match self.pending.take() {
            Some(p) => p,
            None => self.canonical_history(old_tags),
        };
        let n = input.pos.len();
        let (level_of, r_max) = assign_levels(input.radius);
        let levels: Vec<Level> = (0..r_max.len())
            .map(|l| {
                let members: Vec<u32> = (0..n as u32).filter(|&i| level_of[i as usize] as usize == l).collect();
                Level::build(
                    &input.space,
                    input.pos,
                    input.radius,
                    &members,
                    r_max[l],
                    2.0 * r_max[l] + input.skin,
                    self.dense_cells_per_member,
                )
            })
            .collect();

        // Find each pair once and test it as (i, j), d = p_j − p_i. Pairs within one level,
        // cell by cell: each occupied cell meets itself and half of its neighbours (13 hash
        // lookups per cell, not 27 per element), with i the lower index.
        // Pairs across levels, from the element i of the finer level. Rows are sorted
        // afterwards, so the list does not depend on the order pairs are found in.
        let test = |i: usize, j: usize, out: &mut Vec<(u32, u32, u8)>| {
            if let Some(entry) = list_entry(input, i, j) {
                out.push(entry);
            }
        };
        const CELLS: usize = 1024;
        let mut found: Vec<Vec<(u32, u32, u8)>> = Vec::new();
        for level in &levels {
            let cells = level.cell_count();
            if level.is_dense() {
                found.par_extend((0..cells.div_ceil(CELLS)).into_par_iter().map(|c| {
                    let mut out = Vec::new();
                    level.for_each_close_pair(c * CELLS..((c + 1) * CELLS).min(cells), input.skin, |x, y| {
                        let (i, j) = if x < y { (x, y) } else { (y, x) };
                        test(i as usize, j as usize, &mut out);
                    });
                    out
                }));
                continue;
            }
            found.par_extend((0..cells.div_ceil(CELLS)).into_par_iter().map(|c| {
                let mut out = Vec::new();
                let mut near = [0usize; 27];
                for cell in c * CELLS..((c + 1) * CELLS).min(cells) {
                    let own = level.cell_members(cell);
                    let count = level.neighbour_cells(cell, &mut near);
                    for &other_cell in &near[..count] {
                        let others = level.cell_members(other_cell);
                        for (a, &x) in own.iter().enumerate() {
                            let others = if other_cell == cell { &others[a + 1..] } else { others };
                            for &y in others {
                                let (i, j) = if x < y { (x, y) } else { (y, x) };
                                test(i as usize, j as usize, &mut out);
                            }
                        }
                    }
                }
                out
            }));
        }
        if levels.len() > 1 {
            const CHUNK: usize = 2048;
            found.par_extend((0..n.div_ceil(CHUNK)).into_par_iter().map(|c| {
                let mut out = Vec::new();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let pi = input.pos[i];
                    let li = level_of[i] as usize;
                    for level in levels.iter().skip(li + 1) {
                        let reach = input.radius[i] + level.r_max + input.skin;
                        level.for_each_near(pi, reach, |j| test(i, j as usize, &mut out));
                    }
                }
                out
            }));
        }

        // Counting sort into rows, then sort each row by the other element.
        let mut counts = vec![0u32; n + 1];
        for part in &found {
            for &(o, _, _) in part {
                counts[o as usize + 1] += 1;
            }
        }
        for i in 0..n {
            counts[i + 1] += counts[i];
        }
        let total = counts[n] as usize;
        let mut fill = counts.clone();
        let mut entries = vec![(0u32, 0u8); total];
        for part in &found {
            for &(o, j, code) in part {
                let slot = &mut fill[o as usize];
                entries[*slot as usize] = (j, code);
                *slot += 1;
            }
        }
        drop(found);
        let row_start = counts;
        {
            let mut rows: Vec<&mut [(u32, u8)]> = Vec::with_capacity(n);
            let mut rest = entries.as_mut_slice();
            for i in 0..n {
                let (row, tail) = rest.split_at_mut((row_start[i + 1] - row_start[i]) as usize);
                rows.push(row);
                rest = tail;
            }
            rows.into_par_iter().for_each(|row| row.sort_unstable());
        }
        self.other = entries.iter().map(|e| e.0).collect();
        self.shift = entries.iter().map(|e| e.1).collect();
        drop(entries);
        self.row_start = row_start;
        self.restore_history(&saved, input.tag);

        self.slab_bounds = slab_bounds(input.slab, input.slabs);
        self.wraps = input.space.periodic[0] && input.slabs >= 2;
        self.builds += 1;
    }

    /// Active history entries keyed by the sorted tag pair; ξ stored as seen from the
    /// lower tag. `tags` are the tags of the rows' elements.
    pub fn canonical_history(&self, tags: &[u32]) -> Vec<Canon> {
        if self.row_start.len() != tags.len() + 1 {
            return Vec::new();
        }
        let mut saved: Vec<Canon> = (0..tags.len())
            .into_par_iter()
            .flat_map_iter(|i| {
                let range = self.row_start[i] as usize..self.row_start[i + 1] as usize;
                range.filter_map(move |k| {
                    let h = self.hist[k];
                    if h == ContactHistory::default() {
                        return None;
                    }
                    let (a, b) = (tags[i], tags[self.other[k] as usize]);
                    let (key, flip) = pair_key(a, b);
                    Some((key, if flip { ContactHistory { xi: -h.xi, ..h } } else { h }))
                })
            })
            .collect();
        saved.sort_unstable_by_key(|c| c.0);
        saved
    }

    fn restore_history(&mut self, saved: &[Canon], tags: &[u32]) {
        let n = tags.len();
        let mut hist = vec![ContactHistory::default(); self.other.len()];
        if !saved.is_empty() {
            let mut rows: Vec<(usize, &mut [ContactHistory])> = Vec::with_capacity(n);
            let mut rest = hist.as_mut_slice();
            for i in 0..n {
                let (row, tail) = rest.split_at_mut((self.row_start[i + 1] - self.row_start[i]) as usize);
                rows.push((i, row));
                rest = tail;
            }
            let (other, row_start) = (&self.other, &self.row_start);
            rows.into_par_iter().for_each(|(i, row)| {
                for (k, h) in row.iter_mut().enumerate() {
                    let j = other[row_start[i] as usize + k] as usize;
                    let (key, flip) = pair_key(tags[i], tags[j]);
                    if let Ok(s) = saved.binary_search_by_key(&key, |c| c.0) {
                        let c = saved[s].1;
                        *h = if flip { ContactHistory { xi: -c.xi, ..c } } else { c };
                    }
                }
            });
        }
        self.hist = hist;
    }

    /// Number of entries (pairs within the skin).
    pub fn len(&self) -> usize {
        self.other.len()
    }

    /// True when the list holds no pair.
    pub fn is_empty(&self) -> bool {
        self.other.is_empty()
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.row_start.capacity() * 4
            + self.other.capacity() * 4
            + self.shift.capacity()
            + self.hist.capacity() * std::mem::size_of::<ContactHistory>()
            + self.slab_bounds.capacity() * 8
    }
}

/// Sorted key of a tag pair, and whether (a, b) is reversed relative to it.
#[inline]
pub fn pair_key(a: u32, b: u32) -> (u64, bool) {
    if a < b {
        (((a as u64) << 32) | b as u64, false)
    } else {
        (((b as u64) << 32) | a as u64, true)
    }
}

/// The list entry of elements i and j, (owner, other, image code), when they may pair and
/// their nearest images are within r_i + r_j + skin.
#[inline]
fn list_entry(input: &BuildInput, i: usize, j: usize) -> Option<(u32, u32, u8)> {
    if !pairable(input, i, j) {
        return None;
    }
    let d = input.pos[j] - input.pos[i];
    let k = input.space.image(d);
    let l = input.space.len;
    let dd = d + DVec3::new(k[0] as f64 * l.x, k[1] as f64 * l.y, k[2] as f64 * l.z);
    let cut = input.radius[i] + input.radius[j] + input.skin;
    if dd.length_squared() >= cut * cut {
        return None;
    }
    let code = shift_code(k);
    Some(if owns(input, i, j) {
        (i as u32, j as u32, code)
    } else {
        (j as u32, i as u32, reverse_code(code))
    })
}

#[inline]
fn pairable(input: &BuildInput, i: usize, j: usize) -> bool {
    let same_body = input.body[i] != crate::particles::NO_BODY && input.body[i] == input.body[j];
    // Not two elements of one rigid body, nor two fixed ones.
    !(same_body || (input.fixed[i] && input.fixed[j]))
}

/// Owner rule: the element in the lower slab (with periodic x, cyclically: slab n−1 owns
/// pairs with slab 0), the lower index within one slab.
#[inline]
fn owns(input: &BuildInput, i: usize, j: usize) -> bool {
    let (si, sj) = (input.slab[i] as usize, input.slab[j] as usize);
    if si == sj {
        return i < j;
    }
    if !input.space.periodic[0] {
        return si < sj;
    }
    let n = input.slabs;
    if (si + 1) % n == sj {
        true
    } else if (sj + 1) % n == si {
        false
    } else {
        i < j
    }
}

fn slab_bounds(slab: &[u32], slabs: usize) -> Vec<usize> {
    let mut b = vec![0usize; slabs + 1];
    let mut k = 0;
    for s in 0..slabs {
        while k < slab.len() && (slab[k] as usize) < s {
            k += 1;
        }
        b[s] = k;
    }
    b[slabs] = slab.len();
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NO_BODY;
    use crate::rng::Rng;

    /// Every list entry, by testing all n² pairs (the search is what is checked here).
    fn brute_force(input: &BuildInput) -> Vec<(u32, u32, u8)> {
        let n = input.pos.len();
        let mut out: Vec<_> = (0..n)
            .flat_map(|i| (i + 1..n).filter_map(move |j| list_entry(input, i, j)))
            .collect();
        out.sort_unstable();
        out
    }

    fn entries(nl: &NeighbourList) -> Vec<(u32, u32, u8)> {
        let mut out = Vec::new();
        for i in 0..nl.row_start.len() - 1 {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                out.push((i as u32, nl.other[k], nl.shift[k]));
            }
        }
        out
    }

    /// A random mix of 5 µm and 15–35 µm elements (two grid levels), some fixed, some
    /// outside the periodic box by up to 20 µm (as fibre elements of a fibre whose centre is
    /// inside), sorted by slab; built with dense and with sparse cells, and compared with
    /// the brute-force list entry by entry.
    fn check(periodic: [bool; 3], len: DVec3, n: usize, seed: u64) {
        let mut rng = Rng::new(seed);
        let lo = DVec3::new(-1e-4, 2e-4, 0.0);
        let mut pos: Vec<DVec3> = (0..n)
            .map(|_| {
                let mut p = lo + DVec3::new(rng.uniform() * len.x, rng.uniform() * len.y, rng.uniform() * len.z);
                if rng.uniform() < 0.1 {
                    p.x += rng.range(-20e-6, 20e-6);
                }
                p
            })
            .collect();
        let radius: Vec<f64> = (0..n)
            .map(|_| {
                if rng.uniform() < 0.5 {
                    5e-6
                } else {
                    rng.range(15e-6, 35e-6)
                }
            })
            .collect();
        let fixed: Vec<bool> = (0..n).map(|_| rng.uniform() < 0.2).collect();
        let skin = 3e-6;
        let slabs = 4usize;
        let slab_w = len.x / slabs as f64;
        let slab_of = |x: f64| ((((x - lo.x) / slab_w).floor().max(0.0)) as usize).min(slabs - 1) as u32;
        pos.sort_by_key(|p| slab_of(p.x));
        let slab: Vec<u32> = pos.iter().map(|p| slab_of(p.x)).collect();
        let tag: Vec<u32> = (0..n as u32).collect();
        let body = vec![NO_BODY; n];
        let input = BuildInput {
            pos: &pos,
            radius: &radius,
            tag: &tag,
            body: &body,
            fixed: &fixed,
            slab: &slab,
            slabs,
            space: Space { lo, len, periodic },
            skin,
        };
        let expected = brute_force(&input);
        assert!(
            expected.len() > n / 2,
            "too few pairs ({}) to test anything",
            expected.len()
        );
        for dense in [grid::DENSE_CELLS_PER_MEMBER, 0] {
            let mut nl = NeighbourList {
                dense_cells_per_member: dense,
                ..Default::default()
            };
            nl.rebuild(&input, &tag);
            assert_eq!(entries(&nl), expected, "periodic {periodic:?}, dense limit {dense}");
        }
    }

    #[test]
    fn dense_and_sparse_grids_find_every_pair_once() {
        let len = DVec3::new(0.6e-3, 0.45e-3, 0.3e-3);
        check([true, true, false], len, 3000, 1);
        check([false, false, false], len, 3000, 2);
        check([true, true, true], len, 3000, 3);
        // Periodic y only 2.5 cells of the coarse level wide: the sparse path throughout.
        check([true, true, false], DVec3::new(0.6e-3, 0.19e-3, 0.3e-3), 1500, 4);
    }
}

//! Multi-level cell grid used at neighbour-list builds.
//!
//! Elements are split into size levels (a new level starts when a radius exceeds
//! [`LEVEL_RATIO`] × the level's smallest), each with cells of 2 r_max + skin. An element
//! queries only its own level and coarser ones, so a 5 µm fibre element never scans a cell
//! sized for 35 µm spheres (which would hold ~100 fibre elements), and each cross-level pair
//! is found exactly once, from its finer side. Cells are kept sparse (sorted keys), so the
//! memory follows the elements, not the domain volume.

use glam::DVec3;
use rayon::prelude::*;

/// Radius ratio that starts a new level. PA12 alone (15–35 µm, ratio 2.33) is one level;
/// with 5 µm fibre elements there are two.
pub const LEVEL_RATIO: f64 = 2.5;

/// Geometry shared by all levels: the periodic box.
#[derive(Clone, Copy, Debug)]
pub struct Space {
    /// Lower corner (m) of the periodic box (used on periodic axes only).
    pub lo: DVec3,
    /// Box lengths (m) (used on periodic axes only).
    pub len: DVec3,
    /// Which axes are periodic.
    pub periodic: [bool; 3],
}

impl Space {
    /// Minimum-image image shift k ∈ {−2, …, 2} per axis for the vector d = p_j − p_i: the
    /// periodic image of j nearest to i is at p_j + k·len. (Only centres of mass are wrapped
    /// into the box, so a fibre's elements may lie outside it and |k| can reach 2.)
    #[inline]
    pub fn image(&self, d: DVec3) -> [i8; 3] {
        let mut k = [0i8; 3];
        for a in 0..3 {
            if self.periodic[a] {
                // Comparisons instead of round(): |k| ≤ 2, and this runs for every candidate.
                let (l, mut x) = (self.len[a], d[a]);
                let half = 0.5 * l;
                while x > half && k[a] > -2 {
                    x -= l;
                    k[a] -= 1;
                }
                while x < -half && k[a] < 2 {
                    x += l;
                    k[a] += 1;
                }
            }
        }
        k
    }

    /// The 125 shift vectors indexed by [`shift_code`].
    pub fn shift_table(&self) -> [DVec3; SHIFTS] {
        let mut t = [DVec3::ZERO; SHIFTS];
        for (c, s) in t.iter_mut().enumerate() {
            let k = [(c / 25) as f64 - 2.0, ((c / 5) % 5) as f64 - 2.0, (c % 5) as f64 - 2.0];
            *s = DVec3::new(k[0] * self.len.x, k[1] * self.len.y, k[2] * self.len.z);
        }
        t
    }
}

/// Number of image shift codes.
pub const SHIFTS: usize = 125;

/// Code 0..125 of an image shift; 62 is no shift; the reverse pair has code 124 − c.
#[inline]
pub fn shift_code(k: [i8; 3]) -> u8 {
    ((k[0] + 2) * 25 + (k[1] + 2) * 5 + (k[2] + 2)) as u8
}

/// The code of the reverse pair (j, i) of a pair (i, j) with code `c`.
#[inline]
pub fn reverse_code(c: u8) -> u8 {
    (SHIFTS as u8 - 1) - c
}

/// One size level: its cells, dense or sparse.
///
/// Dense (the usual case): every cell of the members' bounding box (the whole period along
/// a periodic axis) is numbered, members are placed by a counting sort (no sort by key, no
/// hashing) and their wrapped centres and radii are stored in cell order, so that the pair
/// search reads candidates sequentially. Sparse, where the box holds more than
/// [`DENSE_CELLS_PER_MEMBER`] cells per member (a few elements spread over a large domain)
/// or a periodic axis has fewer than 3 cells: occupied cells only, sorted by key, found
/// through a hash table.
#[derive(Clone, Debug)]
pub struct Level {
    /// Largest radius in the level (m).
    pub r_max: f64,
    cell: DVec3,
    ncell: [i64; 3],
    origin: DVec3,
    keys: Vec<u64>,
    starts: Vec<u32>,
    items: Vec<u32>,
    table: CellTable,
    dense: Option<Dense>,
}

/// The dense cells of a level: `Level::starts` then has one entry per cell (plus one).
#[derive(Clone, Debug)]
struct Dense {
    /// Cells per axis.
    dims: [i64; 3],
    /// Period per axis (0 where not periodic).
    period: DVec3,
    /// Centre wrapped into the period and radius of each member, in cell order.
    packed: Vec<[f64; 4]>,
}

/// Largest number of dense cells per member before a level is kept sparse.
pub const DENSE_CELLS_PER_MEMBER: usize = 8;

/// Open-addressing hash from a cell key to its index in `keys` (power-of-two capacity,
/// load ≤ 1/2, linear probing). Lookups are deterministic; nothing iterates it.
#[derive(Clone, Debug, Default)]
struct CellTable {
    slots: Vec<(u64, u32)>,
    shift: u32,
}

const EMPTY: u64 = u64::MAX;

impl CellTable {
    fn new(keys: &[u64]) -> Self {
        let cap = (2 * keys.len()).next_power_of_two().max(2);
        let mut t = CellTable {
            slots: vec![(EMPTY, 0); cap],
            shift: 64 - cap.trailing_zeros(),
        };
        let mask = cap - 1;
        for (k, &key) in keys.iter().enumerate() {
            let mut h = t.hash(key);
            while t.slots[h].0 != EMPTY {
                h = (h + 1) & mask;
            }
            t.slots[h] = (key, k as u32);
        }
        t
    }

    #[inline]
    fn hash(&self, key: u64) -> usize {
        (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    #[inline]
    fn get(&self, key: u64) -> Option<usize> {
        let mask = self.slots.len() - 1;
        let mut h = self.hash(key);
        loop {
            let (k, v) = self.slots[h];
            if k == key {
                return Some(v as usize);
            }
            if k == EMPTY {
                return None;
            }
            h = (h + 1) & mask;
        }
    }
}

const BITS: u32 = 21;
const MASK: i64 = (1 << BITS) - 1;

impl Level {
    /// Builds the level's cells for `members` (element indices), cell size ≥ `cell_size`.
    pub fn build(
        space: &Space,
        pos: &[DVec3],
        radius: &[f64],
        members: &[u32],
        r_max: f64,
        cell_size: f64,
        dense_limit: usize,
    ) -> Level {
        let mut lo = DVec3::splat(f64::INFINITY);
        for &m in members {
            lo = lo.min(pos[m as usize]);
        }
        let mut cell = DVec3::splat(cell_size);
        let mut ncell = [0i64; 3];
        let mut origin = lo - DVec3::splat(cell_size);
        for a in 0..3 {
            if space.periodic[a] {
                let n = ((space.len[a] / cell_size).floor() as i64).max(1);
                ncell[a] = n;
                cell[a] = space.len[a] / n as f64;
                origin[a] = space.lo[a];
            }
        }
        let mut level = Level {
            r_max,
            cell,
            ncell,
            origin,
            keys: Vec::new(),
            starts: Vec::new(),
            items: Vec::new(),
            table: CellTable::default(),
            dense: None,
        };
        if level.build_dense(space, pos, radius, members, dense_limit) {
            return level;
        }
        let mut keyed: Vec<(u64, u32)> = members.iter().map(|&m| (level.key_of(pos[m as usize]), m)).collect();
        keyed.sort_unstable();
        level.items = keyed.iter().map(|&(_, m)| m).collect();
        for (k, &(key, _)) in keyed.iter().enumerate() {
            if level.keys.last() != Some(&key) {
                level.keys.push(key);
                level.starts.push(k as u32);
            }
        }
        level.starts.push(keyed.len() as u32);
        level.table = CellTable::new(&level.keys);
        level
    }

    /// Places the members in dense cells when the grid is small enough and every periodic
    /// axis has at least 3 cells (so that the 27 neighbour offsets reach 27 different
    /// cells); returns false, leaving the level untouched, otherwise.
    fn build_dense(&mut self, space: &Space, pos: &[DVec3], radius: &[f64], members: &[u32], limit: usize) -> bool {
        if members.is_empty() {
            return false;
        }
        let mut dims = [0i64; 3];
        let mut period = DVec3::ZERO;
        for a in 0..3 {
            if self.ncell[a] > 0 {
                if self.ncell[a] < 3 {
                    return false;
                }
                dims[a] = self.ncell[a];
                period[a] = space.len[a];
            } else {
                let hi = members
                    .iter()
                    .map(|&m| pos[m as usize][a])
                    .fold(f64::NEG_INFINITY, f64::max);
                dims[a] = self.coord(a, hi) + 1;
            }
        }
        let cells = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d.max(1) as usize));
        let cells = match cells {
            Some(c) if limit > 0 && c <= limit.saturating_mul(members.len()).max(4096) => c,
            _ => return false,
        };
        let index = |c: [i64; 3]| ((c[0] * dims[1] + c[1]) * dims[2] + c[2]) as usize;
        let cell_of: Vec<u32> = members
            .par_iter()
            .with_min_len(4096)
            .map(|&m| {
                let p = pos[m as usize];
                let c = [0, 1, 2].map(|a| self.coord(a, p[a]).clamp(0, dims[a] - 1));
                index(c) as u32
            })
            .collect();
        let mut starts = vec![0u32; cells + 1];
        for &c in &cell_of {
            starts[c as usize + 1] += 1;
        }
        for c in 0..cells {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; members.len()];
        let mut packed = vec![[0.0; 4]; members.len()];
        for (&m, &c) in members.iter().zip(&cell_of) {
            let slot = &mut fill[c as usize];
            let p = pos[m as usize];
            let mut w = p;
            for a in 0..3 {
                if period[a] > 0.0 {
                    w[a] = wrap_coordinate(p[a], space.lo[a], period[a]);
                }
            }
            items[*slot as usize] = m;
            packed[*slot as usize] = [w.x, w.y, w.z, radius[m as usize]];
            *slot += 1;
        }
        self.starts = starts;
        self.items = items;
        self.dense = Some(Dense { dims, period, packed });
        true
    }

    /// True when the level's cells are dense (see [`Level`]).
    #[inline]
    pub fn is_dense(&self) -> bool {
        self.dense.is_some()
    }

    /// Dense levels: calls `f(a, b)` (element indices, each pair once) for the pairs of
    /// members in the cells `cells` and their half stencil whose wrapped centres are nearer
    /// than r_a + r_b + skin, widened by a relative 1e-9 so that the caller's exact test on
    /// the unwrapped positions decides at the cut.
    pub fn for_each_close_pair(&self, cells: std::ops::Range<usize>, skin: f64, mut f: impl FnMut(u32, u32)) {
        let Some(dense) = &self.dense else {
            return;
        };
        let dims = dense.dims;
        let packed = &dense.packed;
        const WIDEN: f64 = 1.0 + 1e-9;
        let close = |a: &[f64; 4], b: &[f64; 4], shift: DVec3| {
            let d = DVec3::new(b[0], b[1], b[2]) + shift - DVec3::new(a[0], a[1], a[2]);
            let cut = (a[3] + b[3] + skin) * WIDEN;
            d.length_squared() < cut * cut
        };
        // The members of cells z_lo..=z_hi of column (x, y), as contiguous runs of `items`
        // (z is the fastest index), each with the periodic shift of its image.
        let column = |x: i64, y: i64, z_lo: i64, z_hi: i64, shift: DVec3, runs: &mut [(usize, usize, DVec3); 3]| {
            let base = ((x * dims[1] + y) * dims[2]) as usize;
            let mut n = 0;
            let mut push = |z0: i64, z1: i64, sz: f64| {
                if z0 <= z1 {
                    let (a, b) = (self.starts[base + z0 as usize], self.starts[base + z1 as usize + 1]);
                    if a < b {
                        runs[n] = (a as usize, b as usize, DVec3::new(shift.x, shift.y, sz));
                        n += 1;
                    }
                }
            };
            push(z_lo.max(0), z_hi.min(dims[2] - 1), 0.0);
            if dense.period.z > 0.0 {
                // One cell past an end of the period: the image lies a period away.
                if z_lo < 0 {
                    push(dims[2] - 1, dims[2] - 1, -dense.period.z);
                }
                if z_hi >= dims[2] {
                    push(0, 0, dense.period.z);
                }
            }
            n
        };
        // x or y one cell past the grid: wrapped with its shift where periodic, else none.
        let wrap_axis = |a: usize, q: i64| -> Option<(i64, f64)> {
            if (0..dims[a]).contains(&q) {
                Some((q, 0.0))
            } else if dense.period[a] == 0.0 {
                None
            } else if q < 0 {
                Some((q + dims[a], -dense.period[a]))
            } else {
                Some((q - dims[a], dense.period[a]))
            }
        };
        let mut runs = [(0usize, 0usize, DVec3::ZERO); 3];
        for c in cells {
            let (lo, hi) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            if lo == hi {
                continue;
            }
            for a in lo..hi {
                for b in a + 1..hi {
                    if close(&packed[a], &packed[b], DVec3::ZERO) {
                        f(self.items[a], self.items[b]);
                    }
                }
            }
            let (x, y, z) = (
                c as i64 / (dims[1] * dims[2]),
                (c as i64 / dims[2]) % dims[1],
                c as i64 % dims[2],
            );
            // The half stencil (HALF_STENCIL) by columns: (0, 0) above c only, (0, +1) and
            // (+1, −1…+1) whole, z − 1 … z + 1.
            for (dx, dy) in [(0i64, 0i64), (0, 1), (1, -1), (1, 0), (1, 1)] {
                let (Some((qx, sx)), Some((qy, sy))) = (wrap_axis(0, x + dx), wrap_axis(1, y + dy)) else {
                    continue;
                };
                let z_lo = if (dx, dy) == (0, 0) { z + 1 } else { z - 1 };
                let n = column(qx, qy, z_lo, z + 1, DVec3::new(sx, sy, 0.0), &mut runs);
                for &(klo, khi, shift) in &runs[..n] {
                    for a in lo..hi {
                        let pa = &packed[a];
                        for b in klo..khi {
                            if close(pa, &packed[b], shift) {
                                f(self.items[a], self.items[b]);
                            }
                        }
                    }
                }
            }
        }
    }

    #[inline]
    fn coord(&self, a: usize, x: f64) -> i64 {
        let c = floor_i64((x - self.origin[a]) / self.cell[a]);
        if self.ncell[a] > 0 {
            wrap_cell(c, self.ncell[a])
        } else {
            c
        }
    }

    #[inline]
    fn pack(c: [i64; 3]) -> u64 {
        (((c[0] & MASK) as u64) << (2 * BITS)) | (((c[1] & MASK) as u64) << BITS) | ((c[2] & MASK) as u64)
    }

    /// Sparse cell key of a position.
    #[inline]
    pub fn key_of(&self, p: DVec3) -> u64 {
        Self::pack([self.coord(0, p.x), self.coord(1, p.y), self.coord(2, p.z)])
    }

    /// Calls `f(j)` for every member within the cells covering the cube p ± reach, each
    /// member once: a periodic axis whose range spans all its cells visits each cell once.
    #[inline]
    pub fn for_each_near(&self, p: DVec3, reach: f64, mut f: impl FnMut(u32)) {
        let mut ranges = [[0i64; 2]; 3];
        for a in 0..3 {
            let lo = floor_i64((p[a] - reach - self.origin[a]) / self.cell[a]);
            let hi = floor_i64((p[a] + reach - self.origin[a]) / self.cell[a]);
            ranges[a] = if self.ncell[a] > 0 && hi - lo + 1 >= self.ncell[a] {
                [0, self.ncell[a] - 1]
            } else {
                [lo, hi]
            };
        }
        let wrap = |a: usize, c: i64| {
            if self.ncell[a] > 0 {
                c.rem_euclid(self.ncell[a])
            } else {
                c
            }
        };
        if let Some(dense) = &self.dense {
            let dims = dense.dims;
            for a in 0..3 {
                if self.ncell[a] == 0 {
                    ranges[a] = [ranges[a][0].max(0), ranges[a][1].min(dims[a] - 1)];
                }
            }
            for cx in ranges[0][0]..=ranges[0][1] {
                let x = wrap(0, cx);
                for cy in ranges[1][0]..=ranges[1][1] {
                    let y = wrap(1, cy);
                    for cz in ranges[2][0]..=ranges[2][1] {
                        let k = ((x * dims[1] + y) * dims[2] + wrap(2, cz)) as usize;
                        for &j in &self.items[self.starts[k] as usize..self.starts[k + 1] as usize] {
                            f(j);
                        }
                    }
                }
            }
            return;
        }
        for cx in ranges[0][0]..=ranges[0][1] {
            let x = wrap(0, cx);
            for cy in ranges[1][0]..=ranges[1][1] {
                let y = wrap(1, cy);
                for cz in ranges[2][0]..=ranges[2][1] {
                    if let Some(k) = self.table.get(Self::pack([x, y, wrap(2, cz)])) {
                        for &j in &self.items[self.starts[k] as usize..self.starts[k + 1] as usize] {
                            f(j);
                        }
                    }
                }
            }
        }
    }

    /// Number of cells: the occupied ones of a sparse level, all of a dense one.
    #[inline]
    pub fn cell_count(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// Members of cell `c` (an index below [`Level::cell_count`]).
    #[inline]
    pub fn cell_members(&self, c: usize) -> &[u32] {
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Writes to `out` cell `c` itself (first) and the occupied cells among its 26
    /// neighbours (periodic axes wrapped) that are paired from c's side; returns how many.
    /// Each pair of distinct neighbouring cells is listed from exactly one of them, so
    /// every pair of members closer than the cell size is met once: in one cell, or in c
    /// and a listed cell.
    pub fn neighbour_cells(&self, c: usize, out: &mut [usize; 27]) -> usize {
        debug_assert!(self.dense.is_none(), "sparse levels only");
        let key = self.keys[c];
        let at = [
            (key >> (2 * BITS)) as i64 & MASK,
            (key >> BITS) as i64 & MASK,
            key as i64 & MASK,
        ];
        let mut n = 0;
        if self.ncell.iter().all(|&m| m == 0 || m >= 3) {
            // Every offset in {−1, 0, 1}³ reaches a different cell, so each pair of
            // neighbouring cells is one offset o and −o apart: visit only the offsets after
            // (0, 0, 0) in lexicographic order (half the lookups), and the cell itself.
            out[0] = c;
            n = 1;
            for &(dx, dy, dz) in &HALF_STENCIL {
                let mut q = [at[0] + dx, at[1] + dy, at[2] + dz];
                for (a, v) in q.iter_mut().enumerate() {
                    if self.ncell[a] > 0 {
                        *v = wrap_cell(*v, self.ncell[a]);
                    }
                }
                if let Some(k) = self.table.get(Self::pack(q)) {
                    out[n] = k;
                    n += 1;
                }
            }
            return n;
        }
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let mut q = [at[0] + dx, at[1] + dy, at[2] + dz];
                    for (a, v) in q.iter_mut().enumerate() {
                        if self.ncell[a] > 0 {
                            *v = v.rem_euclid(self.ncell[a]);
                        }
                    }
                    if let Some(k) = self.table.get(Self::pack(q)) {
                        if !out[..n].contains(&k) {
                            out[n] = k;
                            n += 1;
                        }
                    }
                }
            }
        }
        // Keep the neighbours after c only: with the relation symmetric, each pair of
        // distinct cells is then visited from exactly one of them.
        out[..n].sort_unstable();
        let first = out[..n].partition_point(|&k| k < c);
        out.copy_within(first..n, 0);
        n - first
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.keys.capacity() * 8
            + self.starts.capacity() * 4
            + self.items.capacity() * 4
            + self.table.slots.capacity() * 16
            + self.dense.as_ref().map_or(0, |d| d.packed.capacity() * 32)
    }
}

/// The 13 cell offsets after (0, 0, 0) in lexicographic order: with their opposites and
/// (0, 0, 0) they make the 27-cell stencil.
const HALF_STENCIL: [(i64, i64, i64); 13] = [
    (0, 0, 1),
    (0, 1, -1),
    (0, 1, 0),
    (0, 1, 1),
    (1, -1, -1),
    (1, -1, 0),
    (1, -1, 1),
    (1, 0, -1),
    (1, 0, 0),
    (1, 0, 1),
    (1, 1, -1),
    (1, 1, 0),
    (1, 1, 1),
];

/// Splits radii into levels: returns (level of each element, r_max and r_min per level).
pub fn assign_levels(radius: &[f64]) -> (Vec<u8>, Vec<f64>) {
    // One level when the largest radius is within LEVEL_RATIO of the smallest (PA12 alone):
    // what the general rule below gives, without sorting every radius at every build.
    let (lo, hi) = radius
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &r| (l.min(r), h.max(r)));
    if !radius.is_empty() && hi <= LEVEL_RATIO * lo {
        return (vec![0; radius.len()], vec![hi]);
    }
    let mut distinct: Vec<f64> = radius.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let mut bounds: Vec<(f64, f64)> = Vec::new(); // (r_min, r_max)
    for r in distinct {
        match bounds.last_mut() {
            Some(b) if r <= LEVEL_RATIO * b.0 => b.1 = r,
            _ => bounds.push((r, r)),
        }
    }
    let level = radius
        .iter()
        .map(|&r| {
            bounds
                .iter()
                .position(|b| r <= b.1)
                .unwrap_or(bounds.len().saturating_sub(1)) as u8
        })
        .collect();
    (level, bounds.iter().map(|b| b.1).collect())
}

/// `v.rem_euclid(n)` (n > 0) without the division for the values one cell step outside
/// [0, n), which is all the stencil produces.
#[inline]
fn wrap_cell(v: i64, n: i64) -> i64 {
    if (0..n).contains(&v) {
        v
    } else if (-n..0).contains(&v) {
        v + n
    } else if (n..2 * n).contains(&v) {
        v - n
    } else {
        v.rem_euclid(n)
    }
}

/// `x.floor() as i64`, bit for bit (saturating, NaN to 0), without a call: the target's
/// baseline instruction set has no rounding instruction, and a neighbour build takes a few
/// floors per element.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `lo + (x − lo).rem_euclid(len)`, bit for bit, without the division (`fmod`) for a
/// coordinate already inside [lo, lo + len), as nearly every one is at a build.
#[inline]
pub fn wrap_coordinate(x: f64, lo: f64, len: f64) -> f64 {
    let d = x - lo;
    if (0.0..len).contains(&d) {
        lo + d
    } else {
        lo + d.rem_euclid(len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_floor_and_wrap_match_the_library() {
        let xs = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999,
            -2.000_001,
            1e15 + 0.5,
            -1e15 - 0.5,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            4_503_599_627_370_497.0,
            -4_503_599_627_370_497.0,
        ];
        for x in xs {
            assert_eq!(floor_i64(x), x.floor() as i64, "floor of {x}");
        }
        let (lo, len): (f64, f64) = (-1.3e-4, 3.24e-3);
        for x in [
            lo,
            lo + len,
            lo - 1e-9,
            lo + len + 2e-9,
            0.0,
            1e-3,
            -2e-3,
            lo + len * (1.0 - 1e-16),
        ] {
            let expect = lo + (x - lo).rem_euclid(len);
            assert_eq!(wrap_coordinate(x, lo, len).to_bits(), expect.to_bits(), "wrap of {x}");
        }
    }
}

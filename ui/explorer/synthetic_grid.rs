//! The neighbour grid of the synthetic stand-in: a uniform grid of cubic-ish cells, periodic
//! along y, rebuilt by counting sort each step; [`CellGrid::for_each_pair`] visits every
//! pair of elements closer than the cell size once (a half stencil of 13 neighbour cells
//! plus the cell itself).

/// A uniform grid over x ∈ [x0, x0 + nx·cx), y ∈ [0, width) periodic, z ∈ [0, nz·cz)
/// (elements outside are clamped into the edge cells).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    x0_m: f64,
    cell_m: [f64; 3],
    dims: [usize; 3],
    width_m: f64,
    /// `start[c]..start[c + 1]` indexes `items` for cell c.
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
    fill: Vec<u32>,
}

/// The 13 forward neighbours of a cell (the other 13 see this cell as theirs).
const HALF_STENCIL: [[i64; 3]; 13] = [
    [1, 0, 0],
    [-1, 1, 0],
    [0, 1, 0],
    [1, 1, 0],
    [-1, -1, 1],
    [0, -1, 1],
    [1, -1, 1],
    [-1, 0, 1],
    [0, 0, 1],
    [1, 0, 1],
    [-1, 1, 1],
    [0, 1, 1],
    [1, 1, 1],
];

impl CellGrid {
    /// A grid over `[x0, x1] × [0, width) × [0, z1]` with cells at least `min_cell_m` wide
    /// (along y the width is split into whole cells, at least 3 so the wrap is unambiguous).
    pub fn new(x0_m: f64, x1_m: f64, width_m: f64, z1_m: f64, min_cell_m: f64) -> Self {
        let nx = ((x1_m - x0_m) / min_cell_m).floor().max(1.0) as usize;
        let ny = (width_m / min_cell_m).floor().max(3.0) as usize;
        let nz = (z1_m / min_cell_m).floor().max(1.0) as usize;
        Self {
            x0_m,
            cell_m: [(x1_m - x0_m) / nx as f64, width_m / ny as f64, z1_m / nz as f64],
            dims: [nx, ny, nz],
            width_m,
            ..Self::default()
        }
    }

    fn coords(&self, p: &[f64; 3]) -> [usize; 3] {
        let ix = ((p[0] - self.x0_m) / self.cell_m[0]).floor();
        let iy = (p[1].rem_euclid(self.width_m) / self.cell_m[1]).floor();
        let iz = (p[2] / self.cell_m[2]).floor();
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        [
            clamp(ix, self.dims[0]),
            clamp(iy, self.dims[1]),
            clamp(iz, self.dims[2]),
        ]
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Sorts the elements at `positions` into cells.
    pub fn rebuild(&mut self, positions: &[[f64; 3]]) {
        let cells = self.dims.iter().product::<usize>();
        self.start.clear();
        self.start.resize(cells + 1, 0);
        self.cell_of.clear();
        for p in positions {
            let c = self.index(self.coords(p));
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(positions.len(), 0);
        self.fill.clone_from(&self.start);
        let fill = &mut self.fill;
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            self.items[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    /// Calls `f(i, j, d)` once for every pair closer than `reach(i, j)` (which must not
    /// exceed the smallest cell side), with `d` = pⱼ − pᵢ using the nearest periodic image in y.
    pub fn for_each_pair(
        &self,
        positions: &[[f64; 3]],
        reach: impl Fn(usize, usize) -> f64,
        mut f: impl FnMut(usize, usize, [f64; 3]),
    ) {
        let [nx, ny, nz] = self.dims;
        let w = self.width_m;
        let mut visit = |i: usize, j: usize| {
            let (a, b) = (positions[i], positions[j]);
            let mut d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            if d[1] > 0.5 * w {
                d[1] -= w;
            } else if d[1] < -0.5 * w {
                d[1] += w;
            }
            let r = reach(i, j);
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < r * r {
                f(i, j, d);
            }
        };
        for cz in 0..nz {
            for cy in 0..ny {
                for cx in 0..nx {
                    let here = self.index([cx, cy, cz]);
                    let own = &self.items[self.start[here] as usize..self.start[here + 1] as usize];
                    if own.is_empty() {
                        continue;
                    }
                    for (k, &i) in own.iter().enumerate() {
                        for &j in &own[k + 1..] {
                            visit(i as usize, j as usize);
                        }
                    }
                    for s in HALF_STENCIL {
                        let (x, z) = (cx as i64 + s[0], cz as i64 + s[2]);
                        if x < 0 || x >= nx as i64 || z < 0 || z >= nz as i64 {
                            continue;
                        }
                        let y = (cy as i64 + s[1]).rem_euclid(ny as i64);
                        let there = self.index([x as usize, y as usize, z as usize]);
                        let other = &self.items[self.start[there] as usize..self.start[there + 1] as usize];
                        for &i in own {
                            for &j in other {
                                visit(i as usize, j as usize);
                            }
                        }
                    }
                }
            }
        }
    }
}

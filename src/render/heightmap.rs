//! [`HeightMap`]: the surface of a synthetic deposit on a grid of columns (periodic in y),
//! used to stack spheres and rigid fibres into plausible piles without any physics.

/// Top surface height per grid column.
#[derive(Clone, Debug)]
pub(crate) struct HeightMap {
    x0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    z: Vec<f64>,
}

impl HeightMap {
    /// A flat map at z = 0 over x in [x0, x1) and y in [0, width), columns `cell` wide.
    pub fn new(x0: f64, x1: f64, width: f64, cell: f64) -> Self {
        let nx = (((x1 - x0) / cell).ceil() as usize).max(1);
        let ny = ((width / cell).ceil() as usize).max(1);
        Self {
            x0,
            cell,
            nx,
            ny,
            z: vec![0.0; nx * ny],
        }
    }

    /// Calls `f(index, squared horizontal distance)` for every column within `r` of (x, y)
    /// (y periodic, x clipped to the map).
    fn for_columns(&self, x: f64, y: f64, r: f64, mut f: impl FnMut(usize, f64)) {
        let span = (r / self.cell).ceil() as i64 + 1;
        let ci = ((x - self.x0) / self.cell).floor() as i64;
        let cj = (y / self.cell).floor() as i64;
        for i in ci - span..=ci + span {
            if i < 0 || i >= self.nx as i64 {
                continue;
            }
            let cx = self.x0 + (i as f64 + 0.5) * self.cell;
            for j in cj - span..=cj + span {
                let cy = (j as f64 + 0.5) * self.cell;
                // Unwrapped neighbour column: its distance is the periodic one.
                let dy = cy - y;
                let d2 = (cx - x).powi(2) + dy * dy;
                if d2 <= r * r {
                    let jj = j.rem_euclid(self.ny as i64) as usize;
                    f(i as usize * self.ny + jj, d2);
                }
            }
        }
    }

    /// The lowest centre height at which a sphere of radius `r` at (x, y) rests on the
    /// surface.
    pub fn rest_height(&self, x: f64, y: f64, r: f64) -> f64 {
        let mut z = r;
        self.for_columns(x, y, r, |k, d2| {
            z = z.max(self.z[k] + (r * r - d2).max(0.0).sqrt());
        });
        z
    }

    /// Raises the surface over a sphere of radius `r` centred at (x, y, z).
    pub fn add_sphere(&mut self, x: f64, y: f64, z: f64, r: f64) {
        let mut updates = Vec::new();
        self.for_columns(x, y, r, |k, d2| {
            updates.push((k, z + (r * r - d2).max(0.0).sqrt()));
        });
        for (k, top) in updates {
            self.z[k] = self.z[k].max(top);
        }
    }

    /// The lowest lift such that every sphere (x, y, z + lift, r) of a rigid chain rests on or
    /// above the surface.
    pub fn rest_lift(&self, spheres: &[[f64; 4]]) -> f64 {
        spheres
            .iter()
            .map(|s| self.rest_height(s[0], s[1], s[3]) - s[2])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

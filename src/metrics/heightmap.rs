//! The bed's top surface on an x–y grid (Fig. 4): per cell the highest powder point above the
//! cell centre; RMS roughness and the empty-area fraction.

use glam::DVec3;

/// A height map over x ∈ [x0, x0 + nx·cell), y ∈ [0, ny·cell) (periodic in y).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightMap {
    /// Start in x (m).
    pub x0: f64,
    /// Cell size (m).
    pub cell: f64,
    /// Cells in x.
    pub nx: usize,
    /// Cells in y.
    pub ny: usize,
    /// Height per cell (m), row-major in y; NaN where no powder lies above the cell centre.
    pub heights: Vec<f64>,
}

impl HeightMap {
    /// Rasterises spheres (centre, radius) over the area; periodic in y with `width`.
    pub fn build(spheres: impl Iterator<Item = (DVec3, f64)>, x0: f64, x1: f64, width: f64, cell: f64) -> HeightMap {
        let nx = (((x1 - x0) / cell).floor() as usize).max(1);
        let ny = ((width / cell).round() as usize).max(1);
        let cy = width / ny as f64;
        let mut heights = vec![f64::NAN; nx * ny];
        for (p, r) in spheres {
            let ix0 = ((p.x - r - x0) / cell).floor() as i64;
            let ix1 = ((p.x + r - x0) / cell).floor() as i64;
            let iy0 = ((p.y - r) / cy).floor() as i64;
            let iy1 = ((p.y + r) / cy).floor() as i64;
            for ix in ix0.max(0)..=ix1.min(nx as i64 - 1) {
                let xc = x0 + (ix as f64 + 0.5) * cell;
                for iy in iy0..=iy1 {
                    let yc = (iy as f64 + 0.5) * cy;
                    let d2 = (xc - p.x).powi(2) + (yc - p.y).powi(2);
                    if d2 > r * r {
                        continue;
                    }
                    let top = p.z + (r * r - d2).sqrt();
                    let k = ix as usize * ny + iy.rem_euclid(ny as i64) as usize;
                    let hk = &mut heights[k];
                    if hk.is_nan() || top > *hk {
                        *hk = top;
                    }
                }
            }
        }
        HeightMap {
            x0,
            cell,
            nx,
            ny,
            heights,
        }
    }

    /// Fraction of cells with no powder.
    pub fn empty_fraction(&self) -> f64 {
        self.heights.iter().filter(|h| h.is_nan()).count() as f64 / self.heights.len().max(1) as f64
    }

    /// RMS deviation of the non-empty cells' heights from their mean (m).
    pub fn rms_roughness(&self) -> f64 {
        let full: Vec<f64> = self.heights.iter().copied().filter(|h| !h.is_nan()).collect();
        if full.is_empty() {
            return 0.0;
        }
        let mean = full.iter().sum::<f64>() / full.len() as f64;
        (full.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / full.len() as f64).sqrt()
    }

    /// Mean height of the non-empty cells (m).
    pub fn mean_height(&self) -> f64 {
        let full: Vec<f64> = self.heights.iter().copied().filter(|h| !h.is_nan()).collect();
        if full.is_empty() {
            0.0
        } else {
            full.iter().sum::<f64>() / full.len() as f64
        }
    }
}

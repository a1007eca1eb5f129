//! [`ColorMap`]: the colour maps of the renderer, as sRGB control points interpolated
//! linearly, shared by the GPU instance colours and the CPU-drawn colour bars (so a bar's
//! end colours are exactly the map's end values).

/// A colour map from t in [0, 1] to sRGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ColorMap {
    /// Perceptually uniform sequential (matplotlib's viridis): speed.
    Viridis,
    /// Diverging blue–white–red (ColorBrewer RdBu reversed): signed u_x, white at 0.
    Diverging,
    /// Rainbow (a turbo-like map): height, as the paper's Fig. 4.
    Turbo,
    /// Sequential (matplotlib's plasma): coordination number.
    Plasma,
    /// Light orange to dark red: contact-force magnitude.
    Force,
}

const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 45, 123],
    [59, 82, 139],
    [44, 114, 142],
    [33, 145, 140],
    [40, 174, 128],
    [94, 201, 98],
    [173, 220, 48],
    [253, 231, 37],
];

const DIVERGING: [[u8; 3]; 11] = [
    [5, 48, 97],
    [33, 102, 172],
    [67, 147, 195],
    [146, 197, 222],
    [209, 229, 240],
    [247, 247, 247],
    [253, 219, 199],
    [244, 165, 130],
    [214, 96, 77],
    [178, 24, 43],
    [103, 0, 31],
];

const TURBO: [[u8; 3]; 11] = [
    [48, 18, 59],
    [65, 69, 171],
    [70, 117, 237],
    [57, 162, 252],
    [27, 207, 212],
    [36, 236, 166],
    [97, 252, 108],
    [164, 252, 59],
    [225, 221, 55],
    [249, 150, 38],
    [200, 40, 5],
];

const PLASMA: [[u8; 3]; 10] = [
    [13, 8, 135],
    [70, 3, 159],
    [114, 1, 168],
    [156, 23, 158],
    [189, 55, 134],
    [216, 87, 107],
    [237, 121, 83],
    [251, 159, 58],
    [253, 202, 38],
    [240, 249, 33],
];

const FORCE: [[u8; 3]; 5] = [[254, 196, 79], [253, 141, 60], [240, 59, 32], [189, 0, 38], [90, 0, 30]];

impl ColorMap {
    /// The control points, evenly spaced over [0, 1].
    pub fn control_points(&self) -> &'static [[u8; 3]] {
        match self {
            ColorMap::Viridis => &VIRIDIS,
            ColorMap::Diverging => &DIVERGING,
            ColorMap::Turbo => &TURBO,
            ColorMap::Plasma => &PLASMA,
            ColorMap::Force => &FORCE,
        }
    }

    /// The sRGB colour at `t` (clamped to [0, 1]; NaN maps to 0).
    pub fn sample(&self, t: f32) -> [u8; 3] {
        let pts = self.control_points();
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let x = t * (pts.len() - 1) as f32;
        let i = (x.floor() as usize).min(pts.len() - 2);
        let f = x - i as f32;
        let (a, b) = (pts[i], pts[i + 1]);
        std::array::from_fn(|k| {
            let v = f32::from(a[k]) + (f32::from(b[k]) - f32::from(a[k])) * f;
            v.round().clamp(0.0, 255.0) as u8
        })
    }

    /// The colour at t = 0.
    pub fn low_end(&self) -> [u8; 3] {
        self.sample(0.0)
    }

    /// The colour at t = 1.
    pub fn high_end(&self) -> [u8; 3] {
        self.sample(1.0)
    }
}

/// Packs an sRGB colour and alpha into the little-endian RGBA u32 the shaders unpack.
pub(crate) fn pack_rgba(c: [u8; 3], alpha: u8) -> u32 {
    u32::from_le_bytes([c[0], c[1], c[2], alpha])
}

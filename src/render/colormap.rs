//! [`ColorMap`]: the colour maps of the renderer, from the `colorous` crate (the d3 /
//! matplotlib / ColorBrewer definitions), shared by the GPU instance colours and the
//! CPU-drawn colour bars (so a bar's end colours are exactly the map's end values).

/// A colour map from t in [0, 1] to sRGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ColorMap {
    /// Perceptually uniform sequential (matplotlib's viridis): speed.
    Viridis,
    /// Diverging blue–white–red (ColorBrewer RdBu reversed): signed u_x, white at 0.
    Diverging,
    /// Rainbow (Google's Turbo): height, as the paper's Fig. 4.
    Turbo,
    /// Sequential (matplotlib's plasma): coordination number.
    Plasma,
    /// Light orange to dark red (ColorBrewer YlOrRd from its orange on): contact-force
    /// magnitude.
    Force,
}

/// Where the force map starts on YlOrRd: its pale yellows would vanish on the light
/// background of the gap view.
const FORCE_START: f64 = 0.3;

/// Points a colour bar is drawn through (linear between them, as the GPU instances'
/// colours are sampled exactly: 32 segments keep the bar within a level or two of the map).
pub const BAR_POINTS: usize = 33;

impl ColorMap {
    /// The sRGB colour at `t` (clamped to [0, 1]; NaN maps to 0).
    pub fn sample(&self, t: f32) -> [u8; 3] {
        let t = if t.is_nan() { 0.0 } else { f64::from(t.clamp(0.0, 1.0)) };
        let c = match self {
            ColorMap::Viridis => colorous::VIRIDIS.eval_continuous(t),
            ColorMap::Diverging => colorous::RED_BLUE.eval_continuous(1.0 - t),
            ColorMap::Turbo => colorous::TURBO.eval_continuous(t),
            ColorMap::Plasma => colorous::PLASMA.eval_continuous(t),
            ColorMap::Force => colorous::YELLOW_ORANGE_RED.eval_continuous(FORCE_START + (1.0 - FORCE_START) * t),
        };
        [c.r, c.g, c.b]
    }

    /// [`BAR_POINTS`] colours evenly spaced over [0, 1], for drawing a colour bar.
    pub fn control_points(&self) -> Vec<[u8; 3]> {
        (0..BAR_POINTS)
            .map(|k| self.sample(k as f32 / (BAR_POINTS - 1) as f32))
            .collect()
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

//! [`ColorMode`]: what the element colours show (species, speed, u_x, height, coordination),
//! the value of each element in that mode, its display unit and the auto range.

use crate::render::colormap::ColorMap;
use crate::render::frame::{ElementData, Species};

/// What the element colours show.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColorMode {
    /// PA12, carbon fibre and frozen substrate particles in fixed colours.
    #[default]
    Species,
    /// Speed |v| (viridis, mm/s).
    Speed,
    /// Velocity along the spreading direction u_x (diverging, white at 0, mm/s).
    Ux,
    /// Height z of the element centre (rainbow, µm), as the paper's Fig. 4.
    Height,
    /// Coordination number of the element's body (plasma, contacts).
    Coordination,
}

/// A value range in the mode's SI unit (m/s, m, or contacts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorRange {
    /// Value drawn with the map's low end.
    pub min: f32,
    /// Value drawn with the map's high end.
    pub max: f32,
}

/// PA12 colour (sRGB): ivory, as the powder looks.
pub const PA12_SRGB: [u8; 3] = [232, 212, 166];
/// Carbon-fibre colour (sRGB): charcoal.
pub const CARBON_FIBRE_SRGB: [u8; 3] = [48, 48, 56];
/// Frozen substrate-particle colour (sRGB): steel blue-grey. In the value modes frozen
/// elements keep this colour and stay out of the auto range (they are not powder).
pub const FROZEN_SRGB: [u8; 3] = [128, 146, 176];

impl ColorMode {
    /// All modes, in a fixed order.
    pub const ALL: [ColorMode; 5] = [
        ColorMode::Species,
        ColorMode::Speed,
        ColorMode::Ux,
        ColorMode::Height,
        ColorMode::Coordination,
    ];

    /// Lower-case name as the CLI spells it.
    pub fn name(&self) -> &'static str {
        match self {
            ColorMode::Species => "species",
            ColorMode::Speed => "speed",
            ColorMode::Ux => "ux",
            ColorMode::Height => "height",
            ColorMode::Coordination => "coordination",
        }
    }

    /// The mode of a CLI name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The colour map of a value mode (`None` for `Species`).
    pub fn colormap(&self) -> Option<ColorMap> {
        match self {
            ColorMode::Species => None,
            ColorMode::Speed => Some(ColorMap::Viridis),
            ColorMode::Ux => Some(ColorMap::Diverging),
            ColorMode::Height => Some(ColorMap::Turbo),
            ColorMode::Coordination => Some(ColorMap::Plasma),
        }
    }

    /// Legend title.
    pub fn title(&self) -> &'static str {
        match self {
            ColorMode::Species => "species",
            ColorMode::Speed => "speed |v|",
            ColorMode::Ux => "velocity u_x",
            ColorMode::Height => "height z",
            ColorMode::Coordination => "coordination number",
        }
    }

    /// Display unit and the factor from the SI value to it.
    pub fn display_unit(&self) -> (&'static str, f64) {
        match self {
            ColorMode::Species => ("", 1.0),
            ColorMode::Speed | ColorMode::Ux => ("mm/s", 1e3),
            ColorMode::Height => ("µm", 1e6),
            ColorMode::Coordination => ("contacts", 1.0),
        }
    }

    /// The SI value of element `i` in this mode (0 for `Species`).
    pub fn value(&self, el: &ElementData, i: usize) -> f32 {
        match self {
            ColorMode::Species => 0.0,
            ColorMode::Speed => {
                let v = el.velocity_m_s[i];
                (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
            }
            ColorMode::Ux => el.velocity_m_s[i][0],
            ColorMode::Height => el.position_m[i][2],
            ColorMode::Coordination => f32::from(el.coordination[i]),
        }
    }

    /// The range from the data: speed and coordination from 0 to the maximum, u_x symmetric
    /// about 0, height from the lowest to the highest centre. Frozen and undrawable elements
    /// and non-finite values are skipped; an empty or flat range is widened so min < max.
    pub fn auto_range(&self, el: &ElementData) -> ColorRange {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for i in 0..el.len() {
            if el.species[i] == Species::Frozen || !el.is_drawable(i) {
                continue;
            }
            let v = self.value(el, i);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if lo > hi {
            (lo, hi) = (0.0, 0.0);
        }
        let (min, max) = match self {
            ColorMode::Speed | ColorMode::Coordination => (0.0, hi.max(0.0)),
            ColorMode::Ux => {
                let m = lo.abs().max(hi.abs());
                let m = if m > 0.0 { m } else { self.flat_pad() };
                (-m, m)
            }
            _ => (lo, hi),
        };
        widen(ColorRange { min, max }, self.flat_pad())
    }

    /// Half-width given to a flat range, SI.
    fn flat_pad(&self) -> f32 {
        match self {
            ColorMode::Speed | ColorMode::Ux => 1e-3,
            ColorMode::Height => 1e-6,
            _ => 1.0,
        }
    }

    /// The sRGB colour of element `i` for `range`.
    pub fn element_srgb(&self, el: &ElementData, i: usize, range: &ColorRange) -> [u8; 3] {
        let species = el.species[i];
        match (self.colormap(), species) {
            (_, Species::Frozen) => FROZEN_SRGB,
            (None, Species::Pa12) => PA12_SRGB,
            (None, Species::CarbonFibre) => CARBON_FIBRE_SRGB,
            (Some(map), _) => map.sample(range.normalise(self.value(el, i))),
        }
    }
}

impl ColorRange {
    /// Where `v` falls in the range, 0 at `min` and 1 at `max` (unclamped).
    pub fn normalise(&self, v: f32) -> f32 {
        let span = self.max - self.min;
        if span > 0.0 {
            (v - self.min) / span
        } else {
            1.0
        }
    }

    /// True when both ends are finite and min < max.
    pub fn is_valid(&self) -> bool {
        self.min.is_finite() && self.max.is_finite() && self.min < self.max
    }
}

/// Widens a flat (or inverted) range about its centre so that min < max.
pub(crate) fn widen(r: ColorRange, pad: f32) -> ColorRange {
    if r.max > r.min {
        return r;
    }
    let c = 0.5 * (r.min + r.max);
    if c == 0.0 && pad > 0.0 && r.min == 0.0 {
        return ColorRange { min: 0.0, max: pad };
    }
    ColorRange {
        min: c - pad,
        max: c + pad,
    }
}

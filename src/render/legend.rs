//! [`Legend`]: what the colours of a prepared frame mean (a colour bar with its range and
//! unit, or the species swatches), as plain data an explorer can draw with its own widgets;
//! [`crate::render::legend_draw`] draws it onto a PNG.

use crate::render::color_mode::{ColorMode, ColorRange, CARBON_FIBRE_SRGB, FROZEN_SRGB, PA12_SRGB};
use crate::render::colormap::ColorMap;

/// Where a colour range came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RangeSource {
    /// Taken from the frame's data.
    Auto,
    /// Given in the view options.
    Fixed,
}

/// A continuous colour bar.
#[derive(Clone, Debug, PartialEq)]
pub struct ColorBar {
    /// What the colour shows, e.g. "speed |v|".
    pub title: String,
    /// Display unit, e.g. "mm/s".
    pub unit: String,
    /// The colour map (low end at `min`).
    pub map: ColorMap,
    /// Value at the low end, in `unit`.
    pub min: f64,
    /// Value at the high end, in `unit`.
    pub max: f64,
    /// Auto or fixed range.
    pub source: RangeSource,
    /// An extra line, e.g. how many contacts the threshold hides.
    pub note: Option<String>,
    /// The values are whole numbers (labels without decimals).
    pub integer: bool,
}

/// One legend of a frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Legend {
    /// A colour bar (value modes, contact forces).
    Bar(ColorBar),
    /// Named swatches (species).
    Swatches {
        /// Title.
        title: String,
        /// (label, sRGB colour) pairs.
        entries: Vec<(String, [u8; 3])>,
    },
}

impl Legend {
    /// The element-colour legend of a mode with the range in use (SI).
    pub fn for_elements(mode: ColorMode, range: ColorRange, source: RangeSource) -> Legend {
        let Some(map) = mode.colormap() else {
            return Legend::Swatches {
                title: "species".to_owned(),
                entries: vec![
                    ("PA12".to_owned(), PA12_SRGB),
                    ("carbon fibre".to_owned(), CARBON_FIBRE_SRGB),
                    ("frozen".to_owned(), FROZEN_SRGB),
                ],
            };
        };
        let (unit, scale) = mode.display_unit();
        Legend::Bar(ColorBar {
            title: mode.title().to_owned(),
            unit: unit.to_owned(),
            map,
            min: f64::from(range.min) * scale,
            max: f64::from(range.max) * scale,
            source,
            note: None,
            integer: mode == ColorMode::Coordination,
        })
    }

    /// The force-network legend: range in newtons, shown in a unit that fits its maximum.
    pub fn for_forces(range: ColorRange, source: RangeSource, shown: usize, total: usize) -> Legend {
        let (unit, scale) = force_unit(f64::from(range.max.abs().max(range.min.abs())));
        Legend::Bar(ColorBar {
            title: "contact force |F|".to_owned(),
            unit: unit.to_owned(),
            map: ColorMap::Force,
            min: f64::from(range.min) * scale,
            max: f64::from(range.max) * scale,
            source,
            note: Some(format!("{shown} of {total} contacts shown")),
            integer: false,
        })
    }
}

/// A unit (nN, µN, mN, N) and the factor from newtons to it, for forces up to `max_n`.
pub fn force_unit(max_n: f64) -> (&'static str, f64) {
    if max_n < 1e-6 {
        ("nN", 1e9)
    } else if max_n < 1e-3 {
        ("µN", 1e6)
    } else if max_n < 1.0 {
        ("mN", 1e3)
    } else {
        ("N", 1.0)
    }
}

/// Formats a legend number with as many decimals as a range `span` wide needs (3
/// significant digits of the span), with a plain minus sign.
pub fn format_value(v: f64, span: f64) -> String {
    let span = span.abs();
    let decimals = if span > 0.0 && span.is_finite() {
        (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    // "-0.0" reads as noise.
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_owned()
    } else {
        s
    }
}

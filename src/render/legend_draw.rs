//! Draws [`Legend`]s onto a read-back picture on the CPU: panels stacked at the top-left,
//! each a colour bar (exact colour-map samples, first column = low end, last = high end)
//! with its title, unit, end and middle values and whether the range is auto or fixed, or
//! the species swatches. An explorer that labels with egui skips this and reads the
//! `Legend` data instead.

use crate::render::error::RenderError;
use crate::render::legend::{format_value, ColorBar, Legend, RangeSource};
use crate::render::text::{blend_pixel, TextPainter};

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// Where one legend was drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LegendPanel {
    /// The whole panel.
    pub panel: PixelRect,
    /// The colour bar inside it (`None` for swatches).
    pub bar: Option<PixelRect>,
}

const TEXT_SRGB: [u8; 3] = [20, 22, 26];
const BORDER_SRGB: [u8; 3] = [150, 154, 160];
const PANEL_SRGB: [u8; 3] = [255, 255, 255];

/// Sizes of one legend layout, scaled with the picture height.
struct Metrics {
    font_px: f32,
    pad: f32,
    margin: f32,
    bar_w: f32,
    bar_h: f32,
    line: f32,
}

impl Metrics {
    fn new(w: u32, h: u32, text: &TextPainter) -> Self {
        let s = (h as f32 / 300.0).clamp(1.0, 3.0);
        let font_px = 13.0 * s;
        Self {
            font_px,
            pad: (5.0 * s).round(),
            margin: (6.0 * s).round(),
            bar_w: (w as f32 * 0.3).clamp(60.0, 260.0 * s).round(),
            bar_h: (10.0 * s).round(),
            line: text.line_height(font_px).ceil(),
        }
    }
}

/// Draws `legends` top-left on `img`, one panel under the other (a panel that does not fit
/// is left out); returns where each was drawn.
pub fn draw_legends(img: &mut image::RgbaImage, legends: &[Legend]) -> Result<Vec<LegendPanel>, RenderError> {
    let text = TextPainter::new()?;
    let m = Metrics::new(img.width(), img.height(), &text);
    let mut y = m.margin;
    let mut panels = Vec::with_capacity(legends.len());
    for legend in legends {
        let (lines, bar) = match legend {
            Legend::Bar(b) => (bar_lines(b), true),
            Legend::Swatches { title, entries } => {
                let mut lines = vec![title.clone()];
                lines.extend(entries.iter().map(|(l, _)| format!("       {l}")));
                (lines, false)
            }
        };
        let text_w = lines.iter().map(|l| text.width(m.font_px, l)).fold(0.0, f32::max);
        let inner_w = if bar { text_w.max(m.bar_w) } else { text_w };
        let inner_h = if bar {
            // title, bar, numbers, note
            m.line + 3.0 + m.bar_h + 2.0 + m.line + m.line
        } else {
            m.line * lines.len() as f32
        };
        let panel = rect(m.margin, y, inner_w + 2.0 * m.pad, inner_h + 2.0 * m.pad);
        if panel.y + panel.height > img.height() || panel.x + panel.width > img.width() {
            break;
        }
        fill(img, panel, PANEL_SRGB, 0.85);
        outline(img, panel, BORDER_SRGB);
        let (x0, y0) = (m.margin + m.pad, y + m.pad);
        let bar_rect = match legend {
            Legend::Bar(b) => Some(draw_bar(img, &text, &m, b, x0, y0)),
            Legend::Swatches { title, entries } => {
                text.draw(img, x0, y0, m.font_px, TEXT_SRGB, title);
                for (k, (label, colour)) in entries.iter().enumerate() {
                    let ly = y0 + m.line * (k + 1) as f32;
                    let sw = rect(x0, ly + 0.15 * m.line, 2.2 * m.pad + 4.0, 0.7 * m.line);
                    fill(img, sw, *colour, 1.0);
                    outline(img, sw, BORDER_SRGB);
                    let lx = x0 + text.width(m.font_px, "       ");
                    text.draw(img, lx, ly, m.font_px, TEXT_SRGB, label);
                }
                None
            }
        };
        panels.push(LegendPanel { panel, bar: bar_rect });
        y += panel.height as f32 + m.margin;
    }
    Ok(panels)
}

/// Title and note lines of a bar (the widths decide the panel's).
fn bar_lines(b: &ColorBar) -> Vec<String> {
    vec![bar_title(b), bar_note(b)]
}

fn bar_title(b: &ColorBar) -> String {
    if b.unit.is_empty() {
        b.title.clone()
    } else {
        format!("{} ({})", b.title, b.unit)
    }
}

fn bar_note(b: &ColorBar) -> String {
    let source = match b.source {
        RangeSource::Auto => "auto range",
        RangeSource::Fixed => "fixed range",
    };
    match &b.note {
        Some(n) => format!("{source}; {n}"),
        None => source.to_owned(),
    }
}

fn draw_bar(img: &mut image::RgbaImage, text: &TextPainter, m: &Metrics, b: &ColorBar, x0: f32, y0: f32) -> PixelRect {
    text.draw(img, x0, y0, m.font_px, TEXT_SRGB, &bar_title(b));
    let bar = rect(x0, y0 + m.line + 3.0, m.bar_w, m.bar_h);
    let n = bar.width.max(2);
    for col in 0..bar.width {
        let t = col as f32 / (n - 1) as f32;
        let c = b.map.sample(t);
        for row in 0..bar.height {
            blend_pixel(img, i64::from(bar.x + col), i64::from(bar.y + row), c, 1.0);
        }
    }
    // The border lies outside the bar, so its end columns stay exact samples.
    let border = PixelRect {
        x: bar.x.saturating_sub(1),
        y: bar.y.saturating_sub(1),
        width: bar.width + 2,
        height: bar.height + 2,
    };
    outline(img, border, BORDER_SRGB);
    // Whole numbers print without decimals (a span of 1e3 asks for none).
    let span = if b.integer { 1e3 } else { b.max - b.min };
    let ny = (bar.y + bar.height) as f32 + 2.0;
    let (lo, hi) = (format_value(b.min, span), format_value(b.max, span));
    let mid = format_value(0.5 * (b.min + b.max), span);
    let right = (bar.x + bar.width) as f32;
    text.draw(img, x0, ny, m.font_px, TEXT_SRGB, &lo);
    let hi_w = text.width(m.font_px, &hi);
    text.draw(img, right - hi_w, ny, m.font_px, TEXT_SRGB, &hi);
    let mid_w = text.width(m.font_px, &mid);
    let centre = x0 + 0.5 * bar.width as f32;
    let lo_end = x0 + text.width(m.font_px, &lo);
    let whole = !b.integer || (0.5 * (b.min + b.max)).fract() == 0.0;
    if whole && centre - 0.5 * mid_w > lo_end + 6.0 && centre + 0.5 * mid_w < right - hi_w - 6.0 {
        text.draw(img, centre - 0.5 * mid_w, ny, m.font_px, TEXT_SRGB, &mid);
    }
    text.draw(img, x0, ny + m.line, m.font_px, TEXT_SRGB, &bar_note(b));
    bar
}

pub(crate) fn rect(x: f32, y: f32, w: f32, h: f32) -> PixelRect {
    PixelRect {
        x: x.round().max(0.0) as u32,
        y: y.round().max(0.0) as u32,
        width: w.round().max(1.0) as u32,
        height: h.round().max(1.0) as u32,
    }
}

pub(crate) fn fill(img: &mut image::RgbaImage, r: PixelRect, color: [u8; 3], alpha: f32) {
    for y in r.y..r.y + r.height {
        for x in r.x..r.x + r.width {
            blend_pixel(img, i64::from(x), i64::from(y), color, alpha);
        }
    }
}

pub(crate) fn outline(img: &mut image::RgbaImage, r: PixelRect, color: [u8; 3]) {
    let (x1, y1) = (r.x + r.width - 1, r.y + r.height - 1);
    for x in r.x..=x1 {
        blend_pixel(img, i64::from(x), i64::from(r.y), color, 1.0);
        blend_pixel(img, i64::from(x), i64::from(y1), color, 1.0);
    }
    for y in r.y..=y1 {
        blend_pixel(img, i64::from(r.x), i64::from(y), color, 1.0);
        blend_pixel(img, i64::from(x1), i64::from(y), color, 1.0);
    }
}

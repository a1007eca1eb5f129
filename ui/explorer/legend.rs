//! The renderer's legends ([`Legend`]: colour bars and species swatches) drawn with egui's
//! painter in the top-right corner of the 3D view, so they are part of the window (and of
//! its screenshots) and stay sharp at any size.

use egui::{pos2, vec2, Align2, Color32, FontId, Mesh, Painter, Rect, Stroke};
use spreadscope::render::{format_value, ColorBar, Legend, RangeSource};

/// Width of one legend box, points.
const BOX_W: f32 = 176.0;
/// Height of the colour bar itself, points.
const BAR_H: f32 = 10.0;
const PAD: f32 = 6.0;
const TEXT: Color32 = Color32::from_rgb(30, 30, 36);

/// Draws `legends` stacked down the right edge of `view`.
pub fn legends_ui(painter: &Painter, view: Rect, legends: &[Legend]) {
    let mut top = view.top() + PAD;
    let left = view.right() - BOX_W - PAD;
    if left < view.left() {
        return;
    }
    for legend in legends {
        let height = match legend {
            Legend::Bar(bar) => bar_height(bar),
            Legend::Swatches { entries, .. } => 18.0 + 14.0 * entries.len() as f32,
        };
        let rect = Rect::from_min_size(pos2(left, top), vec2(BOX_W, height));
        if rect.bottom() > view.bottom() {
            return;
        }
        painter.rect_filled(rect, 4.0, Color32::from_rgba_unmultiplied(255, 255, 255, 215));
        match legend {
            Legend::Bar(bar) => draw_bar(painter, rect, bar),
            Legend::Swatches { title, entries } => {
                let font = FontId::proportional(11.0);
                let at = rect.min + vec2(PAD, 3.0);
                painter.text(at, Align2::LEFT_TOP, title, font.clone(), TEXT);
                for (k, (label, rgb)) in entries.iter().enumerate() {
                    let y = at.y + 16.0 + 14.0 * k as f32;
                    let swatch = Rect::from_min_size(pos2(at.x, y + 1.0), vec2(10.0, 10.0));
                    painter.rect_filled(swatch, 2.0, srgb(*rgb));
                    painter.rect_stroke(swatch, 2.0, Stroke::new(0.5, TEXT), egui::StrokeKind::Inside);
                    painter.text(pos2(at.x + 16.0, y), Align2::LEFT_TOP, label, font.clone(), TEXT);
                }
            }
        }
        top = rect.bottom() + PAD;
    }
}

fn bar_height(bar: &ColorBar) -> f32 {
    16.0 + BAR_H + 15.0 + if bar.note.is_some() { 13.0 } else { 0.0 }
}

fn draw_bar(painter: &Painter, rect: Rect, bar: &ColorBar) {
    let font = FontId::proportional(11.0);
    let source = match bar.source {
        RangeSource::Auto => "auto",
        RangeSource::Fixed => "fixed",
    };
    let title = if bar.unit.is_empty() {
        format!("{} ({source})", bar.title)
    } else {
        format!("{} [{}] ({source})", bar.title, bar.unit)
    };
    painter.text(rect.min + vec2(PAD, 3.0), Align2::LEFT_TOP, title, font.clone(), TEXT);
    let strip = Rect::from_min_size(rect.min + vec2(PAD, 17.0), vec2(BOX_W - 2.0 * PAD, BAR_H));
    painter.add(gradient(strip, &bar.map.control_points()));
    painter.rect_stroke(strip, 0.0, Stroke::new(0.5, TEXT), egui::StrokeKind::Outside);
    let span = bar.max - bar.min;
    let label = |v: f64| {
        if bar.integer {
            format!("{}", v.round())
        } else {
            format_value(v, span)
        }
    };
    let y = strip.bottom() + 2.0;
    painter.text(
        pos2(strip.left(), y),
        Align2::LEFT_TOP,
        label(bar.min),
        font.clone(),
        TEXT,
    );
    painter.text(
        pos2(strip.right(), y),
        Align2::RIGHT_TOP,
        label(bar.max),
        font.clone(),
        TEXT,
    );
    if let Some(note) = &bar.note {
        painter.text(pos2(strip.left(), y + 13.0), Align2::LEFT_TOP, note, font, TEXT);
    }
}

/// A horizontal strip through evenly spaced sRGB control points (interpolated in sRGB, as
/// the renderer's colour maps are).
fn gradient(rect: Rect, points: &[[u8; 3]]) -> Mesh {
    let mut mesh = Mesh::default();
    let n = points.len().max(2) - 1;
    for (k, rgb) in points.iter().enumerate() {
        let x = rect.left() + rect.width() * k as f32 / n as f32;
        mesh.colored_vertex(pos2(x, rect.top()), srgb(*rgb));
        mesh.colored_vertex(pos2(x, rect.bottom()), srgb(*rgb));
        if k > 0 {
            let i = (2 * k) as u32;
            mesh.add_triangle(i - 2, i - 1, i);
            mesh.add_triangle(i - 1, i + 1, i);
        }
    }
    mesh
}

fn srgb(c: [u8; 3]) -> Color32 {
    Color32::from_rgb(c[0], c[1], c[2])
}

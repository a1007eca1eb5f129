//! The compare layout (`render --compare`, the explorer's compare mode): two views of the
//! same scene one above the other, each captioned with its roller's motion. The views are
//! stacked rather than set side by side because a spreading scene is long in x and thin in
//! z: at 960 × 540 a view of full width and half height shows the gap and the bed laid
//! behind it, where two half-width views would show only the gap.

use crate::render::error::RenderError;
use crate::render::legend_draw::{fill, outline, rect};
use crate::render::text::TextPainter;

/// Height of the line between the two views, pixels.
pub const SEPARATOR_PX: u32 = 2;

/// What each rotation pattern does at the roller's lowest line, in words (SPEC §1).
pub fn pattern_sentence(omega_y_rad_s: f64) -> &'static str {
    if omega_y_rad_s > 0.0 {
        "forward: the bottom of the roller moves against its travel"
    } else if omega_y_rad_s < 0.0 {
        "counter: the bottom of the roller moves with its travel"
    } else {
        "non-rotating: the roller slides without turning"
    }
}

/// The caption of one view, two lines: the pattern in words; the roller's travel, ω_y and
/// the surface velocity of its lowest line relative to its axis (−R ω_y: against the
/// travel for forward rotation), in mm/s and rad/s.
pub fn roller_caption(v_m_s: f64, omega_y_rad_s: f64, radius_m: f64) -> [String; 2] {
    let surface = -radius_m * omega_y_rad_s * 1e3;
    [
        pattern_sentence(omega_y_rad_s).to_owned(),
        format!(
            "v {:.0} mm/s, ω_y {:+.2} rad/s: lowest line {:+.1} mm/s relative to the axis",
            v_m_s * 1e3,
            omega_y_rad_s,
            surface
        ),
    ]
}

/// Stacks `top` over `bottom` (same width) with a separator line, and writes each
/// caption (its lines) in a light panel at the top-right of its view (its legends take
/// the top-left).
pub fn stack_views(
    top: &image::RgbaImage,
    bottom: &image::RgbaImage,
    captions: [&[String]; 2],
) -> Result<image::RgbaImage, RenderError> {
    let w = top.width().max(bottom.width());
    let h = top.height() + SEPARATOR_PX + bottom.height();
    let mut out = image::RgbaImage::from_pixel(w, h, image::Rgba(SEPARATOR_SRGB));
    image::imageops::replace(&mut out, top, 0, 0);
    image::imageops::replace(&mut out, bottom, 0, i64::from(top.height() + SEPARATOR_PX));
    let text = TextPainter::new()?;
    let px = (top.height() as f32 / 300.0).clamp(1.0, 3.0) * 13.0;
    let line = text.line_height(px).ceil();
    let pad = (px * 0.4).round();
    for (k, lines) in captions.iter().enumerate() {
        let y0 = if k == 0 { 0 } else { top.height() + SEPARATOR_PX };
        let text_w = lines.iter().map(|l| text.width(px, l)).fold(0.0, f32::max);
        let panel_w = text_w + 2.0 * pad;
        let panel = rect(
            w as f32 - panel_w - pad,
            y0 as f32 + pad,
            panel_w,
            line * lines.len() as f32 + 2.0 * pad,
        );
        if panel_w + pad > w as f32 || panel.y + panel.height > h {
            continue;
        }
        fill(&mut out, panel, [255, 255, 255], 0.85);
        outline(&mut out, panel, SEPARATOR_SRGB_RGB);
        for (j, l) in lines.iter().enumerate() {
            let y = panel.y as f32 + pad + line * j as f32;
            text.draw(&mut out, panel.x as f32 + pad, y, px, [20, 22, 26], l);
        }
    }
    Ok(out)
}

const SEPARATOR_SRGB: [u8; 4] = [150, 154, 160, 255];
const SEPARATOR_SRGB_RGB: [u8; 3] = [150, 154, 160];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn captions_follow_the_sign_convention() {
        // Forward (ω_y > 0): the lowest line moves at −R ω_y, against the travel (+x).
        let [a, b] = roller_caption(0.1, 2.4 * std::f64::consts::PI, 0.005);
        assert!(a.starts_with("forward: the bottom of the roller moves against"), "{a}");
        assert!(
            b.contains("v 100 mm/s") && b.contains("ω_y +7.54 rad/s") && b.contains("-37.7 mm/s"),
            "{b}"
        );
        let [a, b] = roller_caption(0.05, -1.0, 0.01);
        assert!(a.starts_with("counter") && b.contains("+10.0 mm/s"), "{a} {b}");
        assert!(roller_caption(0.05, 0.0, 0.01)[0].starts_with("non-rotating"));
    }

    #[test]
    fn stacking_keeps_both_views_and_draws_the_captions() {
        let top = image::RgbaImage::from_pixel(200, 90, image::Rgba([10, 200, 10, 255]));
        let bottom = image::RgbaImage::from_pixel(200, 90, image::Rgba([200, 10, 10, 255]));
        let cap = ["a".to_owned()];
        let out = stack_views(&top, &bottom, [&cap, &cap]).unwrap();
        assert_eq!((out.width(), out.height()), (200, 90 + SEPARATOR_PX + 90));
        assert_eq!(out.get_pixel(0, 0).0, [10, 200, 10, 255]);
        assert_eq!(out.get_pixel(0, 91).0, [150, 154, 160, 255]);
        assert_eq!(out.get_pixel(0, 179).0, [200, 10, 10, 255]);
        // Each caption panel lies inside its own view, at its top-right corner.
        let light = |y: u32| (150..200).any(|x| out.get_pixel(x, y).0[2] > 150);
        assert!(light(10) && light(102));
        assert!(!light(80) && !light(170));
    }
}

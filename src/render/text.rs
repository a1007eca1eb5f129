//! [`TextPainter`]: anti-aliased text on an `RgbaImage` with ab_glyph, using the Ubuntu
//! Light font egui ships (epaint_default_fonts), so no font file lives in the repository.

use ab_glyph::{point, Font, FontRef, GlyphId, PxScale, ScaleFont};

use crate::render::error::RenderError;

/// Draws text onto images.
#[derive(Clone, Debug)]
pub struct TextPainter {
    font: FontRef<'static>,
}

impl TextPainter {
    /// Loads the embedded font.
    pub fn new() -> Result<Self, RenderError> {
        let font = FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT)
            .map_err(|e| RenderError::Font(e.to_string()))?;
        Ok(Self { font })
    }

    /// Width of `text` at `px` pixels per em.
    pub fn width(&self, px: f32, text: &str) -> f32 {
        let scaled = self.font.as_scaled(PxScale::from(px));
        let mut caret = 0.0;
        let mut prev: Option<GlyphId> = None;
        for ch in text.chars() {
            let id = scaled.glyph_id(ch);
            if let Some(p) = prev {
                caret += scaled.kern(p, id);
            }
            caret += scaled.h_advance(id);
            prev = Some(id);
        }
        caret
    }

    /// Height of a line at `px` (ascent − descent).
    pub fn line_height(&self, px: f32) -> f32 {
        let scaled = self.font.as_scaled(PxScale::from(px));
        scaled.ascent() - scaled.descent()
    }

    /// Draws `text` with its top-left corner at (`x`, `y`), blending `color` (sRGB) by the
    /// glyph coverage.
    pub fn draw(&self, img: &mut image::RgbaImage, x: f32, y: f32, px: f32, color: [u8; 3], text: &str) {
        let scaled = self.font.as_scaled(PxScale::from(px));
        let baseline = y + scaled.ascent();
        let mut caret = x;
        let mut prev: Option<GlyphId> = None;
        for ch in text.chars() {
            let id = scaled.glyph_id(ch);
            if let Some(p) = prev {
                caret += scaled.kern(p, id);
            }
            let glyph = id.with_scale_and_position(px, point(caret, baseline));
            caret += scaled.h_advance(id);
            prev = Some(id);
            let Some(outlined) = self.font.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outlined.px_bounds();
            outlined.draw(|gx, gy, coverage| {
                let px_x = bounds.min.x as i64 + i64::from(gx);
                let px_y = bounds.min.y as i64 + i64::from(gy);
                blend_pixel(img, px_x, px_y, color, coverage);
            });
        }
    }
}

/// Blends `color` (sRGB) over pixel (x, y) with weight `alpha` in [0, 1]; outside pixels are
/// ignored.
pub(crate) fn blend_pixel(img: &mut image::RgbaImage, x: i64, y: i64, color: [u8; 3], alpha: f32) {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return;
    }
    let a = alpha.clamp(0.0, 1.0);
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (channel, target) in p.0.iter_mut().zip(color) {
        let v = f32::from(*channel) * (1.0 - a) + f32::from(target) * a;
        *channel = v.round().clamp(0.0, 255.0) as u8;
    }
    p.0[3] = 255;
}

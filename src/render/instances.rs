//! Builds the GPU instance arrays of a frame on the CPU: one sphere per drawable element
//! (colour by the view's mode) and one segment per contact above the force threshold
//! (colour and width by |F|; the strongest drawn on top via the overlay's depth). Positions
//! have the frame origin subtracted in f64 before the cast to f32.

use glam::DVec3;

use crate::render::color_mode::ColorRange;
use crate::render::colormap::{pack_rgba, ColorMap};
use crate::render::frame::{ContactSegment, RenderFrame};
use crate::render::gpu_types::{SegmentInstance, SphereInstance};
use crate::render::legend::{Legend, RangeSource};
use crate::render::options::ViewOptions;

/// `p` minus `origin`, in f64, as f32.
fn relative(p: [f32; 3], origin: DVec3) -> [f32; 3] {
    (DVec3::from_array(p.map(f64::from)) - origin).as_vec3().to_array()
}

/// Fills `out` with the frame's sphere instances; returns the element legend.
pub(crate) fn build_spheres(
    frame: &RenderFrame,
    opts: &ViewOptions,
    origin: DVec3,
    out: &mut Vec<SphereInstance>,
) -> Legend {
    let el = &frame.elements;
    let mode = opts.color_mode;
    let (range, source) = match opts.color_range {
        Some(r) => (r, RangeSource::Fixed),
        None => (mode.auto_range(el), RangeSource::Auto),
    };
    out.clear();
    out.reserve(el.len());
    for i in 0..el.len() {
        if !el.is_drawable(i) {
            continue;
        }
        out.push(SphereInstance {
            centre: relative(el.position_m[i], origin),
            radius: el.radius_m[i],
            color: pack_rgba(mode.element_srgb(el, i, &range), 255),
        });
    }
    Legend::for_elements(mode, range, source)
}

/// True when a contact is drawn: finite ends and |F| at least the threshold.
fn drawn(c: &ContactSegment, threshold: f32) -> bool {
    let f = c.force_n.abs();
    f.is_finite() && f >= threshold && c.a_m.iter().chain(c.b_m.iter()).all(|v| v.is_finite())
}

/// Fills `out` with the force-network segments, in input order; returns the force legend.
/// Each segment's alpha byte carries its place in the force range (0–255): the overlay
/// writes it as depth, so stronger contacts are drawn over weaker ones without sorting.
pub(crate) fn build_forces(
    frame: &RenderFrame,
    opts: &ViewOptions,
    origin: DVec3,
    out: &mut Vec<SegmentInstance>,
) -> Legend {
    let threshold = opts.force_threshold_n;
    let (mut shown, mut min_shown, mut max_shown) = (0usize, f32::INFINITY, 0f32);
    for c in frame.contacts.iter().filter(|c| drawn(c, threshold)) {
        shown += 1;
        min_shown = min_shown.min(c.force_n.abs());
        max_shown = max_shown.max(c.force_n.abs());
    }
    let (range, source) = match opts.force_range_n {
        Some(r) => (r, RangeSource::Fixed),
        None => {
            let lo = if threshold > 0.0 { threshold.min(min_shown) } else { 0.0 };
            let hi = if shown == 0 { 1e-9 } else { max_shown };
            let range = ColorRange {
                min: lo,
                max: hi.max(lo),
            };
            (range, RangeSource::Auto)
        }
    };
    out.clear();
    out.reserve(shown);
    let (w0, w1) = (opts.force_min_width_px, opts.force_max_width_px);
    for c in frame.contacts.iter().filter(|c| drawn(c, threshold)) {
        let t = range.normalise(c.force_n.abs()).clamp(0.0, 1.0);
        out.push(SegmentInstance {
            a: relative(c.a_m, origin),
            width_px: w0 + (w1 - w0) * t,
            b: relative(c.b_m, origin),
            color: pack_rgba(ColorMap::Force.sample(t), (t * 255.0).round() as u8),
        });
    }
    Legend::for_forces(range, source, shown, frame.contacts.len())
}

//! Builds the GPU instance arrays of a frame on the CPU: one sphere per drawable element
//! (colour by the view's mode) and one segment per contact above the force threshold
//! (colour and width by |F|, weakest first so strong chains are drawn on top). Positions
//! have the frame origin subtracted in f64 before the cast to f32.

use glam::DVec3;

use crate::render::color_mode::ColorRange;
use crate::render::colormap::{pack_rgba, ColorMap};
use crate::render::frame::RenderFrame;
use crate::render::gpu_types::{SegmentInstance, SphereInstance};
use crate::render::legend::{Legend, RangeSource};
use crate::render::options::ViewOptions;

/// `p` minus `origin`, in f64, as f32.
fn relative(p: [f32; 3], origin: DVec3) -> [f32; 3] {
    (DVec3::from_array(p.map(f64::from)) - origin)
        .as_vec3()
        .to_array()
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

/// Fills `out` with the force-network segments (using `order` as scratch); returns the
/// force legend.
pub(crate) fn build_forces(
    frame: &RenderFrame,
    opts: &ViewOptions,
    origin: DVec3,
    order: &mut Vec<u64>,
    out: &mut Vec<SegmentInstance>,
) -> Legend {
    let threshold = opts.force_threshold_n;
    order.clear();
    let mut max_shown = 0f32;
    let mut min_shown = f32::INFINITY;
    for (i, c) in frame.contacts.iter().enumerate() {
        let f = c.force_n.abs();
        let finite = c.a_m.iter().chain(c.b_m.iter()).all(|v| v.is_finite());
        if finite && f.is_finite() && f >= threshold {
            // Sort key: for |F| >= 0 the bit pattern orders like the value; the index in
            // the low half breaks ties (deterministic images).
            order.push(u64::from(f.to_bits()) << 32 | i as u64);
            max_shown = max_shown.max(f);
            min_shown = min_shown.min(f);
        }
    }
    // Weakest first: drawn without depth test, the strongest end up on top.
    let t = std::time::Instant::now();
    order.sort_unstable();
    eprintln!("sort {:?}", t.elapsed());
    let (range, source) = match opts.force_range_n {
        Some(r) => (r, RangeSource::Fixed),
        None => {
            let lo = if threshold > 0.0 { threshold.min(min_shown) } else { 0.0 };
            let hi = if order.is_empty() { 1e-9 } else { max_shown };
            (
                ColorRange {
                    min: lo,
                    max: hi.max(lo),
                },
                RangeSource::Auto,
            )
        }
    };
    out.clear();
    out.reserve(order.len());
    let (w0, w1) = (opts.force_min_width_px, opts.force_max_width_px);
    for &key in order.iter() {
        let c = &frame.contacts[(key & u64::from(u32::MAX)) as usize];
        let t = range.normalise(c.force_n.abs()).clamp(0.0, 1.0);
        out.push(SegmentInstance {
            a: relative(c.a_m, origin),
            width_px: w0 + (w1 - w0) * t,
            b: relative(c.b_m, origin),
            color: pack_rgba(ColorMap::Force.sample(t), 255),
        });
    }
    Legend::for_forces(range, source, order.len(), frame.contacts.len())
}

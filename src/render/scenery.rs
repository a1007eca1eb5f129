//! The static scenery built on the CPU: the substrate slab (top at z = 0, a subtle
//! checkerboard) and the domain's footprint lines, with the periodic boundaries y = 0 and
//! y = width drawn in blue. Rebuilt only when the domain or the frame origin changes.

use glam::DVec3;

use crate::render::colormap::pack_rgba;
use crate::render::frame::DomainBox;
use crate::render::gpu_types::{MeshVertex, SegmentInstance};

/// Checkerboard colours of the substrate's top face, sRGB.
const CHECKER_SRGB: [[u8; 3]; 2] = [[206, 209, 214], [194, 197, 203]];
/// Colour of the slab's side faces, sRGB.
const SLAB_SIDE_SRGB: [u8; 3] = [160, 164, 172];
/// Colour of the periodic-boundary lines (y = 0 and y = width), sRGB.
pub const PERIODIC_LINE_SRGB: [u8; 3] = [60, 100, 200];
/// Colour of the domain's x-end lines, sRGB.
const END_LINE_SRGB: [u8; 3] = [110, 114, 122];
/// Most checkerboard cells along one axis.
const MAX_CELLS: usize = 200;
/// Lines are lifted this far above the substrate so that they win the depth test, metres.
const LINE_LIFT_M: f64 = 2e-7;

/// The slab's thickness below z = 0 for a domain, metres: 4 % of the domain's larger
/// horizontal side, between 10 µm and the layer thickness.
pub fn substrate_thickness_m(domain: &DomainBox) -> f64 {
    let side = f64::from(domain.x_max_m - domain.x_min_m).max(f64::from(domain.y_width_m));
    let layer = f64::from(domain.layer_m).max(10e-6);
    (0.04 * side).clamp(10e-6, layer)
}

/// Appends the substrate slab's triangles (positions minus `origin`) to `out`.
pub(crate) fn substrate_mesh(domain: &DomainBox, origin: DVec3, out: &mut Vec<MeshVertex>) {
    let (x0, x1) = (f64::from(domain.x_min_m), f64::from(domain.x_max_m));
    let (y0, y1) = (0.0, f64::from(domain.y_width_m));
    if !(x1 > x0 && y1 > y0) {
        return;
    }
    let step = nice_step((x1 - x0).max(y1 - y0) / 40.0);
    let nx = (((x1 - x0) / step).ceil() as usize).clamp(1, MAX_CELLS);
    let ny = (((y1 - y0) / step).ceil() as usize).clamp(1, MAX_CELLS);
    let (sx, sy) = ((x1 - x0) / nx as f64, (y1 - y0) / ny as f64);
    // Whole cells of about the nice step, so the grid gives a sense of scale.
    let up = [0.0, 0.0, 1.0];
    for i in 0..nx {
        for j in 0..ny {
            let (a, b) = (x0 + i as f64 * sx, x0 + (i + 1) as f64 * sx);
            let (c, d) = (y0 + j as f64 * sy, y0 + (j + 1) as f64 * sy);
            let color = pack_rgba(CHECKER_SRGB[(i + j) % 2], 255);
            let corners = [
                DVec3::new(a, c, 0.0),
                DVec3::new(b, c, 0.0),
                DVec3::new(b, d, 0.0),
                DVec3::new(a, d, 0.0),
            ];
            push_quad(out, corners, origin, up, color);
        }
    }
    let z0 = -substrate_thickness_m(domain);
    let side = pack_rgba(SLAB_SIDE_SRGB, 255);
    let faces: [([DVec3; 4], [f32; 3]); 4] = [
        (
            [
                DVec3::new(x0, y0, z0),
                DVec3::new(x1, y0, z0),
                DVec3::new(x1, y0, 0.0),
                DVec3::new(x0, y0, 0.0),
            ],
            [0.0, -1.0, 0.0],
        ),
        (
            [
                DVec3::new(x0, y1, z0),
                DVec3::new(x1, y1, z0),
                DVec3::new(x1, y1, 0.0),
                DVec3::new(x0, y1, 0.0),
            ],
            [0.0, 1.0, 0.0],
        ),
        (
            [
                DVec3::new(x0, y0, z0),
                DVec3::new(x0, y1, z0),
                DVec3::new(x0, y1, 0.0),
                DVec3::new(x0, y0, 0.0),
            ],
            [-1.0, 0.0, 0.0],
        ),
        (
            [
                DVec3::new(x1, y0, z0),
                DVec3::new(x1, y1, z0),
                DVec3::new(x1, y1, 0.0),
                DVec3::new(x1, y0, 0.0),
            ],
            [1.0, 0.0, 0.0],
        ),
    ];
    for (corners, normal) in faces {
        push_quad(out, corners, origin, normal, side);
    }
}

/// Appends the domain's footprint lines (periodic boundaries and x ends) to `out`.
pub(crate) fn domain_lines(domain: &DomainBox, origin: DVec3, out: &mut Vec<SegmentInstance>) {
    let (x0, x1) = (f64::from(domain.x_min_m), f64::from(domain.x_max_m));
    let w = f64::from(domain.y_width_m);
    let z = LINE_LIFT_M;
    let periodic = pack_rgba(PERIODIC_LINE_SRGB, 255);
    let ends = pack_rgba(END_LINE_SRGB, 255);
    let lines = [
        (DVec3::new(x0, 0.0, z), DVec3::new(x1, 0.0, z), periodic),
        (DVec3::new(x0, w, z), DVec3::new(x1, w, z), periodic),
        (DVec3::new(x0, 0.0, z), DVec3::new(x0, w, z), ends),
        (DVec3::new(x1, 0.0, z), DVec3::new(x1, w, z), ends),
    ];
    for (a, b, color) in lines {
        out.push(SegmentInstance {
            a: (a - origin).as_vec3().to_array(),
            width_px: 1.5,
            b: (b - origin).as_vec3().to_array(),
            color,
        });
    }
}

fn push_quad(out: &mut Vec<MeshVertex>, corners: [DVec3; 4], origin: DVec3, normal: [f32; 3], color: u32) {
    for k in [0, 1, 2, 0, 2, 3] {
        out.push(MeshVertex {
            position: (corners[k] - origin).as_vec3().to_array(),
            normal,
            color,
        });
    }
}

/// The smallest of 1, 2, 5 × 10^k that is ≥ `x` (for x > 0; 1e-6 otherwise).
pub fn nice_step(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1e-6;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

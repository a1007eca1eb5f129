//! The per-frame uniform block ([`GpuGlobals`]) built from the camera, the frame and the
//! view options, and the clear colour of the target.

use glam::DVec3;

use crate::render::camera::{Camera, FrameMatrices, Projection};
use crate::render::frame::{RenderFrame, RollerPose};
use crate::render::gpu_types::GpuGlobals;
use crate::render::options::ViewOptions;

/// sRGB byte to linear intensity.
pub(crate) fn srgb_to_linear(c: u8) -> f64 {
    let c = f64::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The clear colour of a target: linear for sRGB formats (the GPU encodes), else encoded.
pub(crate) fn clear_color(srgb: [u8; 3], format: wgpu::TextureFormat) -> wgpu::Color {
    let ch = |c: u8| {
        if format.is_srgb() {
            srgb_to_linear(c)
        } else {
            f64::from(c) / 255.0
        }
    };
    wgpu::Color {
        r: ch(srgb[0]),
        g: ch(srgb[1]),
        b: ch(srgb[2]),
        a: 1.0,
    }
}

/// The uniform block of one frame.
pub(crate) fn globals_for(
    camera: &Camera,
    m: &FrameMatrices,
    frame: &RenderFrame,
    opts: &ViewOptions,
    origin: DVec3,
    size: (u32, u32),
    format: wgpu::TextureFormat,
) -> GpuGlobals {
    let eye = (camera.eye_m - origin).as_vec3();
    let f = camera.forward().as_vec3();
    let (w, h) = (size.0 as f32, size.1 as f32);
    let bg = opts.background_srgb.map(|c| srgb_to_linear(c) as f32);
    let roller = frame.roller.unwrap_or(RollerPose {
        centre_x_m: 0.0,
        centre_z_m: 0.0,
        radius_m: 0.0,
        angle_rad: 0.0,
    });
    let rel_x = (f64::from(roller.centre_x_m) - origin.x) as f32;
    let rel_z = (f64::from(roller.centre_z_m) - origin.z) as f32;
    let y1 = (f64::from(frame.domain.y_width_m) - origin.y) as f32;
    // Pixel footprint: constant (orthographic) or proportional to the distance.
    let px_m = match camera.projection {
        Projection::Orthographic { height_m } => [(height_m / f64::from(size.1)) as f32, 0.0],
        Projection::Perspective { fov_y_rad } => [0.0, (2.0 * (0.5 * fov_y_rad).tan() / f64::from(size.1)) as f32],
    };
    GpuGlobals {
        view: m.view.to_cols_array_2d(),
        proj: m.proj.to_cols_array_2d(),
        view_proj: (m.proj * m.view).to_cols_array_2d(),
        eye: [eye.x, eye.y, eye.z, if camera.is_orthographic() { 1.0 } else { 0.0 }],
        forward: [f.x, f.y, f.z, m.near as f32],
        viewport: [w, h, 1.0 / w, 1.0 / h],
        background: [bg[0], bg[1], bg[2], 1.0],
        roller: [rel_x, rel_z, roller.radius_m.abs(), roller.angle_rad],
        roller_y: [(-origin.y) as f32, y1, px_m[0], px_m[1]],
        params: [if format.is_srgb() { 0.0 } else { 1.0 }, opts.particle_fade, 0.0, 0.0],
    }
}

//! [`ViewPreset`] and [`camera_for`]: the standard views of a frame (side as the paper's
//! Fig. 2b, top as Fig. 4, the gap close-up of Fig. 6, and an isometric view).

use glam::DVec3;

use crate::render::bounds::{domain_bounds, element_bounds, scene_bounds, working_bounds, Aabb};
use crate::render::camera::{Camera, Projection};
use crate::render::frame::RenderFrame;
use crate::render::orbit::OrbitCamera;

/// The gap close-up shows x' = x − x_roller from this (metres)...
pub const GAP_X_FROM_M: f64 = -0.25e-3;
/// ... to this (metres) ...
pub const GAP_X_TO_M: f64 = 1.0e-3;
/// ... and z from 0 to this (metres), plus a margin below the substrate.
pub const GAP_Z_TO_M: f64 = 0.3e-3;
/// Margin below z = 0 in the gap view, metres (shows the substrate's edge).
pub const GAP_Z_BELOW_M: f64 = 0.02e-3;

/// Vertical field of view of the isometric preset, radians (30°).
pub const ISO_FOV_Y_RAD: f64 = std::f64::consts::PI / 6.0;

/// A standard view of a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ViewPreset {
    /// Orthographic, looking along +y at the x–z plane (+x right, +z up), framing elements,
    /// roller and domain (the paper's Fig. 2b).
    Side,
    /// Orthographic, looking down −z (+x right, +y up), framing the domain and the elements,
    /// not the roller (the paper's Fig. 4).
    Top,
    /// Orthographic side view of the region under the roller: x' = x − x_roller in
    /// [−0.25, 1.0] mm, z in [0, 0.3] mm (extra room goes above, or to both sides).
    #[default]
    Gap,
    /// Perspective from the front-left, above (yaw 30°, pitch 35°), framing everything.
    Iso,
}

impl ViewPreset {
    /// All presets, in a fixed order.
    pub const ALL: [ViewPreset; 4] = [ViewPreset::Side, ViewPreset::Top, ViewPreset::Gap, ViewPreset::Iso];

    /// Lower-case name as the CLI spells it (`side`, `top`, `gap`, `iso`).
    pub fn name(&self) -> &'static str {
        match self {
            ViewPreset::Side => "side",
            ViewPreset::Top => "top",
            ViewPreset::Gap => "gap",
            ViewPreset::Iso => "iso",
        }
    }

    /// The preset of a CLI name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// The camera of `preset` for `frame`, for an image of `aspect` = width / height.
pub fn camera_for(preset: &ViewPreset, frame: &RenderFrame, aspect: f64) -> Camera {
    orbit_for(preset, frame, aspect).to_camera()
}

/// The same view as [`camera_for`], as an orbit camera an explorer can start dragging from.
pub fn orbit_for(preset: &ViewPreset, frame: &RenderFrame, aspect: f64) -> OrbitCamera {
    let aspect = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let bounds = working_bounds(frame);
    let distance = 4.0 * scene_bounds(frame).radius();
    match preset {
        ViewPreset::Side => {
            let (centre, height) = fit_rect([bounds.min.x, bounds.max.x], [bounds.min.z, bounds.max.z], aspect, 1.05);
            ortho(
                DVec3::new(centre[0], bounds.min.y, centre[1]),
                0.0,
                0.0,
                distance,
                height,
            )
        }
        ViewPreset::Top => {
            // Framed on the bed, not the roller (which would dwarf it).
            let mut bounds = domain_bounds(frame);
            bounds.add_box(&element_bounds(frame));
            let (centre, height) = fit_rect([bounds.min.x, bounds.max.x], [bounds.min.y, bounds.max.y], aspect, 1.05);
            ortho(
                DVec3::new(centre[0], centre[1], bounds.max.z),
                0.0,
                std::f64::consts::FRAC_PI_2,
                distance,
                height,
            )
        }
        ViewPreset::Gap => gap_orbit(frame, &bounds, aspect, distance),
        ViewPreset::Iso => {
            let fov = ISO_FOV_Y_RAD;
            // Fit the bounding sphere in the narrower of the two fields of view.
            let half = (0.5 * fov).tan().min((0.5 * fov).tan() * aspect).atan();
            OrbitCamera {
                target_m: bounds.centre(),
                yaw_rad: 30f64.to_radians(),
                pitch_rad: 35f64.to_radians(),
                distance_m: 1.05 * bounds.radius() / half.sin(),
                projection: Projection::Perspective { fov_y_rad: fov },
            }
        }
    }
}

/// The gap close-up: x' in [−0.25, 1.0] mm around the roller, z from just below 0 to 0.3 mm.
fn gap_orbit(frame: &RenderFrame, bounds: &Aabb, aspect: f64, distance: f64) -> OrbitCamera {
    let x_roller = match frame.roller {
        Some(r) => f64::from(r.centre_x_m),
        None => {
            let e = element_bounds(frame);
            if e.is_empty() {
                bounds.centre().x
            } else {
                e.centre().x
            }
        }
    };
    let (x0, x1) = (x_roller + GAP_X_FROM_M, x_roller + GAP_X_TO_M);
    let (z0, z1) = (-GAP_Z_BELOW_M, GAP_Z_TO_M);
    let width = (x1 - x0).max((z1 - z0) * aspect);
    let height = width / aspect;
    // Keep the bottom edge at z0: extra height goes above.
    let target = DVec3::new(0.5 * (x0 + x1), bounds.min.y, z0 + 0.5 * height);
    ortho(target, 0.0, 0.0, distance, height)
}

fn ortho(target: DVec3, yaw: f64, pitch: f64, distance: f64, height: f64) -> OrbitCamera {
    OrbitCamera {
        target_m: target,
        yaw_rad: yaw,
        pitch_rad: pitch,
        distance_m: distance,
        projection: Projection::Orthographic { height_m: height },
    }
}

/// Centre and visible height that show the rectangle `u` × `v` (screen right × up) in an
/// image of `aspect`, enlarged by `margin`.
fn fit_rect(u: [f64; 2], v: [f64; 2], aspect: f64, margin: f64) -> ([f64; 2], f64) {
    let (w, h) = ((u[1] - u[0]).max(0.0), (v[1] - v[0]).max(0.0));
    let height = (h.max(w / aspect) * margin).max(1e-9);
    ([0.5 * (u[0] + u[1]), 0.5 * (v[0] + v[1])], height)
}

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

/// The pass view keeps this much of the laid bed behind the roller's lowest line (metres)...
pub const PASS_X_BEHIND_M: f64 = 0.45e-3;
/// ... and reaches this far past the line where the roller's surface meets the powder's
/// top (metres) ...
pub const PASS_X_PAST_CONTACT_M: f64 = 0.4e-3;
/// ... but no nearer the lowest line than this (metres) ...
pub const PASS_X_AHEAD_MIN_M: f64 = 0.9e-3;
/// ... and no farther than this (metres), nor past the powder's front.
pub const PASS_X_AHEAD_MAX_M: f64 = 2.5e-3;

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
    /// Orthographic side view following the roller that frames its gap and the powder in
    /// front of it: x' = x − x_roller from −0.45 mm to 0.4 mm past where the roller's
    /// surface meets the powder's top (0.9–2.5 mm ahead, not past the powder), z from just
    /// below 0. Where the gap view cuts the heap off (a 5 mm roller meets a 0.3 mm pile
    /// 1.4 mm ahead of its lowest line), this one shows the gap, the heap and the roller's
    /// face pushing it; the explorer opens on it.
    Pass,
    /// Perspective from the front-left, above (yaw 30°, pitch 35°), framing everything.
    Iso,
}

impl ViewPreset {
    /// All presets, in a fixed order.
    pub const ALL: [ViewPreset; 5] = [
        ViewPreset::Side,
        ViewPreset::Top,
        ViewPreset::Gap,
        ViewPreset::Pass,
        ViewPreset::Iso,
    ];

    /// Lower-case name as the CLI spells it (`side`, `top`, `gap`, `iso`).
    pub fn name(&self) -> &'static str {
        match self {
            ViewPreset::Side => "side",
            ViewPreset::Top => "top",
            ViewPreset::Gap => "gap",
            ViewPreset::Pass => "pass",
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
        ViewPreset::Pass => pass_orbit(frame, &bounds, aspect, distance),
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

/// The pass view: x from [`PASS_X_BEHIND_M`] behind the roller's lowest line to
/// [`PASS_X_PAST_CONTACT_M`] past where its surface meets the powder's top (where it pushes
/// the pile or the heap), within [[`PASS_X_AHEAD_MIN_M`], [`PASS_X_AHEAD_MAX_M`]] ahead and not
/// past the powder's front; z from just below 0, extra height above. A frame without a
/// roller is framed as the gap view frames it.
fn pass_orbit(frame: &RenderFrame, bounds: &Aabb, aspect: f64, distance: f64) -> OrbitCamera {
    let Some(roller) = frame.roller.filter(|r| r.is_drawable()) else {
        return gap_orbit(frame, bounds, aspect, distance);
    };
    let lowest = f64::from(roller.centre_x_m);
    let el = &frame.elements;
    let (mut front, mut top) = (lowest, 0.0f64);
    for i in 0..el.len().min(el.radius_m.len()) {
        if el.is_drawable(i) {
            let [x, _, z] = el.position_m[i].map(f64::from);
            let r = f64::from(el.radius_m[i]);
            top = top.max(z + r);
            front = front.max(x + r);
        }
    }
    let (radius, dz) = (f64::from(roller.radius_m.abs()), f64::from(roller.centre_z_m) - top);
    let contact = if dz.abs() < radius {
        (radius * radius - dz * dz).sqrt()
    } else {
        radius
    };
    let ahead = (contact + PASS_X_PAST_CONTACT_M)
        .min(front - lowest)
        .clamp(PASS_X_AHEAD_MIN_M, PASS_X_AHEAD_MAX_M);
    let (x0, x1) = (lowest - PASS_X_BEHIND_M, lowest + ahead);
    let (z0, z1) = (-GAP_Z_BELOW_M, top.max(GAP_Z_TO_M));
    let width = (x1 - x0).max((z1 - z0) * aspect);
    let height = width / aspect;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::frame::{RollerPose, Species};

    /// A 5 mm roller with a 100 µm gap, its lowest line at x = 0, and spheres of 50 µm
    /// radius resting with their tops at 0.3 mm from x = `rear` to `front` (metres).
    fn roller_and_pile(rear: f64, front: f64) -> RenderFrame {
        let mut f = RenderFrame {
            roller: Some(RollerPose {
                centre_x_m: 0.0,
                centre_z_m: 5.1e-3,
                radius_m: 5.0e-3,
                angle_rad: 0.0,
            }),
            ..RenderFrame::default()
        };
        let mut x = rear + 50e-6;
        while x + 50e-6 <= front + 1e-12 {
            f.elements
                .push([x as f32, 0.1e-3, 0.25e-3], 50e-6, Species::Pa12, [0.0; 3]);
            x += 100e-6;
        }
        f
    }

    /// x range and height the pass view shows.
    fn shown(f: &RenderFrame, aspect: f64) -> ([f64; 2], f64) {
        let o = orbit_for(&ViewPreset::Pass, f, aspect);
        let Projection::Orthographic { height_m } = o.projection else {
            panic!("the pass view is orthographic");
        };
        let w = height_m * aspect;
        ([o.target_m.x - 0.5 * w, o.target_m.x + 0.5 * w], height_m)
    }

    #[test]
    fn the_pass_view_reaches_past_where_the_roller_meets_the_powder() {
        // The surface meets z = 0.3 mm at x' = √(R² − (R + h − 0.3 mm)²) = √(25 − 4.8²) mm = 1.4 mm.
        let f = roller_and_pile(1.2e-3, 3.0e-3);
        let ([x0, x1], h) = shown(&f, 2.0);
        let tol = 1e-6; // f32 positions
        assert!((x0 + PASS_X_BEHIND_M).abs() < tol, "left edge {x0}");
        assert!((x1 - (1.4e-3 + PASS_X_PAST_CONTACT_M)).abs() < tol, "right edge {x1}");
        assert!((h - (x1 - x0) / 2.0).abs() < tol, "height {h}");
        // The bottom edge sits just below the substrate.
        let o = orbit_for(&ViewPreset::Pass, &f, 2.0);
        assert!((o.target_m.z - 0.5 * h + GAP_Z_BELOW_M).abs() < tol);
    }

    #[test]
    fn the_pass_view_stops_at_the_powder_front_but_not_nearer_than_its_minimum() {
        // Powder ends 1.0 mm ahead (before the contact line + margin): the view ends there.
        let ([_, x1], _) = shown(&roller_and_pile(0.2e-3, 1.0e-3), 2.0);
        assert!((x1 - 1.0e-3).abs() < 1e-6, "right edge {x1}");
        // Powder ends 0.3 mm ahead: the view still reaches its minimum.
        let ([_, x1], _) = shown(&roller_and_pile(0.0, 0.3e-3), 2.0);
        assert!((x1 - PASS_X_AHEAD_MIN_M).abs() < 1e-6, "right edge {x1}");
        // A very wide window widens x (about the same centre) to show the powder's height.
        let f = roller_and_pile(1.2e-3, 3.0e-3);
        let ([a0, a1], h) = shown(&f, 20.0);
        assert!((h - (0.3e-3 + GAP_Z_BELOW_M)).abs() < 1e-6, "height {h}");
        assert!((0.5 * (a0 + a1) - 0.5 * (1.8e-3 - PASS_X_BEHIND_M)).abs() < 1e-6);
    }

    #[test]
    fn the_pass_view_without_a_roller_is_the_gap_view() {
        let mut f = roller_and_pile(0.0, 1.0e-3);
        f.roller = None;
        assert_eq!(
            orbit_for(&ViewPreset::Pass, &f, 1.5),
            orbit_for(&ViewPreset::Gap, &f, 1.5)
        );
    }
}

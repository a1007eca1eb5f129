//! [`OrbitCamera`]: a free camera (target, yaw, pitch, distance) whose methods an explorer's
//! drag, scroll and pan handlers call directly; it converts to a [`Camera`].
//!
//! Angles: the view direction is `(cos p sin y, cos p cos y, −sin p)`, so yaw 0 / pitch 0 looks
//! along +y (the side view) and pitch +90° looks straight down (the top view, +y up on
//! screen). The screen's right vector is `(cos y, −sin y, 0)` at every pitch, so the top view
//! has no singularity.

use glam::DVec3;

use crate::render::camera::{Camera, Projection};

/// Radians of orbit per pixel of drag.
pub const ORBIT_RAD_PER_PX: f64 = 0.005;

/// A free orbit camera around a target point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point orbited around and looked at, metres.
    pub target_m: DVec3,
    /// Rotation of the view direction about +z, radians (0: looking along +y).
    pub yaw_rad: f64,
    /// Elevation of the eye above the target's horizontal plane, radians, in [−π/2, π/2].
    pub pitch_rad: f64,
    /// Eye-to-target distance, metres (> 0).
    pub distance_m: f64,
    /// Perspective or orthographic.
    pub projection: Projection,
}

impl OrbitCamera {
    /// Unit view direction (eye to target).
    pub fn forward(&self) -> DVec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        DVec3::new(cp * sy, cp * cy, -sp)
    }

    /// Unit right vector on screen (horizontal at every pitch).
    pub fn right(&self) -> DVec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        DVec3::new(cy, -sy, 0.0)
    }

    /// The camera this orbit describes.
    pub fn to_camera(&self) -> Camera {
        let f = self.forward();
        Camera {
            eye_m: self.target_m - f * self.distance_m,
            target_m: self.target_m,
            up: self.right().cross(f),
            projection: self.projection,
        }
    }

    /// The orbit that sees what `camera` sees (yaw and pitch from its view direction; the
    /// camera's roll is dropped).
    pub fn from_camera(camera: &Camera) -> Self {
        let f = camera.forward();
        let pitch = (-f.z).clamp(-1.0, 1.0).asin();
        let horizontal = f.x.hypot(f.y);
        // Looking straight up or down, take the yaw from the camera's right vector.
        let yaw = if horizontal > 1e-9 {
            f.x.atan2(f.y)
        } else {
            let r = camera.right();
            (-r.y).atan2(r.x)
        };
        Self {
            target_m: camera.target_m,
            yaw_rad: yaw,
            pitch_rad: pitch,
            distance_m: (camera.target_m - camera.eye_m).length().max(1e-9),
            projection: camera.projection,
        }
    }

    /// Orbits by a mouse drag of (dx, dy) pixels: right drag turns the scene to the right,
    /// down drag raises the eye. Pitch stays within ±90°.
    pub fn orbit(&mut self, dx_px: f64, dy_px: f64) {
        self.yaw_rad -= dx_px * ORBIT_RAD_PER_PX;
        self.yaw_rad = self.yaw_rad.rem_euclid(std::f64::consts::TAU);
        let limit = std::f64::consts::FRAC_PI_2;
        self.pitch_rad = (self.pitch_rad + dy_px * ORBIT_RAD_PER_PX).clamp(-limit, limit);
    }

    /// Zooms by `factor` (< 1 moves closer / shows less, > 1 farther); non-positive or
    /// non-finite factors are ignored.
    pub fn zoom(&mut self, factor: f64) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        match &mut self.projection {
            Projection::Perspective { .. } => self.distance_m *= factor,
            Projection::Orthographic { height_m } => *height_m *= factor,
        }
    }

    /// Pans by a mouse drag of (dx, dy) pixels in a view `height_px` tall, so the point under
    /// the cursor follows it.
    pub fn pan(&mut self, dx_px: f64, dy_px: f64, height_px: u32) {
        let cam = self.to_camera();
        let m = cam.metres_per_pixel(height_px);
        self.target_m += (-dx_px * cam.right() + dy_px * cam.true_up()) * m;
    }
}

//! [`Camera`]: eye, target, up and a [`Projection`], in f64 world metres, with the
//! matrices the GPU gets (relative to a camera-near origin, then cast to f32) and the
//! [`world_to_pixel`] projection the tests and an explorer's picking use.
//!
//! Depth is reversed (1 at the near plane, 0 far away): perspective uses an infinite far
//! plane, which keeps f32 depth precise over the 1e-5 m features of a 0.1 m domain.

use glam::{DMat4, DVec2, DVec3, DVec4, Mat4};

use crate::render::bounds::Aabb;

/// How the camera projects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Perspective with a vertical field of view in radians.
    Perspective {
        /// Vertical field of view, radians (0, π).
        fov_y_rad: f64,
    },
    /// Orthographic with the visible height in metres (width = height × aspect).
    Orthographic {
        /// Visible height of the view in metres.
        height_m: f64,
    },
}

/// A camera in world metres (f64).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in metres.
    pub eye_m: DVec3,
    /// The point looked at, in metres (the view axis passes through it).
    pub target_m: DVec3,
    /// Up direction (need not be unit or exactly orthogonal to the view direction).
    pub up: DVec3,
    /// Perspective or orthographic.
    pub projection: Projection,
}

impl Camera {
    /// Unit view direction, from eye to target.
    pub fn forward(&self) -> DVec3 {
        (self.target_m - self.eye_m).normalize_or(DVec3::Y)
    }

    /// Unit right vector on screen.
    pub fn right(&self) -> DVec3 {
        let f = self.forward();
        let r = f.cross(self.up);
        if r.length_squared() > 1e-24 {
            r.normalize()
        } else {
            f.any_orthonormal_vector()
        }
    }

    /// Unit up vector on screen (orthogonal to forward and right).
    pub fn true_up(&self) -> DVec3 {
        self.right().cross(self.forward())
    }

    /// True for an orthographic camera.
    pub fn is_orthographic(&self) -> bool {
        matches!(self.projection, Projection::Orthographic { .. })
    }

    /// The view matrix with `origin` subtracted first: maps (world − origin) to view space
    /// (right-handed, looking down −z).
    pub fn view_from_world_rel(&self, origin: DVec3) -> DMat4 {
        let (r, u, f) = (self.right(), self.true_up(), self.forward());
        let e = self.eye_m - origin;
        DMat4::from_cols(
            DVec4::new(r.x, u.x, -f.x, 0.0),
            DVec4::new(r.y, u.y, -f.y, 0.0),
            DVec4::new(r.z, u.z, -f.z, 0.0),
            DVec4::new(-r.dot(e), -u.dot(e), f.dot(e), 1.0),
        )
    }

    /// Near and far view depths (metres along `forward`) that hold `bounds`, for the depth
    /// buffer. Perspective keeps `near > 0`.
    pub fn depth_range(&self, bounds: &Aabb) -> (f64, f64) {
        let f = self.forward();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in bounds.corners() {
            let d = (c - self.eye_m).dot(f);
            lo = lo.min(d);
            hi = hi.max(d);
        }
        let span = (hi - lo).max(1e-9);
        match self.projection {
            Projection::Perspective { .. } => {
                let near = (lo * 0.5).max(hi * 1e-5).max(1e-9);
                (near, hi.max(near) * 2.0)
            }
            Projection::Orthographic { .. } => (lo - 0.05 * span, hi + 0.05 * span),
        }
    }

    /// Projection matrix (reverse depth) for the given aspect and depth range.
    pub fn clip_from_view(&self, aspect: f64, near: f64, far: f64) -> DMat4 {
        match self.projection {
            Projection::Perspective { fov_y_rad } => {
                // Infinite far plane: depth = near / (−z_view).
                let fy = 1.0 / (0.5 * fov_y_rad).tan();
                DMat4::from_cols(
                    DVec4::new(fy / aspect, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, fy, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, 0.0, -1.0),
                    DVec4::new(0.0, 0.0, near, 0.0),
                )
            }
            Projection::Orthographic { height_m } => {
                // depth = (z_view + far) / (far − near): 1 at the near plane, 0 at the far one.
                let (hw, hh) = (0.5 * height_m * aspect, 0.5 * height_m);
                let k = 1.0 / (far - near).max(1e-30);
                DMat4::from_cols(
                    DVec4::new(1.0 / hw, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, 1.0 / hh, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, k, 0.0),
                    DVec4::new(0.0, 0.0, far * k, 1.0),
                )
            }
        }
    }

    /// World size of one pixel at the target's depth, in metres (for panning).
    pub fn metres_per_pixel(&self, height_px: u32) -> f64 {
        let h = f64::from(height_px.max(1));
        match self.projection {
            Projection::Perspective { fov_y_rad } => {
                2.0 * (self.target_m - self.eye_m).length() * (0.5 * fov_y_rad).tan() / h
            }
            Projection::Orthographic { height_m } => height_m / h,
        }
    }
}

/// Projects a world point to pixel coordinates of a `size` = (width, height) image: x to
/// the right from the left edge, y down from the top edge, pixel (i, j) covering
/// [i, i+1) × [j, j+1). `None` when the point is behind a perspective camera.
pub fn world_to_pixel(camera: &Camera, p_m: DVec3, size: (u32, u32)) -> Option<DVec2> {
    let (w, h) = (f64::from(size.0.max(1)), f64::from(size.1.max(1)));
    let view = camera.view_from_world_rel(camera.target_m);
    let v = view.transform_point3(p_m - camera.target_m);
    if !camera.is_orthographic() && v.z >= 0.0 {
        return None;
    }
    // Any positive near plane gives the same x, y.
    let clip = camera.clip_from_view(w / h, 1e-6, 1.0) * DVec4::new(v.x, v.y, v.z, 1.0);
    let ndc = DVec2::new(clip.x / clip.w, clip.y / clip.w);
    Some(DVec2::new((ndc.x + 1.0) * 0.5 * w, (1.0 - ndc.y) * 0.5 * h))
}

/// Radius in pixels of a sphere's outline as drawn: exact for an orthographic camera and for
/// a sphere on the view axis of a perspective one (off the axis the outline is an ellipse).
pub fn projected_radius_px(camera: &Camera, centre_m: DVec3, radius_m: f64, height_px: u32) -> f64 {
    let h = f64::from(height_px.max(1));
    match camera.projection {
        Projection::Orthographic { height_m } => radius_m * h / height_m,
        Projection::Perspective { fov_y_rad } => {
            let d = (centre_m - camera.eye_m).dot(camera.forward());
            let focal_px = 0.5 * h / (0.5 * fov_y_rad).tan();
            let s = (radius_m / d).clamp(-1.0, 1.0);
            focal_px * (s.asin()).tan()
        }
    }
}

/// The f32 matrices of one frame, relative to `origin`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameMatrices {
    pub view: Mat4,
    pub proj: Mat4,
    pub near: f64,
}

impl FrameMatrices {
    /// Matrices for `camera` drawing `bounds` into an image of the given aspect.
    pub fn new(camera: &Camera, origin: DVec3, bounds: &Aabb, aspect: f64) -> Self {
        let (near, far) = camera.depth_range(bounds);
        Self {
            view: camera.view_from_world_rel(origin).as_mat4(),
            proj: camera.clip_from_view(aspect, near, far).as_mat4(),
            near,
        }
    }
}

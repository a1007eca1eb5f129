//! Walls: the substrate plane z = 0 and the analytic roller cylinder (axis along y).
//!
//! A wall is a contact partner of infinite mass and radius (SPEC §4: R* = R_i, m* = m_i).

use glam::DVec3;

/// Geometry of a wall contact seen from the element.
#[derive(Clone, Copy, Debug)]
pub struct WallContact {
    /// Unit normal from the element towards the wall.
    pub normal: DVec3,
    /// Overlap δ (m), positive when interpenetrating.
    pub overlap: f64,
    /// Velocity of the wall's surface at the contact point (m/s).
    pub surface_velocity: DVec3,
    /// Angular velocity of the wall (rad/s), for the relative rotation of rolling resistance.
    pub omega: DVec3,
}

/// A moving, rotating cylinder with its axis parallel to y (SPEC §1).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Roller {
    /// Axis position in x (m).
    pub centre_x_m: f64,
    /// Axis height (m): radius + gap for a roller whose lowest line sits at the gap height.
    pub centre_z_m: f64,
    /// Radius R_r (m).
    pub radius_m: f64,
    /// Translation velocity of the axis (m/s): +v x̂ while spreading; z may be set to lower it.
    pub velocity_m_s: DVec3,
    /// Signed ω_y about +y (rad/s): > 0 forward-rotating, < 0 counter-rotating.
    pub omega_y_rad_s: f64,
    /// Rotation angle about +y accumulated since the start (rad), for drawing.
    pub angle_rad: f64,
}

impl Roller {
    /// Surface velocity at a point p on (or near) the surface: v + ω ŷ × (p − c).
    pub fn surface_velocity(&self, p: DVec3) -> DVec3 {
        let r = DVec3::new(p.x - self.centre_x_m, 0.0, p.z - self.centre_z_m);
        self.velocity_m_s + DVec3::new(0.0, self.omega_y_rad_s, 0.0).cross(r)
    }

    /// Lowest line height z_c − R_r (m).
    pub fn lowest_z_m(&self) -> f64 {
        self.centre_z_m - self.radius_m
    }
}

/// The kinds of wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallShape {
    /// The plane z = 0 with its normal +z (the substrate).
    Substrate,
    /// The roller.
    Roller(Roller),
}

impl WallShape {
    /// Contact with an element of radius `r` at `p`, if the element is within `margin` of it
    /// (a positive margin lets a JKR contact in tension be seen).
    #[inline]
    pub fn contact(&self, p: DVec3, r: f64, margin: f64) -> Option<WallContact> {
        match self {
            WallShape::Substrate => {
                let overlap = r - p.z;
                (overlap > -margin).then_some(WallContact {
                    normal: DVec3::NEG_Z,
                    overlap,
                    surface_velocity: DVec3::ZERO,
                    omega: DVec3::ZERO,
                })
            }
            WallShape::Roller(roller) => {
                let dx = p.x - roller.centre_x_m;
                let dz = p.z - roller.centre_z_m;
                let reach = roller.radius_m + r + margin;
                if dx.abs() >= reach || dz.abs() >= reach {
                    return None;
                }
                let d2 = dx * dx + dz * dz;
                if d2 >= reach * reach || d2 == 0.0 {
                    return None;
                }
                let d = d2.sqrt();
                let overlap = r - (d - roller.radius_m);
                let normal = DVec3::new(-dx / d, 0.0, -dz / d);
                let contact_point = p + normal * (r - 0.5 * overlap);
                Some(WallContact {
                    normal,
                    overlap,
                    surface_velocity: roller.surface_velocity(contact_point),
                    omega: DVec3::new(0.0, roller.omega_y_rad_s, 0.0),
                })
            }
        }
    }
}

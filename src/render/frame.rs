//! The plain data the renderer draws: one [`RenderFrame`] per picture, in SI metres, world
//! frame (x spreading direction, y across and periodic, z up; the substrate is z = 0).
//!
//! These types carry no GPU state and depend on nothing else in the crate, so the engine
//! (or a file loader) fills them and hands them over.

use crate::render::error::RenderError;

/// One frame to draw, in SI metres, world frame: x spreading direction, y across (periodic),
/// z up; substrate is z = 0.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderFrame {
    /// The elements (spheres, fibre elements, frozen substrate particles) as struct of arrays.
    pub elements: ElementData,
    /// The force network: one segment per contact between element centres.
    pub contacts: Vec<ContactSegment>,
    /// The roller, if the scene has one.
    pub roller: Option<RollerPose>,
    /// The simulation box.
    pub domain: DomainBox,
    /// Simulated time of this frame in seconds.
    pub time_s: f64,
}

/// The elements of a frame as struct of arrays; every `Vec` has the same length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ElementData {
    /// Centre of each element in metres.
    pub position_m: Vec<[f32; 3]>,
    /// Radius of each element in metres.
    pub radius_m: Vec<f32>,
    /// What each element belongs to.
    pub species: Vec<Species>,
    /// Lab-frame velocity of each element in m/s.
    pub velocity_m_s: Vec<[f32; 3]>,
    /// Number of contacts of the element's body (a fibre's elements share their fibre's).
    pub coordination: Vec<u16>,
}

/// What an element belongs to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Species {
    /// A PA12 sphere (30–70 µm diameter).
    #[default]
    Pa12,
    /// One sphere of a carbon fibre (a rigid chain of 10 µm spheres).
    CarbonFibre,
    /// A fixed particle of the substrate layer.
    Frozen,
}

/// One contact of the force network, drawn between the two element centres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactSegment {
    /// Centre of the first element in metres.
    pub a_m: [f32; 3],
    /// Centre of the second element in metres.
    pub b_m: [f32; 3],
    /// Magnitude of the contact force in newtons (|F|; the sign is ignored).
    pub force_n: f32,
}

/// Where the roller is and how far it has turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollerPose {
    /// x of the roller axis in metres.
    pub centre_x_m: f32,
    /// z of the roller axis in metres (the gap is `centre_z_m - radius_m`).
    pub centre_z_m: f32,
    /// Roller radius in metres (5 mm by default).
    pub radius_m: f32,
    /// Rotation about +y since the start, in radians; positive = about +y by the right-hand
    /// rule, so a positive angle carries the bottom point towards −x. At 0 the marker points
    /// straight down (−z).
    pub angle_rad: f32,
}

/// The simulation box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DomainBox {
    /// Lower end of the domain along x in metres.
    pub x_min_m: f32,
    /// Upper end of the domain along x in metres.
    pub x_max_m: f32,
    /// Periodic width along y in metres: y lies in [0, width).
    pub y_width_m: f32,
    /// Layer thickness h in metres, the gap under the roller (100 µm by default).
    pub layer_m: f32,
}

impl Default for DomainBox {
    /// A 2 mm × 0.5 mm box with a 100 µm layer.
    fn default() -> Self {
        Self {
            x_min_m: 0.0,
            x_max_m: 2.0e-3,
            y_width_m: 0.5e-3,
            layer_m: 100.0e-6,
        }
    }
}

impl ElementData {
    /// Number of elements (the length of `position_m`).
    pub fn len(&self) -> usize {
        self.position_m.len()
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.position_m.is_empty()
    }

    /// Checks that every array has the same length as `position_m`.
    pub fn validate(&self) -> Result<(), RenderError> {
        let expected = self.position_m.len();
        let lengths = [
            ("elements.radius_m", self.radius_m.len()),
            ("elements.species", self.species.len()),
            ("elements.velocity_m_s", self.velocity_m_s.len()),
            ("elements.coordination", self.coordination.len()),
        ];
        for (field, len) in lengths {
            if len != expected {
                return Err(RenderError::InconsistentFrame { field, len, expected });
            }
        }
        Ok(())
    }

    /// Appends one element.
    pub fn push(&mut self, position_m: [f32; 3], radius_m: f32, species: Species, velocity_m_s: [f32; 3]) {
        self.position_m.push(position_m);
        self.radius_m.push(radius_m);
        self.species.push(species);
        self.velocity_m_s.push(velocity_m_s);
        self.coordination.push(0);
    }

    /// True when element `i` has a finite centre and a finite positive radius (others are
    /// not drawn).
    pub fn is_drawable(&self, i: usize) -> bool {
        let p = self.position_m[i];
        let r = self.radius_m[i];
        p.iter().all(|c| c.is_finite()) && r.is_finite() && r > 0.0
    }
}

impl RollerPose {
    /// True when every field is finite and the radius positive (others are not drawn).
    pub fn is_drawable(&self) -> bool {
        let all = [self.centre_x_m, self.centre_z_m, self.radius_m, self.angle_rad];
        all.iter().all(|v| v.is_finite()) && self.radius_m > 0.0
    }

    /// Where the marker's reference line (on the axis-normal plane) touches the roller
    /// surface, as (x, z) in metres: the bottom point rotated by `angle_rad` about +y.
    pub fn marker_point_m(&self) -> [f32; 2] {
        let (s, c) = self.angle_rad.sin_cos();
        [self.centre_x_m - self.radius_m * s, self.centre_z_m - self.radius_m * c]
    }
}

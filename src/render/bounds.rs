//! [`Aabb`], axis-aligned boxes in world metres, and the bounds of what a frame shows
//! (elements, roller, domain), used to frame camera presets and to set the depth range.

use glam::DVec3;

use crate::render::frame::RenderFrame;
use crate::render::scenery::substrate_thickness_m;

/// An axis-aligned box in world metres (f64, so framing math loses nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lowest corner.
    pub min: DVec3,
    /// Highest corner.
    pub max: DVec3,
}

impl Aabb {
    /// The empty box (grows to whatever is first added).
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// A box from two corners.
    pub fn new(min: DVec3, max: DVec3) -> Self {
        Self { min, max }
    }

    /// True when nothing was added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// Grows the box to hold `p`.
    pub fn add_point(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Grows the box to hold `other`.
    pub fn add_box(&mut self, other: &Aabb) {
        if !other.is_empty() {
            self.add_point(other.min);
            self.add_point(other.max);
        }
    }

    /// Centre of the box.
    pub fn centre(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }

    /// Edge lengths.
    pub fn size(&self) -> DVec3 {
        self.max - self.min
    }

    /// Half the diagonal: the radius of the bounding sphere about [`Aabb::centre`].
    pub fn radius(&self) -> f64 {
        self.size().length() * 0.5
    }

    /// The eight corners.
    pub fn corners(&self) -> [DVec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            DVec3::new(a.x, a.y, a.z),
            DVec3::new(b.x, a.y, a.z),
            DVec3::new(a.x, b.y, a.z),
            DVec3::new(b.x, b.y, a.z),
            DVec3::new(a.x, a.y, b.z),
            DVec3::new(b.x, a.y, b.z),
            DVec3::new(a.x, b.y, b.z),
            DVec3::new(b.x, b.y, b.z),
        ]
    }
}

/// Bounds of the drawable elements (centre ± radius); empty when there are none.
pub fn element_bounds(frame: &RenderFrame) -> Aabb {
    let el = &frame.elements;
    let mut b = Aabb::EMPTY;
    let n = el.len().min(el.radius_m.len());
    for i in 0..n {
        if !el.is_drawable(i) {
            continue;
        }
        let p = DVec3::from_array(el.position_m[i].map(f64::from));
        let r = f64::from(el.radius_m[i]);
        b.add_point(p - DVec3::splat(r));
        b.add_point(p + DVec3::splat(r));
    }
    b
}

/// Bounds of the roller's cylinder over the domain width; empty without a roller.
pub fn roller_bounds(frame: &RenderFrame) -> Aabb {
    let Some(r) = frame.roller.filter(|r| r.is_drawable()) else {
        return Aabb::EMPTY;
    };
    let rad = f64::from(r.radius_m.abs());
    let (cx, cz) = (f64::from(r.centre_x_m), f64::from(r.centre_z_m));
    Aabb::new(
        DVec3::new(cx - rad, 0.0, cz - rad),
        DVec3::new(cx + rad, f64::from(frame.domain.y_width_m), cz + rad),
    )
}

/// Bounds of the domain's floor: x range, periodic width, from the bottom of the substrate
/// slab up to the layer height.
pub fn domain_bounds(frame: &RenderFrame) -> Aabb {
    let d = &frame.domain;
    Aabb::new(
        DVec3::new(f64::from(d.x_min_m), 0.0, -substrate_thickness_m(d)),
        DVec3::new(
            f64::from(d.x_max_m),
            f64::from(d.y_width_m),
            f64::from(d.layer_m.max(0.0)),
        ),
    )
}

/// What the side and iso views frame: the domain and elements, and the part of the roller
/// that reaches down into the powder (its surface below twice the powder's top, or the
/// layer), so a 5 mm roller does not dwarf a 0.1 mm layer.
pub fn working_bounds(frame: &RenderFrame) -> Aabb {
    let elements = element_bounds(frame);
    if elements.is_empty() {
        return scene_bounds(frame);
    }
    let mut b = domain_bounds(frame);
    b.add_box(&elements);
    if let Some(r) = frame.roller.filter(|r| r.is_drawable()) {
        let rad = f64::from(r.radius_m.abs());
        let (cx, cz) = (f64::from(r.centre_x_m), f64::from(r.centre_z_m));
        let top = elements.max.z;
        let z_clip = (2.0 * top).max(3.0 * f64::from(frame.domain.layer_m)).min(cz + rad);
        let dz = cz - z_clip;
        let half = if dz.abs() < rad {
            (rad * rad - dz * dz).sqrt()
        } else {
            0.0
        };
        let lowest = cz - rad;
        if z_clip > lowest {
            b.add_box(&Aabb::new(
                DVec3::new(cx - half, 0.0, lowest),
                DVec3::new(cx + half, f64::from(frame.domain.y_width_m), z_clip),
            ));
        }
    }
    let size = b.size().max_element();
    if !(size.is_finite() && size > 0.0) {
        return scene_bounds(frame);
    }
    b
}

/// Everything a frame shows: elements, roller and domain.
pub fn scene_bounds(frame: &RenderFrame) -> Aabb {
    let mut b = domain_bounds(frame);
    b.add_box(&element_bounds(frame));
    b.add_box(&roller_bounds(frame));
    // A degenerate box (e.g. an empty frame with a zero-size domain) still needs extent.
    let size = b.size().max_element();
    if !(size.is_finite() && size > 0.0) {
        let c = if b.is_empty() { DVec3::ZERO } else { b.centre() };
        return Aabb::new(c - DVec3::splat(1e-3), c + DVec3::splat(1e-3));
    }
    b
}

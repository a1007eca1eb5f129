//! Powder generation (SPEC §3): PA12 diameters and fibre lengths drawn until the mass split
//! and the powder mass are met, placed at random without overlap (fibres at orientations
//! uniform on the sphere) in the box in front of the roller.

use crate::bodies::inertia::{elements_for_length, union_properties};
use crate::error::SimError;
use crate::rng::Rng;
use crate::scene::{Layout, Scene};
use glam::DVec3;
use std::collections::HashMap;
use std::f64::consts::PI;

/// One generated body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BodySpec {
    /// A PA12 sphere: centre and radius (m).
    Sphere {
        /// Centre (m).
        centre: DVec3,
        /// Radius (m).
        radius: f64,
    },
    /// A fibre: centre, unit axis, element count, element radius and spacing (m).
    Fibre {
        /// Centre of mass (m).
        centre: DVec3,
        /// Unit axis.
        axis: DVec3,
        /// Elements.
        n: usize,
        /// Element radius (m).
        radius: f64,
        /// Centre spacing (m).
        spacing: f64,
    },
}

/// Spatial hash of placed element spheres, periodic in y, for overlap checks.
struct Placed {
    cell: f64,
    width: f64,
    cells: HashMap<(i64, i64, i64), Vec<(DVec3, f64)>>,
}

impl Placed {
    fn key(&self, p: DVec3) -> (i64, i64, i64) {
        let ny = ((self.width / self.cell).floor() as i64).max(1);
        (
            (p.x / self.cell).floor() as i64,
            ((p.y / self.cell).floor() as i64).rem_euclid(ny),
            (p.z / self.cell).floor() as i64,
        )
    }

    fn free(&self, p: DVec3, r: f64) -> bool {
        let ny = ((self.width / self.cell).floor() as i64).max(1);
        let (kx, ky, kz) = self.key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = (kx + dx, (ky + dy).rem_euclid(ny), kz + dz);
                    if let Some(list) = self.cells.get(&key) {
                        for &(q, rq) in list {
                            let mut d = q - p;
                            d.y -= self.width * (d.y / self.width).round();
                            if d.length_squared() < (r + rq) * (r + rq) {
                                return false;
                            }
                        }
                    }
                }
            }
        }
        true
    }

    fn insert(&mut self, p: DVec3, r: f64) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push((p, r));
    }
}

/// Draws and places the powder of `scene` in the layout's generation box.
pub fn generate(scene: &Scene, layout: &Layout, species_density: [f64; 2]) -> Result<Vec<BodySpec>, SimError> {
    let w = &scene.powder;
    let mut rng = Rng::new(scene.seed);
    let d_min = w.pa12_diameter_min_um * 1e-6;
    let d_max = w.pa12_diameter_max_um * 1e-6;
    let d_f = w.fibre_diameter_um * 1e-6;
    let s_f = w.fibre_spacing_um * 1e-6;
    // Draw bodies until the powder mass is reached, keeping the split on the drawn masses.
    let mut drawn: Vec<BodySpec> = Vec::new();
    let (mut m_pa12, mut m_cf) = (0.0, 0.0);
    while m_pa12 + m_cf < layout.powder_mass_kg {
        let want_pa12 = !w.fibres || m_pa12 <= w.pa12_mass_fraction * (m_pa12 + m_cf);
        if want_pa12 {
            let d = rng.range(d_min, d_max);
            m_pa12 += species_density[0] * PI / 6.0 * d * d * d;
            drawn.push(BodySpec::Sphere {
                centre: DVec3::ZERO,
                radius: 0.5 * d,
            });
        } else {
            let length = rng.range(w.fibre_length_min_um * 1e-6, w.fibre_length_max_um * 1e-6);
            let n = elements_for_length(length, d_f, s_f);
            m_cf += species_density[1] * union_properties(n, 0.5 * d_f, s_f).volume_m3;
            drawn.push(BodySpec::Fibre {
                centre: DVec3::ZERO,
                axis: DVec3::Z,
                n,
                radius: 0.5 * d_f,
                spacing: s_f,
            });
        }
        if drawn.len() > 5_000_000 {
            return Err(SimError::invalid(
                "powder",
                "more than 5 million bodies: shorten the domain or enlarge the particles",
            ));
        }
    }
    // Place the longest bodies first (fibres), then spheres from large to small.
    let size = |b: &BodySpec| match b {
        BodySpec::Sphere { radius, .. } => 2.0 * radius,
        BodySpec::Fibre { n, spacing, radius, .. } => (*n as f64 - 1.0) * spacing + 2.0 * radius + 1.0,
    };
    drawn.sort_by(|a, b| size(b).total_cmp(&size(a)));
    let mut placed = Placed {
        cell: d_max.max(d_f),
        width: layout.width_m,
        cells: HashMap::new(),
    };
    let (x0, x1, top) = (layout.pile_x0_m, layout.pile_x1_m, layout.pile_top_m);
    let mut out = Vec::with_capacity(drawn.len());
    for body in drawn {
        let mut ok = false;
        for _attempt in 0..2000 {
            match body {
                BodySpec::Sphere { radius, .. } => {
                    let c = DVec3::new(
                        rng.range(x0 + radius, x1 - radius),
                        rng.range(0.0, layout.width_m),
                        rng.range(radius, top - radius),
                    );
                    if placed.free(c, radius) {
                        placed.insert(c, radius);
                        out.push(BodySpec::Sphere { centre: c, radius });
                        ok = true;
                        break;
                    }
                }
                BodySpec::Fibre { n, radius, spacing, .. } => {
                    let axis = rng.unit_vector();
                    let half = 0.5 * (n as f64 - 1.0) * spacing;
                    let ext = axis.abs() * half + DVec3::splat(radius);
                    if x1 - x0 <= 2.0 * ext.x || top <= 2.0 * ext.z {
                        continue;
                    }
                    let c = DVec3::new(
                        rng.range(x0 + ext.x, x1 - ext.x),
                        rng.range(0.0, layout.width_m),
                        rng.range(ext.z, top - ext.z),
                    );
                    let elems: Vec<DVec3> = (0..n)
                        .map(|k| c + axis * ((k as f64 - 0.5 * (n as f64 - 1.0)) * spacing))
                        .collect();
                    if elems.iter().all(|&p| placed.free(p, radius)) {
                        for &p in &elems {
                            placed.insert(p, radius);
                        }
                        out.push(BodySpec::Fibre {
                            centre: c,
                            axis,
                            n,
                            radius,
                            spacing,
                        });
                        ok = true;
                        break;
                    }
                }
            }
        }
        if !ok {
            return Err(SimError::invalid(
                "powder.generation_solid_fraction",
                format!("could not place body {} of the powder without overlap in 2000 tries: lower the fraction or lengthen powder.pile_length_mm", out.len() + 1),
            ));
        }
    }
    Ok(out)
}

//! [`lattice`]: a jittered cubic lattice of any number of PA12 spheres with a contact per
//! lattice bond, for benchmarks (building it is O(n), unlike the deposited piles).

use crate::render::frame::{ContactSegment, DomainBox, ElementData, RenderFrame, RollerPose, Species};
use crate::render::synthetic::Rng;

/// Lattice spacing, metres.
const SPACING_M: f64 = 60e-6;

/// `n` spheres (diameters 30–56 µm) on a jittered cube of side ⌈∛n⌉ sites 60 µm apart,
/// random velocities, a 5 mm roller above, and (with `with_contacts`) one contact per
/// lattice bond along +x, +y and +z (about 3n) with exponentially distributed forces
/// (mean 20 nN).
pub fn lattice(n: usize, seed: u64, with_contacts: bool) -> RenderFrame {
    let m = (n as f64).cbrt().ceil().max(1.0) as usize;
    let mut rng = Rng::new(seed);
    let mut el = ElementData::default();
    for i in 0..n {
        let (ix, iy, iz) = (i % m, (i / m) % m, i / (m * m));
        let jitter = |rng: &mut Rng| rng.range(-4e-6, 4e-6);
        let p = [
            (ix as f64 + 0.5) * SPACING_M + jitter(&mut rng),
            (iy as f64 + 0.5) * SPACING_M + jitter(&mut rng),
            (iz as f64 + 0.5) * SPACING_M + jitter(&mut rng),
        ];
        let v = [rng.range(-0.05, 0.1), rng.range(-0.02, 0.02), rng.range(-0.03, 0.03)];
        let r = 0.5 * rng.range(30e-6, 56e-6);
        el.push(p.map(|c| c as f32), r as f32, Species::Pa12, v.map(|c| c as f32));
    }
    let mut contacts = Vec::new();
    if with_contacts {
        contacts.reserve(3 * n);
        for i in 0..n {
            let (ix, iy) = (i % m, (i / m) % m);
            let neighbours = [
                (ix + 1 < m).then_some(i + 1),
                (iy + 1 < m).then_some(i + m),
                Some(i + m * m),
            ];
            for j in neighbours.into_iter().flatten().filter(|&j| j < n) {
                contacts.push(ContactSegment {
                    a_m: el.position_m[i],
                    b_m: el.position_m[j],
                    force_n: (-2e-8 * (1.0 - rng.unit()).ln()) as f32,
                });
                el.coordination[i] += 1;
                el.coordination[j] += 1;
            }
        }
    }
    let side = m as f64 * SPACING_M;
    RenderFrame {
        elements: el,
        contacts,
        roller: Some(RollerPose {
            centre_x_m: (0.5 * side) as f32,
            centre_z_m: (side + 5.1e-3) as f32,
            radius_m: 5e-3,
            angle_rad: 0.0,
        }),
        domain: DomainBox {
            x_min_m: 0.0,
            x_max_m: side as f32,
            y_width_m: side as f32,
            layer_m: 100e-6,
        },
        time_s: 0.0,
    }
}

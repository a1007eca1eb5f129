//! Deterministic synthetic frames (no physics) for tests, golden images and benchmarks: a
//! small pile, a fibre bundle, the gap under the roller with its force network, and a
//! jittered lattice of any size. Same arguments ⇒ the same frame (the crate's SplitMix64
//! generator, no hash-order iteration); only libm's last bit may differ between platforms.

use std::collections::HashMap;

use crate::render::frame::{ContactSegment, DomainBox, ElementData, RenderFrame, RollerPose, Species};
use crate::render::heightmap::HeightMap;
use crate::rng::SplitMix64;

/// The frames' generator: the crate's SplitMix64 (crate::rng) from the seed mixed with a
/// fixed word, so that seed 0 is not SplitMix64's own start.
#[derive(Clone, Debug)]
pub(crate) struct Rng(SplitMix64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed ^ 0x5DEE_CE66_D1CE_4E5B))
    }
    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        self.0.uniform()
    }
    pub(crate) fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Triangular on [-1, 1], peaked at 0.
    fn triangular(&mut self) -> f64 {
        self.unit() + self.unit() - 1.0
    }
}

/// Elements under construction with the rigid body each belongs to.
#[derive(Default)]
struct Builder {
    el: ElementData,
    body: Vec<u32>,
    bodies: u32,
}

impl Builder {
    fn sphere(&mut self, p: [f64; 3], r: f64, species: Species, v: [f64; 3]) {
        self.el
            .push(p.map(|c| c as f32), r as f32, species, v.map(|c| c as f32));
        self.body.push(self.bodies);
        self.bodies += 1;
    }

    /// A rigid fibre: its spheres share one body and one velocity.
    fn fibre(&mut self, spheres: &[[f64; 4]], v: [f64; 3]) {
        for s in spheres {
            let p = [s[0], s[1], s[2]].map(|c| c as f32);
            self.el.push(p, s[3] as f32, Species::CarbonFibre, v.map(|c| c as f32));
            self.body.push(self.bodies);
        }
        self.bodies += 1;
    }

    /// Finds touching pairs of different bodies (centre distance below 1.03 (rᵢ + rⱼ)),
    /// gives each a force from `force(midpoint, rng)`, and sets every element's coordination
    /// to its body's contact count.
    fn finish(
        mut self,
        rng: &mut Rng,
        force: impl Fn([f64; 3], &mut Rng) -> f64,
    ) -> (ElementData, Vec<ContactSegment>) {
        let pairs = touching_pairs(&self.el, &self.body);
        let mut per_body = vec![0u16; self.bodies as usize];
        let mut contacts = Vec::with_capacity(pairs.len());
        for (i, j) in pairs {
            let (a, b) = (self.el.position_m[i], self.el.position_m[j]);
            let mid = std::array::from_fn(|k| 0.5 * f64::from(a[k] + b[k]));
            contacts.push(ContactSegment {
                a_m: a,
                b_m: b,
                force_n: force(mid, rng) as f32,
            });
            for e in [i, j] {
                let c = &mut per_body[self.body[e] as usize];
                *c = c.saturating_add(1);
            }
        }
        for (e, body) in self.body.iter().enumerate() {
            self.el.coordination[e] = per_body[*body as usize];
        }
        (self.el, contacts)
    }
}

/// Touching pairs (i < j, sorted) of elements of different bodies, via a uniform grid.
fn touching_pairs(el: &ElementData, body: &[u32]) -> Vec<(usize, usize)> {
    let r_max = el.radius_m.iter().copied().fold(0f32, f32::max).max(1e-9);
    let cell = 2.06 * f64::from(r_max);
    let key = |p: [f32; 3]| p.map(|c| (f64::from(c) / cell).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, p) in el.position_m.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i);
    }
    let mut pairs = Vec::new();
    for (i, p) in el.position_m.iter().enumerate() {
        let k = key(*p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(cands) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &j in cands.iter().filter(|&&j| j > i && body[j] != body[i]) {
                        let q = el.position_m[j];
                        let d2: f32 = (0..3).map(|c| (p[c] - q[c]).powi(2)).sum();
                        let reach = 1.03 * (el.radius_m[i] + el.radius_m[j]);
                        if d2 < reach * reach {
                            pairs.push((i, j));
                        }
                    }
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// Spheres of a fibre of length `length` (10 µm spheres, centres 5 µm apart) centred at
/// `c` along unit `dir`, as [x, y, z, r].
fn fibre_spheres(c: [f64; 3], dir: [f64; 3], length: f64) -> Vec<[f64; 4]> {
    const D: f64 = 10e-6;
    let n = (((length - D) / (0.5 * D)).round() as usize) + 1;
    (0..n)
        .map(|k| {
            let s = (k as f64 - 0.5 * (n - 1) as f64) * 0.5 * D;
            [c[0] + s * dir[0], c[1] + s * dir[1], c[2] + s * dir[2], 0.5 * D]
        })
        .collect()
}

/// Lets a sphere of radius `r` dropped near (x, y) roll into the lowest of a few nearby
/// spots (within 1.5 r): denser piles than plain ballistic deposition. Returns the centre.
fn settle(hm: &HeightMap, rng: &mut Rng, x: f64, y: f64, r: f64, width: f64) -> [f64; 3] {
    let mut best = [x, y, hm.rest_height(x, y, r)];
    for _ in 0..6 {
        let (cx, cy) = (x + 1.5 * r * rng.triangular(), y + 1.5 * r * rng.triangular());
        let cy = cy.rem_euclid(width);
        let z = hm.rest_height(cx, cy, r);
        if z < best[2] {
            best = [cx, cy, z];
        }
    }
    best
}

/// A flat layer of frozen 12 µm substrate particles over x in [x0, x1), y in [0, width).
fn frozen_layer(b: &mut Builder, hm: &mut HeightMap, x0: f64, x1: f64, width: f64, rng: &mut Rng) {
    let (r, step) = (12e-6, 36e-6);
    let mut x = x0 + 0.5 * step;
    while x < x1 {
        let mut y = 0.5 * step * rng.unit();
        while y < width {
            b.sphere([x, y, r], r, Species::Frozen, [0.0; 3]);
            hm.add_sphere(x, y, r, r);
            y += step;
        }
        x += step;
    }
}

/// A small heap of `n` PA12 spheres (diameters 30–70 µm) on a strip of frozen substrate
/// particles, in a 1.6 mm × 0.4 mm domain, no roller; velocities are a smooth slumping
/// field (u_x of both signs), contacts where spheres touch.
pub fn pile(n: usize, seed: u64) -> RenderFrame {
    let domain = DomainBox {
        x_min_m: 0.0,
        x_max_m: 1.6e-3,
        y_width_m: 0.4e-3,
        layer_m: 100e-6,
    };
    let (w, xc) = (f64::from(domain.y_width_m), 0.8e-3);
    let mut rng = Rng::new(seed);
    let mut hm = HeightMap::new(0.0, 1.6e-3, w, 5e-6);
    let mut b = Builder::default();
    frozen_layer(&mut b, &mut hm, 0.0, 0.4e-3, w, &mut rng);
    for _ in 0..n {
        let r = 0.5 * rng.range(30e-6, 70e-6);
        let (x, y) = (xc + 0.6e-3 * rng.triangular(), rng.range(0.0, w));
        let [x, y, z] = settle(&hm, &mut rng, x, y, r, w);
        hm.add_sphere(x, y, z, r);
        let h = z / 300e-6;
        let v = [
            0.03 * (x - xc) / 0.6e-3 * h + 0.002 * rng.triangular(),
            0.004 * rng.triangular(),
            -0.02 * h + 0.002 * rng.triangular(),
        ];
        b.sphere([x, y, z], r, Species::Pa12, v);
    }
    let z_top = hm_top(&b.el);
    let (elements, contacts) = b.finish(&mut rng, |m, rng| {
        2e-8 * (1.0 + 3.0 * (z_top - m[2]).max(0.0) / z_top) * rng.range(0.3, 1.3)
    });
    RenderFrame {
        elements,
        contacts,
        roller: None,
        domain,
        time_s: 0.05,
    }
}

/// The highest element top of a set (at least 1 µm).
fn hm_top(el: &ElementData) -> f64 {
    el.position_m
        .iter()
        .zip(&el.radius_m)
        .map(|(p, r)| f64::from(p[2] + r))
        .fold(1e-6, f64::max)
}

/// A bundle of `n_fibres` carbon fibres (lengths 40–180 µm, chains of 10 µm spheres) lying
/// roughly along x, stacked on each other, with a few PA12 spheres among them, in a
/// 0.5 mm × 0.3 mm domain.
pub fn fibre_bundle(n_fibres: usize, seed: u64) -> RenderFrame {
    let domain = DomainBox {
        x_min_m: 0.0,
        x_max_m: 0.5e-3,
        y_width_m: 0.3e-3,
        layer_m: 100e-6,
    };
    let w = f64::from(domain.y_width_m);
    let mut rng = Rng::new(seed);
    let mut hm = HeightMap::new(0.0, 0.5e-3, w, 2.5e-6);
    let mut b = Builder::default();
    for k in 0..n_fibres + n_fibres / 3 {
        let c = [
            0.25e-3 + 0.17e-3 * rng.triangular(),
            0.15e-3 + 0.11e-3 * rng.triangular(),
        ];
        if k % 4 == 3 {
            let r = 0.5 * rng.range(30e-6, 50e-6);
            let z = hm.rest_height(c[0], c[1], r);
            hm.add_sphere(c[0], c[1], z, r);
            b.sphere([c[0], c[1], z], r, Species::Pa12, [0.0, 0.0, -0.002]);
            continue;
        }
        // The lowest of a few drops near the bundle's axis: fibres nest into the bed.
        let length = rng.range(40e-6, 180e-6);
        let mut best: Option<(f64, Vec<[f64; 4]>)> = None;
        for _ in 0..8 {
            let (yaw, tilt) = (0.45 * rng.triangular(), 0.08 * rng.triangular());
            let dir = [yaw.cos() * tilt.cos(), yaw.sin() * tilt.cos(), tilt.sin()];
            let at = [c[0] + 20e-6 * rng.triangular(), c[1] + 20e-6 * rng.triangular(), 0.0];
            let spheres = fibre_spheres(at, dir, length);
            let lift = hm.rest_lift(&spheres);
            if best.as_ref().is_none_or(|(l, _)| lift < *l) {
                best = Some((lift, spheres));
            }
        }
        let Some((lift, mut spheres)) = best else {
            continue;
        };
        for s in &mut spheres {
            s[2] += lift;
            hm.add_sphere(s[0], s[1], s[2], s[3]);
        }
        let v = [0.01 * rng.triangular(), 0.005 * rng.triangular(), -0.003];
        b.fibre(&spheres, v);
    }
    let (elements, contacts) = b.finish(&mut rng, |_, rng| 1e-8 * rng.range(0.2, 1.5));
    RenderFrame {
        elements,
        contacts,
        roller: None,
        domain,
        time_s: 0.02,
    }
}

/// Roller radius of the synthetic gap frame, metres (the paper's 5 mm).
pub const GAP_ROLLER_RADIUS_M: f32 = 5e-3;
/// Roller axis x of the synthetic gap frame, metres.
pub const GAP_ROLLER_X_M: f32 = 1.2e-3;

/// The region under the roller: a 5 mm roller (gap h = 100 µm, turned 0.35 rad) with the
/// spread layer behind it (x < x_roller), a heap in front, frozen substrate particles, some
/// fibres, velocities dragged along by the roller and contact forces strongest at the
/// roller.
pub fn gap_with_forces(seed: u64) -> RenderFrame {
    let (h, big_r, xr) = (100e-6, f64::from(GAP_ROLLER_RADIUS_M), f64::from(GAP_ROLLER_X_M));
    let domain = DomainBox {
        x_min_m: 0.0,
        x_max_m: 2.6e-3,
        y_width_m: 0.3e-3,
        layer_m: h as f32,
    };
    let (w, cz) = (f64::from(domain.y_width_m), h + big_r);
    let to_roller = |x: f64, z: f64| ((x - xr).hypot(z - cz) - big_r).max(0.0);
    let mut rng = Rng::new(seed);
    let mut hm = HeightMap::new(0.0, 2.6e-3, w, 4e-6);
    let mut b = Builder::default();
    frozen_layer(&mut b, &mut hm, 0.0, 2.6e-3, w, &mut rng);
    for k in 0..2600 {
        let behind = k % 3 == 0;
        let x = if behind {
            rng.range(xr - 1.1e-3, xr + 0.05e-3)
        } else {
            xr + 1.1e-3 * rng.triangular().abs()
        };
        let y = rng.range(0.0, w);
        let v_of = |x: f64, z: f64, rng: &mut Rng| {
            let drag = (-to_roller(x, z) / 80e-6).exp();
            [
                0.1 * drag + 0.003 * rng.triangular(),
                0.002 * rng.triangular(),
                0.03 * drag * (x > xr) as u8 as f64,
            ]
        };
        let fits = |z: f64, r: f64, x: f64| {
            let limit = if behind && x < xr { h + 4e-6 } else { 0.4e-3 };
            z + r <= limit && (x - xr).hypot(z - cz) >= big_r + r
        };
        if k % 7 == 6 {
            let yaw = 0.6 * rng.triangular();
            let dir = [yaw.cos(), yaw.sin(), 0.0];
            let mut spheres = fibre_spheres([x, y, 0.0], dir, rng.range(40e-6, 180e-6));
            let lift = hm.rest_lift(&spheres);
            spheres.iter_mut().for_each(|s| s[2] += lift);
            if spheres.iter().all(|s| fits(s[2], s[3], s[0])) {
                spheres.iter().for_each(|s| hm.add_sphere(s[0], s[1], s[2], s[3]));
                let v = v_of(x, spheres[0][2], &mut rng);
                b.fibre(&spheres, v);
            }
            continue;
        }
        let r = 0.5 * rng.range(30e-6, 70e-6);
        let [x, y, z] = settle(&hm, &mut rng, x, y, r, w);
        if fits(z, r, x) {
            hm.add_sphere(x, y, z, r);
            let v = v_of(x, z, &mut rng);
            b.sphere([x, y, z], r, Species::Pa12, v);
        }
    }
    let (elements, contacts) = b.finish(&mut rng, |m, rng| {
        2e-8 * (1.0 + 12.0 * (-to_roller(m[0], m[2]) / 60e-6).exp()) * rng.range(0.4, 1.0)
    });
    RenderFrame {
        elements,
        contacts,
        roller: Some(RollerPose {
            centre_x_m: xr as f32,
            centre_z_m: cz as f32,
            radius_m: big_r as f32,
            angle_rad: 0.35,
        }),
        domain,
        time_s: 0.012,
    }
}

//! The paper's measurements (SPEC §7) as pure functions of body and element states, so each
//! is tested on constructed configurations with known answers.
//!
//! Counting rules: a body belongs to a region by its centre of mass; coordination counts
//! body–body contacts once per pair of bodies, walls excluded.

pub mod flow;
pub mod heightmap;

pub use flow::{Bins, FlowTracker};
pub use heightmap::HeightMap;

use glam::DVec3;

/// A body as the metrics see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodySample {
    /// Stable key.
    pub key: u32,
    /// Centre of mass (m).
    pub com: DVec3,
    /// Velocity (m/s).
    pub vel: DVec3,
    /// Mass (kg).
    pub mass: f64,
    /// Solid volume (m³).
    pub volume: f64,
}

/// Packing density (Eq. 8) and true solid fraction of the bodies whose centre lies in the
/// layer over the area x ∈ [x0, x1] (full periodic width) and z ∈ [z0, z0 + h].
///
/// ρ_d = M / (S h ρ_ref) with ρ_ref the paper's mass-weighted density; solid fraction =
/// V / (S h).
pub fn packing(bodies: &[BodySample], x0: f64, x1: f64, width: f64, z0: f64, h: f64, ref_density: f64) -> (f64, f64) {
    if x1 <= x0 || h <= 0.0 {
        return (0.0, 0.0);
    }
    let (mut m, mut v) = (0.0, 0.0);
    for b in bodies {
        if b.com.x >= x0 && b.com.x < x1 && b.com.z >= z0 && b.com.z <= z0 + h {
            m += b.mass;
            v += b.volume;
        }
    }
    let layer = (x1 - x0) * width * h;
    (m / (layer * ref_density), v / layer)
}

/// Eq. 8's packing density over the rear half [x0, x_m) and the front half [x_m, x1) of the
/// bed area, x_m = (x0 + x1)/2. The halves have equal areas, so their mean is
/// [`packing`]'s ρ_d (to rounding).
pub fn packing_by_half(
    bodies: &[BodySample],
    x0: f64,
    x1: f64,
    width: f64,
    z0: f64,
    h: f64,
    ref_density: f64,
) -> [f64; 2] {
    let xm = 0.5 * (x0 + x1);
    [
        packing(bodies, x0, xm, width, z0, h, ref_density).0,
        packing(bodies, xm, x1, width, z0, h, ref_density).0,
    ]
}

/// Mean number of distinct contacting bodies per body, over the bodies for which `inside`
/// holds. `pairs` are body-key pairs of element contacts (duplicates allowed, walls not
/// included). Returns 0 when no body is inside.
pub fn coordination(bodies: &[BodySample], pairs: &[(u32, u32)], inside: impl Fn(&BodySample) -> bool) -> f64 {
    let mut unique: Vec<(u32, u32)> = pairs
        .iter()
        .filter(|(a, b)| a != b)
        .map(|&(a, b)| (a.min(b), a.max(b)))
        .collect();
    unique.sort_unstable();
    unique.dedup();
    let members: Vec<u32> = {
        let mut m: Vec<u32> = bodies.iter().filter(|b| inside(b)).map(|b| b.key).collect();
        m.sort_unstable();
        m
    };
    if members.is_empty() {
        return 0.0;
    }
    let is_member = |k: u32| members.binary_search(&k).is_ok();
    let mut count = 0usize;
    for &(a, b) in &unique {
        count += is_member(a) as usize + is_member(b) as usize;
    }
    count as f64 / members.len() as f64
}

/// Median and 90th percentile of a list (linear interpolation); (NaN, NaN) when empty.
pub fn median_p90(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let x = p * (v.len() - 1) as f64;
        let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
        v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
    };
    (q(0.5), q(0.9))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(key: u32, com: DVec3) -> BodySample {
        BodySample {
            key,
            com,
            vel: DVec3::ZERO,
            mass: 1.0,
            volume: 0.5,
        }
    }

    #[test]
    fn the_halves_of_the_bed_split_its_mass_by_position() {
        // Mass 1, volume 0.5 each; layer 1 (x) × 1 (width) × 1 (h), reference density 2:
        // ρ_d = M / (2 · area·h) per stretch.
        let at = |k: u32, x: f64, z: f64| body(k, DVec3::new(x, 0.5, z));
        // Three bodies in the rear half, one in the front half, one above the layer (not
        // counted), one exactly at the midline (front: the halves are [x0, x_m), [x_m, x1)).
        let b = [
            at(1, 0.1, 0.5),
            at(2, 0.2, 0.5),
            at(3, 0.4, 0.5),
            at(4, 0.7, 0.5),
            at(5, 0.3, 1.5),
            at(6, 0.5, 0.5),
        ];
        let [rear, front] = packing_by_half(&b, 0.0, 1.0, 1.0, 0.0, 1.0, 2.0);
        assert!((rear - 3.0 / (2.0 * 0.5)).abs() < 1e-12, "rear {rear}");
        assert!((front - 2.0 / (2.0 * 0.5)).abs() < 1e-12, "front {front}");
        let (whole, _) = packing(&b, 0.0, 1.0, 1.0, 0.0, 1.0, 2.0);
        assert!(
            (0.5 * (rear + front) - whole).abs() < 1e-12,
            "the mean of the halves is ρ_d"
        );
    }

    #[test]
    fn percentiles() {
        let (m, p) = median_p90(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(m, 3.0);
        assert!((p - 4.6).abs() < 1e-12);
    }

    #[test]
    fn coordination_counts_body_pairs_once() {
        let b = [body(1, DVec3::ZERO), body(2, DVec3::X), body(3, DVec3::Y)];
        // 1–2 touch through two element contacts (a fibre), 2–3 once.
        let pairs = [(1, 2), (2, 1), (2, 3)];
        let c = coordination(&b, &pairs, |_| true);
        assert!((c - 4.0 / 3.0).abs() < 1e-12);
        let only_2 = coordination(&b, &pairs, |s| s.key == 2);
        assert_eq!(only_2, 2.0);
    }
}

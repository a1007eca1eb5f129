//! Mass properties of a fibre: the union of n equal spheres (radius r) whose centres lie on
//! a line with spacing s (SPEC §3, the paper's "Boolean subtraction").
//!
//! All centres are on the axis, so the union is a solid of revolution whose radius at
//! height z is that of the nearest centre's circle. Each sphere therefore owns the slice
//! of its Voronoi interval, [z_k − h, z_k + h] with h = min(s/2, r) inside the chain and r
//! at the ends, and the volume and inertia are sums of polynomial integrals over those
//! slices — exact for every spacing (with s = D/2 it equals n·V − (n−1)·V_lens; with D/4 it
//! also accounts for the deeper overlaps).

use std::f64::consts::PI;

/// Volume and principal moments of inertia per unit density of a fibre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnionProperties {
    /// Volume (m³).
    pub volume_m3: f64,
    /// Moment of inertia about the fibre axis, divided by density (m⁵).
    pub axial_m5: f64,
    /// Moment about any transverse axis through the centre, divided by density (m⁵).
    pub transverse_m5: f64,
}

/// ∫ (r² − u²) du, ∫ (r² − u²)² du, ∫ (r² − u²) u du, ∫ (r² − u²) u² du from a to b.
fn moments(r: f64, a: f64, b: f64) -> [f64; 4] {
    let r2 = r * r;
    let p = |u: f64| -> [f64; 4] {
        let u2 = u * u;
        let u3 = u2 * u;
        let u5 = u3 * u2;
        [
            r2 * u - u3 / 3.0,
            r2 * r2 * u - 2.0 * r2 * u3 / 3.0 + u5 / 5.0,
            r2 * u2 / 2.0 - u2 * u2 / 4.0,
            r2 * u3 / 3.0 - u5 / 5.0,
        ]
    };
    let (pb, pa) = (p(b), p(a));
    [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2], pb[3] - pa[3]]
}

/// Exact mass properties (per unit density) of `n` spheres of radius `r`, spacing `s`,
/// centred on the origin along the axis.
pub fn union_properties(n: usize, r: f64, s: f64) -> UnionProperties {
    let mut out = UnionProperties {
        volume_m3: 0.0,
        axial_m5: 0.0,
        transverse_m5: 0.0,
    };
    let h = (0.5 * s).min(r);
    for k in 0..n {
        let zk = (k as f64 - 0.5 * (n as f64 - 1.0)) * s;
        let lo = if k == 0 { -r } else { -h };
        let hi = if k + 1 == n { r } else { h };
        let [m0, m1, m2, m3] = moments(r, lo, hi);
        out.volume_m3 += PI * m0;
        out.axial_m5 += 0.5 * PI * m1;
        // Disc of radius ρ at height z: ρ⁴π/4 about a diameter plus ρ²π z² (parallel axis).
        out.transverse_m5 += 0.25 * PI * m1 + PI * (m3 + 2.0 * zk * m2 + zk * zk * m0);
    }
    out
}

/// Volume of the lens shared by two spheres of radius r at centre distance d < 2r.
pub fn lens_volume(r: f64, d: f64) -> f64 {
    if d >= 2.0 * r {
        0.0
    } else {
        PI * (4.0 * r + d) * (2.0 * r - d).powi(2) / 12.0
    }
}

/// Number of elements for a drawn fibre length L (SPEC §3): round((L − D)/s) + 1.
pub fn elements_for_length(length_m: f64, diameter_m: f64, spacing_m: f64) -> usize {
    (((length_m - diameter_m) / spacing_m).round().max(0.0) as usize) + 1
}

/// An independent check of [`union_properties`]: the same quantities by midpoint quadrature
/// (`steps` slices) of the radius profile ρ(z)² = max_k (r² − (z − z_k)²), which takes the
/// maximum over every sphere instead of assigning slices.
pub fn quadrature(n: usize, r: f64, s: f64, steps: usize) -> UnionProperties {
    let half = 0.5 * (n as f64 - 1.0) * s + r;
    let dz = 2.0 * half / steps as f64;
    let mut out = UnionProperties {
        volume_m3: 0.0,
        axial_m5: 0.0,
        transverse_m5: 0.0,
    };
    for i in 0..steps {
        let z = -half + (i as f64 + 0.5) * dz;
        let rho2 = (0..n)
            .map(|k| r * r - (z - (k as f64 - 0.5 * (n as f64 - 1.0)) * s).powi(2))
            .fold(0.0f64, f64::max);
        out.volume_m3 += PI * rho2 * dz;
        out.axial_m5 += 0.5 * PI * rho2 * rho2 * dz;
        out.transverse_m5 += (0.25 * PI * rho2 * rho2 + PI * rho2 * z * z) * dz;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_matches_quadrature_and_lens_formula() {
        let r = 5e-6;
        for s in [0.5 * r, r, 2.0 * r] {
            for n in [2, 3, 7, 18, 36] {
                let exact = union_properties(n, r, s);
                let q = quadrature(n, r, s, 200_000);
                for (a, b) in [
                    (exact.volume_m3, q.volume_m3),
                    (exact.axial_m5, q.axial_m5),
                    (exact.transverse_m5, q.transverse_m5),
                ] {
                    assert!((a - b).abs() / b < 1e-3, "n {n} s {s}: {a} vs {b}");
                }
                if s >= r {
                    let v = n as f64 * 4.0 / 3.0 * PI * r.powi(3) - (n - 1) as f64 * lens_volume(r, s);
                    assert!((exact.volume_m3 - v).abs() / v < 1e-12);
                }
            }
        }
    }
}

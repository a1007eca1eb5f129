//! Statistics of a sweep over seeds: mean, SD and SE, and the paired two-sided t-test with
//! the number of seeds a difference needs.

/// n, mean, sample SD (n − 1) and SE of the finite values of `x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// Finite values counted.
    pub n: usize,
    /// Mean (NaN for n = 0).
    pub mean: f64,
    /// Sample standard deviation (NaN for n < 2).
    pub sd: f64,
    /// Standard error of the mean, sd/√n (NaN for n < 2).
    pub se: f64,
}

/// [`Summary`] of the finite values of `x`.
pub fn summary(x: &[f64]) -> Summary {
    let v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return Summary {
            n,
            mean: f64::NAN,
            sd: f64::NAN,
            se: f64::NAN,
        };
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Summary {
            n,
            mean,
            sd: f64::NAN,
            se: f64::NAN,
        };
    }
    let sd = (v.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    Summary {
        n,
        mean,
        sd,
        se: sd / (n as f64).sqrt(),
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms: ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1−x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = G[0];
    for (k, g) in G.iter().enumerate().skip(1) {
        a += g / (x + k as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction of the regularized incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularized incomplete beta function I_x(a, b), 0 ≤ x ≤ 1.
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// Two-sided p of Student's t with `df` degrees of freedom: P(|T| ≥ |t|).
pub fn t_two_sided_p(t: f64, df: f64) -> f64 {
    if !t.is_finite() {
        return if t.is_nan() { f64::NAN } else { 0.0 };
    }
    incomplete_beta(0.5 * df, 0.5, df / (df + t * t))
}

/// The paired two-sided t-test of differences `d` (one per seed) against 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// The differences' summary.
    pub diff: Summary,
    /// t = mean / SE.
    pub t: f64,
    /// Two-sided p (NaN for n < 2 or SE = 0 with mean 0).
    pub p: f64,
    /// Seeds that would resolve the mean at the observed SD (two-sided α = 0.05, power 0.8:
    /// n = ((z₀.₉₇₅ + z₀.₈) SD / |mean|)², at least 2); None when the mean is 0 or n < 2.
    pub seeds_needed: Option<usize>,
}

/// [`Paired`] of the differences `d`.
pub fn paired(d: &[f64]) -> Paired {
    let diff = summary(d);
    let (t, p) = if diff.n < 2 {
        (f64::NAN, f64::NAN)
    } else if diff.se == 0.0 {
        if diff.mean == 0.0 {
            (f64::NAN, f64::NAN)
        } else {
            (diff.mean.signum() * f64::INFINITY, 0.0)
        }
    } else {
        let t = diff.mean / diff.se;
        (t, t_two_sided_p(t, (diff.n - 1) as f64))
    };
    let seeds_needed = if diff.n >= 2 && diff.mean != 0.0 && diff.sd.is_finite() {
        let z = 1.959_963_984_540_054 + 0.841_621_233_572_914_3;
        Some(((z * diff.sd / diff.mean.abs()).powi(2)).ceil().max(2.0) as usize)
    } else {
        None
    };
    Paired {
        diff,
        t,
        p,
        seeds_needed,
    }
}

/// Least-squares slope of y against x (NaN for fewer than 2 distinct x).
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len()) as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    if sxx == 0.0 {
        f64::NAN
    } else {
        sxy / sxx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_by_hand() {
        let s = summary(&[1.0, 2.0, 3.0, 6.0, f64::NAN]);
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, 3.0);
        // Σ(x − 3)² = 4 + 1 + 0 + 9 = 14; SD = √(14/3); SE = SD/2.
        assert!((s.sd - (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.se - 0.5 * (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
    }

    /// Student t quantiles from the tables: t₀.₉₇₅ with 4 and 9 degrees of freedom, t₀.₉₉₅
    /// with 3, t₀.₉₅ with 1 (the Cauchy distribution: p = 1 − 2 atan(t)/π).
    #[test]
    fn t_test_p_matches_the_tables() {
        assert!((t_two_sided_p(2.776_445, 4.0) - 0.05).abs() < 1e-6);
        assert!((t_two_sided_p(2.262_157, 9.0) - 0.05).abs() < 1e-6);
        assert!((t_two_sided_p(5.840_909, 3.0) - 0.01).abs() < 1e-6);
        let t: f64 = 6.313_752;
        assert!((t_two_sided_p(t, 1.0) - (1.0 - 2.0 * t.atan() / std::f64::consts::PI)).abs() < 1e-9);
        assert!((t_two_sided_p(0.0, 5.0) - 1.0).abs() < 1e-12);
        assert!(t_two_sided_p(-2.776_445, 4.0) > 0.049 && t_two_sided_p(-2.776_445, 4.0) < 0.051);
    }

    #[test]
    fn paired_test_by_hand() {
        // d = 1, 2, 3, 4: mean 2.5, SD √(5/3), SE √(5/3)/2, t = 3.873, df 3.
        let p = paired(&[1.0, 2.0, 3.0, 4.0]);
        assert!((p.t - 2.5 / ((5.0f64 / 3.0).sqrt() / 2.0)).abs() < 1e-12);
        assert!(p.p > 0.02 && p.p < 0.04, "{}", p.p);
        // ((2.8016 · 1.291) / 2.5)² = 2.09 → 3 seeds.
        assert_eq!(p.seeds_needed, Some(3));
        assert!(paired(&[1.0]).p.is_nan());
    }

    #[test]
    fn slope_of_a_line() {
        assert!((slope(&[50.0, 100.0, 150.0], &[0.5, 0.4, 0.3]) + 0.002).abs() < 1e-15);
    }
}

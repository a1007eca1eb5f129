//! The physics verification suite of `spreadscope validate` and the tests: closed forms
//! (SPEC §8), rigid-body impact theory and converged solutions of the same equations.
//!
//! Each case returns [`Check`] rows; the tests assert them and the CLI prints them.

pub mod cases;
pub mod fibres;
pub mod impact;

use serde::Serialize;

/// One verified quantity.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    /// What is measured, with its case.
    pub name: String,
    /// Measured value.
    pub measured: f64,
    /// Expected value (closed form, theory or converged solution).
    pub expected: f64,
    /// |measured − expected| / |expected| (or the measured relative quantity itself for bounds).
    pub rel_error: f64,
    /// Allowed rel_error.
    pub tolerance: f64,
    /// rel_error ≤ tolerance.
    pub pass: bool,
}

impl Check {
    /// Compares `measured` with `expected` relatively.
    pub fn rel(name: impl Into<String>, measured: f64, expected: f64, tolerance: f64) -> Check {
        // Against an expected 0 no relative error exists: only an exact 0 passes (a row
        // whose target is 0 takes `bound` or `scaled`). Taking |measured| instead made a
        // closed form returning 0 pass whenever the quantity is small in SI units (a
        // pull-off force of 2e-8 N "within 1 %" of 0: a cargo-mutants survivor).
        let rel_error = if expected == 0.0 {
            if measured == 0.0 {
                0.0
            } else {
                f64::INFINITY
            }
        } else {
            ((measured - expected) / expected).abs()
        };
        Check::make(name, measured, expected, rel_error, tolerance)
    }

    /// A relative quantity that must stay at or below `bound` (expected 0).
    pub fn bound(name: impl Into<String>, measured: f64, bound: f64) -> Check {
        Check::make(name, measured, 0.0, measured.abs(), bound)
    }

    /// Compares with an absolute scale: rel_error = |measured − expected| / scale.
    pub fn scaled(name: impl Into<String>, measured: f64, expected: f64, scale: f64, tolerance: f64) -> Check {
        Check::make(
            name,
            measured,
            expected,
            ((measured - expected) / scale).abs(),
            tolerance,
        )
    }

    /// Compares relatively, with a floor under the expected value's size: rel_error =
    /// |measured − expected| / max(|expected|, floor). For quantities that may be near zero
    /// (a spin change, a velocity after an impact), with a floor small against the values
    /// that matter, so that a small quantity is judged by its own size.
    pub fn rel_floor(name: impl Into<String>, measured: f64, expected: f64, floor: f64, tolerance: f64) -> Check {
        Check::make(
            name,
            measured,
            expected,
            ((measured - expected) / expected.abs().max(floor)).abs(),
            tolerance,
        )
    }

    /// A yes/no property (measured 1 = holds).
    pub fn holds(name: impl Into<String>, ok: bool) -> Check {
        Check::make(name, if ok { 1.0 } else { 0.0 }, 1.0, if ok { 0.0 } else { 1.0 }, 0.0)
    }

    fn make(name: impl Into<String>, measured: f64, expected: f64, rel_error: f64, tolerance: f64) -> Check {
        let pass = rel_error.is_finite() && rel_error <= tolerance && measured.is_finite();
        Check {
            name: name.into(),
            measured,
            expected,
            rel_error,
            tolerance,
            pass,
        }
    }
}

/// A named group of checks.
pub struct Case {
    /// Short name.
    pub name: &'static str,
    /// Runs the case.
    pub run: fn() -> Vec<Check>,
}

/// Every case of the suite, in the order of issue #2's list.
pub fn all_cases() -> Vec<Case> {
    vec![
        Case {
            name: "hertz",
            run: impact::hertz_checks,
        },
        Case {
            name: "chung-ooi-1-3",
            run: impact::chung_ooi_normal,
        },
        Case {
            name: "chung-ooi-4-6",
            run: impact::chung_ooi_oblique,
        },
        Case {
            name: "chung-ooi-7-8",
            run: impact::chung_ooi_pairs,
        },
        Case {
            name: "restitution",
            run: impact::restitution_checks,
        },
        Case {
            name: "tangential-damping",
            run: cases::tangential_damping,
        },
        Case {
            name: "jkr",
            run: cases::jkr_checks,
        },
        Case {
            name: "rolling",
            run: cases::rolling_checks,
        },
        Case {
            name: "sliding",
            run: cases::sliding_checks,
        },
        Case {
            name: "sliding-cohesive",
            run: cases::cohesive_sliding_checks,
        },
        Case {
            name: "energy",
            run: cases::energy_checks,
        },
        Case {
            name: "determinism",
            run: cases::determinism_checks,
        },
        Case {
            name: "fibre-mass",
            run: fibres::mass_properties,
        },
        Case {
            name: "fibre-tumbling",
            run: fibres::tumbling,
        },
        Case {
            name: "fibre-tipping",
            run: fibres::tipping,
        },
        Case {
            name: "fibre-resting",
            run: fibres::resting,
        },
        Case {
            name: "fibre-sliding",
            run: fibres::sliding,
        },
        Case {
            name: "fibre-struck",
            run: fibres::struck,
        },
        Case {
            name: "fibre-pairs",
            run: fibres::fibre_pairs,
        },
        Case {
            name: "fibre-determinism",
            run: fibres::determinism,
        },
    ]
}

/// Formats checks as an aligned text table.
pub fn table(checks: &[Check]) -> String {
    let w = checks.iter().map(|c| c.name.len()).max().unwrap_or(4).max(4);
    let mut s = format!(
        "{:<w$}  {:>14}  {:>14}  {:>10}  {:>10}  pass\n",
        "name", "measured", "expected", "rel_error", "tolerance"
    );
    for c in checks {
        s += &format!(
            "{:<w$}  {:>14.6e}  {:>14.6e}  {:>10.3e}  {:>10.3e}  {}\n",
            c.name,
            c.measured,
            c.expected,
            c.rel_error,
            c.tolerance,
            if c.pass { "yes" } else { "NO" }
        );
    }
    s
}

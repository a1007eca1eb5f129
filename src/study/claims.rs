//! The paper's claims (SPEC §7), each judged from paired differences on shared piles with a
//! two-sided paired t-test: `confirmed` when p < 0.05 and the mean has the claimed sign,
//! `refuted` when p < 0.05 and it has the other sign, `not resolved` otherwise, with the
//! seeds that would resolve the observed mean at the observed spread.

use super::stats::{paired, slope, Paired};
use super::{CaseRun, Measure, SweepDef};

/// Significance level of every test.
pub const ALPHA: f64 = 0.05;

/// The margin within which two packing densities count as "about the same" (claim 7): a
/// 90 % interval of the paired difference (mean ± 2 SE) inside ±0.02.
pub const SAME_MARGIN: f64 = 0.02;

/// A claim's verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The data support it at α.
    Confirmed,
    /// The data contradict it at α.
    Refuted,
    /// Neither, at this number of seeds.
    NotResolved,
    /// A step of a monotone claim that neither falls nor rises significantly: it does not
    /// contradict the claim, and it is no evidence for it either.
    NotRefuted,
}

impl Verdict {
    /// As written in `claims.md`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Confirmed => "confirmed",
            Verdict::Refuted => "refuted",
            Verdict::NotResolved => "not resolved",
            Verdict::NotRefuted => "not refuted",
        }
    }
}

/// The verdict of a one-signed claim (`positive`: the claim is mean > 0).
pub fn verdict(t: &Paired, positive: bool) -> Verdict {
    if t.diff.n < 2 || !(t.p < ALPHA) {
        Verdict::NotResolved
    } else if (t.diff.mean > 0.0) == positive {
        Verdict::Confirmed
    } else {
        Verdict::Refuted
    }
}

/// The verdict of "about the same": confirmed when mean ± 2 SE lies inside ±margin, refuted
/// when the difference is significant and its mean is outside the margin.
pub fn same_verdict(t: &Paired, margin: f64) -> Verdict {
    if t.diff.n < 2 || !t.diff.se.is_finite() {
        Verdict::NotResolved
    } else if t.diff.mean.abs() + 2.0 * t.diff.se <= margin {
        Verdict::Confirmed
    } else if t.p < ALPHA && t.diff.mean.abs() > margin {
        Verdict::Refuted
    } else {
        Verdict::NotResolved
    }
}

/// A step of "counter falls monotonically": confirmed when ρ_d falls significantly, refuted
/// when it rises significantly, not refuted when neither (no evidence of a rise, none of a
/// fall), not resolved without two seeds to test.
pub fn monotone_step(t: &Paired) -> Verdict {
    match verdict(t, false) {
        Verdict::NotResolved if t.diff.n >= 2 => Verdict::NotRefuted,
        v => v,
    }
}

/// One row of `claims.md`.
#[derive(Clone, Debug)]
pub struct ClaimRow {
    /// The claim, with its case.
    pub claim: String,
    /// What was differenced.
    pub statistic: String,
    /// The paired test.
    pub test: Paired,
    /// Its verdict.
    pub verdict: Verdict,
}

/// The overall verdict of a claim made "at every" value: refuted if any row is, confirmed if
/// at least one row is and every other row is confirmed or not refuted (the steps of a
/// monotone claim: its slope row carries the evidence), not resolved otherwise.
pub fn all_of(rows: &[ClaimRow]) -> Verdict {
    if rows.iter().any(|r| r.verdict == Verdict::Refuted) {
        Verdict::Refuted
    } else if rows.iter().any(|r| r.verdict == Verdict::Confirmed)
        && rows
            .iter()
            .all(|r| matches!(r.verdict, Verdict::Confirmed | Verdict::NotRefuted))
    {
        Verdict::Confirmed
    } else {
        Verdict::NotResolved
    }
}

/// ρ_d (or `key`) of the case whose axes match every (path, value) of `want`, for a seed.
struct Lookup<'a> {
    def: &'a SweepDef,
    cases: Vec<super::Case>,
    runs: &'a [CaseRun],
}

impl Lookup<'_> {
    fn axis(&self, path: &str) -> Option<&super::Axis> {
        self.def.axes.iter().find(|a| a.path == path)
    }

    fn value(&self, want: &[(&str, &str)], seed: usize, key: &str) -> f64 {
        let Some(c) = self.cases.iter().position(|c| {
            want.iter()
                .all(|(p, v)| c.values.iter().any(|(cp, cv)| cp == p && cv == v))
        }) else {
            return f64::NAN;
        };
        self.runs
            .iter()
            .find(|r| r.case == c && r.seed == seed)
            .map(|r| r.get(key))
            .unwrap_or(f64::NAN)
    }

    /// Per seed, f over the seed's values; seeds with a missing value are left out.
    fn per_seed(&self, f: impl Fn(usize) -> f64) -> Vec<f64> {
        (0..self.def.seeds).map(f).filter(|v| v.is_finite()).collect()
    }
}

fn parse(v: &str) -> f64 {
    v.parse().unwrap_or(f64::NAN)
}

/// Every claim the sweep's axes allow, judged on `measure` of each run (ρ_d or another
/// measure of the bed, [`Measure`]).
pub fn evaluate(def: &SweepDef, runs: &[CaseRun], measure: Measure) -> Vec<(String, Verdict, Vec<ClaimRow>)> {
    let l = Lookup {
        def,
        cases: def.cases(),
        runs,
    };
    let mut out = Vec::new();
    let patterns: Vec<String> = l.axis("roller.pattern").map(|a| a.values.clone()).unwrap_or_default();
    let has = |p: &str| patterns.iter().any(|x| x == p);
    let speeds: Vec<String> = l
        .axis("roller.speed_mm_s")
        .map(|a| a.values.clone())
        .unwrap_or_default();
    let omegas: Vec<String> = l
        .axis("roller.omega_rad_s")
        .map(|a| a.values.clone())
        .unwrap_or_default();
    // With an |ω| axis the v-claims are judged at each |ω|; fig3 has none.
    let omega_sets: Vec<Option<&str>> = if omegas.is_empty() {
        vec![None]
    } else {
        omegas.iter().map(|o| Some(o.as_str())).collect()
    };
    let at = |pattern: &str, v: &str, o: Option<&str>| -> Vec<(String, String)> {
        let mut w = vec![("roller.pattern".to_string(), pattern.to_string())];
        if !v.is_empty() {
            w.push(("roller.speed_mm_s".to_string(), v.to_string()));
        }
        if let Some(o) = o {
            w.push(("roller.omega_rad_s".to_string(), o.to_string()));
        }
        w
    };
    let get = |w: &[(String, String)], seed: usize| -> f64 {
        let refs: Vec<(&str, &str)> = w.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        l.value(&refs, seed, measure.key)
    };
    let v_list: Vec<String> = if speeds.is_empty() {
        vec![String::new()]
    } else {
        speeds.clone()
    };
    let omega_label = |o: Option<&str>| {
        o.map(|o| format!(", |ω| = {:.1}π", parse(o) / std::f64::consts::PI))
            .unwrap_or_default()
    };
    let v_label = |v: &str| {
        if v.is_empty() {
            String::new()
        } else {
            format!("v = {v} mm/s")
        }
    };

    // Claims 1–2: forward > counter, forward > none, at every v; with an |ω| axis (Fig. 5)
    // at every v and every |ω| > 0 (at |ω| = 0 the patterns are the same roller).
    let many_omegas = omegas.len() > 1;
    for other in ["counter", "none"] {
        if !(has("forward") && has(other)) {
            continue;
        }
        // Seed k's forward − `other`, averaged over the (v, |ω|) cells given (NaN when a
        // cell has no run: the seed is then left out).
        let mean_lead = |cells: &[(&str, Option<&str>)], k: usize| -> f64 {
            let sum: f64 = cells
                .iter()
                .map(|&(v, o)| get(&at("forward", v, o), k) - get(&at(other, v, o), k))
                .sum();
            sum / cells.len() as f64
        };
        let mut rows: Vec<ClaimRow> = Vec::new();
        for v in &v_list {
            for &o in omega_sets
                .iter()
                .filter(|o| !many_omegas || o.is_some_and(|o| parse(o) > 0.0))
            {
                let d = l.per_seed(|k| get(&at("forward", v, o), k) - get(&at(other, v, o), k));
                let t = paired(&d);
                let at_what = format!(
                    "{}{}",
                    v_label(v),
                    if many_omegas { omega_label(o) } else { String::new() }
                );
                let at_what = at_what.trim_start_matches(", ");
                rows.push(ClaimRow {
                    claim: if at_what.is_empty() {
                        format!("forward > {other}")
                    } else {
                        format!("forward > {other} at {at_what}")
                    },
                    statistic: format!("ρ_d(forward) − ρ_d({other})"),
                    verdict: verdict(&t, true),
                    test: t,
                });
            }
        }
        let name = if many_omegas {
            format!("forward > {other} at every v and |ω| > 0")
        } else {
            format!("forward > {other} at every v")
        };
        out.push((name, all_of(&rows), rows));
        if !many_omegas && speeds.len() > 1 {
            // The same comparison with each seed's differences averaged over the speeds:
            // one paired test that uses every run (a row per v alone rarely resolves at a
            // few seeds); a seed missing any speed is left out.
            let o = omega_sets[0];
            let cells: Vec<(&str, Option<&str>)> = v_list.iter().map(|v| (v.as_str(), o)).collect();
            let d = l.per_seed(|k| mean_lead(&cells, k));
            let t = paired(&d);
            let row = ClaimRow {
                claim: format!("forward > {other}, mean over v = {} mm/s", v_list.join(", ")),
                statistic: format!("mean over v of ρ_d(forward) − ρ_d({other})"),
                verdict: verdict(&t, true),
                test: t,
            };
            out.push((format!("forward > {other} on average over v"), row.verdict, vec![row]));
        }
        if many_omegas {
            // The same comparison with each seed's differences averaged over the |ω| > 0
            // of a v: one paired test per v that uses every run of that speed (a row per
            // |ω| alone rarely resolves at a few seeds); a seed missing any |ω| is left out.
            let turning: Vec<Option<&str>> = omega_sets
                .iter()
                .copied()
                .filter(|o| o.is_some_and(|o| parse(o) > 0.0))
                .collect();
            let rows: Vec<ClaimRow> = v_list
                .iter()
                .map(|v| {
                    let cells: Vec<(&str, Option<&str>)> = turning.iter().map(|&o| (v.as_str(), o)).collect();
                    let d = l.per_seed(|k| mean_lead(&cells, k));
                    let t = paired(&d);
                    ClaimRow {
                        claim: format!("forward > {other} at {}, mean over |ω| > 0", v_label(v)),
                        statistic: format!("mean over |ω| of ρ_d(forward) − ρ_d({other})"),
                        verdict: verdict(&t, true),
                        test: t,
                    }
                })
                .collect();
            out.push((
                format!("forward > {other} on average over |ω| > 0, at every v"),
                all_of(&rows),
                rows,
            ));
        }
    }

    // Claim 3: ρ_d falls with v, for each pattern (per-seed least-squares slope).
    if speeds.len() >= 2 {
        for o in &omega_sets {
            let rows: Vec<ClaimRow> = patterns
                .iter()
                .map(|p| {
                    let x: Vec<f64> = speeds.iter().map(|v| parse(v)).collect();
                    let d = l.per_seed(|k| {
                        let y: Vec<f64> = speeds.iter().map(|v| get(&at(p, v, *o), k)).collect();
                        if y.iter().all(|v| v.is_finite()) {
                            slope(&x, &y) * 100.0
                        } else {
                            f64::NAN
                        }
                    });
                    let t = paired(&d);
                    ClaimRow {
                        claim: format!("ρ_d falls with v, {p}{}", omega_label(*o)),
                        statistic: "per-seed slope dρ_d/dv (per 100 mm/s)".into(),
                        verdict: verdict(&t, false),
                        test: t,
                    }
                })
                .collect();
            out.push((format!("ρ_d falls with v{}", omega_label(*o)), all_of(&rows), rows));
        }
    }

    if omegas.len() >= 3 {
        let x: Vec<f64> = omegas.iter().map(|o| parse(o)).collect();
        // Claim 4: counter falls monotonically with |ω| (per-seed slope, and each step).
        if has("counter") {
            let rows: Vec<ClaimRow> = v_list
                .iter()
                .flat_map(|v| {
                    let mut rows = Vec::new();
                    let d = l.per_seed(|k| {
                        let y: Vec<f64> = omegas.iter().map(|o| get(&at("counter", v, Some(o)), k)).collect();
                        if y.iter().all(|v| v.is_finite()) {
                            slope(&x, &y) * std::f64::consts::PI
                        } else {
                            f64::NAN
                        }
                    });
                    let t = paired(&d);
                    rows.push(ClaimRow {
                        claim: format!("counter falls with |ω| at {}", v_label(v)),
                        statistic: "per-seed slope dρ_d/d|ω| (per π rad/s)".into(),
                        verdict: verdict(&t, false),
                        test: t,
                    });
                    for w in omegas.windows(2) {
                        let d = l.per_seed(|k| {
                            get(&at("counter", v, Some(&w[1])), k) - get(&at("counter", v, Some(&w[0])), k)
                        });
                        let t = paired(&d);
                        let step = monotone_step(&t);
                        rows.push(ClaimRow {
                            claim: format!(
                                "counter does not rise from {:.1}π to {:.1}π at {}",
                                parse(&w[0]) / std::f64::consts::PI,
                                parse(&w[1]) / std::f64::consts::PI,
                                v_label(v)
                            ),
                            statistic: "ρ_d(next |ω|) − ρ_d(|ω|)".into(),
                            verdict: step,
                            test: t,
                        });
                    }
                    rows
                })
                .collect();
            out.push(("counter falls monotonically with |ω|".into(), all_of(&rows), rows));
        }
        if has("forward") {
            // Claim 5: an interior optimum: best interior |ω| against the better end.
            let mean_at = |v: &str, o: &str| -> f64 {
                let y = l.per_seed(|k| get(&at("forward", v, Some(o)), k));
                super::stats::summary(&y).mean
            };
            let argmax = |vals: &[f64]| -> usize {
                let mut best = 0;
                for (i, &x) in vals.iter().enumerate() {
                    if x > vals[best] || !vals[best].is_finite() {
                        best = i;
                    }
                }
                best
            };
            let last = omegas.len() - 1;
            let rows5: Vec<ClaimRow> = v_list
                .iter()
                .map(|v| {
                    let means: Vec<f64> = omegas.iter().map(|o| mean_at(v, o)).collect();
                    let interior = 1 + argmax(&means[1..last]);
                    let end = if means[0] >= means[last] { 0 } else { last };
                    let d = l.per_seed(|k| {
                        get(&at("forward", v, Some(&omegas[interior])), k)
                            - get(&at("forward", v, Some(&omegas[end])), k)
                    });
                    let t = paired(&d);
                    // Without a finished case at this v there is no best |ω| to name.
                    let known = means.iter().any(|m| m.is_finite());
                    let pi = |i: usize| {
                        if known {
                            format!("{:.1}π", x[i] / std::f64::consts::PI)
                        } else {
                            "–".into()
                        }
                    };
                    ClaimRow {
                        claim: format!(
                            "forward has an interior optimum in |ω| at {} (best interior {})",
                            v_label(v),
                            pi(interior)
                        ),
                        statistic: format!("ρ_d(best interior) − ρ_d(better end, {})", pi(end)),
                        verdict: verdict(&t, true),
                        test: t,
                    }
                })
                .collect();
            out.push(("forward has an interior optimum in |ω|".into(), all_of(&rows5), rows5));
            if speeds.len() >= 2 {
                // Claim 6: the optimum grows with v (per-seed argmax, its slope against v).
                let vx: Vec<f64> = speeds.iter().map(|v| parse(v)).collect();
                // A seed's optimum at v (π), NaN unless every |ω| of it is finished.
                let best_at = |v: &str, k: usize| -> f64 {
                    let y: Vec<f64> = omegas.iter().map(|o| get(&at("forward", v, Some(o)), k)).collect();
                    if y.iter().all(|v| v.is_finite()) {
                        x[argmax(&y)] / std::f64::consts::PI
                    } else {
                        f64::NAN
                    }
                };
                let d = l.per_seed(|k| {
                    let best: Vec<f64> = speeds.iter().map(|v| best_at(v, k)).collect();
                    if best.iter().all(|b| b.is_finite()) {
                        slope(&vx, &best) * 100.0
                    } else {
                        f64::NAN
                    }
                });
                let t = paired(&d);
                let mut rows = vec![ClaimRow {
                    claim: "the forward optimum grows with v".into(),
                    statistic: "per-seed slope of argmax |ω| (π) against v (per 100 mm/s)".into(),
                    verdict: verdict(&t, true),
                    test: t,
                }];
                // Step by step, so that a sweep run in stages says what the speeds done show;
                // the claim's verdict is the slope's, over the seeds with every speed.
                for w in speeds.windows(2) {
                    let d = l.per_seed(|k| best_at(&w[1], k) - best_at(&w[0], k));
                    let t = paired(&d);
                    rows.push(ClaimRow {
                        claim: format!("the forward optimum grows from {} to {} mm/s", w[0], w[1]),
                        statistic: "argmax |ω| (π) at the higher v − at the lower".into(),
                        verdict: verdict(&t, true),
                        test: t,
                    });
                }
                let overall = rows[0].verdict;
                out.push(("the forward optimum grows with v".into(), overall, rows));
                // Claim 7: the optimum's ρ_d about the same at every v (highest v − lowest),
                // then step by step like claim 6; confirmed only if every row is.
                let (lo, hi) = (&speeds[0], &speeds[speeds.len() - 1]);
                // A seed's best ρ_d over |ω| at v, NaN unless every |ω| of it is finished.
                let best_rho = |v: &str, k: usize| -> f64 {
                    let y: Vec<f64> = omegas.iter().map(|o| get(&at("forward", v, Some(o)), k)).collect();
                    if y.iter().all(|v| v.is_finite()) {
                        y.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    } else {
                        f64::NAN
                    }
                };
                let same = |a: &str, b: &str, claim: String| {
                    let t = paired(&l.per_seed(|k| best_rho(b, k) - best_rho(a, k)));
                    ClaimRow {
                        claim,
                        statistic: format!("max_|ω| ρ_d at {b} − at {a} mm/s"),
                        verdict: same_verdict(&t, SAME_MARGIN),
                        test: t,
                    }
                };
                let mut rows = vec![same(
                    lo,
                    hi,
                    format!("the forward optimum's ρ_d is about the same at every v (within ±{SAME_MARGIN})"),
                )];
                if speeds.len() > 2 {
                    for w in speeds.windows(2) {
                        rows.push(same(
                            &w[0],
                            &w[1],
                            format!(
                                "the forward optimum's ρ_d is about the same at {} and {} mm/s",
                                w[0], w[1]
                            ),
                        ));
                    }
                }
                out.push((
                    "the forward optimum's ρ_d is about the same at every v".into(),
                    all_of(&rows),
                    rows,
                ));
            }
        }
    }
    out
}

fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4}")
    } else {
        "–".into()
    }
}

/// `claims.md`: the header, then one section per claim with its rows, judged on `measure`.
pub fn markdown(def: &SweepDef, runs: &[CaseRun], header: &str, measure: Measure) -> String {
    let claims = evaluate(def, runs, measure);
    let mut s = String::new();
    s += header;
    s += &format!(
        "\nTest: two-sided paired t-test on the per-seed differences (shared piles), α = {ALPHA}; seeds needed: n = ((z₀.₉₇₅ + z₀.₈)·SD/|mean|)² (power 0.8). \"About the same\": mean ± 2 SE inside ±{SAME_MARGIN}. Rows are tested one by one, without a correction for multiple comparisons: among k rows with no real difference, about {ALPHA}·k come out confirmed or refuted by chance, so a claim \"at every v\" is confirmed only when every row is. A step of \"counter falls monotonically\" is *not refuted* when it neither falls nor rises significantly; that claim is confirmed when its slope row is and no step is refuted.\n\n"
    );
    if claims.is_empty() {
        s += "No claim of SPEC §7 applies to these axes (the claims need roller.pattern with roller.speed_mm_s or roller.omega_rad_s).\n";
        return s;
    }
    s += "| claim | verdict |\n|---|---|\n";
    for (name, v, _) in &claims {
        s += &format!("| {name} | **{}** |\n", v.name());
    }
    for (name, v, rows) in &claims {
        s += &format!("\n## {name}: {}\n\n| case | statistic | mean ± SE (n) | t | p | verdict | seeds needed |\n|---|---|---|---|---|---|---|\n", v.name());
        for r in rows {
            s += &format!(
                "| {} | {} | {} ± {} ({}) | {} | {} | {} | {} |\n",
                r.claim,
                r.statistic,
                fmt(r.test.diff.mean),
                fmt(r.test.diff.se),
                r.test.diff.n,
                fmt(r.test.t),
                fmt(r.test.p),
                r.verdict.name(),
                r.test.seeds_needed.map(|n| n.to_string()).unwrap_or_else(|| "–".into())
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::stats::paired;

    #[test]
    fn verdicts_of_constructed_differences() {
        // A clear difference: confirmed; its reverse: refuted; noise: not resolved.
        let clear = paired(&[0.05, 0.06, 0.055, 0.052]);
        assert_eq!(verdict(&clear, true), Verdict::Confirmed);
        assert_eq!(verdict(&clear, false), Verdict::Refuted);
        let noise = paired(&[0.03, -0.02, 0.01, -0.015]);
        assert_eq!(verdict(&noise, true), Verdict::NotResolved);
        // Seeds needed at that spread: mean 0.00125, SD 0.0222 → ((2.80·0.0222)/0.00125)² ≈ 2478.
        let n = noise.seeds_needed.expect("a nonzero mean");
        assert!(n > 2000 && n < 3000, "{n}");
        assert_eq!(verdict(&paired(&[0.1]), true), Verdict::NotResolved);
    }

    /// A fig5 of 3 seeds on constructed ρ_d: forward peaks at 1.6π, 2.4π, 3.2π for
    /// v = 50, 100, 150 mm/s (the same height), counter falls with |ω|; a little seed noise.
    fn constructed_fig5(keep: impl Fn(&str, &str, usize) -> bool) -> (SweepDef, Vec<CaseRun>) {
        let scene = crate::scene::presets::quick();
        let def = SweepDef::new("fig5", None, &scene, &[], 3).expect("fig5");
        let mut runs = Vec::new();
        for (c, case) in def.cases().iter().enumerate() {
            let get = |p: &str| {
                case.values
                    .iter()
                    .find(|(q, _)| q == p)
                    .map(|(_, v)| v.clone())
                    .expect("axis")
            };
            let (pattern, omega, v) = (
                get("roller.pattern"),
                get("roller.omega_rad_s"),
                get("roller.speed_mm_s"),
            );
            let w = parse(&omega) / std::f64::consts::PI;
            let vs = parse(&v);
            for k in 0..3 {
                if !keep(&pattern, &v, k) {
                    continue;
                }
                let noise = 0.001 * [1.0, -1.0, 0.5][k];
                let rho = if pattern == "forward" {
                    let peak = 1.6 + 0.8 * (vs - 50.0) / 50.0;
                    0.40 - 0.01 * (w - peak).powi(2) + noise
                } else {
                    0.35 - 0.005 * w - 0.0002 * vs + noise
                };
                runs.push(CaseRun {
                    case: c,
                    seed: k,
                    values: vec![("packing_density".into(), rho)],
                });
            }
        }
        (def, runs)
    }

    #[test]
    fn the_jammed_line_counts_bodies_and_names_the_largest_share() {
        let (def, mut runs) = constructed_fig5(|_, _, _| true);
        let n = runs.len();
        assert_eq!(
            crate::study::jammed_line(&def, &runs),
            format!("- removed as jammed (`physics.on_wall_jam`): none in {n} finished runs\n")
        );
        let jam = |r: &mut CaseRun, pa12: f64, fibres: f64, mg: f64| {
            r.values.extend([
                ("removed_jammed.pa12".to_string(), pa12),
                ("removed_jammed.fibres".to_string(), fibres),
                ("removed_jammed.mass_mg".to_string(), mg),
                ("generated.mass_mg".to_string(), 0.04),
            ]);
        };
        jam(&mut runs[3], 0.0, 1.0, 0.0004);
        jam(&mut runs[7], 1.0, 2.0, 0.001);
        jam(&mut runs[9], 0.0, 0.0, 0.0);
        let worst = def.cases()[runs[7].case].dir_name();
        assert_eq!(
            crate::study::jammed_line(&def, &runs),
            format!(
                "- removed as jammed (`physics.on_wall_jam`, docs/watchdog.md): 4 bodies in 2 of {n} finished runs; at most 2.50 % of a run's generated mass ({worst}, seed {})\n",
                runs[7].seed + 1
            )
        );
    }

    #[test]
    fn the_runs_time_line_sums_the_runs_own_wall_times() {
        let (_, mut runs) = constructed_fig5(|_, _, _| true);
        assert_eq!(
            crate::study::runs_time_line(&runs[..2]),
            "- wall time of the finished runs: not recorded (2 runs)\n"
        );
        runs.truncate(4);
        for (r, w) in runs.iter_mut().zip([100.0, 3500.0, 300.0]) {
            r.values.push(("wall_s".into(), w));
        }
        assert_eq!(
            crate::study::runs_time_line(&runs),
            "- wall time of the finished runs: 1.08 h summed over 3 runs (median 300 s, 100–3500 s; each on its worker's threads, the piles not counted); 1 without a recorded wall time\n"
        );
        runs.truncate(2);
        assert!(crate::study::runs_time_line(&runs).contains("2 runs (median 1800 s, 100–3500 s;"));
    }

    fn claim<'a>(claims: &'a [(String, Verdict, Vec<ClaimRow>)], name: &str) -> &'a (String, Verdict, Vec<ClaimRow>) {
        claims
            .iter()
            .find(|(n, _, _)| n == name)
            .unwrap_or_else(|| panic!("no claim {name}"))
    }

    /// The claims read the measure they are given: a measure that reverses every ρ_d
    /// (0.7 − ρ_d) reverses the verdicts that ρ_d gave.
    #[test]
    fn the_claims_judge_the_measure_they_are_given() {
        let (def, mut runs) = constructed_fig5(|_, _, _| true);
        let rear = Measure::parse("packing_density_by_half.rear").expect("a measure");
        for r in &mut runs {
            let rho = r.get("packing_density");
            r.values.push((rear.key.into(), 0.7 - rho));
        }
        let name = "counter falls monotonically with |ω|";
        assert_eq!(
            claim(&evaluate(&def, &runs, Measure::DEFAULT), name).1,
            Verdict::Confirmed
        );
        let reversed = evaluate(&def, &runs, rear);
        assert_eq!(claim(&reversed, name).1, Verdict::Refuted);
        let fc = claim(&reversed, "forward > counter at every v and |ω| > 0");
        let row =
            fc.2.iter()
                .find(|r| r.claim == "forward > counter at v = 100 mm/s, |ω| = 2.4π")
                .expect("row");
        // ρ_d: forward 0.40 at its optimum, counter 0.35 − 0.005·2.4 − 0.02 = 0.318; reversed,
        // forward − counter = −(0.40 − 0.318).
        assert!((row.test.diff.mean + 0.082).abs() < 1e-9, "{}", row.test.diff.mean);
        assert_eq!(row.verdict, Verdict::Refuted);
        // A measure the runs lack leaves every row without seeds.
        let solid = Measure::parse("solid_fraction").expect("a measure");
        assert!(evaluate(&def, &runs, solid)
            .iter()
            .all(|(_, v, rows)| *v == Verdict::NotResolved && rows.iter().all(|r| r.test.diff.n == 0)));
    }

    #[test]
    fn measures_are_named_by_their_summary_keys() {
        assert_eq!(Measure::DEFAULT.key, "packing_density");
        assert_eq!(Measure::DEFAULT.suffix(), "");
        let m = Measure::parse("packing_density_by_half.front").expect("a measure");
        assert_eq!(m.suffix(), "_packing_density_by_half_front");
        let e = Measure::parse("roughness_um")
            .expect_err("not a measure of ρ_d")
            .to_string();
        assert!(
            e.contains("--metric") && e.contains("roughness_um") && e.contains("packing_density_by_half.rear"),
            "{e}"
        );
    }

    #[test]
    fn the_omega_claims_on_a_constructed_fig5() {
        let (def, runs) = constructed_fig5(|_, _, _| true);
        let claims = evaluate(&def, &runs, Measure::DEFAULT);
        assert_eq!(
            claim(&claims, "counter falls monotonically with |ω|").1,
            Verdict::Confirmed
        );
        assert_eq!(
            claim(&claims, "forward has an interior optimum in |ω|").1,
            Verdict::Confirmed
        );
        let grows = claim(&claims, "the forward optimum grows with v");
        assert_eq!(grows.1, Verdict::Confirmed);
        // The slope: 0.8π per 50 mm/s = 1.6π per 100 mm/s, then one row per step of v.
        assert_eq!(grows.2.len(), 3);
        assert!(
            (grows.2[0].test.diff.mean - 1.6).abs() < 1e-9,
            "{}",
            grows.2[0].test.diff.mean
        );
        for r in &grows.2[1..] {
            assert!((r.test.diff.mean - 0.8).abs() < 1e-9 && r.test.diff.n == 3, "{r:?}");
        }
        assert_eq!(
            claim(&claims, "the forward optimum's ρ_d is about the same at every v").1,
            Verdict::Confirmed
        );
        // Forward against counter at each v and |ω| > 0 (3 × 6 rows): ahead near the
        // optimum, behind at the largest |ω| for 50 mm/s (0.298 against 0.316), so refuted.
        let fc = claim(&claims, "forward > counter at every v and |ω| > 0");
        assert_eq!(fc.2.len(), 18);
        assert_eq!(fc.1, Verdict::Refuted);
        let row = |label: &str| {
            fc.2.iter()
                .find(|r| r.claim == label)
                .unwrap_or_else(|| panic!("{label}"))
        };
        assert_eq!(
            row("forward > counter at v = 100 mm/s, |ω| = 2.4π").verdict,
            Verdict::Confirmed
        );
        assert_eq!(
            row("forward > counter at v = 50 mm/s, |ω| = 4.8π").verdict,
            Verdict::Refuted
        );
        // Averaged over |ω| > 0 forward leads at every v (at 50 mm/s by 0.3669 − 0.3260).
        let avg = claim(&claims, "forward > counter on average over |ω| > 0, at every v");
        assert_eq!((avg.1, avg.2.len()), (Verdict::Confirmed, 3));
        assert!((avg.2[0].test.diff.mean - 0.040_933).abs() < 1e-5, "{:?}", avg.2[0]);
    }

    /// A fig3 of 3 seeds at two speeds whose forward − counter differences alone do not
    /// resolve at either v (0.010, 0.052, 0.030 and 0.048, 0.010, 0.030), while each seed's
    /// mean over the two (0.029, 0.031, 0.030) does.
    #[test]
    fn a_fig3_pools_each_seeds_differences_over_v() {
        let scene = crate::scene::presets::quick();
        let def = SweepDef::new(
            "two.toml",
            Some("[axes]\n\"roller.pattern\" = [\"forward\", \"counter\"]\n\"roller.speed_mm_s\" = [50, 150]\n"),
            &scene,
            &[],
            3,
        )
        .expect("sweep");
        let diff = |v: &str, k: usize| {
            if v == "50" {
                [0.010, 0.052, 0.030][k]
            } else {
                [0.048, 0.010, 0.030][k]
            }
        };
        let mut runs = Vec::new();
        for (c, case) in def.cases().iter().enumerate() {
            let get = |path: &str| &case.values.iter().find(|(q, _)| q == path).expect("axis").1;
            let (p, v) = (get("roller.pattern"), get("roller.speed_mm_s"));
            for k in 0..3 {
                let rho = 0.3 + if p == "forward" { diff(v, k) } else { 0.0 };
                runs.push(CaseRun {
                    case: c,
                    seed: k,
                    values: vec![("packing_density".into(), rho)],
                });
            }
        }
        let claims = evaluate(&def, &runs, Measure::DEFAULT);
        let every = claim(&claims, "forward > counter at every v");
        assert_eq!(every.2.len(), 2);
        assert!(every.2.iter().all(|r| r.verdict == Verdict::NotResolved), "{every:?}");
        let avg = claim(&claims, "forward > counter on average over v");
        assert_eq!((avg.1, avg.2.len()), (Verdict::Confirmed, 1));
        assert_eq!(avg.2[0].claim, "forward > counter, mean over v = 50, 150 mm/s");
        let t = &avg.2[0].test;
        assert!((t.diff.mean - 0.030).abs() < 1e-12 && t.diff.n == 3, "{t:?}");
        // SD of (0.029, 0.031, 0.030) is 0.001: t = 0.030 / (0.001/√3) = 51.96.
        assert!((t.t - 51.961_524).abs() < 1e-3, "{t:?}");
    }

    #[test]
    fn a_fig5_run_in_stages_judges_what_is_done() {
        // 50 mm/s done for the first seed only: the slope over every speed has one seed (not
        // resolved), the step from 100 to 150 mm/s has all three.
        let (def, runs) = constructed_fig5(|_, v, k| v != "50" || k == 0);
        // With nothing at all at 150 mm/s, its optimum is not named.
        let (def_none, runs_none) = constructed_fig5(|_, v, _| v != "150");
        let opt = evaluate(&def_none, &runs_none, Measure::DEFAULT);
        let opt = claim(&opt, "forward has an interior optimum in |ω|");
        assert!(opt.2[2].claim.ends_with("(best interior –)"), "{}", opt.2[2].claim);
        assert_eq!(opt.2[2].statistic, "ρ_d(best interior) − ρ_d(better end, –)");
        let claims = evaluate(&def, &runs, Measure::DEFAULT);
        let grows = claim(&claims, "the forward optimum grows with v");
        assert_eq!(grows.1, Verdict::NotResolved);
        // The average over |ω| at 50 mm/s stands on the one seed that has them all.
        let avg = claim(&claims, "forward > counter on average over |ω| > 0, at every v");
        assert_eq!(avg.2.iter().map(|r| r.test.diff.n).collect::<Vec<_>>(), vec![1, 3, 3]);
        assert_eq!(grows.2[0].test.diff.n, 1);
        assert_eq!(grows.2[1].test.diff.n, 1);
        assert_eq!((grows.2[2].test.diff.n, grows.2[2].verdict), (3, Verdict::Confirmed));
        // The optimum's ρ_d likewise: over every speed one seed, from 100 to 150 mm/s three.
        let same = claim(&claims, "the forward optimum's ρ_d is about the same at every v");
        let n: Vec<usize> = same.2.iter().map(|r| r.test.diff.n).collect();
        assert_eq!(n, vec![1, 1, 3]);
        assert_eq!(same.1, Verdict::NotResolved);
        assert_eq!(
            same.2[2].claim,
            "the forward optimum's ρ_d is about the same at 100 and 150 mm/s"
        );
        let opt = claim(&claims, "forward has an interior optimum in |ω|");
        assert!(opt.2[1].claim.ends_with("(best interior 2.4π)"), "{}", opt.2[1].claim);
        // Counter's steps at 50 mm/s have one seed each: not resolved, not confirmed.
        let counter = claim(&claims, "counter falls monotonically with |ω|");
        let at50: Vec<&ClaimRow> = counter.2.iter().filter(|r| r.claim.ends_with("v = 50 mm/s")).collect();
        assert!(
            !at50.is_empty() && at50.iter().all(|r| r.verdict == Verdict::NotResolved),
            "{at50:?}"
        );
        assert_eq!(counter.1, Verdict::NotResolved);
    }

    #[test]
    fn a_monotone_step_needs_seeds() {
        // A significant rise refutes; a fall or noise does not; no data resolves nothing
        // (a step of cases not run yet must not count as confirmed).
        assert_eq!(monotone_step(&paired(&[0.05, 0.06, 0.055, 0.052])), Verdict::Refuted);
        assert_eq!(
            monotone_step(&paired(&[-0.05, -0.06, -0.055, -0.052])),
            Verdict::Confirmed
        );
        // Noise neither falls nor rises: not refuted, which alone confirms nothing.
        let noise = paired(&[0.03, -0.02, 0.01, -0.015]);
        assert_eq!(monotone_step(&noise), Verdict::NotRefuted);
        let row = |verdict| ClaimRow {
            claim: String::new(),
            statistic: String::new(),
            test: noise,
            verdict,
        };
        assert_eq!(
            all_of(&[row(Verdict::NotRefuted), row(Verdict::NotRefuted)]),
            Verdict::NotResolved
        );
        assert_eq!(
            all_of(&[row(Verdict::Confirmed), row(Verdict::NotRefuted)]),
            Verdict::Confirmed
        );
        assert_eq!(
            all_of(&[row(Verdict::Confirmed), row(Verdict::NotResolved)]),
            Verdict::NotResolved
        );
        assert_eq!(
            all_of(&[row(Verdict::NotRefuted), row(Verdict::Refuted)]),
            Verdict::Refuted
        );
        assert_eq!(monotone_step(&paired(&[])), Verdict::NotResolved);
        assert_eq!(monotone_step(&paired(&[0.05])), Verdict::NotResolved);
    }

    #[test]
    fn about_the_same() {
        assert_eq!(
            same_verdict(&paired(&[0.001, -0.002, 0.0015, 0.0]), 0.02),
            Verdict::Confirmed
        );
        assert_eq!(
            same_verdict(&paired(&[0.05, 0.06, 0.055, 0.052]), 0.02),
            Verdict::Refuted
        );
        assert_eq!(
            same_verdict(&paired(&[0.03, -0.02, 0.01, -0.015]), 0.02),
            Verdict::NotResolved
        );
    }
}

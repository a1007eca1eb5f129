//! A sweep's figures in the paper's layout, error bars = SE over seeds: `fig3.png` (ρ_d
//! against v, one line per pattern), `fig5a.png` (counter) and `fig5b.png` (forward), ρ_d
//! against |ω|, one line per v; a sweep of other axes gets `sweep.png`, ρ_d against its
//! last axis, one line per combination of the others. Another measure of the bed than ρ_d
//! ([`Measure`], `sweep --metric`) gets the same figures, their names ending in its suffix.

use super::stats::summary;
use super::{CaseRun, Measure, SweepDef};
use crate::error::SimError;
use crate::spread::output::{plot_err, register_fonts, save_rgb};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Line colours, in series order (forward, counter, none in the paper's figures).
const COLOURS: [RGBColor; 8] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 80, 200),
    RGBColor(40, 40, 40),
    RGBColor(30, 150, 60),
    RGBColor(200, 120, 0),
    RGBColor(140, 40, 160),
    RGBColor(0, 160, 170),
    RGBColor(130, 90, 40),
];

/// One line of a plot: its label and (x, mean, SE) points.
pub type Series = (String, Vec<(f64, f64, f64)>);

/// Lines with SE error bars, a marker at each point and a legend, saved as PNG.
pub fn series_plot(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<(), SimError> {
    lines_plot(path, title, x_label, y_label, series, true)
}

/// Lines with SE error bars (where SE > 0) and a legend, saved as PNG; `markers` draws a
/// dot at each point (off for dense curves: time series, distributions).
pub fn lines_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    markers: bool,
) -> Result<(), SimError> {
    register_fonts();
    let (w, h) = (800u32, 500u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: String| plot_err(path)(e);
    let pts: Vec<(f64, f64, f64)> = series
        .iter()
        .flat_map(|(_, p)| p.iter().copied())
        .filter(|(x, y, _)| x.is_finite() && y.is_finite())
        .collect();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let se = |s: f64| if s.is_finite() { s } else { 0.0 };
        let (mut x0, mut x1) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (mut y0, mut y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1 - se(p.2)), b.max(p.1 + se(p.2)))
        });
        if pts.is_empty() {
            // Nothing finished (every run failed): empty axes over [0, 1], not ±∞ (on which
            // the tick search never ends).
            (x0, x1) = (0.0, 1.0);
        } else if !(x1 > x0) {
            (x0, x1) = (x0.min(0.0).min(x1), x0.max(1.0) + 1.0);
        }
        if !(y1 > y0) {
            (y0, y1) = (0.0, 1.0);
        }
        let (px, py) = (0.05 * (x1 - x0), 0.1 * (y1 - y0));
        // Room above the data for the legend (upper right), so that it never covers a
        // point: its share of the plot's height, ~22 px a line, of the ~390 px plotted.
        let legend_share = ((16.0 + 22.0 * series.len() as f64) / 390.0).min(0.5);
        let span = (y1 - y0) + 2.0 * py;
        let headroom = span * legend_share / (1.0 - legend_share);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py + headroom))
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for (i, (label, p)) in series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let fin: Vec<(f64, f64, f64)> = p
                .iter()
                .copied()
                .filter(|(x, y, _)| x.is_finite() && y.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(
                    fin.iter().map(|&(x, y, _)| (x, y)),
                    colour.stroke_width(2),
                ))
                .map_err(|e| err(e.to_string()))?
                .label(if fin.is_empty() {
                    format!("{label} (no finished runs)")
                } else {
                    label.clone()
                })
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
            if markers {
                chart
                    .draw_series(fin.iter().map(|&(x, y, _)| Circle::new((x, y), 3, colour.filled())))
                    .map_err(|e| err(e.to_string()))?;
            }
            chart
                .draw_series(
                    fin.iter()
                        .filter(|p| p.2.is_finite() && p.2 > 0.0)
                        .map(|&(x, y, s)| PathElement::new(vec![(x, y - s), (x, y + s)], colour.stroke_width(1))),
                )
                .map_err(|e| err(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    save_rgb(path, w, h, buf)
}

/// A plotted point: mean and SE of measure `m` over the finished seeds of the case whose
/// axes match `want`, and how many.
fn point(def: &SweepDef, runs: &[CaseRun], want: &[(&str, &str)], m: Measure) -> (f64, f64, usize) {
    let cases = def.cases();
    let Some(c) = cases.iter().position(|c| {
        want.iter()
            .all(|(p, v)| c.values.iter().any(|(cp, cv)| cp == p && cv == v))
    }) else {
        return (f64::NAN, f64::NAN, 0);
    };
    let s = summary(
        &runs
            .iter()
            .filter(|r| r.case == c)
            .map(|r| r.get(m.key))
            .collect::<Vec<_>>(),
    );
    (s.mean, s.se, s.n)
}

/// The seeds in a figure's title: "4 seeds", or "3–4 seeds" where its points have
/// different numbers of finished seeds (points with none are left out).
fn seeds_label(ns: &[usize]) -> String {
    let have: Vec<usize> = ns.iter().copied().filter(|&n| n > 0).collect();
    match (have.iter().min(), have.iter().max()) {
        (Some(a), Some(b)) if a != b => format!("{a}–{b} seeds"),
        (Some(a), _) => format!("{a} seed{}", if *a == 1 { "" } else { "s" }),
        _ => "no finished seeds".into(),
    }
}

fn axis<'a>(def: &'a SweepDef, path: &str) -> Option<&'a [String]> {
    def.axes.iter().find(|a| a.path == path).map(|a| a.values.as_slice())
}

fn parse(v: &str) -> f64 {
    v.parse().unwrap_or(f64::NAN)
}

const PI: f64 = std::f64::consts::PI;

/// Writes the sweep's figures of measure `m` into `out` (file names end with
/// [`Measure::suffix`]); returns their paths.
pub fn write(def: &SweepDef, runs: &[CaseRun], out: &Path, m: Measure) -> Result<Vec<PathBuf>, SimError> {
    let mut written = Vec::new();
    let ylab = m.what;
    let (sym, sfx) = (m.short, m.suffix());
    let patterns = axis(def, "roller.pattern");
    let speeds = axis(def, "roller.speed_mm_s");
    let omegas = axis(def, "roller.omega_rad_s");
    if let (Some(pats), Some(vs), None) = (patterns, speeds, omegas) {
        if def.axes.len() == 2 {
            let mut ns = Vec::new();
            let series: Vec<Series> = pats
                .iter()
                .map(|p| {
                    let pts = vs
                        .iter()
                        .map(|v| {
                            let (mean, se, n) = point(def, runs, &[("roller.pattern", p), ("roller.speed_mm_s", v)], m);
                            ns.push(n);
                            (parse(v), mean, se)
                        })
                        .collect();
                    (p.clone(), pts)
                })
                .collect();
            let path = out.join(format!("fig3{sfx}.png"));
            series_plot(
                &path,
                &format!("Fig. 3: {sym} against v ({}, ± SE)", seeds_label(&ns)),
                "roller speed v (mm/s)",
                ylab,
                &series,
            )?;
            written.push(path);
            return Ok(written);
        }
    }
    if let (Some(pats), Some(os)) = (patterns, omegas) {
        if def.axes.len() <= 3 {
            let vs: Vec<String> = speeds.map(|v| v.to_vec()).unwrap_or_else(|| vec![String::new()]);
            for (p, file, label) in [
                ("counter", "fig5a", "Fig. 5a: counter"),
                ("forward", "fig5b", "Fig. 5b: forward"),
            ] {
                if !pats.iter().any(|x| x == p) {
                    continue;
                }
                let mut ns = Vec::new();
                let series: Vec<Series> = vs
                    .iter()
                    .map(|v| {
                        let pts = os
                            .iter()
                            .map(|o| {
                                let mut want = vec![("roller.pattern", p), ("roller.omega_rad_s", o.as_str())];
                                if !v.is_empty() {
                                    want.push(("roller.speed_mm_s", v.as_str()));
                                }
                                let (mean, se, n) = point(def, runs, &want, m);
                                ns.push(n);
                                (parse(o) / PI, mean, se)
                            })
                            .collect();
                        (
                            if v.is_empty() {
                                p.to_string()
                            } else {
                                format!("v = {v} mm/s")
                            },
                            pts,
                        )
                    })
                    .collect();
                let path = out.join(format!("{file}{sfx}.png"));
                series_plot(
                    &path,
                    &format!("{label}, {sym} against |ω| ({}, ± SE)", seeds_label(&ns)),
                    "|ω| (π rad/s)",
                    ylab,
                    &series,
                )?;
                written.push(path);
            }
            return Ok(written);
        }
    }
    // Any other sweep: ρ_d against the last axis (numeric, or by index), one line per
    // combination of the others.
    let last = def.axes.len() - 1;
    let xs = &def.axes[last].values;
    let numeric = xs.iter().all(|v| v.parse::<f64>().is_ok());
    let mut groups: Vec<Vec<(String, String)>> = Vec::new();
    for c in def.cases() {
        let g = c.values[..last].to_vec();
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let mut ns = Vec::new();
    let series: Vec<Series> = groups
        .iter()
        .map(|g| {
            let pts = xs
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    let mut want: Vec<(&str, &str)> = g.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
                    want.push((def.axes[last].path.as_str(), x.as_str()));
                    let (mean, se, n) = point(def, runs, &want, m);
                    ns.push(n);
                    (if numeric { parse(x) } else { i as f64 }, mean, se)
                })
                .collect();
            let label = if g.is_empty() {
                sym.to_string()
            } else {
                g.iter()
                    .map(|(a, b)| format!("{}={b}", a.rsplit('.').next().unwrap_or(a)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            (label, pts)
        })
        .collect();
    let path = out.join(format!("sweep{sfx}.png"));
    let xlab = if numeric {
        def.axes[last].path.clone()
    } else {
        format!("{} (index: {})", def.axes[last].path, xs.join(", "))
    };
    series_plot(
        &path,
        &format!("{}: {sym} ({}, ± SE)", def.name, seeds_label(&ns)),
        &xlab,
        ylab,
        &series,
    )?;
    written.push(path);
    Ok(written)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_title_counts_the_seeds_its_points_have() {
        assert_eq!(super::seeds_label(&[4, 4, 0, 4]), "4 seeds");
        assert_eq!(super::seeds_label(&[3, 4, 4]), "3–4 seeds");
        assert_eq!(super::seeds_label(&[1]), "1 seed");
        assert_eq!(super::seeds_label(&[0, 0]), "no finished seeds");
    }

    /// A sweep whose every run failed still gets its figure: empty axes, no endless tick
    /// search over an infinite range.
    #[test]
    fn a_plot_without_a_finite_point_is_drawn_empty() {
        let path = std::env::temp_dir().join(format!("spreadscope-empty-plot-{}.png", std::process::id()));
        let series = vec![
            ("forward".to_string(), vec![(1.0, f64::NAN, f64::NAN)]),
            ("counter".to_string(), vec![]),
        ];
        super::series_plot(&path, "empty", "x", "y", &series).expect("plot");
        let img = image::open(&path).expect("png");
        assert_eq!((img.width(), img.height()), (800, 500));
        let _ = std::fs::remove_file(&path);
    }
}

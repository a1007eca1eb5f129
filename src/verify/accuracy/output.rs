//! The report's files: `accuracy.csv`, `accuracy.md`, `pareto.png`.

use super::{MetricError, Report, Row, PAIR_METRICS, PILE_METRICS};
use crate::error::SimError;
use crate::spread::output::{plot_err, register_fonts, save_rgb};
use crate::table::Table;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// The CSV: one row per knob setting.
pub fn csv(report: &Report) -> Result<String, SimError> {
    let mut head = vec![
        "knob".to_string(),
        "value".into(),
        "baseline".into(),
        "pile_reference".into(),
        "pair_reference".into(),
        "seeds".into(),
        "elements".into(),
        "pile_wall_s".into(),
        "element_steps_per_s".into(),
        "pair_wall_s".into(),
    ];
    for m in PILE_METRICS {
        for s in ["mean", "sd", "error", "spread", "below_spread"] {
            head.push(format!("{m}_{s}"));
        }
    }
    for m in PAIR_METRICS {
        head.push(format!("{m}_value"));
        head.push(format!("{m}_error"));
    }
    head.push("energy_drift".into());
    head.push("failure".into());
    head.push("reference".into());
    let mut t = Table::new("accuracy.csv", &head)?;
    for r in &report.rows {
        let mut f = vec![
            r.knob.clone(),
            r.value.clone(),
            r.baseline.to_string(),
            r.is_pile_ref.to_string(),
            r.is_pair_ref.to_string(),
            r.seeds.to_string(),
            r.elements.map(|e| e.to_string()).unwrap_or_default(),
            opt(r.pile_wall_s),
            opt(r.element_steps_per_s),
            opt(r.pair_wall_s),
        ];
        for m in 0..PILE_METRICS.len() {
            match r.pile.as_ref().map(|p| p[m]) {
                Some(e) => {
                    f.extend([
                        num(e.mean),
                        num(e.sd),
                        num(e.error),
                        num(e.spread),
                        e.below_spread().to_string(),
                    ]);
                }
                None => f.extend(std::iter::repeat_n(String::new(), 5)),
            }
        }
        for m in 0..PAIR_METRICS.len() {
            match r.pair.as_ref().map(|p| p[m]) {
                Some(e) => f.extend([num(e.mean), num(e.error)]),
                None => f.extend([String::new(), String::new()]),
            }
        }
        f.push(opt(r.energy_drift));
        f.push(r.failure.clone().unwrap_or_default());
        f.push(r.reference_note.clone());
        t.row(&f)?;
    }
    t.into_string()
}

fn pct(e: &MetricError) -> String {
    if !e.error.is_finite() {
        return "–".into();
    }
    let mark = if e.below_spread() { "≈" } else { "" };
    if e.spread > 0.0 {
        format!("{mark}{:+.1} ± {:.1} %", 100.0 * e.error, 100.0 * e.spread)
    } else {
        format!("{:+.2} %", 100.0 * e.error)
    }
}

fn row_label(r: &Row) -> String {
    let mut tags = Vec::new();
    if r.baseline {
        tags.push("baseline");
    }
    if r.is_pile_ref || r.is_pair_ref {
        tags.push("ref");
    }
    if tags.is_empty() {
        r.value.clone()
    } else {
        format!("{} ({})", r.value, tags.join(", "))
    }
}

/// The Markdown table and notes.
pub fn markdown(report: &Report, command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Speed against error\n");
    let _ = writeln!(
        s,
        "`{command}` — {:.0} s wall time, {} seeds per pile setting, {} pile runs at a time (each on one thread).\n",
        report.wall_s, report.options.seeds, report.options.workers
    );
    let _ = writeln!(s, "Baseline: {}.\n", report.baseline);
    let _ = writeln!(
        s,
        "Errors are relative to each knob's reference (`ref`; how it was chosen is below the table), as mean over seeds ± the standard error of the difference; `≈` marks an error below its spread (not resolved by these seeds). Pile: packing density ρ (Eq. 8), solid fraction φ, coordination number Z, mass flow Q, roughness Ra, largest overlap δ/r. Two-body (PA12 pair R 25 + 20 µm and CF pair R 5 µm, 0.2 m/s head-on): restitution e and contact durations t_c, t_c,CF. Energy drift: frictionless elastic gas of 216 spheres, max |ΔE|/E. The real-modulus Hertz duration of the PA12 pair is {:.3e} s (closed form).\n",
        report.real_pair_duration_s
    );
    let _ = writeln!(
        s,
        "| knob | value | pile wall s | element-steps/s | ρ | φ | Z | Q | Ra | δ/r max | e | t_c | t_c,CF | energy drift |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &report.rows {
        let mut cells = vec![
            r.knob.clone(),
            row_label(r),
            r.pile_wall_s.map(|w| format!("{w:.1}")).unwrap_or_else(|| "–".into()),
            r.element_steps_per_s
                .map(|w| format!("{w:.2e}"))
                .unwrap_or_else(|| "–".into()),
        ];
        match &r.pile {
            Some(p) => {
                for (m, e) in p.iter().enumerate() {
                    if m == PILE_METRICS.len() - 1 {
                        cells.push(format!("{:.3} ({})", e.mean, pct(e)));
                    } else {
                        cells.push(pct(e));
                    }
                }
            }
            None => cells.extend(std::iter::repeat_n("–".to_string(), PILE_METRICS.len())),
        }
        match &r.pair {
            Some(p) => cells.extend(p.iter().map(pct)),
            None => cells.extend(std::iter::repeat_n("–".to_string(), PAIR_METRICS.len())),
        }
        cells.push(r.energy_drift.map(|d| format!("{d:.1e}")).unwrap_or_else(|| "–".into()));
        if let Some(f) = &r.failure {
            let first = f.split(':').next().unwrap_or("");
            cells[1] = format!("{} — {first} failed (CSV)", cells[1]);
        }
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    }
    let _ = writeln!(s, "\nReferences:\n");
    for k in &report.knobs {
        let _ = writeln!(s, "- `{}` ({}): {}.", k.name, k.what, k.reference_note);
    }
    s
}

/// Error of the packing density against pile wall time, one marker per setting (error bars:
/// ± the spread; hollow markers: the references, zero by construction), log time axis.
pub fn pareto_png(report: &Report, path: &Path) -> Result<(), SimError> {
    let pts: Vec<ParetoPoint> = report
        .rows
        .iter()
        .filter_map(|r| {
            let wall = r.pile_wall_s?;
            let e = r.pile.as_ref()?[0];
            (wall.is_finite() && wall > 0.0 && e.error.is_finite()).then(|| {
                (
                    r.knob.clone(),
                    wall,
                    100.0 * e.error.abs(),
                    100.0 * e.spread,
                    r.is_pile_ref,
                )
            })
        })
        .collect();
    pareto_points_png(&pts, path)
}

/// (knob, wall s, |error| %, spread %, is the reference).
pub type ParetoPoint = (String, f64, f64, f64, bool);

/// The Pareto points of an `accuracy.csv` (rows with a pile run).
pub fn pareto_points_from_csv(text: &str) -> Vec<ParetoPoint> {
    super::parse_csv(text)
        .iter()
        .filter_map(|r| {
            let f = |k: &str| r.get(k).and_then(|v| v.parse::<f64>().ok());
            let (wall, e, s) = (
                f("pile_wall_s")?,
                f("packing_density_error")?,
                f("packing_density_spread")?,
            );
            Some((
                r.get("knob")?.clone(),
                wall,
                100.0 * e.abs(),
                100.0 * s,
                r.get("pile_reference")? == "true",
            ))
        })
        .collect()
}

/// Draws the Pareto plot of these points.
pub fn pareto_points_png(pts: &[ParetoPoint], path: &Path) -> Result<(), SimError> {
    register_fonts();
    let (w, h) = (1100u32, 640u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let mut knobs: Vec<String> = Vec::new();
    for p in pts {
        if !knobs.contains(&p.0) {
            knobs.push(p.0.clone());
        }
    }
    let err = |e: String| plot_err(path)(e);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (plot, legend) = root.split_horizontally(820);
        let x0 = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let x1 = pts.iter().map(|p| p.1).fold(0.0, f64::max);
        let (x0, x1) = if x0.is_finite() && x1 > x0 {
            (x0 * 0.8, x1 * 1.25)
        } else {
            (1.0, 100.0)
        };
        let y1 = pts.iter().map(|p| p.2 + p.3).fold(1.0, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&plot)
            .caption(
                "packing-density error against wall time (pile case)",
                ("sans-serif", 22),
            )
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d((x0..x1).log_scale(), 0.0..y1)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("wall time of one pile run (s, median over seeds, one thread)")
            .y_desc("|error| of packing density (%), bars: ± spread")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        for (i, k) in knobs.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let mine: Vec<_> = pts.iter().filter(|p| &p.0 == k).cloned().collect();
            chart
                .draw_series(mine.iter().map(|p| {
                    PathElement::new(
                        vec![(p.1, (p.2 - p.3).max(0.0)), (p.1, p.2 + p.3)],
                        colour.stroke_width(1),
                    )
                }))
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series(mine.iter().map(|p| {
                    let style = if p.4 { colour.stroke_width(2) } else { colour.filled() };
                    Circle::new((p.1, p.2), 5, style)
                }))
                .map_err(|e| err(e.to_string()))?;
        }
        // Legend in its own panel, so it hides no marker.
        let font = ("sans-serif", 15).into_font();
        for (i, k) in knobs.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let y = 60 + 24 * i as i32;
            legend
                .draw(&Circle::new((16, y), 5, colour.filled()))
                .map_err(|e| err(e.to_string()))?;
            legend
                .draw(&Text::new(k.clone(), (28, y - 8), font.clone()))
                .map_err(|e| err(e.to_string()))?;
        }
        let y = 60 + 24 * knobs.len() as i32 + 12;
        legend
            .draw(&Circle::new((16, y), 5, BLACK.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?;
        legend
            .draw(&Text::new("hollow: the knob's reference", (28, y - 8), font.clone()))
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    save_rgb(path, w, h, buf)
}

/// Writes `accuracy.csv`, `accuracy.md` and `pareto.png` into `dir`.
pub fn write_report(report: &Report, dir: &Path, command: &str) -> Result<(), SimError> {
    let io = |p: &Path| {
        let p = p.display().to_string();
        move |source| SimError::Io {
            path: p.clone(),
            source,
        }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let c = dir.join("accuracy.csv");
    std::fs::write(&c, csv(report)?).map_err(io(&c))?;
    let m = dir.join("accuracy.md");
    std::fs::write(&m, markdown(report, command)).map_err(io(&m))?;
    pareto_png(report, &dir.join("pareto.png"))
}

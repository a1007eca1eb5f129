//! `spreadscope figure (fig4 | fig6 | fig7)`: the paper's figures that compare runs on one
//! settled pile (SPEC §7), so that the patterns differ on the same powder.
//!
//! - fig4: the three patterns at the scene's v and |ω| (the presets: 100 mm/s, 2.4π): the
//!   bed's height maps one above the other on one height scale, each captioned with its
//!   roughness and empty fraction (`fig4.png`).
//! - fig6: the same three runs: the gap view with the contact-force network at one roller
//!   position (the middle of the bed), side by side on one |F| colour scale (`fig6a.png`),
//!   and coordination in the region of interest (`fig6b.png`) and mass flow (`fig6c.png`)
//!   against roller position, the three overlaid.
//! - fig7: |ω| ∈ {0, 0.8π, …, 4.8π} (SPEC §7's Fig. 5 values) at the scene's v, counter and
//!   forward (|ω| = 0 run once, as `none`): the roller-frame u_x profiles in the h×h×h boxes
//!   along x′ (`fig7b1.png` counter, `fig7b2.png` forward, as the paper's Fig. 7b1–b2) and
//!   the distributions of deposition time as cumulative fractions (`fig7c1.png`,
//!   `fig7c2.png`).
//!
//! Every run writes its `run` outputs under `runs/<label>/`; `figure.csv` has one row per
//! run (its settings and headline metrics), `fig7_profiles.csv` the profiles' numbers.

use super::figures::{lines_plot, Series};
use super::{on_workers, FIG5_OMEGA_PI};
use crate::error::SimError;
use crate::metrics::HeightMap;
use crate::render::{force_unit, ColorMode, ColorRange, Offscreen, RenderFrame, ViewOptions, ViewPreset};
use crate::scene::overrides::apply_sets;
use crate::scene::{Pattern, Scene};
use crate::spread::output::{heightmaps_png, plot_err, register_fonts, save_rgb};
use crate::spread::state::PileState;
use crate::spread::{Provenance, SpreadRun, Stage, TimeRow};
use crate::table::{num, Table};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A figure of `spreadscope figure`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Figure {
    /// Height maps of the three patterns.
    Fig4,
    /// Force networks, coordination and mass flow of the three patterns.
    Fig6,
    /// Roller-frame u_x profiles and deposition times against |ω|.
    Fig7,
}

impl Figure {
    /// The names `figure` accepts.
    pub const NAMES: [&'static str; 3] = ["fig4", "fig6", "fig7"];

    /// Parses a figure name; anything else is a bad-input error naming the allowed ones.
    pub fn parse(name: &str) -> Result<Figure, SimError> {
        match name {
            "fig4" => Ok(Figure::Fig4),
            "fig6" => Ok(Figure::Fig6),
            "fig7" => Ok(Figure::Fig7),
            other => Err(SimError::invalid(
                "figure",
                format!("`{other}` is not a figure; one of: {}", Figure::NAMES.join(", ")),
            )),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Fig4 => "fig4",
            Figure::Fig6 => "fig6",
            Figure::Fig7 => "fig7",
        }
    }

    /// The runs it needs, on the scene's v (and |ω| for fig4 and fig6).
    pub fn runs(self, scene: &Scene) -> Vec<FigureRun> {
        let w = scene.roller.omega_rad_s;
        match self {
            Figure::Fig4 | Figure::Fig6 => [Pattern::Forward, Pattern::Counter, Pattern::None]
                .into_iter()
                .map(|pattern| FigureRun {
                    pattern,
                    omega_rad_s: if pattern == Pattern::None { 0.0 } else { w },
                })
                .collect(),
            Figure::Fig7 => {
                let mut v = vec![FigureRun {
                    pattern: Pattern::None,
                    omega_rad_s: 0.0,
                }];
                for pattern in [Pattern::Counter, Pattern::Forward] {
                    v.extend(FIG5_OMEGA_PI[1..].iter().map(|k| FigureRun {
                        pattern,
                        omega_rad_s: k * std::f64::consts::PI,
                    }));
                }
                v
            }
        }
    }
}

/// One run of a figure: a pattern and |ω| on the shared pile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureRun {
    /// Rotation pattern.
    pub pattern: Pattern,
    /// |ω| (rad/s); 0 for `none`.
    pub omega_rad_s: f64,
}

impl FigureRun {
    /// |ω| in multiples of π, as the paper writes it.
    pub fn omega_pi(&self) -> f64 {
        self.omega_rad_s / std::f64::consts::PI
    }

    /// Directory name under `runs/`: `forward_2.4pi`, `none`.
    pub fn label(&self) -> String {
        match self.pattern {
            Pattern::None => "none".into(),
            p => format!("{}_{}pi", p.name(), trim(self.omega_pi())),
        }
    }

    /// The `--set` list that makes it from the figure's scene.
    pub fn sets(&self) -> Vec<String> {
        vec![
            format!("roller.pattern={}", self.pattern.name()),
            format!("roller.omega_rad_s={}", self.omega_rad_s),
        ]
    }
}

/// `2.4`, `0.8`, `0`: |ω|/π to one decimal, without a trailing `.0`.
fn trim(x: f64) -> String {
    let s = format!("{x:.1}");
    s.strip_suffix(".0").map(str::to_owned).unwrap_or(s)
}

/// How `make_figure` runs.
#[derive(Clone, Debug)]
pub struct FigureOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Runs at once.
    pub workers: usize,
    /// Threads per run.
    pub threads_per_worker: usize,
    /// Size of each panel of `fig6a.png` (pixels).
    pub panel_size: (u32, u32),
    /// The command line, for each run's `summary.json`.
    pub command: String,
    /// The `--set` list the figure's scene was made with.
    pub sets: Vec<String>,
    /// The state file the pile came from (for provenance), if any.
    pub state_file: Option<PathBuf>,
}

/// Progress of `make_figure`.
#[derive(Clone, Debug)]
pub enum FigureEvent {
    /// A run finished.
    Run {
        /// Its label.
        label: String,
        /// Its packing density.
        packing_density: f64,
        /// Wall time (s).
        wall_s: f64,
        /// Runs finished so far.
        done: usize,
        /// Runs in all.
        total: usize,
    },
    /// A run going now has done `fraction` (0–1) of its pass (every chunk of steps).
    Running {
        /// Its label.
        label: String,
        /// Share of the run done.
        fraction: f64,
    },
}

/// What a figure keeps of each run.
struct RunResult {
    run: FigureRun,
    rows: Vec<TimeRow>,
    heightmap: HeightMap,
    packing_density: f64,
    profile: Vec<(f64, f64)>,
    deposition_ms: Vec<f64>,
    frame: Option<(RenderFrame, f64)>,
    summary: Vec<(String, f64)>,
}

/// The roller position (m) at which fig6 captures the force network: the middle of the bed.
pub fn capture_x_m(run: &SpreadRun) -> f64 {
    0.5 * (run.layout.bed_x0_m + run.layout.bed_x1_m)
}

/// Runs one figure run from the pile to the end; captures the frame at `capture` (m).
fn one_run(
    base: &Scene,
    pile: &PileState,
    fr: FigureRun,
    capture: bool,
    opts: &FigureOptions,
    progress: &dyn Fn(f64),
) -> Result<RunResult, SimError> {
    let scene = apply_sets(base, &fr.sets())?;
    let mut run = SpreadRun::from_state(scene, pile.clone(), opts.threads_per_worker)?;
    let mut sets = opts.sets.clone();
    sets.extend(fr.sets());
    run.provenance = match &opts.state_file {
        Some(p) => Provenance::from_file(opts.command.clone(), sets, Some(p))?,
        None => Provenance {
            command: opts.command.clone(),
            sets,
            ..Provenance::default()
        },
    };
    let start = std::time::Instant::now();
    let target = capture_x_m(&run);
    let mut frame = None;
    let from = run.progress();
    while run.stage != Stage::Done {
        let mut chunk = 2000;
        if capture && frame.is_none() && run.stage == Stage::Spreading {
            let x = run.roller().centre_x_m;
            if x >= target {
                frame = Some((run.render_frame(true), x));
            } else {
                // Steps to the capture position at the roller's speed: every pattern (same
                // v, same pile, same steps) reaches it at the same step.
                let per_step = (run.scene.roller.speed_mm_s * 1e-3 * run.sim.cfg.dt_s).max(1e-18);
                chunk = (((target - x) / per_step).ceil() as u64).clamp(1, 2000);
            }
        }
        run.advance(chunk)?;
        progress(super::share_done(&run, from));
    }
    let dir = opts.out.join("runs").join(fr.label());
    let fin = run.write_outputs(&dir, start.elapsed().as_secs_f64())?;
    let summary = super::numeric_entries(&super::read_summary(&dir)?);
    let b = &run.profile;
    let profile = (0..b.n.0)
        .filter_map(|ia| {
            let (m, n) = b.mean(ia, 0);
            (n > 0).then(|| (b.centre(ia, 0).0 * 1e3, m * 1e3))
        })
        .collect();
    Ok(RunResult {
        run: fr,
        rows: run.timeseries.clone(),
        heightmap: fin.heightmap,
        packing_density: fin.packing_density,
        profile,
        deposition_ms: run.flow.deposition_times_s.iter().map(|t| t * 1e3).collect(),
        frame,
        summary,
    })
}

/// Runs the figure's cases from `pile` (each from the same state) and draws it into
/// `opts.out`; returns the files written. fig6 needs a renderer (a GPU or lavapipe): it is
/// opened first, so that a machine that cannot draw is told so before anything runs.
pub fn make_figure(
    fig: Figure,
    base: &Scene,
    pile: &PileState,
    opts: &FigureOptions,
    report: &(dyn Fn(FigureEvent) + Sync),
) -> Result<Vec<PathBuf>, SimError> {
    let mut renderer = match fig {
        Figure::Fig6 => Some(Offscreen::new().map_err(|e| {
            SimError::invalid(
                "figure fig6",
                format!("needs a renderer (a GPU or lavapipe, see PLATFORM.md): {e}"),
            )
        })?),
        _ => None,
    };
    std::fs::create_dir_all(&opts.out).map_err(|source| SimError::Io {
        path: opts.out.display().to_string(),
        source,
    })?;
    let runs = fig.runs(base);
    let total = runs.len();
    let results: Mutex<Vec<Option<RunResult>>> = Mutex::new((0..total).map(|_| None).collect());
    let done = std::sync::atomic::AtomicUsize::new(0);
    on_workers(opts.workers, total, |k| {
        let start = std::time::Instant::now();
        let r = one_run(base, pile, runs[k], fig == Figure::Fig6, opts, &|fraction| {
            report(FigureEvent::Running {
                label: runs[k].label(),
                fraction,
            });
        })?;
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        report(FigureEvent::Run {
            label: runs[k].label(),
            packing_density: r.packing_density,
            wall_s: start.elapsed().as_secs_f64(),
            done: d,
            total,
        });
        results
            .lock()
            .map_err(|_| SimError::invalid("figure", "a worker panicked"))?[k] = Some(r);
        Ok(())
    })?;
    let results: Vec<RunResult> = results
        .into_inner()
        .map_err(|_| SimError::invalid("figure", "a worker panicked"))?
        .into_iter()
        .flatten()
        .collect();
    let mut written = vec![write_table(&results, &opts.out.join("figure.csv"))?];
    match fig {
        Figure::Fig4 => written.push(fig4(&results, &opts.out)?),
        Figure::Fig6 => {
            if let Some(off) = renderer.as_mut() {
                written.push(fig6a(off, &results, opts)?);
            }
            written.extend(fig6bc(&results, &opts.out)?);
        }
        Figure::Fig7 => written.extend(fig7(&results, &opts.out)?),
    }
    Ok(written)
}

/// `figure.csv`: one row per run, its pattern and |ω| and every numeric entry of its
/// `summary.json` that all runs share.
fn write_table(results: &[RunResult], path: &Path) -> Result<PathBuf, SimError> {
    let keys: Vec<&String> = results
        .first()
        .map(|r| r.summary.iter().map(|(k, _)| k).collect())
        .unwrap_or_default();
    let mut header = vec!["run".to_owned(), "pattern".into(), "omega_pi".into()];
    header.extend(keys.iter().map(|k| (*k).clone()));
    let mut t = Table::new("figure.csv", &header)?;
    for r in results {
        let mut row = vec![r.run.label(), r.run.pattern.name().into(), trim(r.run.omega_pi())];
        row.extend(keys.iter().map(|k| num(metric(r, k))));
        t.row(&row)?;
    }
    t.write(path)?;
    Ok(path.to_path_buf())
}

fn metric(r: &RunResult, key: &str) -> f64 {
    r.summary
        .iter()
        .find(|(k, _)| k == key)
        .map(|e| e.1)
        .unwrap_or(f64::NAN)
}

/// A run's caption: the pattern, and |ω| where it turns.
fn caption(r: &RunResult) -> String {
    match r.run.pattern {
        Pattern::None => "none (ω = 0)".into(),
        p => format!("{} |ω| = {}π rad/s", p.name(), trim(r.run.omega_pi())),
    }
}

fn fig4(results: &[RunResult], out: &Path) -> Result<PathBuf, SimError> {
    let panels: Vec<(String, &HeightMap)> = results
        .iter()
        .map(|r| {
            (
                format!(
                    "{}: roughness {:.1} µm, empty fraction {:.3}, ρ_d {:.3}",
                    caption(r),
                    metric(r, "roughness_um"),
                    metric(r, "empty_fraction"),
                    r.packing_density
                ),
                &r.heightmap,
            )
        })
        .collect();
    let path = out.join("fig4.png");
    heightmaps_png(&panels, &path)?;
    Ok(path)
}

/// The share of the contacts below the top of fig6a's |F| scale: one jammed contact can
/// carry a hundred times the typical force, and a scale up to it leaves every chain pale.
pub const FIG6_FORCE_QUANTILE: f64 = 0.98;

/// The `q` quantile of `forces` (nearest rank; 0 when empty).
pub fn force_quantile(mut forces: Vec<f32>, q: f64) -> f32 {
    if forces.is_empty() {
        return 0.0;
    }
    forces.sort_by(f32::total_cmp);
    let k = ((q * forces.len() as f64).ceil() as usize).clamp(1, forces.len()) - 1;
    forces[k]
}

/// The gap views side by side on one |F| scale, each labelled; the scale's top is the
/// [`FIG6_FORCE_QUANTILE`] quantile of the forces in all of them (stronger contacts are
/// drawn in the top colour), and the largest force is stated.
fn fig6a(off: &mut Offscreen, results: &[RunResult], opts: &FigureOptions) -> Result<PathBuf, SimError> {
    let path = opts.out.join("fig6a.png");
    let (pw, ph) = opts.panel_size;
    let forces: Vec<f32> = results
        .iter()
        .filter_map(|r| r.frame.as_ref())
        .flat_map(|(f, _)| f.contacts.iter().map(|c| c.force_n))
        .collect();
    let f_largest = forces.iter().copied().fold(0.0f32, f32::max);
    let f_max = force_quantile(forces, FIG6_FORCE_QUANTILE).max(f32::MIN_POSITIVE);
    // A band above for the captions, one below for the scale note.
    let (label_h, foot_h) = (36u32, 32u32);
    let (w, h) = (pw * results.len().max(1) as u32, ph + label_h + foot_h);
    let mut canvas = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    let mut labels = Vec::new();
    let mut xs = Vec::new();
    for (i, r) in results.iter().enumerate() {
        let Some((frame, x)) = &r.frame else {
            return Err(SimError::invalid(
                "figure fig6",
                format!(
                    "{}: the run ended before the roller reached the capture position",
                    r.run.label()
                ),
            ));
        };
        let mut v = ViewOptions::preset(ViewPreset::Gap, ColorMode::Species);
        v.show_forces = true;
        v.force_range_n = Some(ColorRange { min: 0.0, max: f_max });
        let img = off
            .render_image(frame, &v, pw, ph)
            .map_err(|e| plot_err(&path)(format!("rendering failed: {e}")))?;
        for (px, py, p) in img.enumerate_pixels() {
            canvas.put_pixel(i as u32 * pw + px, label_h + py, image::Rgb([p[0], p[1], p[2]]));
        }
        labels.push(format!("{} — roller at x = {:.3} mm", caption(r), x * 1e3));
        xs.push(*x);
    }
    // Same v, same pile, same step count: one roller position for all.
    if xs.iter().any(|x| *x != xs[0]) {
        return Err(SimError::invalid(
            "figure fig6",
            format!("the runs reached the capture position at different roller positions: {xs:?} m"),
        ));
    }
    println!(
        "fig6a: force networks at roller x = {:.4} mm",
        xs.first().copied().unwrap_or(f64::NAN) * 1e3
    );
    let (unit, scale) = force_unit(f64::from(f_max));
    let mut buf = canvas.into_raw();
    {
        use plotters::prelude::*;
        register_fonts();
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let style = ("sans-serif", 18).into_font().color(&BLACK);
        for (i, l) in labels.iter().enumerate() {
            root.draw_text(l, &style, (i as i32 * pw as i32 + 10, 8))
                .map_err(|e| plot_err(&path)(e.to_string()))?;
        }
        let scale_note = format!(
            "|F| colour scale 0 – {:.3} {unit} ({:.0} % of the contacts below; largest {:.3} {unit}), shared",
            f64::from(f_max) * scale,
            FIG6_FORCE_QUANTILE * 100.0,
            f64::from(f_largest) * scale
        );
        root.draw_text(&scale_note, &style, (10, h as i32 - foot_h as i32 + 6))
            .map_err(|e| plot_err(&path)(e.to_string()))?;
        root.present().map_err(|e| plot_err(&path)(e.to_string()))?;
    }
    save_rgb(&path, w, h, buf)?;
    Ok(path)
}

fn fig6bc(results: &[RunResult], out: &Path) -> Result<Vec<PathBuf>, SimError> {
    let over = |f: &dyn Fn(&TimeRow) -> f64| -> Vec<Series> {
        results
            .iter()
            .map(|r| {
                (
                    caption(r),
                    r.rows.iter().map(|row| (row.roller_x_m * 1e3, f(row), 0.0)).collect(),
                )
            })
            .collect()
    };
    let b = out.join("fig6b.png");
    lines_plot(
        &b,
        "Coordination number in the region of interest (Fig. 6b)",
        "roller position x (lowest line, mm)",
        "contacts per body",
        &over(&|row| row.coordination),
        false,
    )?;
    let c = out.join("fig6c.png");
    lines_plot(
        &c,
        "Mass flow into the bed under the roller (Fig. 6c)",
        "roller position x (lowest line, mm)",
        "mass flow (mg/s)",
        &over(&|row| row.mass_flow_kg_s * 1e6),
        false,
    )?;
    Ok(vec![b, c])
}

/// The empirical cumulative distribution of `values`: (value, fraction ≤ it).
pub fn cumulative(values: &[f64]) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    v.iter().enumerate().map(|(i, &x)| (x, (i + 1) as f64 / n)).collect()
}

fn fig7(results: &[RunResult], out: &Path) -> Result<Vec<PathBuf>, SimError> {
    let v = results.first().map(|r| metric(r, "v_mm_s")).unwrap_or(f64::NAN);
    let mut written = Vec::new();
    // |ω| = 0 belongs to both patterns' families.
    let family = |p: Pattern| -> Vec<&RunResult> {
        let mut f: Vec<&RunResult> = results
            .iter()
            .filter(|r| r.run.pattern == p || r.run.pattern == Pattern::None)
            .collect();
        f.sort_by(|a, b| a.run.omega_rad_s.total_cmp(&b.run.omega_rad_s));
        f
    };
    let label = |r: &RunResult| match r.run.omega_pi() {
        0.0 => "|ω| = 0".to_owned(),
        k => format!("|ω| = {}π", trim(k)),
    };
    for (p, tag, fig) in [(Pattern::Counter, "1", "7b1"), (Pattern::Forward, "2", "7b2")] {
        let fam = family(p);
        let profiles: Vec<Series> = fam
            .iter()
            .map(|r| (label(r), r.profile.iter().map(|&(x, u)| (x, u, 0.0)).collect()))
            .collect();
        let path = out.join(format!("fig7b{tag}.png"));
        lines_plot(
            &path,
            &format!(
                "{}: u_x in h×h×h boxes along the gap, roller frame, v = {v} mm/s (Fig. {fig})",
                p.name()
            ),
            "x' = x − x_roller (mm)",
            "mean u_x (mm/s)",
            &profiles,
            true,
        )?;
        written.push(path);
        let dist: Vec<Series> = fam
            .iter()
            .map(|r| {
                let median = crate::metrics::median_p90(&r.deposition_ms).0;
                (
                    format!("{} (median {:.2} ms, n = {})", label(r), median, r.deposition_ms.len()),
                    cumulative(&r.deposition_ms)
                        .into_iter()
                        .map(|(x, y)| (x, y, 0.0))
                        .collect(),
                )
            })
            .collect();
        let path = out.join(format!("fig7c{tag}.png"));
        lines_plot(
            &path,
            &format!(
                "{}: deposition time, cumulative fraction of deposited bodies, v = {v} mm/s",
                p.name()
            ),
            "deposition time (ms)",
            "fraction deposited within",
            &dist,
            false,
        )?;
        written.push(path);
    }
    let path = out.join("fig7_profiles.csv");
    let mut t = Table::new(
        "fig7_profiles.csv",
        &["run", "pattern", "omega_pi", "x_prime_mm", "ux_mm_s"],
    )?;
    for r in results {
        for &(x, u) in &r.profile {
            t.row(&[
                r.run.label(),
                r.run.pattern.name().into(),
                trim(r.run.omega_pi()),
                num(x),
                num(u),
            ])?;
        }
    }
    t.write(&path)?;
    written.push(path);
    Ok(written)
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_force_quantile_is_the_nearest_rank() {
        let f: Vec<f32> = (1..=100).map(|k| k as f32).collect();
        assert_eq!(force_quantile(f.clone(), 0.98), 98.0);
        assert_eq!(force_quantile(f.clone(), 1.0), 100.0);
        assert_eq!(force_quantile(f, 0.0), 1.0);
        assert_eq!(force_quantile(vec![], 0.98), 0.0);
        // One jammed contact does not set the scale.
        let mut g = vec![1.0f32; 99];
        g.push(500.0);
        assert_eq!(force_quantile(g, 0.98), 1.0);
    }

    use super::*;

    #[test]
    fn figure_names_parse_and_others_are_refused() {
        for n in Figure::NAMES {
            assert_eq!(Figure::parse(n).map(Figure::name).ok(), Some(n));
        }
        let e = Figure::parse("fig5").unwrap_err().to_string();
        assert!(e.contains("fig4, fig6, fig7"), "{e}");
    }

    #[test]
    fn fig7_runs_every_omega_of_both_patterns_and_zero_once() {
        let s = crate::scene::presets::quick();
        let runs = Figure::Fig7.runs(&s);
        assert_eq!(runs.len(), 13);
        assert_eq!(runs.iter().filter(|r| r.omega_rad_s == 0.0).count(), 1);
        let labels: Vec<String> = runs.iter().map(FigureRun::label).collect();
        assert!(labels.contains(&"counter_4.8pi".to_owned()) && labels.contains(&"forward_0.8pi".to_owned()));
        let three = Figure::Fig4.runs(&s);
        let w: Vec<f64> = three.iter().map(|r| r.pattern.omega_y(r.omega_rad_s)).collect();
        assert!(w[0] > 0.0 && w[1] < 0.0 && w[2] == 0.0, "{w:?}");
    }

    #[test]
    fn cumulative_distribution_by_hand() {
        let c = cumulative(&[3.0, 1.0, f64::NAN, 2.0, 2.0]);
        assert_eq!(c, vec![(1.0, 0.25), (2.0, 0.5), (2.0, 0.75), (3.0, 1.0)]);
    }
}

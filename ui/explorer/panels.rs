//! The read-only panels: the statistics grid ([`stats_ui`]), the live plots over simulated
//! time ([`History`], [`plots_ui`], with egui_plot; one line per run, two in compare mode) and the scene's shortcuts
//! ([`shortcuts_ui`]).

use std::f64::consts::PI;

use egui_plot::{Line, Plot};

use super::live::SimStats;
use super::sim_thread::Published;

/// Most points kept per series; older ones are thinned by half when it is reached.
pub const MAX_POINTS: usize = 4000;

/// The time series of the plots, one point per new snapshot.
#[derive(Clone, Debug, Default)]
pub struct History {
    generation: Option<u64>,
    time_ms: Vec<f64>,
    series: [Vec<f64>; 4],
    /// The newest snapshot's roller x and the x from which it measures the packing
    /// density, metres (the packing density's title says how far the roller has to go).
    roller_x_m: f64,
    packing_from_x_m: f64,
}

/// Title, unit and colour of each plotted series.
const SERIES: [(&str, &str, egui::Color32); 4] = [
    ("packing density", "", egui::Color32::from_rgb(40, 110, 200)),
    ("coordination (ROI)", "", egui::Color32::from_rgb(170, 60, 160)),
    ("mass flow", "mg/s", egui::Color32::from_rgb(30, 150, 90)),
    ("kinetic energy", "J", egui::Color32::from_rgb(210, 110, 30)),
];

impl History {
    /// Adds the snapshot's numbers (a new scene starts the series again; a snapshot not
    /// later in simulated time than the last point is skipped).
    pub fn record(&mut self, p: &Published) {
        if self.generation != Some(p.run.generation) {
            *self = Self {
                generation: Some(p.run.generation),
                ..Self::default()
            };
        }
        let s = &p.snapshot.stats;
        let t_ms = s.time_s * 1e3;
        if self.time_ms.last().is_some_and(|&last| t_ms <= last) || !t_ms.is_finite() {
            return;
        }
        if self.time_ms.len() >= MAX_POINTS {
            self.thin();
        }
        self.time_ms.push(t_ms);
        (self.roller_x_m, self.packing_from_x_m) = (s.roller_x_m, s.packing_from_x_m);
        let values = [s.packing_density, s.coordination, s.mass_flow_mg_s, s.kinetic_energy_j];
        for (series, v) in self.series.iter_mut().zip(values) {
            series.push(v);
        }
    }

    /// Keeps every other point.
    fn thin(&mut self) {
        let keep = |v: &mut Vec<f64>| {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                i % 2 == 1
            });
        };
        keep(&mut self.time_ms);
        self.series.iter_mut().for_each(keep);
    }

    /// The newest value of series `k` (NaN: not measured yet).
    fn last(&self, k: usize) -> Option<f64> {
        self.series[k].last().copied()
    }

    /// The newest value of series `k` as its title shows it ("–" before the first point
    /// and while not measured).
    fn shown(&self, k: usize, unit: &str) -> String {
        match self.last(k) {
            None => "–".to_owned(),
            Some(v) if v.is_finite() => format_number(v, unit),
            Some(_) => "–".to_owned(),
        }
    }

    /// Why series `k` has no value yet, if it is the packing density before the bed is
    /// long enough: from where it is measured and where the roller is.
    fn pending(&self, k: usize) -> Option<String> {
        let waiting = k == 0 && self.last(k).is_some_and(f64::is_nan) && self.packing_from_x_m.is_finite();
        waiting.then(|| {
            format!(
                "measured once the roller passes x = {:.2} mm; now at {:.2}",
                self.packing_from_x_m * 1e3,
                self.roller_x_m * 1e3
            )
        })
    }

    /// Series `k` as plot points (time in ms, value); values not measured (NaN) are left
    /// out.
    fn points(&self, k: usize) -> Vec<[f64; 2]> {
        self.time_ms
            .iter()
            .zip(&self.series[k])
            .filter(|(_, v)| v.is_finite())
            .map(|(t, v)| [*t, *v])
            .collect()
    }
}

/// Line colours of the two runs of compare mode (top, bottom).
pub const SIDE_COLORS: [egui::Color32; 2] = [
    egui::Color32::from_rgb(40, 110, 200),
    egui::Color32::from_rgb(215, 95, 20),
];

/// The four plots in two rows of two, each `height` points tall, time in ms along x: one
/// line per run (one run: each series in its own colour; two: one colour per run, a legend,
/// and both newest values in the title). Two rows rather than one leave the 3D view a wider
/// aspect (less of it is roller above the gap) and each plot twice the width.
pub fn plots_ui(ui: &mut egui::Ui, height: f32, runs: &[(&History, String)]) {
    for row in [0..2, 2..4] {
        plots_row(ui, height, runs, row);
    }
}

fn plots_row(ui: &mut egui::Ui, height: f32, runs: &[(&History, String)], ks: std::ops::Range<usize>) {
    let gap = ui.spacing().item_spacing.x;
    let width = ((ui.available_width() - gap) / 2.0).max(60.0);
    let compare = runs.len() > 1;
    ui.horizontal(|ui| {
        for k in ks {
            let (title, unit, color) = &SERIES[k];
            ui.vertical(|ui| {
                ui.set_width(width);
                let values: Vec<String> = runs.iter().map(|(h, _)| h.shown(k, unit)).collect();
                let pending = runs.iter().find_map(|(h, _)| h.pending(k));
                let why = pending.map_or(String::new(), |p| format!(" ({p})"));
                ui.label(egui::RichText::new(format!("{title}: {}{why}", values.join(" / "))).small());
                let mut plot = Plot::new(("plot", k))
                    .width(width)
                    .height(height)
                    .allow_drag(false)
                    .allow_zoom(false)
                    .allow_scroll(false)
                    .allow_boxed_zoom(false)
                    .allow_double_click_reset(false)
                    .include_y(0.0)
                    .y_axis_min_width(28.0)
                    .x_axis_formatter(|mark, _| format!("{:.0} ms", mark.value))
                    .y_axis_formatter(|mark, _| format_number(mark.value, ""));
                if compare && k == 0 {
                    plot = plot.legend(egui_plot::Legend::default().position(egui_plot::Corner::LeftTop));
                }
                plot.show(ui, |plot| {
                    for (j, (history, label)) in runs.iter().enumerate() {
                        let (name, c) = if compare {
                            (label.as_str(), SIDE_COLORS[j.min(1)])
                        } else {
                            (*title, *color)
                        };
                        plot.line(Line::new(name, history.points(k)).stroke(egui::Stroke::new(1.5, c)));
                    }
                });
            });
        }
    });
}

/// A number with about 3 significant digits and its unit.
fn format_number(v: f64, unit: &str) -> String {
    let body = if v == 0.0 {
        "0".to_owned()
    } else if (1e-2..1e4).contains(&v.abs()) {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    };
    if unit.is_empty() {
        body
    } else {
        format!("{body} {unit}")
    }
}

/// The statistics grid: elements, contacts, time, rates, frame rate, stage, roller.
pub fn stats_ui(ui: &mut egui::Ui, p: &Published, fps: f64) {
    let s: &SimStats = &p.snapshot.stats;
    let rows: [(&str, String, &str); 10] = [
        (
            "elements",
            s.elements.to_string(),
            "Spheres and fibre elements simulated.",
        ),
        ("contacts", s.contacts.to_string(), "Particle–particle contacts now."),
        (
            "simulated time",
            format!("{:.3} ms", s.time_s * 1e3),
            "Simulated time since the scene opened.",
        ),
        (
            "steps / s",
            format!("{:.0}", p.run.steps_per_s),
            "Time steps per wall-clock second.",
        ),
        (
            "sim s / wall s",
            format!("{:.2e}", p.run.sim_s_per_wall_s),
            "Simulated seconds per wall-clock second.",
        ),
        ("frames / s", format!("{fps:.0}"), "Frames the window draws per second."),
        (
            "stage",
            stage_text(p),
            "settling: the pile comes to rest; spreading: the roller moves; done.",
        ),
        (
            "roller x",
            format!("{:.3} mm", s.roller_x_m * 1e3),
            "Position of the roller axis along x.",
        ),
        (
            "roller v",
            format!("{:.0} mm/s", s.roller_v_m_s * 1e3),
            "Translation velocity of the roller now.",
        ),
        (
            "roller ω_y",
            format!("{:+.2}π rad/s", s.roller_omega_y_rad_s / PI),
            "Angular velocity about +y now: > 0 forward-rotating, < 0 counter-rotating.",
        ),
    ];
    egui::Grid::new("stats")
        .num_columns(2)
        .spacing([10.0, 0.0])
        .show(ui, |ui| {
            for (name, value, tip) in rows {
                ui.label(egui::RichText::new(name).size(11.5)).on_hover_text(tip);
                ui.label(egui::RichText::new(value).monospace().size(11.5));
                ui.end_row();
            }
        });
}

fn stage_text(p: &Published) -> String {
    match (p.run.alive, p.run.paused) {
        (false, _) => "stopped".to_owned(),
        (true, true) => format!("{} (paused)", p.snapshot.stats.stage),
        (true, false) => p.snapshot.stats.stage.clone(),
    }
}

/// The scene's shortcuts and what each costs in error, one wrapped line each.
pub fn shortcuts_ui(ui: &mut egui::Ui, shortcuts: &[String]) {
    if shortcuts.is_empty() {
        ui.label("none: the scene is simulated as specified");
    }
    for line in shortcuts {
        ui.label(egui::RichText::new(format!("• {line}")).small());
    }
}

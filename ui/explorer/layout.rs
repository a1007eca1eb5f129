//! [`layout_ui`]: the explorer's window. Controls and statistics in a left panel; the live
//! plots in a bottom strip; the 3D view fills the rest, with its legends and the latest
//! message of the simulation drawn over it.

use egui::{Color32, RichText};

use super::controls::{Controls, UiAction};
use super::panels::{shortcuts_ui, stats_ui, History};
use super::sim_thread::Published;
use super::viewport::Viewport;

/// Width of the controls panel, points.
pub const CONTROLS_W: f32 = 262.0;
/// Height of each live plot, points.
pub const PLOT_H: f32 = 74.0;

/// What one frame of the UI shows and edits.
pub struct UiParts<'a> {
    /// The controls' state.
    pub controls: &'a mut Controls,
    /// The plotted time series.
    pub history: &'a History,
    /// The snapshot drawn.
    pub published: &'a Published,
    /// The 3D view.
    pub viewport: &'a mut Viewport,
    /// Frames per second of the window.
    pub fps: f64,
    /// A line from the window itself (e.g. where a screenshot went).
    pub status: Option<&'a str>,
}

/// Lays out the whole window; every change is pushed to `out` as a [`UiAction`].
pub fn layout_ui(ui: &mut egui::Ui, parts: UiParts<'_>, out: &mut Vec<UiAction>) {
    let UiParts {
        controls,
        history,
        published,
        viewport,
        fps,
        status,
    } = parts;
    // No panel fill: the window is cleared to the panel colour (cheaper on a CPU rasterizer).
    let frame = egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT);
    egui::Panel::left("controls")
        .frame(frame)
        .exact_size(CONTROLS_W)
        .resizable(false)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| controls_column(ui, controls, published, fps, out));
        });
    egui::Panel::bottom("plots")
        .frame(frame)
        .resizable(false)
        .show(ui, |ui| {
            history.plots_ui(ui, PLOT_H);
        });
    egui::CentralPanel::no_frame().show(ui, |ui| {
        let frame = &published.snapshot.frame;
        viewport.ui(ui, frame, out);
        let rect = ui.min_rect();
        let mut lines: Vec<(String, Color32)> = Vec::new();
        if let Some(n) = &published.run.notice {
            let color = if n.is_error {
                Color32::from_rgb(180, 30, 30)
            } else {
                Color32::from_rgb(40, 40, 48)
            };
            lines.push((n.text.clone(), color));
        }
        if let Some(s) = status {
            lines.push((s.to_owned(), Color32::from_rgb(20, 90, 40)));
        }
        let painter = ui.painter();
        for (k, (text, color)) in lines.into_iter().enumerate() {
            let at = rect.left_top() + egui::vec2(8.0, 6.0 + 15.0 * k as f32);
            painter.text(
                at,
                egui::Align2::LEFT_TOP,
                text,
                egui::FontId::proportional(12.0),
                color,
            );
        }
    });
}

fn controls_column(
    ui: &mut egui::Ui,
    controls: &mut Controls,
    published: &Published,
    fps: f64,
    out: &mut Vec<UiAction>,
) {
    ui.add_space(4.0);
    ui.label(RichText::new("spreadscope explorer").strong());
    section(ui, "Roller", true, |ui| {
        let radius = published.snapshot.frame.roller.map(|r| f64::from(r.radius_m));
        controls.roller_ui(ui, radius, out);
    });
    section(ui, "Run", true, |ui| controls.run_ui(ui, out));
    section(ui, "Statistics", true, |ui| stats_ui(ui, published, fps));
    section(ui, "View", true, |ui| controls.view_ui(ui, out));
    section(ui, "Scene", false, |ui| {
        controls.scene_ui(ui, &published.run.source, out)
    });
    let shortcuts = &published.run.shortcuts;
    let title = format!("Shortcuts ({})", shortcuts.len());
    section(ui, &title, false, |ui| shortcuts_ui(ui, shortcuts));
}

fn section(ui: &mut egui::Ui, title: &str, open: bool, body: impl FnOnce(&mut egui::Ui)) {
    egui::CollapsingHeader::new(RichText::new(title).strong())
        .id_salt(title.split(' ').next().unwrap_or(title))
        .default_open(open)
        .show(ui, body);
}

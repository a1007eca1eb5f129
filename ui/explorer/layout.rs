//! [`layout_ui`]: the explorer's window. Controls and statistics in a left panel; the live
//! plots in a bottom strip; the 3D view fills the rest, with its legends and the latest
//! message of the simulation drawn over it.

use egui::{Color32, RichText};

use super::controls::{Controls, UiAction};
use super::panels::{plots_ui, shortcuts_ui, stats_ui, History};
use super::sim_thread::Published;
use super::viewport::Viewport;

/// Width of the controls panel, points.
pub const CONTROLS_W: f32 = 262.0;
/// Height of each live plot, points.
pub const PLOT_H: f32 = 62.0;

/// What the UI shows and edits of one simulation.
pub struct SidePart<'a> {
    /// Its controls' state (the first side's also holds what both share).
    pub controls: &'a mut Controls,
    /// Its plotted time series.
    pub history: &'a History,
    /// Its snapshot drawn.
    pub published: &'a Published,
}

/// What one frame of the UI shows and edits.
pub struct UiParts<'a> {
    /// The simulations shown: one, or two in compare mode (top first).
    pub sides: Vec<SidePart<'a>>,
    /// One 3D view per side.
    pub viewports: &'a mut [Viewport],
    /// Frames per second of the window.
    pub fps: f64,
    /// A line from the window itself (e.g. where a screenshot went).
    pub status: Option<&'a str>,
}

/// Height kept free for a view's caption (two lines) in compare mode, points.
const CAPTION_ROOM: f32 = 52.0;

/// Gap between the stacked views of compare mode, points.
pub const VIEW_GAP: f32 = 2.0;

/// Where side `k` of `n` is drawn, in words.
pub fn side_name(k: usize, n: usize) -> &'static str {
    match (n, k) {
        (1, _) => "",
        (_, 0) => "top",
        _ => "bottom",
    }
}

/// Lays out the whole window; every change is pushed to `out` as a [`UiAction`].
pub fn layout_ui(ui: &mut egui::Ui, parts: UiParts<'_>, out: &mut Vec<UiAction>) {
    let UiParts {
        mut sides,
        viewports,
        fps,
        status,
    } = parts;
    let n = sides.len().min(viewports.len());
    // No panel fill: the window is cleared to the panel colour (cheaper on a CPU rasterizer).
    let frame = egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT);
    egui::Panel::left("controls")
        .frame(frame)
        .exact_size(CONTROLS_W)
        .resizable(false)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| controls_column(ui, &mut sides[..n], fps, out));
        });
    egui::Panel::bottom("plots")
        .frame(frame)
        .resizable(false)
        .show(ui, |ui| {
            let runs: Vec<(&History, String)> = sides[..n]
                .iter()
                .enumerate()
                .map(|(k, s)| (s.history, side_label(k, n, s.controls)))
                .collect();
            plots_ui(ui, PLOT_H, &runs);
        });
    egui::CentralPanel::no_frame().show(ui, |ui| {
        let all = ui.available_rect_before_wrap();
        let h = ((all.height() - VIEW_GAP * (n as f32 - 1.0)) / n as f32).max(1.0);
        let mut moved = None;
        for (k, (side, viewport)) in sides.iter().zip(viewports.iter_mut()).enumerate() {
            let top = all.top() + k as f32 * (h + VIEW_GAP);
            let rect = egui::Rect::from_min_size(egui::pos2(all.left(), top), egui::vec2(all.width(), h));
            if viewport.ui_at(ui, rect, &side.published.snapshot.frame, out) {
                moved = Some(k);
            }
            if n > 1 {
                caption(ui.painter(), rect, side);
            }
            if sides[0].controls.teaching_marks {
                let camera = viewport.camera_for(&side.published.snapshot.frame);
                teaching_marks(ui.painter(), rect, &camera, side);
            }
        }
        // One camera for both views: the one the mouse moved leads.
        if let Some(k) = moved {
            let camera = viewports[k].camera_state();
            for (j, v) in viewports.iter_mut().enumerate() {
                if j != k {
                    v.set_camera_state(camera);
                }
            }
        }
        let mut lines: Vec<(String, Color32)> = Vec::new();
        for (k, side) in sides[..n].iter().enumerate() {
            if let Some(note) = &side.published.run.notice {
                let color = if note.is_error {
                    Color32::from_rgb(180, 30, 30)
                } else {
                    Color32::from_rgb(40, 40, 48)
                };
                let which = side_name(k, n);
                let text = if which.is_empty() {
                    note.text.clone()
                } else {
                    format!("{which}: {}", note.text)
                };
                lines.push((text, color));
            }
        }
        if let Some(s) = status {
            lines.push((s.to_owned(), Color32::from_rgb(20, 90, 40)));
        }
        let painter = ui.painter();
        // Below the top view's caption in compare mode.
        let first = if n > 1 { CAPTION_ROOM } else { 6.0 };
        for (k, (text, color)) in lines.into_iter().enumerate() {
            let at = all.left_top() + egui::vec2(8.0, first + 15.0 * k as f32);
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

/// "top: forward" (compare mode) or the pattern alone.
fn side_label(k: usize, n: usize, controls: &Controls) -> String {
    let which = side_name(k, n);
    if which.is_empty() {
        controls.pattern.name().to_owned()
    } else {
        format!("{which}: {}", controls.pattern.name())
    }
}

/// The roller's motion of one view in words, at its top-left corner (compare mode; the
/// legends take the top-right, the messages go below the top view's caption).
fn caption(painter: &egui::Painter, rect: egui::Rect, side: &SidePart<'_>) {
    let c = &side.controls;
    let radius = side
        .published
        .snapshot
        .frame
        .roller
        .map_or(0.0, |r| f64::from(r.radius_m));
    let omega_y = c.pattern.sign() * c.omega_abs_rad_s;
    let lines = spreadscope::render::roller_caption(c.speed_mm_s * 1e-3, omega_y, radius);
    let galley = painter.layout_no_wrap(
        lines.join("\n"),
        egui::FontId::proportional(12.0),
        Color32::from_rgb(20, 22, 26),
    );
    let pad = 5.0;
    let size = galley.size() + egui::vec2(2.0 * pad, 2.0 * pad);
    // Top left: the pass and gap views keep the powder and the gap at the bottom, the
    // legends take the top right.
    let min = egui::pos2(rect.left() + 6.0, rect.top() + 6.0);
    let panel = egui::Rect::from_min_size(min, size);
    painter.rect_filled(panel, 2.0, Color32::from_rgba_unmultiplied(255, 255, 255, 220));
    painter.galley(min + egui::vec2(pad, pad), galley, Color32::BLACK);
}

/// Arrows at the roller's lowest line: the travel (v along +x, dark), the surface velocity
/// there relative to the axis (−R ω_y x̂, teal, the roller marker's colour), and a curved
/// arrow turning as the roller does, each labelled; lengths in proportion, the larger of
/// the two speeds 60 points long.
fn teaching_marks(
    painter: &egui::Painter,
    rect: egui::Rect,
    camera: &spreadscope::render::Camera,
    side: &SidePart<'_>,
) {
    use glam::DVec3;
    let frame = &side.published.snapshot.frame;
    let Some(roller) = frame.roller else {
        return;
    };
    let c = &side.controls;
    let (v, omega_y, r) = (
        c.speed_mm_s * 1e-3,
        c.pattern.sign() * c.omega_abs_rad_s,
        f64::from(roller.radius_m),
    );
    let size = (rect.width().max(1.0) as u32, rect.height().max(1.0) as u32);
    let y = 0.5 * f64::from(frame.domain.y_width_m);
    let axis = DVec3::new(f64::from(roller.centre_x_m), y, f64::from(roller.centre_z_m));
    let bottom = axis - DVec3::Z * r;
    let to_screen = |p: DVec3| {
        spreadscope::render::world_to_pixel(camera, p, size).map(|q| rect.min + egui::vec2(q.x as f32, q.y as f32))
    };
    let (Some(b), Some(bx), Some(ax)) = (
        to_screen(bottom),
        to_screen(bottom + DVec3::X * r * 0.01),
        to_screen(axis),
    ) else {
        return;
    };
    if !rect.expand(-4.0).contains(b) {
        return;
    }
    let dx = (bx - b).normalized();
    if !dx.x.is_finite() {
        return;
    }
    let surface = -r * omega_y;
    let scale = 60.0 / v.abs().max(surface.abs()).max(1e-9) as f32;
    let dark = Color32::from_rgb(30, 34, 44);
    let teal = Color32::from_rgb(0, 170, 190);
    let font = egui::FontId::proportional(11.0);
    let arrow = |from: egui::Pos2, vec: egui::Vec2, color: Color32, label: String| {
        if vec.length() < 2.0 {
            return;
        }
        painter.arrow(from, vec, egui::Stroke::new(2.5, color));
        let at = from + vec + egui::vec2(0.0, -2.0);
        let align = if vec.x >= 0.0 {
            egui::Align2::LEFT_BOTTOM
        } else {
            egui::Align2::RIGHT_BOTTOM
        };
        painter.text(at, align, label, font.clone(), color);
    };
    // The travel just above the lowest line, the surface velocity at it.
    let up = egui::vec2(0.0, -14.0);
    arrow(
        b + up,
        dx * (v as f32 * scale),
        dark,
        format!("travel {:.0} mm/s", v * 1e3),
    );
    arrow(
        b,
        dx * (surface as f32 * scale),
        teal,
        format!("surface {:+.1} mm/s", surface * 1e3),
    );
    if omega_y != 0.0 {
        // The screen's sense of rotation: the bottom point moves along `dx * surface`
        // about the axis's image; its cross product with (bottom − axis) gives the sign.
        let rel = b - ax;
        let motion = dx * surface as f32;
        let sense = (rel.x * motion.y - rel.y * motion.x).signum();
        let centre = b + egui::vec2(0.0, -42.0);
        let radius = 10.0;
        let points: Vec<egui::Pos2> = (0..=20)
            .map(|k| {
                let t = 0.25 * std::f32::consts::PI + sense * k as f32 / 20.0 * 1.5 * std::f32::consts::PI;
                centre + radius * egui::vec2(t.cos(), t.sin())
            })
            .collect();
        let (tip, prev) = (points[20], points[19]);
        painter.add(egui::Shape::line(points, egui::Stroke::new(2.0, teal)));
        painter.arrow(prev, (tip - prev).normalized() * 6.0, egui::Stroke::new(2.0, teal));
    }
}

fn controls_column(ui: &mut egui::Ui, sides: &mut [SidePart<'_>], fps: f64, out: &mut Vec<UiAction>) {
    let n = sides.len();
    ui.add_space(4.0);
    ui.label(RichText::new("spreadscope explorer").strong());
    section(ui, "Roller", true, |ui| {
        for (k, side) in sides.iter_mut().enumerate() {
            let radius = side.published.snapshot.frame.roller.map(|r| f64::from(r.radius_m));
            if n == 1 {
                side.controls.roller_ui(ui, radius, out);
                continue;
            }
            ui.label(RichText::new(format!("{} view", side_name(k, n))).strong().small());
            let mut own = Vec::new();
            ui.push_id(("roller", k), |ui| side.controls.roller_ui(ui, radius, &mut own));
            out.extend(own.into_iter().map(|a| UiAction::ForSide(k, Box::new(a))));
        }
    });
    let comparing = n > 1;
    section(ui, "Run", true, |ui| sides[0].controls.run_ui(ui, comparing, out));
    section(ui, "Statistics", true, |ui| {
        for (k, side) in sides.iter().enumerate() {
            if comparing {
                let title = format!("{} ({})", side_name(k, n), side.controls.pattern.name());
                ui.label(RichText::new(title).strong().small());
            }
            ui.push_id(("stats", k), |ui| stats_ui(ui, side.published, fps));
        }
    });
    let first = &mut sides[0];
    section(ui, "View", true, |ui| first.controls.view_ui(ui, out));
    section(ui, "Scene", false, |ui| {
        first.controls.scene_ui(ui, &first.published.run.source, out);
    });
    let shortcuts = &first.published.run.shortcuts;
    let title = format!("Shortcuts ({})", shortcuts.len());
    section(ui, &title, false, |ui| shortcuts_ui(ui, shortcuts));
}

fn section(ui: &mut egui::Ui, title: &str, open: bool, body: impl FnOnce(&mut egui::Ui)) {
    egui::CollapsingHeader::new(RichText::new(title).strong())
        .id_salt(title.split(' ').next().unwrap_or(title))
        .default_open(open)
        .show(ui, body);
}

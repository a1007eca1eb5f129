//! [`Controls`]: the state behind the explorer's controls, the egui panel that edits it, and
//! [`UiAction`], the one path every change takes (a widget or a test hook produces an
//! action; the app applies it with [`Controls::note`] and forwards it to the simulation or
//! the view).
//!
//! The roller controls follow the simulation until the user touches them (and again after a
//! scene is opened or a command refused), so they always show what is simulated.

use std::f64::consts::PI;
use std::path::PathBuf;

use egui::{RichText, Slider};
use spreadscope::render::{force_unit, format_value, ColorMode, ViewPreset};

use super::live::{Pattern, SceneSource};
use super::sim_thread::Published;
use super::tooltips;

/// Largest rotation speed the slider offers, in multiples of π rad/s (SPEC §1 asks for 4.8π;
/// 8π covers pure rolling at 100 mm/s, 6.4π).
pub const MAX_OMEGA_PI: f64 = 8.0;
/// Largest translation speed the slider offers, mm/s.
pub const MAX_SPEED_MM_S: f64 = 500.0;
/// Range of the force-threshold slider, newtons (logarithmic; 0 shows every contact).
pub const MAX_FORCE_THRESHOLD_N: f64 = 1e-3;

/// One change requested through the UI (a control, or a test hook using the same path).
#[derive(Clone, Debug, PartialEq)]
pub enum UiAction {
    /// Roller rotation pattern.
    SetPattern(Pattern),
    /// Roller translation speed, mm/s.
    SetSpeedMmS(f64),
    /// Roller rotation speed |ω|, rad/s.
    SetOmegaRadS(f64),
    /// Pause the simulation.
    Pause,
    /// Resume the simulation.
    Resume,
    /// One step of the paused simulation.
    Step,
    /// Re-open the current scene.
    Reset,
    /// Open a scene.
    Open(SceneSource),
    /// Element colours.
    SetColorMode(ColorMode),
    /// Force-network overlay on or off.
    SetForces(bool),
    /// Force-network threshold, newtons.
    SetForceThresholdN(f32),
    /// A camera preset, or `None` for the free orbit camera where it is now.
    SetCamera(Option<ViewPreset>),
    /// Save the window as drawn to a PNG.
    Screenshot(PathBuf),
    /// A roller action ([`UiAction::SetPattern`], [`UiAction::SetSpeedMmS`],
    /// [`UiAction::SetOmegaRadS`]) for side `k` of compare mode (0: the top one, which the
    /// plain roller actions address).
    ForSide(usize, Box<UiAction>),
    /// Compare mode from this instant: the running simulation is copied, bit for bit, and
    /// the copy goes on beside it with this pattern ("what if the roller turned the other
    /// way from here?").
    Fork(Pattern),
    /// Back to one simulation (the top one).
    EndCompare,
    /// Teaching marks on or off: arrows at each roller's lowest line for its travel and its
    /// surface velocity, and its sense of rotation.
    SetTeachingMarks(bool),
}

impl UiAction {
    /// Whether this is a roller action (one that a side of compare mode takes).
    pub fn is_roller(&self) -> bool {
        matches!(
            self,
            UiAction::SetPattern(_) | UiAction::SetSpeedMmS(_) | UiAction::SetOmegaRadS(_)
        )
    }
}

/// The state of the controls.
#[derive(Debug)]
pub struct Controls {
    /// Rotation pattern shown.
    pub pattern: Pattern,
    /// Translation speed shown, mm/s.
    pub speed_mm_s: f64,
    /// Rotation speed |ω| shown, rad/s (kept while the pattern is `None`).
    pub omega_abs_rad_s: f64,
    /// Paused as last asked.
    pub paused: bool,
    /// Element colours.
    pub color_mode: ColorMode,
    /// Force overlay on.
    pub show_forces: bool,
    /// Force threshold, newtons.
    pub force_threshold_n: f32,
    /// The camera preset in use (`None`: free orbit).
    pub camera: Option<ViewPreset>,
    /// Teaching marks drawn over the views.
    pub teaching_marks: bool,
    presets: Vec<String>,
    file_text: String,
    state_text: String,
    touched: Touched,
    generation: Option<u64>,
    notice_seen: u64,
    shots: u32,
}

#[derive(Debug, Default)]
struct Touched {
    pattern: bool,
    speed: bool,
    omega: bool,
}

impl Controls {
    /// Controls listing `presets`, starting with camera `view`; the roller values come from
    /// the first snapshots.
    pub fn new(presets: Vec<String>, view: ViewPreset) -> Self {
        Self {
            pattern: Pattern::Forward,
            speed_mm_s: 100.0,
            omega_abs_rad_s: 0.0,
            paused: false,
            color_mode: ColorMode::Species,
            show_forces: false,
            force_threshold_n: 0.0,
            camera: Some(view),
            teaching_marks: true,
            presets,
            file_text: String::new(),
            state_text: String::new(),
            touched: Touched::default(),
            generation: None,
            notice_seen: 0,
            shots: 0,
        }
    }

    /// Follows the simulation: untouched roller controls take its values; a new scene or a
    /// refusal makes them all follow again.
    pub fn follow(&mut self, p: &Published) {
        if self.generation != Some(p.run.generation) {
            self.generation = Some(p.run.generation);
            self.touched = Touched::default();
        }
        if let Some(n) = p.run.notice.as_ref().filter(|n| n.sequence > self.notice_seen) {
            self.notice_seen = n.sequence;
            if n.is_error {
                self.touched = Touched::default();
            }
        }
        self.paused = p.run.paused;
        let s = &p.snapshot.stats;
        if s.roller_omega_y_rad_s != 0.0 {
            if !self.touched.pattern {
                self.pattern = Pattern::of_omega_y(s.roller_omega_y_rad_s);
            }
            if !self.touched.omega {
                self.omega_abs_rad_s = s.roller_omega_y_rad_s.abs();
            }
        }
        // The roller stands still while the pile settles: only a moving roller tells its speed.
        if s.roller_v_m_s > 0.0 && !self.touched.speed {
            self.speed_mm_s = s.roller_v_m_s * 1e3;
        }
    }

    /// Records an action in the controls' state (both for widgets and for test hooks).
    pub fn note(&mut self, action: &UiAction) {
        match action {
            UiAction::SetPattern(p) => {
                self.pattern = *p;
                self.touched.pattern = true;
            }
            UiAction::SetSpeedMmS(v) => {
                self.speed_mm_s = *v;
                self.touched.speed = true;
            }
            UiAction::SetOmegaRadS(w) => {
                self.omega_abs_rad_s = *w;
                self.touched.omega = true;
            }
            UiAction::Pause | UiAction::Step => self.paused = true,
            UiAction::Resume => self.paused = false,
            UiAction::SetColorMode(m) => self.color_mode = *m,
            UiAction::SetForces(on) => self.show_forces = *on,
            UiAction::SetForceThresholdN(f) => self.force_threshold_n = *f,
            UiAction::SetCamera(c) => self.camera = *c,
            UiAction::SetTeachingMarks(on) => self.teaching_marks = *on,
            UiAction::Reset
            | UiAction::Open(_)
            | UiAction::Screenshot(_)
            | UiAction::ForSide(..)
            | UiAction::Fork(_)
            | UiAction::EndCompare => {}
        }
    }

    /// The roller section: pattern, translation speed, rotation speed (`radius_m`, the
    /// roller's radius if known, gives the surface speed shown).
    pub fn roller_ui(&mut self, ui: &mut egui::Ui, radius_m: Option<f64>, out: &mut Vec<UiAction>) {
        ui.horizontal(|ui| {
            for p in Pattern::ALL {
                let label = if p == Pattern::None { "non-rotating" } else { p.name() };
                let r = ui
                    .selectable_label(self.pattern == p, label)
                    .on_hover_text(tooltips::pattern(p));
                if r.clicked() && self.pattern != p {
                    out.push(UiAction::SetPattern(p));
                }
            }
        });
        let mut v = self.speed_mm_s;
        let r = ui.add(
            Slider::new(&mut v, 0.0..=MAX_SPEED_MM_S)
                .text("v")
                .suffix(" mm/s")
                .max_decimals(0),
        );
        if r.on_hover_text(tooltips::SPEED).changed() {
            out.push(UiAction::SetSpeedMmS(v));
        }
        let rotating = self.pattern != Pattern::None;
        let mut w_pi = if rotating { self.omega_abs_rad_s / PI } else { 0.0 };
        let slider = Slider::new(&mut w_pi, 0.0..=MAX_OMEGA_PI)
            .text("|ω|")
            .suffix("π rad/s")
            .fixed_decimals(2)
            .step_by(0.05);
        let r = ui.add_enabled(rotating, slider);
        let r = r
            .on_hover_text(tooltips::OMEGA)
            .on_disabled_hover_text("Non-rotating: pick forward or counter to turn the roller.");
        if r.changed() {
            out.push(UiAction::SetOmegaRadS(w_pi * PI));
        }
        let omega_y = self.pattern.sign() * self.omega_abs_rad_s;
        let surface = radius_m.map_or(String::new(), |r| {
            format!(", surface {:.0} mm/s", omega_y.abs() * r * 1e3)
        });
        let text = format!("{}: ω_y = {omega_y:+.2} rad/s{surface}", self.pattern.name());
        ui.label(RichText::new(text).small());
    }

    /// The run section: pause / resume, step, reset, and fork / end compare (`comparing`:
    /// two simulations are shown).
    pub fn run_ui(&mut self, ui: &mut egui::Ui, comparing: bool, out: &mut Vec<UiAction>) {
        ui.horizontal(|ui| {
            if self.paused {
                if ui.button("resume").on_hover_text(tooltips::RESUME).clicked() {
                    out.push(UiAction::Resume);
                }
            } else if ui.button("pause").on_hover_text(tooltips::PAUSE).clicked() {
                out.push(UiAction::Pause);
            }
            if ui.button("step").on_hover_text(tooltips::STEP).clicked() {
                out.push(UiAction::Step);
            }
            if ui.button("reset").on_hover_text(tooltips::RESET).clicked() {
                out.push(UiAction::Reset);
            }
        });
        ui.horizontal(|ui| {
            if comparing {
                if ui.button("end compare").on_hover_text(tooltips::END_COMPARE).clicked() {
                    out.push(UiAction::EndCompare);
                }
            } else {
                let other = self.pattern.opposite();
                let label = format!("fork: {} from here", other.name());
                if ui.button(label).on_hover_text(tooltips::FORK).clicked() {
                    out.push(UiAction::Fork(other));
                }
            }
        });
    }

    /// The scene section: a preset list, a scene file and a saved state.
    pub fn scene_ui(&mut self, ui: &mut egui::Ui, current: &SceneSource, out: &mut Vec<UiAction>) {
        ui.label(format!("now: {}", current.label()));
        let selected = match current {
            SceneSource::Preset(name) => name.clone(),
            _ => "(preset)".to_owned(),
        };
        egui::ComboBox::from_id_salt("preset")
            .selected_text(selected.clone())
            .show_ui(ui, |ui| {
                for name in &self.presets {
                    if ui.selectable_label(*name == selected, name).clicked() {
                        out.push(UiAction::Open(SceneSource::Preset(name.clone())));
                    }
                }
            })
            .response
            .on_hover_text(tooltips::PRESET);
        for (text, hint, tip, state) in [
            (&mut self.file_text, "scene.toml", tooltips::SCENE_FILE, false),
            (&mut self.state_text, "pile.state", tooltips::STATE_FILE, true),
        ] {
            ui.horizontal(|ui| {
                let edit = egui::TextEdit::singleline(text).hint_text(hint).desired_width(150.0);
                ui.add(edit).on_hover_text(tip);
                let open = ui.add_enabled(!text.trim().is_empty(), egui::Button::new("open"));
                if open.on_hover_text(tip).clicked() {
                    let path = PathBuf::from(text.trim());
                    out.push(UiAction::Open(if state {
                        SceneSource::State(path)
                    } else {
                        SceneSource::File(path)
                    }));
                }
            });
        }
    }

    /// The view section: colours, force network, camera, screenshot.
    pub fn view_ui(&mut self, ui: &mut egui::Ui, out: &mut Vec<UiAction>) {
        let mode = self.color_mode;
        egui::ComboBox::from_id_salt("colour")
            .selected_text(format!("colour: {}", mode.name()))
            .show_ui(ui, |ui| {
                for m in ColorMode::ALL {
                    let r = ui
                        .selectable_label(m == mode, m.name())
                        .on_hover_text(tooltips::color_mode(m));
                    if r.clicked() {
                        out.push(UiAction::SetColorMode(m));
                    }
                }
            })
            .response
            .on_hover_text(tooltips::color_mode(mode));
        let mut marks = self.teaching_marks;
        if ui
            .checkbox(&mut marks, "teaching marks")
            .on_hover_text(tooltips::TEACHING_MARKS)
            .changed()
        {
            out.push(UiAction::SetTeachingMarks(marks));
        }
        let mut on = self.show_forces;
        if ui
            .checkbox(&mut on, "force network")
            .on_hover_text(tooltips::FORCES)
            .changed()
        {
            out.push(UiAction::SetForces(on));
        }
        let mut threshold = f64::from(self.force_threshold_n);
        let slider = Slider::new(&mut threshold, 0.0..=MAX_FORCE_THRESHOLD_N)
            .logarithmic(true)
            .smallest_positive(1e-10)
            .text("|F| ≥")
            .custom_formatter(|v, _| format_force(v));
        if ui
            .add_enabled(self.show_forces, slider)
            .on_hover_text(tooltips::FORCE_THRESHOLD)
            .changed()
        {
            out.push(UiAction::SetForceThresholdN(threshold as f32));
        }
        ui.horizontal_wrapped(|ui| {
            for p in ViewPreset::ALL {
                let r = ui
                    .selectable_label(self.camera == Some(p), p.name())
                    .on_hover_text(tooltips::view(p));
                if r.clicked() {
                    out.push(UiAction::SetCamera(Some(p)));
                }
            }
            let r = ui
                .selectable_label(self.camera.is_none(), "free")
                .on_hover_text(tooltips::FREE_CAMERA);
            if r.clicked() {
                out.push(UiAction::SetCamera(None));
            }
        });
        if ui
            .button("save screenshot")
            .on_hover_text(tooltips::SCREENSHOT)
            .clicked()
        {
            out.push(UiAction::Screenshot(self.next_screenshot_path()));
        }
    }

    /// `spreadscope-explorer-NNN.png` in the working folder, the first that does not exist.
    fn next_screenshot_path(&mut self) -> PathBuf {
        loop {
            self.shots += 1;
            let path = PathBuf::from(format!("spreadscope-explorer-{:03}.png", self.shots));
            if !path.exists() || self.shots >= 999 {
                return path;
            }
        }
    }
}

/// A force with a unit that fits it (nN, µN, mN, N); 0 reads "all".
pub fn format_force(v_n: f64) -> String {
    if v_n <= 0.0 {
        return "all".to_owned();
    }
    let (unit, scale) = force_unit(v_n);
    format!("{} {unit}", format_value(v_n * scale, v_n * scale))
}

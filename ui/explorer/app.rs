//! [`App`]: the winit application. Each frame it applies hook requests, takes the newest
//! snapshot (never waiting for one), runs the egui pass, applies the resulting actions,
//! draws the 3D view into its texture and egui into the surface (and, for a screenshot,
//! into an offscreen copy that is read back), then presents. Frames are paced to at most
//! [`MAX_FPS`] on a GPU and [`MAX_FPS_CPU_ADAPTER`] on a CPU rasterizer, where every frame
//! costs the simulation core time.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::window::WindowId;

use spreadscope::render::{RenderFrame, ViewPreset};

use super::compose::PANEL_REFRESH;
use super::controls::{Controls, UiAction};
use super::error::ExplorerError;
use super::hooks::{FrameReport, HookRequest, Screenshot, SideReport, TestHooks};
use super::layout::{layout_ui, SidePart, UiParts};
use super::live::{Opener, Pattern, SimCommand};
use super::panels::History;
use super::sim_thread::{Command, Published, SimThread, StartError};
use super::window::WindowState;

/// The first seconds of a run, left out of the mean frame rate (shaders compile then).
const WARM_UP: Duration = Duration::from_secs(2);

/// Most frames per second the window draws on a GPU.
pub const MAX_FPS: f64 = 60.0;
/// Most frames per second on a CPU rasterizer (lavapipe, llvmpipe): a little above the
/// 30 the explorer promises, the rest of the cores is the simulation's.
pub const MAX_FPS_CPU_ADAPTER: f64 = 36.0;

/// Where a captured frame goes.
#[derive(Debug)]
pub enum ShotTarget {
    /// The screenshot button: a PNG, reported in the status line.
    Button(PathBuf),
    /// `--screenshot` at exit: a PNG, an error fails the run.
    Final(PathBuf),
    /// A test hook.
    Hook(Sender<Result<Screenshot, String>>),
}

/// Start-up settings of the app.
#[derive(Debug)]
pub struct AppSettings {
    /// Inner size of the window, logical pixels.
    pub window_size: [u32; 2],
    /// The first camera preset.
    pub view: ViewPreset,
    /// Close after this long (from the first frame).
    pub exit_after: Option<Duration>,
    /// Write the last frame here before closing.
    pub screenshot: Option<PathBuf>,
    /// Print the adapter and the frame rate on stderr.
    pub verbose: bool,
    /// Start with the force network on.
    pub show_forces: bool,
    /// Nice value of the simulation threads a fork starts.
    pub sim_nice: i32,
}

/// One simulation the window shows: its thread, the newest snapshot, its plotted history
/// and the controls of its roller. The first side's controls also hold what both sides
/// share (pause, colours, forces, camera, scene).
pub struct Side {
    sim: SimThread,
    published: Arc<Published>,
    sequence: u64,
    history: History,
    controls: Controls,
    /// Wall seconds from the first frame to the first snapshot of a finished pass.
    done_after_s: Option<f64>,
}

impl Side {
    fn new(sim: SimThread, presets: Vec<String>, view: ViewPreset) -> Self {
        let published = sim.latest().latest().unwrap_or_default();
        Self {
            sim,
            published,
            sequence: 0,
            history: History::default(),
            controls: Controls::new(presets, view),
            done_after_s: None,
        }
    }

    /// Takes the newest snapshot, if there is a newer one.
    fn take_newest(&mut self) {
        if let Some((seq, p)) = self.sim.latest().newer_than(self.sequence) {
            self.sequence = seq;
            self.controls.follow(&p);
            self.history.record(&p);
            self.published = p;
        }
    }

    /// Sends the roller commands of `pattern` (|ω| = the controls' own; `none` stops the
    /// rotation first, as the simulation refuses `none` while it turns).
    fn send_pattern(&self, pattern: Pattern) {
        let sim = |c: SimCommand| Command::Sim(c);
        if pattern == Pattern::None {
            self.sim.send(sim(SimCommand::SetOmegaRadS(0.0)));
            self.sim.send(sim(SimCommand::SetPattern(Pattern::None)));
        } else {
            self.sim.send(sim(SimCommand::SetPattern(pattern)));
            if self.controls.omega_abs_rad_s > 0.0 {
                self.sim
                    .send(sim(SimCommand::SetOmegaRadS(self.controls.omega_abs_rad_s)));
            }
        }
    }
}

/// The explorer's winit application.
pub struct App {
    settings: AppSettings,
    /// The simulations shown: one, or two in compare mode (drawn one above the other).
    sides: Vec<Side>,
    hooks: Option<TestHooks>,
    win: Option<WindowState>,
    /// The first error; the loop exits when one is set.
    pub error: Option<ExplorerError>,
    presets: Vec<String>,
    /// Opens scenes for a forked side's reset.
    opener: Arc<Opener>,
    shots: Vec<ShotTarget>,
    closing: bool,
    started: Option<Instant>,
    next_frame: Instant,
    frames: u64,
    frame_times: VecDeque<Instant>,
    status: Option<(String, Instant)>,
    /// Wall seconds summed over frames: the egui pass, and the whole frame.
    ui_s: [f64; 2],
    /// Frame count and time when the warm-up (shader compilation) was over.
    warm: Option<(u64, Instant)>,
    /// Frame count and time when the last running pass finished (every side done).
    all_done: Option<(u64, Instant)>,
    /// egui saw input since the panels were last drawn.
    ui_input: bool,
    /// When the cached panels were last drawn.
    panels_drawn: Option<Instant>,
    max_fps: f64,
}

impl App {
    /// An app over running simulation threads: one, or two for compare mode (the first is
    /// drawn on top).
    pub fn new(
        settings: AppSettings,
        sims: Vec<SimThread>,
        opener: Arc<Opener>,
        hooks: Option<TestHooks>,
        presets: Vec<String>,
    ) -> Self {
        let sides = sims
            .into_iter()
            .map(|sim| {
                let mut side = Side::new(sim, presets.clone(), settings.view);
                side.controls.show_forces = settings.show_forces;
                side
            })
            .collect();
        Self {
            settings,
            sides,
            hooks,
            win: None,
            error: None,
            presets,
            opener,
            shots: Vec::new(),
            closing: false,
            started: None,
            next_frame: Instant::now(),
            frames: 0,
            frame_times: VecDeque::new(),
            status: None,
            ui_s: [0.0; 2],
            warm: None,
            all_done: None,
            ui_input: true,
            panels_drawn: None,
            max_fps: MAX_FPS,
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: ExplorerError) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    /// Applies one action: the controls' state first, then the simulation(s) or the view.
    /// Roller actions go to the first side ([`UiAction::ForSide`] names another); pause,
    /// step, reset and open go to every side.
    fn apply(&mut self, action: UiAction) {
        self.ui_input = true;
        match action {
            UiAction::ForSide(k, inner) => {
                if k < self.sides.len() && inner.is_roller() {
                    self.apply_roller(k, *inner);
                }
            }
            a @ (UiAction::SetPattern(_) | UiAction::SetSpeedMmS(_) | UiAction::SetOmegaRadS(_)) => {
                self.apply_roller(0, a);
            }
            UiAction::Fork(p) => self.fork(p),
            UiAction::EndCompare => {
                self.sides.truncate(1);
                self.status = Some(("compare ended".to_owned(), Instant::now()));
            }
            other => {
                for side in &mut self.sides {
                    side.controls.note(&other);
                }
                self.apply_shared(other);
            }
        }
    }

    fn apply_roller(&mut self, k: usize, action: UiAction) {
        let side = &mut self.sides[k];
        side.controls.note(&action);
        let sim = |c: SimCommand| Command::Sim(c);
        match action {
            UiAction::SetPattern(p) => side.send_pattern(p),
            UiAction::SetSpeedMmS(v) => side.sim.send(sim(SimCommand::SetSpeedMmS(v))),
            UiAction::SetOmegaRadS(w) => side.sim.send(sim(SimCommand::SetOmegaRadS(w))),
            _ => {}
        }
    }

    fn apply_shared(&mut self, action: UiAction) {
        let all = |sides: &[Side], c: Command| sides.iter().for_each(|s| s.sim.send(c.clone()));
        match action {
            UiAction::Pause => all(&self.sides, Command::Pause),
            UiAction::Resume => all(&self.sides, Command::Resume),
            UiAction::Step => all(&self.sides, Command::Step),
            UiAction::Reset | UiAction::Open(_) => {
                let command = match action {
                    UiAction::Open(source) => Command::Open(source),
                    _ => Command::Reset,
                };
                all(&self.sides, command);
                if self.sides.len() > 1 {
                    // Each side starts again from the scene with the roller motion it shows.
                    for side in &self.sides {
                        let c = &side.controls;
                        side.sim.send(Command::Sim(SimCommand::SetSpeedMmS(c.speed_mm_s)));
                        side.send_pattern(c.pattern);
                    }
                }
            }
            UiAction::SetCamera(c) => {
                if let Some(win) = &mut self.win {
                    let frame = &self.sides[0].published.snapshot.frame;
                    win.viewports.iter_mut().for_each(|v| v.set_camera(c, frame));
                }
            }
            UiAction::Screenshot(path) => self.shots.push(ShotTarget::Button(path)),
            _ => {}
        }
    }

    /// Compare mode from here: a copy of the running simulation, bit for bit at this step,
    /// continues beside it with roller pattern `pattern` (the same v and |ω|).
    fn fork(&mut self, pattern: Pattern) {
        if self.sides.len() > 1 {
            self.status = Some(("already comparing: end the comparison first".to_owned(), Instant::now()));
            return;
        }
        let first = &self.sides[0];
        let forked = first.sim.fork().and_then(|mut sim| {
            super::set_pattern(sim.as_mut(), pattern)?;
            // From a non-rotating parent, the |ω| its controls kept.
            if pattern != Pattern::None && first.controls.omega_abs_rad_s > 0.0 {
                sim.apply(&SimCommand::SetOmegaRadS(first.controls.omega_abs_rad_s))?;
            }
            let source = first.published.run.source.clone();
            SimThread::spawn_sim(sim, source, Arc::clone(&self.opener), self.settings.sim_nice).map_err(|e| match e {
                StartError::Open(m) => m,
                StartError::Spawn(e) => format!("cannot start its thread ({e})"),
            })
        });
        match forked {
            Ok(thread) => {
                let mut side = Side::new(thread, self.presets.clone(), self.settings.view);
                side.history = first.history.clone();
                side.controls.pattern = pattern;
                side.controls.omega_abs_rad_s = first.controls.omega_abs_rad_s;
                side.controls.speed_mm_s = first.controls.speed_mm_s;
                side.controls.note(&UiAction::SetPattern(pattern));
                self.sides.push(side);
                self.status = Some((format!("forked: {} below", pattern.name()), Instant::now()));
            }
            Err(e) => self.status = Some((format!("fork failed: {e}"), Instant::now())),
        }
    }

    fn take_hook_requests(&mut self) {
        let requests: Vec<HookRequest> = match &self.hooks {
            Some(hooks) => hooks.requests.try_iter().collect(),
            None => return,
        };
        for r in requests {
            match r {
                HookRequest::Ui(a) => self.apply(a),
                HookRequest::Screenshot(tx) => self.shots.push(ShotTarget::Hook(tx)),
                HookRequest::Quit => self.begin_close(),
            }
        }
    }

    /// Closing takes one more frame when the last one must be saved.
    fn begin_close(&mut self) {
        if !self.closing {
            self.closing = true;
            if let Some(path) = self.settings.screenshot.clone() {
                self.shots.push(ShotTarget::Final(path));
            }
        }
    }

    fn fps(&self) -> f64 {
        match (self.frame_times.front(), self.frame_times.back()) {
            (Some(a), Some(b)) if b > a => (self.frame_times.len() - 1) as f64 / (*b - *a).as_secs_f64(),
            _ => 0.0,
        }
    }

    fn frame(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let started = *self.started.get_or_insert(now);
        self.take_hook_requests();
        if self.settings.exit_after.is_some_and(|d| now - started >= d) {
            self.begin_close();
        }
        for side in &mut self.sides {
            side.take_newest();
            if side.done_after_s.is_none() && side.published.snapshot.stats.stage == "done" {
                side.done_after_s = Some((now - started).as_secs_f64());
            }
        }
        if self.all_done.is_none() && self.sides.iter().all(|s| s.done_after_s.is_some()) {
            self.all_done = Some((self.frames, now));
        }
        let mut actions = Vec::new();
        let fps = self.fps();
        let Some(win) = &mut self.win else {
            return;
        };
        let raw = win.egui_state.take_egui_input(&win.window);
        let status = self
            .status
            .as_ref()
            .filter(|(_, t)| t.elapsed() < Duration::from_secs(5));
        win.ensure_viewports(self.sides.len());
        let mut output = win.egui_ctx.clone().run_ui(raw, |ui| {
            let parts = UiParts {
                sides: self
                    .sides
                    .iter_mut()
                    .map(|s| SidePart {
                        controls: &mut s.controls,
                        history: &s.history,
                        published: &s.published,
                    })
                    .collect(),
                viewports: &mut win.viewports,
                fps,
                status: status.map(|(s, _)| s.as_str()),
            };
            layout_ui(ui, parts, &mut actions);
        });
        self.ui_s[0] += now.elapsed().as_secs_f64();
        let platform = std::mem::take(&mut output.platform_output);
        win.egui_state.handle_platform_output(&win.window, platform);
        actions.into_iter().for_each(|a| self.apply(a));
        let shots = std::mem::take(&mut self.shots);
        let Some(win) = &mut self.win else {
            return;
        };
        let opts = win.viewports[0].options(&self.sides[0].controls);
        let views: Vec<(&RenderFrame, u64)> = self
            .sides
            .iter()
            .map(|s| (&s.published.snapshot.frame, s.sequence))
            .collect();
        let animating = output
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .is_some_and(|v| v.repaint_delay.is_zero());
        let refresh = self.ui_input || animating || self.panels_drawn.is_none_or(|t| now - t >= PANEL_REFRESH);
        match win.draw(output, &views, &opts, refresh, !shots.is_empty()) {
            Ok(Some(Some(image))) => {
                self.deliver(shots, image);
                self.mark_panels(refresh, now);
            }
            Ok(Some(None)) => self.mark_panels(refresh, now),
            Ok(None) => self.shots = shots,
            Err(e) => return self.fail(event_loop, e),
        }
        self.frames += 1;
        self.ui_s[1] += now.elapsed().as_secs_f64();
        self.frame_times.push_back(now);
        while self.frame_times.len() > 2 && now - self.frame_times[0] > Duration::from_secs(1) {
            self.frame_times.pop_front();
        }
        if self.warm.is_none() && now - started >= WARM_UP {
            self.warm = Some((self.frames, now));
        }
        self.report(now - started);
        if self.closing && !self.shots.iter().any(|s| matches!(s, ShotTarget::Final(_))) {
            if self.settings.verbose {
                self.print_profile();
            }
            event_loop.exit();
        }
    }

    fn mark_panels(&mut self, refreshed: bool, now: Instant) {
        if refreshed {
            self.panels_drawn = Some(now);
            self.ui_input = false;
        }
    }

    /// The frame rate and where a frame's time went, on stderr.
    fn print_profile(&self) {
        let n = self.frames.max(1) as f64;
        let ms = |s: f64| s / n * 1e3;
        let [ui, total] = self.ui_s;
        let mean = self.warm.map_or(0.0, |(f, t)| {
            (self.frames - f) as f64 / t.elapsed().as_secs_f64().max(1e-9)
        });
        eprint!(
            "explorer: {} frames, {mean:.1} frames/s after the first {}s ({:.1} in the last second)",
            self.frames,
            WARM_UP.as_secs(),
            self.fps(),
        );
        if let (Some((f0, t0)), Some((f1, t1))) = (self.warm, self.all_done) {
            let running = (f1.saturating_sub(f0)) as f64 / (t1 - t0).as_secs_f64().max(1e-9);
            eprint!(" ({running:.1} frames/s until the last pass was done)");
        }
        eprint!("; per frame: egui pass {:.1} ms", ms(ui));
        if let Some(w) = &self.win {
            let st = w.stage_s;
            eprint!(
                ", acquire {:.1}, 3D {:.1}, egui draw {:.1}, submit {:.1}, present {:.1} ms; 3D redrawn {} times",
                ms(st[0]),
                ms(st[1]),
                ms(st[2]),
                ms(st[3]),
                ms(st[4]),
                w.viewports[0].frames_drawn()
            );
            eprint!(", {} frames re-presented unchanged", w.reused);
        }
        eprint!(", whole frame {:.1} ms", ms(total));
        for (k, side) in self.sides.iter().enumerate() {
            let run = &side.published.run;
            let which = if self.sides.len() > 1 {
                format!(" {} ({})", ["top", "bottom"][k.min(1)], side.controls.pattern.name())
            } else {
                String::new()
            };
            let stats = &side.published.snapshot.stats;
            let done = side
                .done_after_s
                .map_or(String::new(), |t| format!(", pass done after {t:.1} s"));
            eprint!(
                "; simulation{which} {:.0} steps/s, {:.2e} simulated s per wall s, {} at {:.3} ms{done}, {} snapshots ({:.1} ms each)",
                run.steps_per_s,
                run.sim_s_per_wall_s,
                stats.stage,
                stats.time_s * 1e3,
                run.snapshots,
                1e3 * run.snapshot_s / run.snapshots.max(1) as f64
            );
        }
        eprintln!();
    }

    fn report(&self, wall: Duration) {
        let Some(hooks) = &self.hooks else {
            return;
        };
        let p = &self.sides[0].published;
        let _ = hooks.reports.send(FrameReport {
            frame: self.frames,
            fps: self.fps(),
            wall_s: wall.as_secs_f64(),
            snapshot_sequence: self.sides[0].sequence,
            stats: p.snapshot.stats.clone(),
            paused: p.run.paused,
            notice: p.run.notice.as_ref().map(|n| n.text.clone()),
            scene_draws: self.win.as_ref().map_or(0, |w| w.viewports[0].frames_drawn()),
            panel_draws: self.win.as_ref().map_or(0, |w| w.layers.refreshes),
            reused_frames: self.win.as_ref().map_or(0, |w| w.reused),
            others: self.sides[1..]
                .iter()
                .map(|s| SideReport {
                    snapshot_sequence: s.sequence,
                    stats: s.published.snapshot.stats.clone(),
                    paused: s.published.run.paused,
                    notice: s.published.run.notice.as_ref().map(|n| n.text.clone()),
                })
                .collect(),
        });
    }

    fn deliver(&mut self, shots: Vec<ShotTarget>, image: Result<image::RgbaImage, String>) {
        let viewports_px: Vec<[u32; 4]> = self
            .win
            .as_ref()
            .map_or_else(Vec::new, |w| w.viewports.iter().map(|v| v.rect_px()).collect());
        let viewport_px = viewports_px.first().copied().unwrap_or([0; 4]);
        for shot in shots {
            match shot {
                ShotTarget::Hook(tx) => {
                    let _ = tx.send(image.clone().map(|image| Screenshot {
                        image,
                        viewport_px,
                        viewports_px: viewports_px.clone(),
                    }));
                }
                ShotTarget::Button(path) => {
                    let saved = image.as_ref().map_err(Clone::clone).and_then(|i| save(i, &path));
                    let text = match saved {
                        Ok(()) => format!("saved {}", path.display()),
                        Err(e) => format!("screenshot failed: {e}"),
                    };
                    self.status = Some((text, Instant::now()));
                }
                ShotTarget::Final(path) => {
                    if let Err(e) = image.as_ref().map_err(Clone::clone).and_then(|i| save(i, &path)) {
                        self.error
                            .get_or_insert(ExplorerError::Screenshot(format!("{}: {e}", path.display())));
                    }
                }
            }
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.win.is_some() {
            return;
        }
        match WindowState::open(event_loop, self.settings.window_size, self.settings.verbose) {
            Ok(mut win) => {
                let cpu = win.gpu.adapter_info.device_type == wgpu::DeviceType::Cpu;
                if cpu {
                    self.max_fps = MAX_FPS_CPU_ADAPTER;
                }
                win.ensure_viewports(self.sides.len());
                let frame = &self.sides[0].published.snapshot.frame;
                win.viewports
                    .iter_mut()
                    .for_each(|v| v.set_camera(Some(self.settings.view), frame));
                self.sides
                    .iter_mut()
                    .for_each(|s| s.controls.camera = Some(self.settings.view));
                self.win = Some(win);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(win) = &mut self.win else {
            return;
        };
        // egui asks for a repaint on every event it does not handle, RedrawRequested among
        // them: that one is the frame itself, not input (counting it redrew the panels
        // every frame).
        let repaint = win.egui_state.on_window_event(&win.window, &event).repaint;
        if repaint && !matches!(event, WindowEvent::RedrawRequested) {
            self.ui_input = true;
        }
        match event {
            WindowEvent::CloseRequested => {
                self.begin_close();
                if !self.shots.iter().any(|s| matches!(s, ShotTarget::Final(_))) {
                    event_loop.exit();
                }
            }
            WindowEvent::Resized(size) => win.gpu.resize(size.width, size.height),
            WindowEvent::RedrawRequested => {
                let interval = Duration::from_secs_f64(1.0 / self.max_fps);
                self.next_frame = (self.next_frame + interval).max(Instant::now());
                self.frame(event_loop);
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(win) = &self.win else {
            return;
        };
        if Instant::now() >= self.next_frame {
            win.window.request_redraw();
        }
        event_loop.set_control_flow(ControlFlow::WaitUntil(self.next_frame));
    }
}

fn save(image: &image::RgbaImage, path: &std::path::Path) -> Result<(), String> {
    spreadscope::render::save_png(image, path).map_err(|e| e.to_string())
}

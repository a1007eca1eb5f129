//! The interactive explorer (`spreadscope explore`): a winit window drawn with wgpu, egui on
//! top, driving a live simulation on its own thread.
//!
//! - [`run_explorer`] with [`ExplorerOptions`] and an [`Opener`] is the one entry point.
//! - [`LiveSim`], [`Snapshot`], [`SimStats`], [`SimCommand`], [`SceneSource`]: the boundary
//!   with the simulation ([`live`]); [`synthetic`] is a stand-in simulation for tests.
//! - Threads: the simulation thread ([`SimThread`]) publishes `Arc` snapshots through a
//!   [`Latest`] slot and receives [`Command`]s over a channel; nothing else crosses. The
//!   render loop draws the newest snapshot and never waits for one; the simulation never
//!   waits for a frame.
//! - [`TestHooks`] / [`hook_pair`]: inject [`UiAction`]s (the controls' own path), grab
//!   screenshots and follow every frame, for tests and scripts.
//!
//! Module layout: `live` (boundary), `handover` (snapshot slot), `sim_thread`, `app` (winit
//! loop), `window` (GPU and egui per frame), `compose` (cached panels, overlay), `gpu`,
//! `viewport` (3D view), `layout`, `controls`, `tooltips`, `panels` (stats, plots,
//! shortcuts), `legend`, `hooks`, `error`, `synthetic` + `synthetic_grid` (the stand-in).

mod app;
mod compose;
mod controls;
mod error;
mod gpu;
mod handover;
// Test and script support: the CLI itself does not drive the hooks.
#[allow(dead_code)]
mod hooks;
mod layout;
mod legend;
pub mod live;
mod panels;
mod sim_thread;
// The stand-in simulation, for tests and development (the CLI opens the engine's scenes).
#[allow(dead_code)]
pub mod synthetic;
mod synthetic_grid;
mod tooltips;
mod viewport;
mod window;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

pub use error::ExplorerError;
// The boundary types (also reachable as `explorer::live::…`).
#[allow(unused_imports)]
pub use live::{LiveSim, Opener, Pattern, SceneSource, SimCommand, SimStats, Snapshot};
// The lower levels, for tests and scripts (the CLI needs only the items above).
#[allow(unused_imports)]
pub use {
    controls::UiAction,
    error::HEADLESS_HINT,
    handover::Latest,
    hooks::{hook_pair, FrameReport, HookDriver, HookRequest, Screenshot, TestHooks},
    sim_thread::{Command, Notice, Published, RunStatus, SimThread, StartError},
};

/// Default window size, logical pixels.
pub const DEFAULT_WINDOW_SIZE: [u32; 2] = [960, 540];

/// Default nice value of the simulation thread: on a CPU rasterizer the simulation would
/// otherwise take half of the cores the drawing needs.
pub const DEFAULT_SIM_NICE: i32 = 10;

/// How to run the explorer.
#[derive(Debug)]
pub struct ExplorerOptions {
    /// The scene opened first (default: the `default` preset).
    pub scene: SceneSource,
    /// Preset names offered in the scene list.
    pub presets: Vec<String>,
    /// Close after this many wall seconds from the first frame (`--exit-after`).
    pub exit_after_s: Option<f64>,
    /// Save the last frame as drawn, egui included, to this PNG when closing (`--screenshot`).
    pub screenshot: Option<PathBuf>,
    /// The camera preset the 3D view starts with (default: the gap close-up under the
    /// roller, where the layer forms).
    pub view: spreadscope::render::ViewPreset,
    /// Inner window size, logical pixels (default 960 × 540).
    pub window_size: [u32; 2],
    /// Worker threads the simulation should use (the opener reads this when it builds the
    /// simulation; default [`default_sim_threads`]).
    pub sim_threads: usize,
    /// Nice value of the simulation thread and its pool (Linux): above 0 the window's
    /// drawing gets the cores it needs first (default [`DEFAULT_SIM_NICE`]; 0 = same
    /// priority as the window).
    pub sim_nice: i32,
    /// Print the adapter and the final frame rate on stderr.
    pub verbose: bool,
    /// Start with the contact-force network drawn (`--forces`).
    pub show_forces: bool,
    /// Test and script hooks (None for normal use).
    pub test_hooks: Option<TestHooks>,
    /// Compare mode from the start (`--compare A,B`): the scene is opened once, copied bit
    /// for bit, and the two run side by side (drawn one above the other) with these roller
    /// patterns, each on its own thread and pool of `sim_threads`.
    pub compare: Option<[Pattern; 2]>,
}

impl Default for ExplorerOptions {
    fn default() -> Self {
        Self {
            scene: SceneSource::default(),
            presets: vec!["default".to_owned(), "quick".to_owned(), "paper".to_owned()],
            exit_after_s: None,
            screenshot: None,
            view: spreadscope::render::ViewPreset::Pass,
            window_size: DEFAULT_WINDOW_SIZE,
            sim_threads: default_sim_threads(),
            sim_nice: DEFAULT_SIM_NICE,
            verbose: false,
            show_forces: false,
            test_hooks: None,
            compare: None,
        }
    }
}

/// The cores this process may use (1 if unknown).
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The simulation's default pool: one thread on up to 2 cores (the UI thread and a CPU
/// rasterizer need the other), else all cores but two.
pub fn default_sim_threads() -> usize {
    let cores = available_cores();
    if cores <= 2 {
        1
    } else {
        cores - 2
    }
}

/// Worker threads for a CPU rasterizer (lavapipe/llvmpipe's `LP_NUM_THREADS`): every core
/// (at most 16). The simulation runs at a lower priority ([`DEFAULT_SIM_NICE`]), so the
/// rasterizer takes the cores while a frame is drawn and the simulation the rest of the
/// time; measured on 2 cores this beats splitting them one and one.
pub fn cpu_raster_threads(cores: usize) -> usize {
    cores.clamp(1, 16)
}

/// Opens the initial scene, starts the simulation thread and runs the window until it is
/// closed (or `exit_after_s` has passed). Errors name what is missing (display, X
/// libraries, GPU driver) and point at the headless commands; see
/// [`ExplorerError::exit_code`].
pub fn run_explorer(opts: ExplorerOptions, opener: Opener) -> Result<(), ExplorerError> {
    let exit_after = match opts.exit_after_s {
        Some(s) if s.is_finite() && s >= 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => {
            return Err(ExplorerError::InvalidOption {
                field: "exit_after_s",
                message: format!("{s}: must be a finite number of seconds >= 0"),
            })
        }
        None => None,
    };
    let [w, h] = opts.window_size;
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        return Err(ExplorerError::InvalidOption {
            field: "window_size",
            message: format!("{w}×{h}: each side must be 1 to 16384 pixels"),
        });
    }
    if !(0..=19).contains(&opts.sim_nice) {
        return Err(ExplorerError::InvalidOption {
            field: "sim_nice",
            message: format!("{}: must be 0 to 19", opts.sim_nice),
        });
    }
    if opts.sim_threads == 0 {
        return Err(ExplorerError::InvalidOption {
            field: "sim_threads",
            message: "0: at least 1".to_owned(),
        });
    }
    if std::env::var_os("LP_NUM_THREADS").is_none() {
        // Read by lavapipe/llvmpipe when the device is created; set before any thread starts.
        let n = cpu_raster_threads(available_cores());
        std::env::set_var("LP_NUM_THREADS", n.to_string());
    }
    // Cheap checks first, then the scene (bad input fails before any window), then winit.
    error::check_display()?;
    let opener = Arc::new(opener);
    let scene_error = |message: String| ExplorerError::Scene {
        source_label: opts.scene.label(),
        message,
    };
    let start_error = |e: StartError| match e {
        StartError::Open(message) => scene_error(message),
        StartError::Spawn(e) => ExplorerError::Thread(format!("cannot start it ({e})")),
    };
    let threads = match opts.compare {
        None => vec![SimThread::spawn(opts.scene.clone(), Arc::clone(&opener), opts.sim_nice).map_err(start_error)?],
        Some(patterns) => {
            let [a, b] = open_compare(&opts.scene, &opener, patterns, opts.sim_nice).map_err(scene_error)?;
            let spawn = |sim| SimThread::spawn_sim(sim, opts.scene.clone(), Arc::clone(&opener), opts.sim_nice);
            vec![spawn(a).map_err(start_error)?, spawn(b).map_err(start_error)?]
        }
    };
    let event_loop = error::create_event_loop()?;
    let settings = app::AppSettings {
        window_size: opts.window_size,
        view: opts.view,
        exit_after,
        screenshot: opts.screenshot,
        verbose: opts.verbose,
        show_forces: opts.show_forces,
        sim_nice: opts.sim_nice,
    };
    let mut app = app::App::new(settings, threads, opener, opts.test_hooks, opts.presets);
    let ran = event_loop.run_app(&mut app);
    let error = app.error.take();
    drop(app);
    if let Some(e) = error {
        return Err(e);
    }
    ran.map_err(|e| ExplorerError::WindowSystem(format!("the event loop failed ({e})")))
}

/// Opens `source` once and copies it, bit for bit, into two simulations with roller
/// `patterns` (on a thread at the simulations' priority, which their pools inherit).
pub fn open_compare(
    source: &SceneSource,
    opener: &Arc<Opener>,
    patterns: [Pattern; 2],
    nice: i32,
) -> Result<[Box<dyn LiveSim>; 2], String> {
    let (source, opener) = (source.clone(), Arc::clone(opener));
    let opened = std::thread::Builder::new()
        .name("spreadscope-open".to_owned())
        .spawn(move || -> Result<[Box<dyn LiveSim>; 2], String> {
            sim_thread::lower_priority(nice);
            let mut first = opener(&source)?;
            let mut second = first.fork()?;
            set_pattern(first.as_mut(), patterns[0])?;
            set_pattern(second.as_mut(), patterns[1])?;
            Ok([first, second])
        })
        .map_err(|e| format!("cannot start a thread ({e})"))?;
    opened.join().map_err(|_| "opening the scene panicked".to_owned())?
}

/// Gives `sim` roller pattern `p` at its |ω| (`none`: the rotation stopped first).
pub fn set_pattern(sim: &mut dyn LiveSim, p: Pattern) -> Result<(), String> {
    if p == Pattern::None {
        sim.apply(&SimCommand::SetOmegaRadS(0.0))?;
    }
    sim.apply(&SimCommand::SetPattern(p))
}

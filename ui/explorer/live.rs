//! The boundary between the explorer and a simulation: the [`LiveSim`] trait the explorer
//! drives, the [`Snapshot`] it draws, the [`SimCommand`]s it sends, and the [`Opener`] that
//! turns a [`SceneSource`] into a running simulation.
//!
//! The real spreading run implements [`LiveSim`]; [`super::synthetic`] is a
//! stand-in for development and tests. Sign convention (SPEC §1): forward-rotating is
//! ω_y > 0 (the bottom surface moves against the travel direction, as a wheel rolling on the
//! substrate), counter-rotating is ω_y < 0, non-rotating is ω_y = 0.

use std::path::PathBuf;
use std::time::Duration;

use spreadscope::render::RenderFrame;

/// What the explorer drives. Implemented by the real spreading run and by the synthetic
/// stand-in.
pub trait LiveSim: Send + 'static {
    /// Advance the simulation for about `budget` of wall time (a few ms), in whole steps;
    /// at least one step, so `advance(Duration::ZERO)` is the explorer's single step.
    /// Returning well before the budget (under a quarter of it) tells the explorer there
    /// was nothing to do (e.g. the pass is done): it then idles the slice out and
    /// publishes no new snapshot.
    fn advance(&mut self, budget: Duration) -> Result<(), String>;
    /// A snapshot of the current state for drawing and the stats panel.
    fn snapshot(&self) -> Snapshot;
    /// Apply a command from the UI (pattern, speeds); Err(message) if refused (e.g. `none`
    /// with |ω| > 0).
    fn apply(&mut self, cmd: &SimCommand) -> Result<(), String>;
    /// The scene's shortcuts and what each costs in error, one line each (shown in the UI).
    fn shortcuts(&self) -> Vec<String>;
}

/// One published state of a simulation: what to draw and the numbers of the stats panel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// The frame the renderer draws (SI metres, world frame).
    pub frame: RenderFrame,
    /// The numbers shown in the stats panel and plotted over time.
    pub stats: SimStats,
}

/// The numbers of one snapshot, SI units unless the name says otherwise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimStats {
    /// Simulated time, seconds.
    pub time_s: f64,
    /// Time steps taken since the scene was opened.
    pub steps: u64,
    /// Elements (spheres and fibre elements).
    pub elements: usize,
    /// Element–element contacts.
    pub contacts: usize,
    /// `"settling"`, `"spreading"` or `"done"`.
    pub stage: String,
    /// x of the roller axis, metres.
    pub roller_x_m: f64,
    /// Translation velocity of the roller along +x, m/s.
    pub roller_v_m_s: f64,
    /// Angular velocity of the roller about +y, rad/s (> 0 forward-rotating, SPEC §1).
    pub roller_omega_y_rad_s: f64,
    /// Packing density of the bed laid so far (Eq. 8, a fraction).
    pub packing_density: f64,
    /// Mean coordination number in the region of interest.
    pub coordination: f64,
    /// Mass flow under the roller, mg/s.
    pub mass_flow_mg_s: f64,
    /// Kinetic energy of the powder, joules.
    pub kinetic_energy_j: f64,
}

/// The roller's rotation pattern (SPEC §1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Pattern {
    /// ω_y > 0: the bottom surface moves against the travel direction, as a wheel rolling on
    /// the substrate (the paper's proposal).
    #[default]
    Forward,
    /// ω_y < 0: the bottom surface moves with the travel direction (the usual roller).
    Counter,
    /// ω_y = 0.
    None,
}

impl Pattern {
    /// All patterns, in the order the UI lists them.
    pub const ALL: [Pattern; 3] = [Pattern::Forward, Pattern::Counter, Pattern::None];

    /// The scene-file spelling: `forward`, `counter`, `none`.
    pub fn name(&self) -> &'static str {
        match self {
            Pattern::Forward => "forward",
            Pattern::Counter => "counter",
            Pattern::None => "none",
        }
    }

    /// The sign of ω_y this pattern gives a speed |ω| (+1, −1 or 0).
    pub fn sign(&self) -> f64 {
        match self {
            Pattern::Forward => 1.0,
            Pattern::Counter => -1.0,
            Pattern::None => 0.0,
        }
    }

    /// The pattern of a signed ω_y (0 is non-rotating).
    pub fn of_omega_y(omega_y_rad_s: f64) -> Pattern {
        if omega_y_rad_s > 0.0 {
            Pattern::Forward
        } else if omega_y_rad_s < 0.0 {
            Pattern::Counter
        } else {
            Pattern::None
        }
    }
}

/// A command from the UI to the simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum SimCommand {
    /// Set the rotation pattern (keeps |ω|; `None` is refused while |ω| > 0).
    SetPattern(Pattern),
    /// Set the roller's translation speed, mm/s (≥ 0).
    SetSpeedMmS(f64),
    /// Set the roller's rotation speed |ω| ≥ 0, rad/s; the pattern gives the sign.
    SetOmegaRadS(f64),
}

/// Opens a scene: a preset name, a scene file, or a saved state; returns the live simulation.
pub type Opener = Box<dyn Fn(&SceneSource) -> Result<Box<dyn LiveSim>, String> + Send + Sync>;

/// Where a scene comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SceneSource {
    /// A built-in preset by name (`default`, `quick`, `paper`, …).
    Preset(String),
    /// A scene file.
    File(PathBuf),
    /// A saved state (a settled pile written by `spreadscope run --save-state`).
    State(PathBuf),
}

impl SceneSource {
    /// A short description for the UI: `preset quick`, `file a.toml`, `state pile.bin`.
    pub fn label(&self) -> String {
        match self {
            SceneSource::Preset(name) => format!("preset {name}"),
            SceneSource::File(p) => format!("file {}", p.display()),
            SceneSource::State(p) => format!("state {}", p.display()),
        }
    }
}

impl Default for SceneSource {
    /// The `default` preset (what `spreadscope` with no arguments opens).
    fn default() -> Self {
        SceneSource::Preset("default".to_owned())
    }
}

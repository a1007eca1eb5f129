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
    /// A second simulation in exactly this state, bit for bit, with its own pool: stepped
    /// alike the two stay identical (compare mode, fork). Err(message) if it cannot be
    /// copied.
    fn fork(&self) -> Result<Box<dyn LiveSim>, String>;
    /// A digest of the whole evolving state (equal digests: bit-identical states), for
    /// tests and scripts; `None` where the simulation has none.
    #[allow(dead_code)] // read by tests/explorer.rs, not by the CLI
    fn state_digest(&self) -> Option<String> {
        None
    }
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
    /// Packing density of the bed laid so far (Eq. 8, a fraction); NaN while the bed is
    /// too short to measure (the roller behind `packing_from_x_m`).
    pub packing_density: f64,
    /// The roller x from which the packing density is measured, metres.
    pub packing_from_x_m: f64,
    /// Mean coordination number in the region of interest.
    pub coordination: f64,
    /// Mass flow under the roller, mg/s.
    pub mass_flow_mg_s: f64,
    /// Kinetic energy of the powder, joules.
    pub kinetic_energy_j: f64,
}

/// The roller's rotation pattern (SPEC §1): the scene's own type.
pub use spreadscope::scene::Pattern;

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

//! The explorer's simulation: a [`SpreadRun`] behind the explorer's `LiveSim` boundary, and
//! the opener that turns a preset, a scene file or a saved pile into one.

use crate::explorer::live::{LiveSim, Opener, SceneSource, SimCommand, SimStats, Snapshot};
use spreadscope::scene::{presets, Scene};
use spreadscope::spread::{PileState, SpreadRun, Stage};
use std::time::{Duration, Instant};

/// The settled pile of the `default` preset, shipped so the explorer starts spreading at once.
pub const DEFAULT_PILE: &str = include_str!("assets/default_pile.json");

/// A spreading run driven by the explorer.
pub struct LiveSpread {
    run: SpreadRun,
    shortcuts: Vec<String>,
    threads: usize,
}

impl LiveSpread {
    /// Wraps a run (`threads`: the pool a fork of it gets).
    pub fn new(run: SpreadRun, threads: usize) -> LiveSpread {
        let shortcuts = shortcuts_of(&run.scene);
        LiveSpread {
            run,
            shortcuts,
            threads,
        }
    }
}

/// The committed speed-against-error report (`spreadscope accuracy`; README has the command).
pub const ACCURACY_CSV: &str = include_str!("assets/accuracy.csv");

/// What a scene leaves out and what each shortcut costs in error, from the committed
/// accuracy report (SPEC §6), plus the substrate model.
pub fn shortcuts_of(s: &Scene) -> Vec<String> {
    let mut out = spreadscope::verify::accuracy::shortcut_costs(s, ACCURACY_CSV);
    out.push(format!(
        "substrate: {} ({}× the species' friction)",
        s.substrate.kind, s.substrate.friction_factor
    ));
    out
}

impl LiveSim for LiveSpread {
    fn advance(&mut self, budget: Duration) -> Result<(), String> {
        let start = Instant::now();
        loop {
            self.run.advance(25).map_err(|e| e.to_string())?;
            if start.elapsed() >= budget || self.run.stage == Stage::Done {
                return Ok(());
            }
        }
    }

    fn snapshot(&self) -> Snapshot {
        let frame = self.run.render_frame(true);
        let r = self.run.roller();
        let row = self.run.timeseries.last().copied().unwrap_or_default();
        let stats = SimStats {
            time_s: self.run.sim.time_s,
            steps: self.run.steps,
            elements: self.run.sim.elements().len(),
            contacts: frame.contacts.len(),
            stage: self.run.stage.name().to_string(),
            roller_x_m: r.centre_x_m,
            roller_v_m_s: r.velocity_m_s.x,
            roller_omega_y_rad_s: r.omega_y_rad_s,
            // NaN until the bed is long enough to mean something (not drawn).
            packing_density: if self.run.timeseries.is_empty() {
                f64::NAN
            } else {
                row.packing_density
            },
            packing_from_x_m: self.run.packing_reported_from_x_m(),
            coordination: row.coordination,
            mass_flow_mg_s: row.mass_flow_kg_s * 1e6,
            kinetic_energy_j: row.kinetic_energy_j,
        };
        Snapshot { frame, stats }
    }

    fn apply(&mut self, cmd: &SimCommand) -> Result<(), String> {
        let r = &self.run.scene.roller;
        let mut pattern = r.pattern;
        let (mut speed, mut magnitude) = (r.speed_mm_s, r.omega_rad_s);
        match cmd {
            SimCommand::SetSpeedMmS(v) => speed = *v,
            SimCommand::SetOmegaRadS(w) => magnitude = *w,
            SimCommand::SetPattern(p) => pattern = *p,
        }
        self.run
            .set_roller_motion(speed, pattern, magnitude)
            .map_err(|e| e.to_string())
    }

    fn shortcuts(&self) -> Vec<String> {
        self.shortcuts.clone()
    }

    fn fork(&self) -> Result<Box<dyn LiveSim>, String> {
        let run = self.run.fork(self.threads).map_err(|e| e.to_string())?;
        Ok(Box::new(LiveSpread {
            run,
            shortcuts: self.shortcuts.clone(),
            threads: self.threads,
        }))
    }

    fn state_digest(&self) -> Option<String> {
        self.run.state_sha256().ok()
    }
}

/// Opens scenes for the explorer with `threads` simulation threads.
pub fn opener(threads: usize) -> Opener {
    Box::new(move |source: &SceneSource| -> Result<Box<dyn LiveSim>, String> {
        let run = match source {
            SceneSource::Preset(name) if name == "default" => {
                let pile: PileState =
                    serde_json::from_str(DEFAULT_PILE).map_err(|e| format!("shipped default pile: {e}"))?;
                SpreadRun::from_state(presets::default_scene(), pile, threads)
            }
            SceneSource::Preset(name) => presets::preset(name).and_then(|s| SpreadRun::generate(s, threads)),
            SceneSource::File(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
                Scene::from_toml_named(&text, &path.display().to_string()).and_then(|s| SpreadRun::generate(s, threads))
            }
            SceneSource::State(path) => {
                let pile = PileState::load_as(path, "--state").map_err(|e| e.to_string())?;
                let scene = presets::preset(&pile.scene).unwrap_or_else(|_| presets::default_scene());
                SpreadRun::from_state(scene, pile, threads)
            }
        }
        .map_err(|e| e.to_string())?;
        Ok(Box::new(LiveSpread::new(run, threads)))
    })
}

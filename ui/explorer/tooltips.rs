//! The one-line tooltips of the explorer's controls: what each does physically, in the words
//! of SPEC §1 (they are read aloud in teaching demos, so they say what happens to the
//! powder, not which widget does what).

use spreadscope::render::{ColorMode, ViewPreset};

use super::live::Pattern;

/// The tooltip of a rotation pattern.
pub fn pattern(p: Pattern) -> &'static str {
    match p {
        Pattern::Forward => {
            "Forward-rotating (ω_y > 0): the roller's bottom surface moves against the travel direction, \
             as a wheel rolling on the substrate (the paper's proposal)."
        }
        Pattern::Counter => {
            "Counter-rotating (ω_y < 0): the bottom surface moves with the travel direction, \
             throwing powder ahead of the roller (the usual roller)."
        }
        Pattern::None => "Non-rotating (ω_y = 0): the roller slides over the powder without turning, like a blade.",
    }
}

/// Translation speed.
pub const SPEED: &str =
    "Translation speed v of the roller along +x, the spreading direction: how fast the layer is laid (mm/s).";
/// Rotation speed.
pub const OMEGA: &str = "Rotation speed |ω| about the roller's axis, in multiples of π rad/s; the pattern gives \
     the sense. Surface speed = |ω|·R_r: 4.8π rad/s is 75 mm/s on the 5 mm roller.";
/// Pause / resume.
pub const PAUSE: &str = "Freeze simulated time (the picture stays; controls still reach the simulation).";
/// Resume.
pub const RESUME: &str = "Let simulated time run again.";
/// Single step.
pub const STEP: &str = "Advance the paused simulation by one slice of time steps (at least one step).";
/// Reset.
pub const RESET: &str = "Start the scene again from its initial pile (the same scene source, re-opened).";
/// Teaching marks.
pub const TEACHING_MARKS: &str = "Arrows at the roller's lowest line: its travel (v, along +x) and the velocity of its surface there relative to its axis (−R ω_y: against the travel for forward rotation), and a curved arrow for its sense of rotation.";
/// Fork into compare mode.
pub const FORK: &str = "Copy the running simulation, bit for bit, at this step: the copy goes on below with the other roller pattern (same v and |ω|), so both meet the same powder from here.";
/// End compare mode.
pub const END_COMPARE: &str = "Stop the lower simulation and show the upper one alone.";
/// Preset scenes.
pub const PRESET: &str = "Open a built-in scene: a pile generated, settled and then spread by the roller.";
/// Scene file.
pub const SCENE_FILE: &str = "Open a scene file (TOML: powder, roller, domain, materials), as `spreadscope run` takes.";
/// Saved state.
pub const STATE_FILE: &str =
    "Open a settled pile saved by `spreadscope run --save-state`, to spread the same pile with another pattern.";
/// Colour mode.
pub fn color_mode(m: ColorMode) -> &'static str {
    match m {
        ColorMode::Species => "Colour by material: PA12 spheres ivory, carbon-fibre elements charcoal, substrate grey-blue.",
        ColorMode::Speed => "Colour by particle speed |v| (mm/s): where the roller sets powder in motion.",
        ColorMode::Ux => {
            "Colour by velocity along the spreading direction u_x (mm/s): red moves with the roller, blue against it."
        }
        ColorMode::Height => "Colour by height z of the particle centre (µm): the bed's surface profile, as the paper's Fig. 4.",
        ColorMode::Coordination => {
            "Colour by coordination number (contacts per particle): how densely each particle is held by its neighbours."
        }
    }
}
/// Force network toggle.
pub const FORCES: &str = "Draw the contact-force network: a line between the centres of every pair of particles \
     in contact, darker and wider for stronger contacts.";
/// Force threshold.
pub const FORCE_THRESHOLD: &str =
    "Hide contacts weaker than this force, leaving the strong chains that carry the roller's load.";
/// Camera presets.
pub fn view(p: ViewPreset) -> &'static str {
    match p {
        ViewPreset::Side => "Look along the roller's axis at the whole domain (the paper's Fig. 2b).",
        ViewPreset::Top => "Look down on the bed: the laid layer and its gaps (the paper's Fig. 4).",
        ViewPreset::Gap => "Close-up of the gap under the roller, following it: where the layer is formed (Fig. 6).",
        ViewPreset::Pass => {
            "Side view following the roller: its gap and the powder in front of it (the pile it is about to meet, then the heap)."
        }
        ViewPreset::Iso => "A perspective view from the front left, above.",
    }
}
/// The free orbit camera.
pub const FREE_CAMERA: &str =
    "Free camera: drag in the view to orbit, right- or middle-drag to pan, scroll to zoom; it stays where you leave it.";
/// Screenshot button.
pub const SCREENSHOT: &str =
    "Save the window as drawn (controls, plots and the 3D view) as a PNG in the working folder.";

//! [`ViewOptions`]: how to draw a frame (camera, colour mode and range, force overlay,
//! scenery, legend), and [`CameraChoice`].

use crate::render::camera::Camera;
use crate::render::color_mode::{ColorMode, ColorRange};
use crate::render::error::RenderError;
use crate::render::orbit::OrbitCamera;
use crate::render::presets::ViewPreset;

/// Which camera to draw with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraChoice {
    /// A preset, framed for each frame (see [`crate::render::camera_for`]).
    Preset(ViewPreset),
    /// A free orbit camera (the explorer's).
    Orbit(OrbitCamera),
    /// A fixed camera.
    Fixed(Camera),
}

impl Default for CameraChoice {
    /// The gap close-up.
    fn default() -> Self {
        CameraChoice::Preset(ViewPreset::Gap)
    }
}

/// How to draw a frame. `Default` gives the gap view coloured by species, forces off,
/// substrate, domain and roller on, legend on.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// The camera.
    pub camera: CameraChoice,
    /// What the element colours show.
    pub color_mode: ColorMode,
    /// Explicit colour range in the mode's SI unit (m/s, m, contacts); `None` = auto from
    /// the data (see [`ColorMode::auto_range`]); the legend says which.
    pub color_range: Option<ColorRange>,
    /// Draw the contact-force network on top of the elements.
    pub show_forces: bool,
    /// Contacts with |F| below this (newtons) are not drawn (default 0: all).
    pub force_threshold_n: f32,
    /// Explicit force colour/width range in newtons; `None` = from 0 (or from the threshold,
    /// when one is set) to the strongest drawn contact.
    pub force_range_n: Option<ColorRange>,
    /// Width in pixels of the weakest drawn contact (default 1).
    pub force_min_width_px: f32,
    /// Width in pixels of the strongest drawn contact (default 5).
    pub force_max_width_px: f32,
    /// Fades the elements towards the background, 0 (none) to 1 (invisible); useful under
    /// the force overlay (default 0).
    pub particle_fade: f32,
    /// Draw the substrate (a slab below z = 0 with a subtle checkerboard).
    pub show_substrate: bool,
    /// Draw the domain's footprint and periodic boundaries (lines at y = 0 and y = width).
    pub show_domain: bool,
    /// Draw the roller (when the frame has one).
    pub show_roller: bool,
    /// Label the PNG with a colour-bar legend (numbers and units, drawn on the CPU by
    /// [`crate::render::Offscreen`]); an explorer drawing its own labels ignores it.
    pub legend: bool,
    /// Background colour, sRGB.
    pub background_srgb: [u8; 3],
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            camera: CameraChoice::default(),
            color_mode: ColorMode::Species,
            color_range: None,
            show_forces: false,
            force_threshold_n: 0.0,
            force_range_n: None,
            force_min_width_px: 1.0,
            force_max_width_px: 5.0,
            particle_fade: 0.0,
            show_substrate: true,
            show_domain: true,
            show_roller: true,
            legend: true,
            background_srgb: [242, 244, 247],
        }
    }
}

impl ViewOptions {
    /// Options for a preset view in a colour mode, everything else default.
    pub fn preset(preset: ViewPreset, color_mode: ColorMode) -> Self {
        Self {
            camera: CameraChoice::Preset(preset),
            color_mode,
            ..Self::default()
        }
    }

    /// Checks every numeric option; names the field and the allowed range.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |field, value: f32, allowed| RenderError::InvalidOption {
            field,
            value: value.to_string(),
            allowed,
        };
        if !(self.force_threshold_n.is_finite() && self.force_threshold_n >= 0.0) {
            return Err(bad(
                "force_threshold_n",
                self.force_threshold_n,
                "a finite force >= 0 N",
            ));
        }
        for (field, w) in [
            ("force_min_width_px", self.force_min_width_px),
            ("force_max_width_px", self.force_max_width_px),
        ] {
            if !(w.is_finite() && (0.0..=64.0).contains(&w)) {
                return Err(bad(field, w, "0 to 64 pixels"));
            }
        }
        if !(0.0..=1.0).contains(&self.particle_fade) {
            return Err(bad("particle_fade", self.particle_fade, "0 to 1"));
        }
        for (field, range) in [("color_range", self.color_range), ("force_range_n", self.force_range_n)] {
            if let Some(r) = range {
                if !r.is_valid() {
                    return Err(RenderError::InvalidOption {
                        field,
                        value: format!("{}..{}", r.min, r.max),
                        allowed: "finite ends with min < max",
                    });
                }
            }
        }
        Ok(())
    }
}

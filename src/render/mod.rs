//! The renderer: instanced sphere impostors, the roller, the substrate, the periodic domain
//! and the contact-force network, drawn with wgpu into any `&wgpu::TextureView`, so the
//! explorer's window and offscreen PNGs share one path. It imports neither winit nor egui
//! and depends on nothing else in the crate: it draws plain [`RenderFrame`] data.
//!
//! - [`Renderer`]: `new(&Device, &Queue, format)`, `prepare(.., &RenderFrame, &ViewOptions,
//!   (w, h))`, `render(&mut CommandEncoder, &TextureView)`.
//! - [`Offscreen`], [`render_to_image`], [`save_png`]: headless pictures with legends.
//! - [`camera_for`], [`ViewPreset`], [`OrbitCamera`], [`world_to_pixel`]: cameras.
//! - [`synthetic`] and [`lattice`]: deterministic frames for tests and [`bench_frames`].
//! - [`golden`]: golden-image comparison for tests.
//!
//! Precision: the camera target, snapped to a 1 mm grid, is subtracted from every position
//! in f64 on the CPU before the f32 upload; depth is reversed (1 near, 0 far).

mod bench;
mod bounds;
mod camera;
mod color_mode;
mod colormap;
mod compare;
mod error;
mod frame;
mod globals;
pub mod golden;
mod gpu_types;
mod heightmap;
mod instances;
mod lattice;
mod legend;
mod legend_draw;
mod offscreen;
mod options;
mod orbit;
mod pipelines;
mod presets;
mod renderer;
mod scenery;
pub mod shaders;
pub mod synthetic;
mod text;
mod upload;

pub use bench::{bench_frames, BenchResult};
pub use bounds::{element_bounds, roller_bounds, scene_bounds, Aabb};
pub use camera::{projected_radius_px, world_to_pixel, Camera, Projection};
pub use color_mode::{ColorMode, ColorRange, CARBON_FIBRE_SRGB, FROZEN_SRGB, PA12_SRGB};
pub use colormap::ColorMap;
pub use compare::{pattern_sentence, roller_caption, stack_views, SEPARATOR_PX};
pub use error::RenderError;
pub use frame::{ContactSegment, DomainBox, ElementData, RenderFrame, RollerPose, Species};
pub use lattice::lattice;
pub use legend::{force_unit, format_value, ColorBar, Legend, RangeSource};
pub use legend_draw::{draw_legends, LegendPanel, PixelRect};
pub use offscreen::{padded_row_bytes, render_to_image, save_png, FrameTimings, Offscreen, Rendered, OFFSCREEN_FORMAT};
pub use options::{CameraChoice, ViewOptions};
pub use orbit::{OrbitCamera, ORBIT_RAD_PER_PX};
pub use presets::{
    camera_for, orbit_for, ViewPreset, GAP_X_FROM_M, GAP_X_TO_M, GAP_Z_BELOW_M, GAP_Z_TO_M, ISO_FOV_Y_RAD,
};
pub use renderer::{PrepareStats, Renderer, ORIGIN_SNAP_M};
pub use scenery::{nice_step, substrate_thickness_m, PERIODIC_LINE_SRGB};
pub use text::TextPainter;

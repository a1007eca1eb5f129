//! [`bench_frames`]: times prepare + render + read-back of synthetic lattice frames on the
//! offscreen device, so the CLI can offer a renderer benchmark.

use std::time::Instant;

use crate::render::color_mode::ColorMode;
use crate::render::error::RenderError;
use crate::render::lattice::lattice;
use crate::render::offscreen::Offscreen;
use crate::render::options::ViewOptions;
use crate::render::presets::ViewPreset;

/// What one benchmark run measured (times in seconds, means over the timed frames).
#[derive(Clone, Debug, PartialEq)]
pub struct BenchResult {
    /// The adapter, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)".
    pub adapter: String,
    /// Elements per frame.
    pub n_elements: usize,
    /// Contact segments drawn per frame (0 without the overlay).
    pub n_contacts: usize,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Timed frames (after one untimed warm-up frame).
    pub frames: u32,
    /// The warm-up frame (buffer creation, first pipeline use).
    pub first_frame_s: f64,
    /// Mean `prepare` (CPU instance build + upload).
    pub prepare_s: f64,
    /// Mean render + GPU wait + read-back.
    pub render_readback_s: f64,
    /// Mean whole frame.
    pub frame_s: f64,
}

impl BenchResult {
    /// Frames per second of the mean frame.
    pub fn fps(&self) -> f64 {
        if self.frame_s > 0.0 {
            1.0 / self.frame_s
        } else {
            0.0
        }
    }

    /// One human-readable line.
    pub fn summary(&self) -> String {
        format!(
            "{} elements, {} contacts drawn, {}x{}: frame {:.1} ms (prepare {:.1} ms, \
             render+readback {:.1} ms), {:.1} fps, first frame {:.1} ms [{}]",
            self.n_elements,
            self.n_contacts,
            self.width,
            self.height,
            self.frame_s * 1e3,
            self.prepare_s * 1e3,
            self.render_readback_s * 1e3,
            self.fps(),
            self.first_frame_s * 1e3,
            self.adapter
        )
    }
}

/// Renders `frames` frames of an `n_elements` lattice (iso view, coloured by speed, legend
/// off; with `with_forces` about 3 contacts per element are all drawn) at `width` ×
/// `height`. Two frames whose positions differ are alternated, so every frame uploads.
pub fn bench_frames(
    n_elements: usize,
    width: u32,
    height: u32,
    with_forces: bool,
    frames: u32,
) -> Result<BenchResult, RenderError> {
    let mut offscreen = Offscreen::new()?;
    let a = lattice(n_elements, 1, with_forces);
    let mut b = a.clone();
    for p in &mut b.elements.position_m {
        p[0] += 1e-6;
    }
    let opts = ViewOptions {
        show_forces: with_forces,
        legend: false,
        ..ViewOptions::preset(ViewPreset::Iso, ColorMode::Speed)
    };
    let start = Instant::now();
    let first = offscreen.render(&b, &opts, width, height)?;
    let first_frame_s = start.elapsed().as_secs_f64();
    let (mut prepare, mut render) = (0.0, 0.0);
    let start = Instant::now();
    for k in 0..frames {
        let frame = if k % 2 == 0 { &a } else { &b };
        let r = offscreen.render(frame, &opts, width, height)?;
        prepare += r.timings.prepare_s;
        render += r.timings.render_readback_s;
    }
    let n = f64::from(frames.max(1));
    Ok(BenchResult {
        adapter: format!(
            "{} ({:?})",
            offscreen.adapter_info().name,
            offscreen.adapter_info().backend
        ),
        n_elements,
        n_contacts: first.stats.contacts as usize,
        width,
        height,
        frames,
        first_frame_s,
        prepare_s: prepare / n,
        render_readback_s: render / n,
        frame_s: start.elapsed().as_secs_f64() / n,
    })
}

//! [`WindowState`]: the window, its GPU, egui's context, input state and renderer, and the
//! 3D [`Viewport`]; [`WindowState::draw`] records and presents one frame: the 3D view into
//! its texture (when it changed), then egui over the whole surface, and for a screenshot the
//! same egui pass into an offscreen copy that is read back (the window as drawn).

use std::sync::Arc;
use std::time::Instant;

use spreadscope::render::{RenderFrame, ViewOptions};
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::error::ExplorerError;
use super::gpu::{Capture, Gpu};
use super::viewport::Viewport;

/// The colour the egui pass clears to (the light theme's panel grey; only visible before the
/// first 3D frame).
const CLEAR: wgpu::Color = wgpu::Color {
    r: 0.93,
    g: 0.93,
    b: 0.93,
    a: 1.0,
};

/// The window and everything drawn into it.
pub struct WindowState {
    /// The window.
    pub window: Arc<Window>,
    /// Its GPU.
    pub gpu: Gpu,
    /// egui's context (cheap to clone).
    pub egui_ctx: egui::Context,
    /// egui's winit input state.
    pub egui_state: egui_winit::State,
    /// egui's wgpu renderer.
    pub egui_renderer: egui_wgpu::Renderer,
    /// The 3D view.
    pub viewport: Viewport,
    /// Wall seconds spent in the stages of [`WindowState::draw`], summed over frames:
    /// acquire, 3D prepare + record, egui tessellate + upload + record, submit, present.
    pub stage_s: [f64; 5],
}

impl WindowState {
    /// Opens a window of `size` logical pixels with its GPU and egui.
    pub fn open(event_loop: &ActiveEventLoop, size: [u32; 2], verbose: bool) -> Result<Self, ExplorerError> {
        let attrs = Window::default_attributes()
            .with_title("spreadscope explorer")
            .with_inner_size(winit::dpi::LogicalSize::new(f64::from(size[0]), f64::from(size[1])));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| ExplorerError::WindowSystem(format!("cannot create the window ({e})")))?,
        );
        let gpu = Gpu::new(Arc::clone(&window), event_loop.owned_display_handle())?;
        if verbose {
            let i = &gpu.adapter_info;
            eprintln!(
                "explorer: adapter {} ({:?}, {}), surface {:?} {:?}",
                i.name, i.backend, i.driver_info, gpu.config.format, gpu.config.present_mode
            );
        }
        let egui_ctx = egui::Context::default();
        egui_ctx.set_visuals(egui::Visuals::light());
        let max_side = gpu.device.limits().max_texture_dimension_2d as usize;
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            event_loop,
            Some(window.scale_factor() as f32),
            None,
            Some(max_side),
        );
        let options = egui_wgpu::RendererOptions::default();
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, gpu.config.format, options);
        let viewport = Viewport::new(&gpu.device, &gpu.queue);
        Ok(Self {
            window,
            gpu,
            egui_ctx,
            egui_state,
            egui_renderer,
            viewport,
            stage_s: [0.0; 5],
        })
    }

    /// Draws and presents one frame from egui's `output`, the 3D `frame` (snapshot number
    /// `sequence`) seen with `opts`. With `capture`, also returns the frame as drawn.
    /// `Ok(None)`: the surface skipped this frame (try again next one).
    pub fn draw(
        &mut self,
        mut output: egui::FullOutput,
        frame: &RenderFrame,
        sequence: u64,
        opts: &ViewOptions,
        capture: bool,
    ) -> Result<Option<Option<Result<image::RgbaImage, String>>>, ExplorerError> {
        let mut clock = Instant::now();
        let mut lap = |stage: &mut f64| {
            let now = Instant::now();
            *stage += (now - clock).as_secs_f64();
            clock = now;
        };
        let acquired = self.gpu.acquire();
        lap(&mut self.stage_s[0]);
        let Some(surface) = acquired else {
            // egui's texture changes must still be applied, or they are lost.
            self.apply_textures(&mut output);
            for id in output.textures_delta.free.drain() {
                self.egui_renderer.free_texture(&id);
            }
            return Ok(None);
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("explorer frame"),
        });
        self.viewport
            .render(device, queue, &mut self.egui_renderer, &mut encoder, frame, sequence, opts)
            .map_err(ExplorerError::Gpu)?;
        lap(&mut self.stage_s[1]);
        self.apply_textures(&mut output);
        let ppp = output.pixels_per_point;
        let primitives = self.egui_ctx.tessellate(std::mem::take(&mut output.shapes), ppp);
        let config = &self.gpu.config;
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [config.width, config.height],
            pixels_per_point: ppp,
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let extra = self
            .egui_renderer
            .update_buffers(device, queue, &mut encoder, &primitives, &screen);
        let view = surface.texture.create_view(&wgpu::TextureViewDescriptor::default());
        egui_pass(&mut encoder, &view, &self.egui_renderer, &primitives, &screen);
        let copy = capture.then(|| {
            let c = Capture::new(device, config);
            egui_pass(&mut encoder, &c.view, &self.egui_renderer, &primitives, &screen);
            c.copy(&mut encoder);
            c
        });
        lap(&mut self.stage_s[2]);
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        lap(&mut self.stage_s[3]);
        self.window.pre_present_notify();
        queue.present(surface);
        lap(&mut self.stage_s[4]);
        for id in output.textures_delta.free.drain() {
            self.egui_renderer.free_texture(&id);
        }
        let captured = copy.map(|c| c.read(device));
        if let Some(e) = self.gpu.take_error() {
            return Err(ExplorerError::Gpu(e));
        }
        Ok(Some(captured))
    }

    /// Uploads egui's new and changed textures (its font atlas, mostly).
    fn apply_textures(&mut self, output: &mut egui::FullOutput) {
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        for (id, deltas) in output.textures_delta.set.drain() {
            for delta in deltas {
                self.egui_renderer.update_texture(device, queue, id, &delta);
            }
        }
    }
}

/// One egui pass over `target`, cleared first.
fn egui_pass(
    encoder: &mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    renderer: &egui_wgpu::Renderer,
    primitives: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let mut pass = encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("explorer egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(CLEAR),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
        .forget_lifetime();
    renderer.render(&mut pass, primitives, screen);
}

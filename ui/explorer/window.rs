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
use super::viewport::{Composite, Viewport};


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
        // Dithering costs a CPU rasterizer time per pixel and changes pixels frame to frame.
        let options = egui_wgpu::RendererOptions {
            dithering: false,
            ..egui_wgpu::RendererOptions::default()
        };
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, gpu.config.format, options);
        let composite = if gpu.surface_takes_copies() {
            Composite::Copy(gpu.config.format)
        } else {
            Composite::Image
        };
        let viewport = Viewport::new(&gpu.device, &gpu.queue, composite);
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
        let clear = clear_color(self.egui_ctx.global_style().visuals.panel_fill, config.format);
        let pass = Pass {
            primitives: &primitives,
            screen: &screen,
            clear,
        };
        let view = surface.texture.create_view(&wgpu::TextureViewDescriptor::default());
        self.compose(&mut encoder, &surface.texture, &view, &pass);
        let copy = capture.then(|| {
            let c = Capture::new(device, config);
            self.compose(&mut encoder, &c.texture, &c.view, &pass);
            c.copy(&mut encoder);
            c
        });
        lap(&mut self.stage_s[2]);
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        if std::env::var_os("TEMP_WAIT").is_some() { let _ = device.poll(wgpu::PollType::wait_indefinitely()); }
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

    /// Composes one target: the 3D view, then egui over it.
    fn compose(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture, view: &wgpu::TextureView, pass: &Pass<'_>) {
        match self.viewport.composite() {
            Composite::Copy(_) => {
                // The panels have no fill: the clear is their background.
                drop(begin(encoder, view, wgpu::LoadOp::Clear(pass.clear)));
                self.viewport.composite_into(encoder, texture);
                let mut rp = begin(encoder, view, wgpu::LoadOp::Load);
                self.egui_renderer.render(&mut rp, pass.primitives, pass.screen);
            }
            Composite::Image => {
                let mut rp = begin(encoder, view, wgpu::LoadOp::Clear(pass.clear));
                self.egui_renderer.render(&mut rp, pass.primitives, pass.screen);
            }
        }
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

/// What the egui pass draws.
struct Pass<'a> {
    primitives: &'a [egui::ClippedPrimitive],
    screen: &'a egui_wgpu::ScreenDescriptor,
    clear: wgpu::Color,
}

/// A colour pass over `target` (no depth).
fn begin(encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView, load: wgpu::LoadOp<wgpu::Color>) -> wgpu::RenderPass<'static> {
    encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("explorer egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
        .forget_lifetime()
}

/// An egui colour as the clear value of a target of `format` (linear for sRGB formats).
fn clear_color(c: egui::Color32, format: wgpu::TextureFormat) -> wgpu::Color {
    let ch = |v: u8| {
        let x = f64::from(v) / 255.0;
        if !format.is_srgb() {
            x
        } else if x <= 0.04045 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        }
    };
    wgpu::Color {
        r: ch(c.r()),
        g: ch(c.g()),
        b: ch(c.b()),
        a: 1.0,
    }
}

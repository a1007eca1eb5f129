//! [`WindowState`]: the window, its GPU, egui's context, input state and renderers, and
//! the 3D [`Viewport`]; [`WindowState::draw`] records and presents one frame (the 3D view
//! into its texture when it changed, then the composition of [`super::compose`]), and for
//! a screenshot composes the same frame into an offscreen copy that is read back (the
//! window as drawn).

use std::sync::Arc;
use std::time::Instant;

use spreadscope::render::{RenderFrame, ViewOptions};
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::compose::{clear_color, split, Layers, Prepared};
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
    /// egui's wgpu renderers and the cached panel layer.
    pub layers: Layers,
    /// The 3D views: one, or two in compare mode (top first).
    pub viewports: Vec<Viewport>,
    /// Wall seconds spent in the stages of [`WindowState::draw`], summed over frames:
    /// acquire, 3D prepare + record, egui tessellate + upload + record, submit, present.
    pub stage_s: [f64; 5],
    frames: FramePair,
    /// The offscreen frame drawn last time, shown at the start of the next.
    ready: Option<usize>,
    /// The offscreen frame composed last, and a hash of the overlay drawn into it: a frame
    /// whose panels, 3D views and overlay are all unchanged presents it again instead of
    /// composing the same picture (on a CPU adapter composing is most of a frame's cost).
    composed: Option<(usize, Option<u64>)>,
    /// Frames that re-presented the last composed picture.
    pub reused: u64,
}

/// Two offscreen frames of the surface's size and format, drawn into in turn.
#[derive(Default)]
struct FramePair {
    textures: [Option<(wgpu::Texture, wgpu::TextureView)>; 2],
    current: usize,
    shown: u64,
}

impl FramePair {
    /// The frame to draw into now, (re)created at the surface's size.
    fn target(
        &mut self,
        device: &wgpu::Device,
        config: &wgpu::SurfaceConfiguration,
    ) -> Option<&(wgpu::Texture, wgpu::TextureView)> {
        let slot = &mut self.textures[self.current];
        let fits = slot
            .as_ref()
            .is_some_and(|(t, _)| (t.width(), t.height()) == (config.width, config.height));
        if !fits {
            *slot = Some(super::gpu::surface_texture(
                device,
                config,
                "explorer frame",
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::COPY_DST,
            ));
        }
        slot.as_ref()
    }

    /// Hands over the frame just drawn (its index) and turns to the other one.
    fn advance(&mut self) -> usize {
        let drawn = self.current;
        self.current ^= 1;
        drawn
    }

    /// Frame `i` if it still has the surface's size.
    fn texture(&self, i: usize, config: &wgpu::SurfaceConfiguration) -> Option<&wgpu::Texture> {
        self.textures[i]
            .as_ref()
            .map(|(t, _)| t)
            .filter(|t| (t.width(), t.height()) == (config.width, config.height))
    }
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
        let layers = Layers::new(&gpu.device, gpu.config.format);
        let composite = if gpu.surface_takes_copies() {
            Composite::Copy(gpu.config.format)
        } else {
            Composite::Image
        };
        let viewports = vec![Viewport::new(&gpu.device, &gpu.queue, composite)];
        Ok(Self {
            window,
            gpu,
            egui_ctx,
            egui_state,
            layers,
            viewports,
            stage_s: [0.0; 5],
            frames: FramePair::default(),
            ready: None,
            composed: None,
            reused: 0,
        })
    }

    /// `n` views (a new one takes the first one's camera; extra ones are dropped).
    pub fn ensure_viewports(&mut self, n: usize) {
        let n = n.max(1);
        while self.viewports.len() < n {
            let composite = self.viewports[0].composite();
            let mut v = Viewport::new(&self.gpu.device, &self.gpu.queue, composite);
            v.set_camera_state(self.viewports[0].camera_state());
            self.viewports.push(v);
        }
        self.viewports.truncate(n);
    }

    /// The rect (points) the 3D views cover together.
    fn views_rect(&self) -> egui::Rect {
        self.viewports
            .iter()
            .map(Viewport::rect)
            .fold(egui::Rect::NOTHING, |a, b| a.union(b))
    }

    /// Draws one frame from egui's `output`, the 3D `views` (a frame and its snapshot
    /// number, one per viewport) seen with `opts`, and presents; `refresh_panels` redraws the cached panels (input,
    /// animation, new numbers). With `capture`, also returns the frame as drawn.
    /// `Ok(None)`: the surface skipped this frame (try again next one).
    ///
    /// With [`Composite::Copy`] frames are drawn into one of two offscreen frames and shown
    /// one frame later (a copy into the surface): presenting then waits only for the frame
    /// before, whose rasterization overlapped this frame's UI work.
    pub fn draw(
        &mut self,
        mut output: egui::FullOutput,
        views: &[(&RenderFrame, u64)],
        opts: &ViewOptions,
        refresh_panels: bool,
        capture: bool,
    ) -> Result<Option<Option<Result<image::RgbaImage, String>>>, ExplorerError> {
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        // egui's texture changes are applied even when the surface skips the frame.
        self.layers.set_textures(device, queue, &mut output.textures_delta);
        let layered = matches!(self.viewports[0].composite(), Composite::Copy(_));
        let mut surface = None;
        if layered {
            if let Some(i) = self.ready.take() {
                self.show(i);
            }
        } else {
            let t = Instant::now();
            surface = self.gpu.acquire();
            self.stage_s[0] += t.elapsed().as_secs_f64();
            if surface.is_none() {
                self.layers.free_textures(&mut output.textures_delta);
                return Ok(None);
            }
        }
        let t = Instant::now();
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("explorer frame"),
        });
        let mut drawn_3d = false;
        for (viewport, view) in self.viewports.iter_mut().zip(views) {
            drawn_3d |= viewport
                .render((device, queue), &mut self.layers.panels, &mut encoder, *view, opts)
                .map_err(ExplorerError::Gpu)?;
        }
        self.stage_s[1] += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let ppp = output.pixels_per_point;
        let primitives = self.egui_ctx.tessellate(std::mem::take(&mut output.shapes), ppp);
        let config = self.gpu.config.clone();
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [config.width, config.height],
            pixels_per_point: ppp,
        };
        let (panels, overlay) = if layered {
            split(primitives, self.views_rect())
        } else {
            (primitives, Vec::new())
        };
        let redraw = !layered || refresh_panels || capture || self.layers.cache_stale(&config);
        let overlay_hash = hash_primitives(&overlay);
        if layered && !redraw && !drawn_3d {
            if let Some((last, hash)) = self.composed {
                if hash.is_some() && hash == overlay_hash && self.frames.texture(last, &config).is_some() {
                    // The same picture as the last composed one: present that again.
                    self.stage_s[2] += t.elapsed().as_secs_f64();
                    self.ready = Some(last);
                    self.reused += 1;
                    self.layers.free_textures(&mut output.textures_delta);
                    return Ok(Some(None));
                }
            }
        }
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let mut extra = Vec::new();
        if redraw {
            extra.extend(
                self.layers
                    .panels
                    .update_buffers(device, queue, &mut encoder, &panels, &screen),
            );
        }
        extra.extend(
            self.layers
                .overlay
                .update_buffers(device, queue, &mut encoder, &overlay, &screen),
        );
        let prepared = Prepared {
            panels: redraw.then_some(panels.as_slice()),
            overlay: &overlay,
            screen: &screen,
            clear: clear_color(self.egui_ctx.global_style().visuals.panel_fill, config.format),
        };
        if layered && redraw {
            self.layers.draw_cache(device, &config, &mut encoder, &prepared);
        }
        let target = if layered {
            let Some((texture, view)) = self.frames.target(device, &config) else {
                return Err(ExplorerError::Gpu("no offscreen frame".to_owned()));
            };
            (texture.clone(), view.clone())
        } else {
            let Some(s) = &surface else {
                return Ok(None);
            };
            let view = s.texture.create_view(&wgpu::TextureViewDescriptor::default());
            (s.texture.clone(), view)
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        self.layers
            .compose(&mut encoder, (&target.0, &target.1), &self.viewports, &prepared);
        let copy = capture.then(|| {
            let c = Capture::new(device, &config);
            if layered {
                // The offscreen frame is exactly what the window will show.
                encoder.copy_texture_to_texture(target.0.as_image_copy(), c.texture.as_image_copy(), c.extent());
            } else {
                self.layers
                    .compose(&mut encoder, (&c.texture, &c.view), &self.viewports, &prepared);
            }
            c.copy(&mut encoder);
            c
        });
        self.stage_s[2] += t.elapsed().as_secs_f64();
        let t = Instant::now();
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        self.stage_s[3] += t.elapsed().as_secs_f64();
        if let Some(s) = surface {
            let t = Instant::now();
            self.window.pre_present_notify();
            queue.present(s);
            self.stage_s[4] += t.elapsed().as_secs_f64();
        } else {
            let drawn = self.frames.advance();
            self.composed = Some((drawn, overlay_hash));
            if self.frames.shown == 0 {
                // The very first frame is shown at once.
                self.show(drawn);
            } else {
                self.ready = Some(drawn);
            }
        }
        self.layers.free_textures(&mut output.textures_delta);
        let captured = copy.map(|c| c.read(&self.gpu.device));
        if let Some(e) = self.gpu.take_error() {
            return Err(ExplorerError::Gpu(e));
        }
        Ok(Some(captured))
    }

    /// Presents offscreen frame `i`: a copy into the next surface texture (skipped when the
    /// surface has none to give, or `i` no longer matches its size).
    fn show(&mut self, i: usize) {
        let t = Instant::now();
        let acquired = self.gpu.acquire();
        self.stage_s[0] += t.elapsed().as_secs_f64();
        let (Some(surface), Some(texture)) = (acquired, self.frames.texture(i, &self.gpu.config)) else {
            return;
        };
        let t = Instant::now();
        let mut encoder = self.gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("explorer present"),
        });
        let size = wgpu::Extent3d {
            width: texture.width().min(surface.texture.width()),
            height: texture.height().min(surface.texture.height()),
            depth_or_array_layers: 1,
        };
        encoder.copy_texture_to_texture(texture.as_image_copy(), surface.texture.as_image_copy(), size);
        self.gpu.queue.submit([encoder.finish()]);
        self.window.pre_present_notify();
        self.gpu.queue.present(surface);
        self.frames.shown += 1;
        self.stage_s[4] += t.elapsed().as_secs_f64();
    }
}

/// A hash of egui primitives (clip rects, vertices, indices, textures): equal hashes, the
/// same overlay drawn. None where a paint callback may draw anything.
fn hash_primitives(primitives: &[egui::ClippedPrimitive]) -> Option<u64> {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for p in primitives {
        let r = p.clip_rect;
        [r.min.x, r.min.y, r.max.x, r.max.y].map(f32::to_bits).hash(&mut h);
        match &p.primitive {
            egui::epaint::Primitive::Mesh(m) => {
                m.texture_id.hash(&mut h);
                m.indices.hash(&mut h);
                for v in &m.vertices {
                    [v.pos.x, v.pos.y, v.uv.x, v.uv.y].map(f32::to_bits).hash(&mut h);
                    v.color.to_array().hash(&mut h);
                }
            }
            egui::epaint::Primitive::Callback(_) => return None,
        }
    }
    Some(h.finish())
}

#[cfg(test)]
mod tests {
    use super::hash_primitives;

    fn mesh(color: egui::Color32) -> egui::ClippedPrimitive {
        let mut m = egui::Mesh::default();
        m.add_colored_rect(
            egui::Rect::from_min_size(egui::pos2(1.0, 2.0), egui::vec2(3.0, 4.0)),
            color,
        );
        egui::ClippedPrimitive {
            clip_rect: egui::Rect::from_min_size(egui::pos2(0.0, 0.0), egui::vec2(10.0, 10.0)),
            primitive: egui::epaint::Primitive::Mesh(m),
        }
    }

    #[test]
    fn the_overlay_hash_sees_every_change_of_what_is_drawn() {
        let a = [mesh(egui::Color32::RED)];
        assert_eq!(hash_primitives(&a), hash_primitives(&[mesh(egui::Color32::RED)]));
        assert!(hash_primitives(&a).is_some());
        assert_ne!(hash_primitives(&a), hash_primitives(&[mesh(egui::Color32::BLUE)]));
        let mut moved = mesh(egui::Color32::RED);
        if let egui::epaint::Primitive::Mesh(m) = &mut moved.primitive {
            m.vertices[0].pos.x += 0.5;
        }
        assert_ne!(hash_primitives(&a), hash_primitives(&[moved]));
        let mut clipped = mesh(egui::Color32::RED);
        clipped.clip_rect.max.x = 9.0;
        assert_ne!(hash_primitives(&a), hash_primitives(&[clipped]));
        assert_ne!(hash_primitives(&a), hash_primitives(&[]));
    }
}

//! How a frame is put together from the 3D view and egui's primitives.
//!
//! With [`Composite::Copy`] (the surface takes copies) egui's output is split in two:
//! the panels (primitives clipped outside the 3D view) are drawn into a cached layer only
//! when the UI changed (input, an animation, or every [`PANEL_REFRESH`]), and each frame
//! copies that layer into the target, copies the 3D view into its rect and draws the
//! overlay (the legends and messages over the view, tooltips, menus) on top. On a CPU
//! rasterizer egui's text costs about 1 µs a triangle, so redrawing every panel every frame
//! would cost as much as the 3D view. With [`Composite::Image`] egui draws everything,
//! the 3D view included as an image, every frame.

use std::time::Duration;

use super::viewport::{Composite, Viewport};

/// How often the cached panels are redrawn while nothing else asks for it (the numbers and
/// plots in them then update 5 times a second; input redraws them at once).
pub const PANEL_REFRESH: Duration = Duration::from_millis(200);

/// egui's renderers and the cached panel layer.
pub struct Layers {
    /// Draws the panels (and, with [`Composite::Image`], everything).
    pub panels: egui_wgpu::Renderer,
    /// Draws the overlay every frame.
    pub overlay: egui_wgpu::Renderer,
    cache: Option<(wgpu::Texture, wgpu::TextureView)>,
    /// Times the panel layer was redrawn.
    pub refreshes: u64,
}

/// egui's primitives of one frame, ready to draw.
pub struct Prepared<'a> {
    /// Primitives of the cached layer (or all, with [`Composite::Image`]); empty when the
    /// cache is reused.
    pub panels: Option<&'a [egui::ClippedPrimitive]>,
    /// Primitives drawn over the 3D view every frame.
    pub overlay: &'a [egui::ClippedPrimitive],
    /// Window size and scale.
    pub screen: &'a egui_wgpu::ScreenDescriptor,
    /// The clear colour (the panels' background).
    pub clear: wgpu::Color,
}

impl Layers {
    /// Two renderers for targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        // Dithering costs a CPU rasterizer time per pixel and changes pixels frame to frame.
        let options = egui_wgpu::RendererOptions {
            dithering: false,
            ..egui_wgpu::RendererOptions::default()
        };
        Self {
            panels: egui_wgpu::Renderer::new(device, format, options),
            overlay: egui_wgpu::Renderer::new(device, format, options),
            cache: None,
            refreshes: 0,
        }
    }

    /// Applies egui's texture changes to both renderers (`free` after the frame).
    pub fn set_textures(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, delta: &mut egui::TexturesDelta) {
        for (id, deltas) in delta.set.drain() {
            for d in deltas {
                self.panels.update_texture(device, queue, id, &d);
                self.overlay.update_texture(device, queue, id, &d);
            }
        }
    }

    /// Frees the textures egui no longer needs.
    pub fn free_textures(&mut self, delta: &mut egui::TexturesDelta) {
        for id in delta.free.drain() {
            self.panels.free_texture(&id);
            self.overlay.free_texture(&id);
        }
    }

    /// True when the cached layer is missing or of another size than `config`'s.
    pub fn cache_stale(&self, config: &wgpu::SurfaceConfiguration) -> bool {
        self.cache
            .as_ref()
            .is_none_or(|(t, _)| (t.width(), t.height()) != (config.width, config.height))
    }

    /// Records the redraw of the cached panel layer.
    pub fn draw_cache(
        &mut self,
        device: &wgpu::Device,
        config: &wgpu::SurfaceConfiguration,
        encoder: &mut wgpu::CommandEncoder,
        frame: &Prepared<'_>,
    ) {
        let Some(panels) = frame.panels else {
            return;
        };
        if self.cache_stale(config) {
            self.cache = Some(super::gpu::surface_texture(
                device,
                config,
                "explorer panels",
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            ));
        }
        if let Some((_, view)) = &self.cache {
            let mut pass = begin(encoder, view, wgpu::LoadOp::Clear(frame.clear));
            self.panels.render(&mut pass, panels, frame.screen);
            self.refreshes += 1;
        }
    }

    /// Records one target (the surface or a screenshot, of the surface's size and format).
    pub fn compose(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: (&wgpu::Texture, &wgpu::TextureView),
        viewports: &[Viewport],
        frame: &Prepared<'_>,
    ) {
        let (texture, view) = target;
        let composite = viewports.first().map_or(Composite::Image, Viewport::composite);
        match (composite, &self.cache) {
            (Composite::Copy(_), Some((cache, _))) => {
                encoder.copy_texture_to_texture(
                    cache.as_image_copy(),
                    texture.as_image_copy(),
                    wgpu::Extent3d {
                        width: cache.width().min(texture.width()),
                        height: cache.height().min(texture.height()),
                        depth_or_array_layers: 1,
                    },
                );
                viewports.iter().for_each(|v| v.composite_into(encoder, texture));
                let mut pass = begin(encoder, view, wgpu::LoadOp::Load);
                self.overlay.render(&mut pass, frame.overlay, frame.screen);
            }
            _ => {
                let mut pass = begin(encoder, view, wgpu::LoadOp::Clear(frame.clear));
                self.panels.render(&mut pass, frame.panels.unwrap_or(&[]), frame.screen);
            }
        }
    }
}

/// Splits egui's primitives: those clipped away from the 3D view's `rect` (points) go to
/// the panel layer, the rest (over the view: legends, messages, tooltips, menus) to the
/// overlay. Order is kept within each part; the parts only meet inside the view, where the
/// overlay is drawn last anyway.
pub fn split(
    primitives: Vec<egui::ClippedPrimitive>,
    rect: egui::Rect,
) -> (Vec<egui::ClippedPrimitive>, Vec<egui::ClippedPrimitive>) {
    primitives.into_iter().partition(|p| {
        let i = p.clip_rect.intersect(rect);
        !(i.width() > 0.5 && i.height() > 0.5)
    })
}

/// A colour pass over `target` (no depth).
pub fn begin(
    encoder: &mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> wgpu::RenderPass<'static> {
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
pub fn clear_color(c: egui::Color32, format: wgpu::TextureFormat) -> wgpu::Color {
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

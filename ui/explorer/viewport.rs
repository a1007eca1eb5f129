//! [`Viewport`]: the 3D view. The renderer draws into a texture sized to the view's rect
//! (in physical pixels); mouse drags orbit the free camera, right or middle drags pan it,
//! the wheel zooms. A frame is prepared and drawn again only when the snapshot, the
//! options, the camera or the size changed.
//!
//! The texture reaches the window by a copy into the surface before egui draws over it
//! ([`Composite::Copy`], the default: on a CPU rasterizer sampling a 700 × 400 image
//! through egui costs more than drawing it), or, where the surface cannot be a copy
//! destination, as an egui image ([`Composite::Image`]).

use egui::{pos2, Rect, Sense};
use spreadscope::render::{orbit_for, CameraChoice, OrbitCamera, RenderFrame, Renderer, ViewOptions, ViewPreset};

use super::controls::{Controls, UiAction};
use super::legend::legends_ui;

/// The texture format of the 3D view shown as an egui image: egui samples native textures
/// as gamma-encoded `Rgba8Unorm`, and the renderer encodes sRGB in its shader for a
/// non-sRGB target.
pub const IMAGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// How the 3D view's texture reaches the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Composite {
    /// Copied into the surface (of this format) at the view's rect, before the egui pass.
    Copy(wgpu::TextureFormat),
    /// Drawn by egui as an image.
    Image,
}
/// Wheel zoom per point of scroll.
const ZOOM_PER_POINT: f64 = 0.003;

struct Target {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    size: (u32, u32),
}

/// The 3D view's renderer, texture and camera.
pub struct Viewport {
    composite: Composite,
    renderer: Renderer,
    target: Option<Target>,
    texture_id: Option<egui::TextureId>,
    preset: Option<ViewPreset>,
    orbit: Option<OrbitCamera>,
    rect: Rect,
    pixels_per_point: f32,
    drawn: Option<(u64, ViewOptions, (u32, u32))>,
    frames_drawn: u64,
}

impl Viewport {
    /// A view drawing through a new [`Renderer`] on `device`, composited as `composite`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, composite: Composite) -> Self {
        let format = match composite {
            Composite::Copy(f) => f,
            Composite::Image => IMAGE_FORMAT,
        };
        Self {
            composite,
            renderer: Renderer::new(device, queue, format),
            target: None,
            texture_id: None,
            preset: Some(ViewPreset::Pass),
            orbit: None,
            rect: Rect::NOTHING,
            pixels_per_point: 1.0,
            drawn: None,
            frames_drawn: 0,
        }
    }

    /// The view's rect in physical pixels of the window: x, y, width, height.
    pub fn rect_px(&self) -> [u32; 4] {
        let ppp = self.pixels_per_point;
        let r = self.rect;
        if !r.is_positive() {
            return [0; 4];
        }
        let px = |v: f32| (v * ppp).round().max(0.0) as u32;
        [px(r.left()), px(r.top()), px(r.width()), px(r.height())]
    }

    /// How many times the 3D scene was drawn (it is skipped when nothing changed).
    pub fn frames_drawn(&self) -> u64 {
        self.frames_drawn
    }

    /// Switches to a preset, or to the free orbit camera starting where the view is now.
    pub fn set_camera(&mut self, preset: Option<ViewPreset>, frame: &RenderFrame) {
        match preset {
            Some(p) => {
                self.preset = Some(p);
                self.orbit = None;
            }
            None => self.start_orbit(frame),
        }
    }

    fn start_orbit(&mut self, frame: &RenderFrame) {
        if let Some(p) = self.preset.take() {
            let aspect = f64::from(self.rect.width().max(1.0)) / f64::from(self.rect.height().max(1.0));
            self.orbit = Some(orbit_for(&p, frame, aspect));
        }
    }

    /// The view options of the controls with this view's camera.
    pub fn options(&self, controls: &Controls) -> ViewOptions {
        let camera = match (self.preset, self.orbit) {
            (Some(p), _) => CameraChoice::Preset(p),
            (None, Some(o)) => CameraChoice::Orbit(o),
            (None, None) => CameraChoice::Preset(ViewPreset::Side),
        };
        ViewOptions {
            camera,
            color_mode: controls.color_mode,
            show_forces: controls.show_forces,
            force_threshold_n: controls.force_threshold_n,
            particle_fade: if controls.show_forces { 0.35 } else { 0.0 },
            legend: false,
            ..ViewOptions::default()
        }
    }

    /// The camera this view draws `frame` with (a preset is fitted to the frame and to the
    /// view's aspect, as the renderer fits it).
    pub fn camera_for(&self, frame: &RenderFrame) -> spreadscope::render::Camera {
        let [_, _, w, h] = self.rect_px();
        let aspect = f64::from(w.max(1)) / f64::from(h.max(1));
        match (self.preset, self.orbit) {
            (Some(p), _) => spreadscope::render::camera_for(&p, frame, aspect),
            (None, Some(o)) => o.to_camera(),
            (None, None) => spreadscope::render::camera_for(&ViewPreset::Side, frame, aspect),
        }
    }

    /// The camera: a preset, or the free orbit camera.
    pub fn camera_state(&self) -> (Option<ViewPreset>, Option<OrbitCamera>) {
        (self.preset, self.orbit)
    }

    /// Takes another view's camera (compare mode's two views share one).
    pub fn set_camera_state(&mut self, (preset, orbit): (Option<ViewPreset>, Option<OrbitCamera>)) {
        self.preset = preset;
        self.orbit = orbit;
    }

    /// Lays out the view in `rect`: the image, the mouse camera and the legends of the last
    /// drawn frame. Returns whether the mouse moved the camera.
    pub fn ui_at(&mut self, ui: &mut egui::Ui, rect: Rect, frame: &RenderFrame, out: &mut Vec<UiAction>) -> bool {
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        self.rect = rect;
        self.pixels_per_point = ui.ctx().pixels_per_point();
        if let Some(id) = self.texture_id {
            let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
            ui.painter().image(id, rect, uv, egui::Color32::WHITE);
        }
        let ppp = f64::from(self.pixels_per_point);
        let drag = response.drag_delta();
        let (dx, dy) = (f64::from(drag.x) * ppp, f64::from(drag.y) * ppp);
        let scroll = if response.hovered() {
            ui.input(|i| i.smooth_scroll_delta.y)
        } else {
            0.0
        };
        let moving = (dx != 0.0 || dy != 0.0) && response.dragged() || scroll != 0.0;
        if moving && self.preset.is_some() {
            self.start_orbit(frame);
            out.push(UiAction::SetCamera(None));
        }
        let before = self.orbit;
        let height_px = self.rect_px()[3].max(1);
        if let Some(orbit) = &mut self.orbit {
            if response.dragged_by(egui::PointerButton::Primary) {
                orbit.orbit(dx, dy);
            } else if response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
            {
                orbit.pan(dx, dy, height_px);
            }
            if scroll != 0.0 {
                orbit.zoom((-f64::from(scroll) * ZOOM_PER_POINT).exp());
            }
        }
        legends_ui(ui.painter(), rect, self.renderer.legends());
        moving || self.orbit != before
    }

    /// Draws `frame` (snapshot number `sequence`) into the view's texture when something
    /// changed, (re)creating the texture at the view's pixel size and registering it with
    /// egui. Returns whether the scene was drawn.
    pub fn render(
        &mut self,
        (device, queue): (&wgpu::Device, &wgpu::Queue),
        egui_renderer: &mut egui_wgpu::Renderer,
        encoder: &mut wgpu::CommandEncoder,
        (frame, sequence): (&RenderFrame, u64),
        opts: &ViewOptions,
    ) -> Result<bool, String> {
        let [_, _, w, h] = self.rect_px();
        if w == 0 || h == 0 {
            return Ok(false);
        }
        let max = device.limits().max_texture_dimension_2d;
        let size = (w.min(max), h.min(max));
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            self.resize(device, egui_renderer, size);
        }
        let key = (sequence, opts.clone(), size);
        if self.drawn.as_ref() == Some(&key) {
            return Ok(false);
        }
        let Some(target) = &self.target else {
            return Ok(false);
        };
        self.renderer
            .prepare(device, queue, frame, opts, size)
            .map_err(|e| e.to_string())?;
        self.renderer.render(encoder, &target.view).map_err(|e| e.to_string())?;
        self.drawn = Some(key);
        self.frames_drawn += 1;
        Ok(true)
    }

    /// With [`Composite::Copy`], records the copy of the view into `dst` (the surface or a
    /// screenshot of its size and format) at the view's rect; otherwise does nothing.
    pub fn composite_into(&self, encoder: &mut wgpu::CommandEncoder, dst: &wgpu::Texture) {
        let (Composite::Copy(_), Some(t)) = (self.composite, &self.target) else {
            return;
        };
        let [x, y, _, _] = self.rect_px();
        let w = t.size.0.min(dst.width().saturating_sub(x));
        let h = t.size.1.min(dst.height().saturating_sub(y));
        if w == 0 || h == 0 {
            return;
        }
        encoder.copy_texture_to_texture(
            t.texture.as_image_copy(),
            wgpu::TexelCopyTextureInfo {
                texture: dst,
                mip_level: 0,
                origin: wgpu::Origin3d { x, y, z: 0 },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
    }

    /// The view's rect in points (as laid out in the last egui pass).
    pub fn rect(&self) -> Rect {
        self.rect
    }

    /// How the view reaches the window.
    pub fn composite(&self) -> Composite {
        self.composite
    }

    fn resize(&mut self, device: &wgpu::Device, egui_renderer: &mut egui_wgpu::Renderer, size: (u32, u32)) {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("explorer 3D view"),
            size: wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.renderer.color_format(),
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        if self.composite == Composite::Image {
            // One texel per pixel: nearest sampling keeps the picture exact.
            let filter = wgpu::FilterMode::Nearest;
            match self.texture_id {
                Some(id) => egui_renderer.update_egui_texture_from_wgpu_texture(device, &view, filter, id),
                None => self.texture_id = Some(egui_renderer.register_native_texture(device, &view, filter)),
            }
        }
        self.target = Some(Target { texture, view, size });
        self.drawn = None;
    }
}

//! [`Offscreen`]: a headless device, an sRGB target and a padded read-back buffer, so a
//! frame becomes an `image::RgbaImage` (and a PNG) through the same [`Renderer`] as the
//! explorer's window; [`render_to_image`] and [`save_png`] for one-shot use.

use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use crate::render::camera::Camera;
use crate::render::error::RenderError;
use crate::render::frame::RenderFrame;
use crate::render::legend::Legend;
use crate::render::legend_draw::{draw_legends, LegendPanel};
use crate::render::options::ViewOptions;
use crate::render::renderer::{check_size, PrepareStats, Renderer};

/// Colour format of the offscreen target: its bytes are the PNG's.
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// One rendered picture and what it shows.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The picture (legend drawn in when the options asked for it).
    pub image: image::RgbaImage,
    /// The legends of the frame (also when not drawn into the image).
    pub legends: Vec<Legend>,
    /// Where each legend was drawn (empty without the legend).
    pub legend_panels: Vec<LegendPanel>,
    /// The camera used (for [`crate::render::world_to_pixel`]).
    pub camera: Camera,
    /// What was drawn and uploaded.
    pub stats: PrepareStats,
    /// Where the time went.
    pub timings: FrameTimings,
}

/// Wall-clock seconds of the stages of one offscreen render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// `Renderer::prepare`: instance build on the CPU and upload.
    pub prepare_s: f64,
    /// Recording, submitting, waiting for the GPU and reading the image back.
    pub render_readback_s: f64,
    /// Drawing the legend onto the picture.
    pub legend_s: f64,
}

struct Target {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    readback: wgpu::Buffer,
    size: (u32, u32),
    padded_row_bytes: u32,
}

/// A headless renderer: its own device, a target sized to the last request, a reused
/// read-back buffer.
pub struct Offscreen {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_info: wgpu::AdapterInfo,
    renderer: Renderer,
    target: Option<Target>,
    gpu_error: Arc<Mutex<Option<String>>>,
}

impl std::fmt::Debug for Offscreen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Offscreen")
            .field("adapter", &self.adapter_info.name)
            .field("backend", &self.adapter_info.backend)
            .finish_non_exhaustive()
    }
}

impl Offscreen {
    /// Opens an adapter (chosen by `WGPU_BACKEND` etc. from the environment; a software one
    /// such as lavapipe counts) and a device with that adapter's limits.
    pub fn new() -> Result<Self, RenderError> {
        Self::with_instance(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
    }

    /// [`Offscreen::new`] with explicit instance options (e.g. a fixed set of backends).
    pub fn with_instance(desc: wgpu::InstanceDescriptor) -> Result<Self, RenderError> {
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("spreadscope offscreen"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::RequestDevice(e.to_string()))?;
        let gpu_error = Arc::new(Mutex::new(None));
        let sink = Arc::clone(&gpu_error);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut slot) = sink.lock() {
                slot.get_or_insert_with(|| e.to_string());
            }
        }));
        let renderer = Renderer::new(&device, &queue, OFFSCREEN_FORMAT);
        let me = Self {
            device,
            queue,
            adapter_info: adapter.get_info(),
            renderer,
            target: None,
            gpu_error,
        };
        me.take_gpu_error()?;
        Ok(me)
    }

    /// The adapter in use (name, backend, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.adapter_info
    }

    /// The largest width or height this device can render.
    pub fn max_image_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// The device (e.g. to build another [`Renderer`] on it).
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue of [`Offscreen::device`].
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// Renders `frame` into a `width` × `height` picture (the legend drawn in when
    /// `opts.legend`). Sizes are checked against the device before anything is created.
    pub fn render(
        &mut self,
        frame: &RenderFrame,
        opts: &ViewOptions,
        width: u32,
        height: u32,
    ) -> Result<Rendered, RenderError> {
        let size = (width, height);
        check_size(&self.device, size)?;
        self.ensure_target(size)?;
        let t0 = Instant::now();
        self.renderer.prepare(&self.device, &self.queue, frame, opts, size)?;
        let t1 = Instant::now();
        let Some(target) = &self.target else {
            return Err(RenderError::NotPrepared);
        };
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("spreadscope offscreen"),
        });
        self.renderer.render(&mut encoder, &target.view)?;
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &target.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &target.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(target.padded_row_bytes),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        let mut image = read_back(&self.device, target)?;
        self.take_gpu_error()?;
        let t2 = Instant::now();
        let legends = self.renderer.legends().to_vec();
        let legend_panels = if opts.legend {
            draw_legends(&mut image, &legends)?
        } else {
            Vec::new()
        };
        let camera = self.renderer.camera().copied().ok_or(RenderError::NotPrepared)?;
        let timings = FrameTimings {
            prepare_s: (t1 - t0).as_secs_f64(),
            render_readback_s: (t2 - t1).as_secs_f64(),
            legend_s: t2.elapsed().as_secs_f64(),
        };
        Ok(Rendered {
            image,
            legends,
            legend_panels,
            camera,
            stats: self.renderer.stats(),
            timings,
        })
    }

    /// [`Offscreen::render`], keeping only the picture.
    pub fn render_image(
        &mut self,
        frame: &RenderFrame,
        opts: &ViewOptions,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        Ok(self.render(frame, opts, width, height)?.image)
    }

    fn take_gpu_error(&self) -> Result<(), RenderError> {
        let taken = match self.gpu_error.lock() {
            Ok(mut slot) => slot.take(),
            Err(_) => Some("GPU error handler poisoned".to_owned()),
        };
        taken.map_or(Ok(()), |e| Err(RenderError::Gpu(e)))
    }

    fn ensure_target(&mut self, size: (u32, u32)) -> Result<(), RenderError> {
        if self.target.as_ref().is_some_and(|t| t.size == size) {
            return Ok(());
        }
        let (width, height) = size;
        let padded_row_bytes = padded_row_bytes(width);
        let bytes = u64::from(padded_row_bytes) * u64::from(height);
        let max = self.device.limits().max_buffer_size;
        if bytes > max {
            return Err(RenderError::ReadbackTooLarge {
                width,
                height,
                bytes,
                max,
            });
        }
        self.target = None;
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("spreadscope offscreen target"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("spreadscope readback"),
            size: bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        self.take_gpu_error()?;
        self.target = Some(Target {
            texture,
            view,
            readback,
            size,
            padded_row_bytes,
        });
        Ok(())
    }
}

/// Bytes per row of an RGBA8 image of `width`, padded to `COPY_BYTES_PER_ROW_ALIGNMENT`.
pub fn padded_row_bytes(width: u32) -> u32 {
    let unpadded = width * 4;
    unpadded.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
}

/// Maps the read-back buffer, waits for it and strips the row padding.
fn read_back(device: &wgpu::Device, target: &Target) -> Result<image::RgbaImage, RenderError> {
    let (width, height) = target.size;
    let slice = target.readback.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        // The receiver outlives the poll below; a send can only fail if it is gone.
        let _ = tx.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Gpu(format!("waiting for the frame: {e}")))?;
    rx.recv()
        .map_err(|_| RenderError::Gpu("read-back callback never ran".to_owned()))?
        .map_err(|e| RenderError::Gpu(format!("mapping the read-back buffer: {e}")))?;
    let row = width as usize * 4;
    let mut pixels = Vec::with_capacity(row * height as usize);
    {
        let mapped = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Gpu(format!("reading the mapped buffer: {e}")))?;
        for chunk in mapped.chunks(target.padded_row_bytes as usize).take(height as usize) {
            pixels.extend_from_slice(&chunk[..row]);
        }
    }
    target.readback.unmap();
    image::RgbaImage::from_raw(width, height, pixels)
        .ok_or_else(|| RenderError::Gpu("read-back size mismatch".to_owned()))
}

/// Renders one frame on a fresh headless device (see [`Offscreen`] to render many).
pub fn render_to_image(
    frame: &RenderFrame,
    opts: &ViewOptions,
    width: u32,
    height: u32,
) -> Result<image::RgbaImage, RenderError> {
    Offscreen::new()?.render_image(frame, opts, width, height)
}

/// Writes `image` as a PNG, creating missing parent folders.
pub fn save_png(image: &image::RgbaImage, path: &Path) -> Result<(), RenderError> {
    let err = |message: String| RenderError::Png {
        path: path.to_path_buf(),
        message,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
    }
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| err(e.to_string()))
}

//! [`Gpu`]: the wgpu instance, window surface, adapter, device and queue of the explorer,
//! and [`Capture`], the offscreen copy of a frame that screenshots read back.
//!
//! The instance is built from the environment (`WGPU_BACKEND=vulkan|gl` pins the backend)
//! with the event loop's display handle (GL on X11/Wayland needs it). The surface prefers a
//! non-sRGB 8-bit format (what egui wants) and mailbox presentation; the app paces frames
//! itself.

use std::sync::{Arc, Mutex};

use winit::event_loop::OwnedDisplayHandle;
use winit::window::Window;

use super::error::ExplorerError;

/// The window's GPU state.
pub struct Gpu {
    /// The window surface.
    pub surface: wgpu::Surface<'static>,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The surface configuration in use.
    pub config: wgpu::SurfaceConfiguration,
    /// Adapter name, backend and driver, for the log line.
    pub adapter_info: wgpu::AdapterInfo,
    errors: Arc<Mutex<Option<String>>>,
}

impl Gpu {
    /// Opens an adapter that can present to `window` and configures its surface.
    pub fn new(window: Arc<Window>, display: OwnedDisplayHandle) -> Result<Self, ExplorerError> {
        let desc = wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(display));
        let instance = wgpu::Instance::new(desc);
        let size = window.inner_size();
        let surface = instance
            .create_surface(window)
            .map_err(|e| ExplorerError::NoGpu(format!("cannot create a surface for the window ({e})")))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| ExplorerError::NoGpu(format!("no adapter can draw into the window ({e})")))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("spreadscope explorer"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| ExplorerError::NoGpu(format!("the adapter refused a device ({e})")))?;
        // wgpu's default handler panics; keep the first error and fail the run with it.
        let errors = Arc::new(Mutex::new(None));
        let sink = Arc::clone(&errors);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut slot) = sink.lock() {
                slot.get_or_insert_with(|| e.to_string());
            }
        }));
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| matches!(f, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm))
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| ExplorerError::NoGpu("the surface offers no texture format".to_owned()))?;
        let present_mode = if caps.present_modes.contains(&wgpu::PresentMode::Mailbox) {
            wgpu::PresentMode::Mailbox
        } else {
            wgpu::PresentMode::AutoVsync
        };
        // Copying the 3D view into the surface is cheaper than sampling it through egui.
        let copy_dst = caps.usages & wgpu::TextureUsages::COPY_DST;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | copy_dst,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&device, &config);
        Ok(Self {
            surface,
            device,
            queue,
            config,
            adapter_info: adapter.get_info(),
            errors,
        })
    }

    /// The first GPU error reported since the last call, if any.
    pub fn take_error(&self) -> Option<String> {
        self.errors
            .lock()
            .map_or_else(|_| Some("GPU error handler poisoned".to_owned()), |mut e| e.take())
    }

    /// True when the surface can be a copy destination.
    pub fn surface_takes_copies(&self) -> bool {
        self.config.usage.contains(wgpu::TextureUsages::COPY_DST)
    }

    /// Reconfigures the surface for a new window size (ignored while minimised).
    pub fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
    }

    /// The next surface texture; `None` when this frame should be skipped (the surface is
    /// reconfigured when it was outdated or lost).
    pub fn acquire(&mut self) -> Option<wgpu::SurfaceTexture> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => {
                drop(t);
                self.surface.configure(&self.device, &self.config);
                None
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                None
            }
            _ => None,
        }
    }
}

/// An offscreen copy of the window: the final (egui) pass is drawn into it as well, then
/// copied into a padded read-back buffer.
/// A 2D texture (and its view) of the surface's size and format, for drawing into.
pub fn surface_texture(
    device: &wgpu::Device,
    config: &wgpu::SurfaceConfiguration,
    label: &str,
    usage: wgpu::TextureUsages,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: config.width,
            height: config.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: config.format,
        usage,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    (texture, view)
}

pub struct Capture {
    /// The texture the frame is drawn into.
    pub texture: wgpu::Texture,
    /// The view the egui pass draws into.
    pub view: wgpu::TextureView,
    buffer: wgpu::Buffer,
    size: (u32, u32),
    padded_row: u32,
    format: wgpu::TextureFormat,
}

impl Capture {
    /// A capture target of the surface's size and format.
    pub fn new(device: &wgpu::Device, config: &wgpu::SurfaceConfiguration) -> Self {
        let size = (config.width, config.height);
        let (texture, view) = surface_texture(
            device,
            config,
            "explorer screenshot",
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::COPY_DST,
        );
        let padded_row = spreadscope::render::padded_row_bytes(size.0);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("explorer screenshot read-back"),
            size: u64::from(padded_row) * u64::from(size.1),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Self {
            texture,
            view,
            buffer,
            size,
            padded_row,
            format: config.format,
        }
    }

    /// The capture's size as a copy extent.
    pub fn extent(&self) -> wgpu::Extent3d {
        wgpu::Extent3d {
            width: self.size.0,
            height: self.size.1,
            depth_or_array_layers: 1,
        }
    }

    /// Records the copy of the captured frame into the read-back buffer.
    pub fn copy(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.size.1),
                },
            },
            wgpu::Extent3d {
                width: self.size.0,
                height: self.size.1,
                depth_or_array_layers: 1,
            },
        );
    }

    /// After the submit: waits for the copy and returns the picture as RGBA (opaque).
    pub fn read(&self, device: &wgpu::Device) -> Result<image::RgbaImage, String> {
        let slice = self.buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("waiting for the frame: {e}"))?;
        rx.recv()
            .map_err(|_| "the read-back callback never ran".to_owned())?
            .map_err(|e| format!("mapping the read-back buffer: {e}"))?;
        let (w, h) = self.size;
        let row = w as usize * 4;
        let bgra = matches!(
            self.format,
            wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
        );
        let mut pixels = Vec::with_capacity(row * h as usize);
        {
            let mapped = slice
                .get_mapped_range()
                .map_err(|e| format!("reading the mapped buffer: {e}"))?;
            for chunk in mapped.chunks(self.padded_row as usize).take(h as usize) {
                for px in chunk[..row].chunks_exact(4) {
                    let (r, b) = if bgra { (px[2], px[0]) } else { (px[0], px[2]) };
                    pixels.extend_from_slice(&[r, px[1], b, 255]);
                }
            }
        }
        self.buffer.unmap();
        image::RgbaImage::from_raw(w, h, pixels).ok_or_else(|| "read-back size mismatch".to_owned())
    }
}

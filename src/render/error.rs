//! [`RenderError`], the one error type of the renderer.

use std::path::PathBuf;

/// Everything that can go wrong while rendering; no renderer path panics on bad input.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU adapter (not even a software one) could be found.
    #[error(
        "no GPU adapter found ({0}); for headless rendering install a software driver, e.g. \
         `apt-get install mesa-vulkan-drivers libvulkan1` (Vulkan, lavapipe) and set \
         WGPU_BACKEND=vulkan"
    )]
    NoAdapter(String),
    /// The adapter refused to create a device.
    #[error("the GPU adapter refused to create a device: {0}")]
    RequestDevice(String),
    /// A width or height of zero was asked for.
    #[error("image size {width}×{height} is empty: both sides must be at least 1 pixel")]
    EmptySize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
    },
    /// The image is larger than the device allows.
    #[error(
        "image size {width}×{height} is larger than this device allows \
         (at most {max}×{max} pixels)"
    )]
    SizeTooLarge {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
    /// The read-back buffer would exceed the device's largest buffer.
    #[error(
        "image size {width}×{height} needs a {bytes}-byte read-back buffer, more than this device allows ({max} bytes)"
    )]
    ReadbackTooLarge {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Bytes needed.
        bytes: u64,
        /// The device's `max_buffer_size`.
        max: u64,
    },
    /// The data of a frame would exceed the device's largest buffer.
    #[error("{what} needs {bytes} bytes of GPU buffer, more than this device allows ({max} bytes)")]
    BufferTooLarge {
        /// Which buffer.
        what: &'static str,
        /// Bytes needed.
        bytes: u64,
        /// The device's `max_buffer_size`.
        max: u64,
    },
    /// The arrays of a frame's `ElementData` differ in length.
    #[error("frame field `{field}` has {len} entries, expected {expected} (one per element)")]
    InconsistentFrame {
        /// The field path, e.g. `elements.radius_m`.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The length of `elements.position_m`.
        expected: usize,
    },
    /// The target given to `render` does not match what `prepare` was told.
    #[error("render target mismatch: {0}")]
    TargetMismatch(String),
    /// `render` was called before `prepare`.
    #[error("Renderer::render called before Renderer::prepare")]
    NotPrepared,
    /// A view option is out of range.
    #[error("view option `{field}` = {value} is out of range: {allowed}")]
    InvalidOption {
        /// The option's field path.
        field: &'static str,
        /// The offending value, printed.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The GPU reported an error (validation, out of memory, lost device, map failure).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// The embedded legend font could not be read.
    #[error("embedded legend font unreadable: {0}")]
    Font(String),
    /// Writing or encoding a PNG failed.
    #[error("could not write PNG {path}: {message}")]
    Png {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

//! [`Renderer`]: long-lived pipelines and grow-only buffers; `prepare` uploads a frame
//! (only what changed), `render` records one pass into any `&wgpu::TextureView` of the
//! colour format it was built for, with its own depth texture sized to the target.

use glam::DVec3;

use crate::render::bounds::scene_bounds;
use crate::render::camera::{Camera, FrameMatrices};
use crate::render::error::RenderError;
use crate::render::frame::RenderFrame;
use crate::render::globals::{clear_color, globals_for};
use crate::render::gpu_types::{GpuGlobals, MeshVertex, SegmentInstance, SphereInstance};
use crate::render::instances::{build_forces, build_spheres};
use crate::render::legend::Legend;
use crate::render::options::{CameraChoice, ViewOptions};
use crate::render::pipelines::{Pipelines, DEPTH_FORMAT};
use crate::render::presets::camera_for;
use crate::render::scenery::{domain_lines, substrate_mesh};
use crate::render::upload::GrowBuffer;

/// The frame origin (subtracted from every position on the CPU, in f64) is the camera
/// target snapped to this grid, metres, so small pans do not re-upload every instance.
pub const ORIGIN_SNAP_M: f64 = 1e-3;

/// What the last `prepare` drew and uploaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PrepareStats {
    /// Spheres drawn (drawable elements).
    pub spheres: u32,
    /// Contact segments drawn (0 with the overlay off).
    pub contacts: u32,
    /// Bytes written to GPU buffers by this `prepare` (unchanged chunks are skipped).
    pub bytes_uploaded: u64,
    /// Capacity of the sphere instance buffer, bytes (it only grows).
    pub sphere_capacity_bytes: u64,
}

/// The state `render` needs from the last `prepare`.
#[derive(Debug)]
struct Prepared {
    size: (u32, u32),
    camera: Camera,
    legends: Vec<Legend>,
    draw_roller: bool,
    draw_substrate: bool,
    draw_lines: bool,
    clear: wgpu::Color,
}

/// CPU scratch arrays reused from frame to frame.
#[derive(Debug, Default)]
struct Scratch {
    spheres: Vec<SphereInstance>,
    forces: Vec<SegmentInstance>,
    mesh: Vec<MeshVertex>,
    lines: Vec<SegmentInstance>,
}

/// Draws frames into texture views of one colour format.
#[derive(Debug)]
pub struct Renderer {
    color_format: wgpu::TextureFormat,
    pipelines: Pipelines,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    spheres: GrowBuffer,
    forces: GrowBuffer,
    lines: GrowBuffer,
    substrate: GrowBuffer,
    counts: [u32; 4],
    scenery_key: Option<[u32; 7]>,
    depth: Option<(wgpu::TextureView, (u32, u32))>,
    scratch: Scratch,
    prepared: Option<Prepared>,
    stats: PrepareStats,
}

const SPHERES: usize = 0;
const FORCES: usize = 1;
const LINES: usize = 2;
const SUBSTRATE: usize = 3;

impl Renderer {
    /// Builds the pipelines for targets of `color_format` (sRGB or not: a non-sRGB target
    /// gets its colours encoded in the shader).
    pub fn new(device: &wgpu::Device, _queue: &wgpu::Queue, color_format: wgpu::TextureFormat) -> Self {
        let pipelines = Pipelines::new(device, color_format);
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("spreadscope globals"),
            size: std::mem::size_of::<GpuGlobals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("spreadscope globals"),
            layout: &pipelines.bind_group_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let vertex = wgpu::BufferUsages::VERTEX;
        Self {
            color_format,
            pipelines,
            globals,
            bind_group,
            spheres: GrowBuffer::new("spheres", vertex),
            forces: GrowBuffer::new("contact forces", vertex),
            lines: GrowBuffer::new("domain lines", vertex),
            substrate: GrowBuffer::new("substrate", vertex),
            counts: [0; 4],
            scenery_key: None,
            depth: None,
            scratch: Scratch::default(),
            prepared: None,
            stats: PrepareStats::default(),
        }
    }

    /// The colour format the pipelines were built for.
    pub fn color_format(&self) -> wgpu::TextureFormat {
        self.color_format
    }

    /// The camera of the last `prepare` (for picking with [`crate::render::world_to_pixel`]).
    pub fn camera(&self) -> Option<&Camera> {
        self.prepared.as_ref().map(|p| &p.camera)
    }

    /// The legends of the last `prepare`: element colours first, then forces if shown.
    pub fn legends(&self) -> &[Legend] {
        self.prepared.as_ref().map_or(&[], |p| p.legends.as_slice())
    }

    /// What the last `prepare` drew and uploaded.
    pub fn stats(&self) -> PrepareStats {
        self.stats
    }

    /// Uploads `frame` as seen with `opts` into an image of `size` = (width, height) pixels.
    /// Buffers only grow; unchanged data is not uploaded again.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &RenderFrame,
        opts: &ViewOptions,
        size: (u32, u32),
    ) -> Result<(), RenderError> {
        // A failed prepare leaves nothing half-updated to render.
        self.prepared = None;
        opts.validate()?;
        frame.elements.validate()?;
        check_size(device, size)?;
        let aspect = f64::from(size.0) / f64::from(size.1);
        let camera = match &opts.camera {
            CameraChoice::Preset(p) => camera_for(p, frame, aspect),
            CameraChoice::Orbit(o) => o.to_camera(),
            CameraChoice::Fixed(c) => *c,
        };
        let origin = (camera.target_m / ORIGIN_SNAP_M).round() * ORIGIN_SNAP_M;
        let matrices = FrameMatrices::new(&camera, origin, &scene_bounds(frame), aspect);
        let mut uploaded = 0;

        let element_legend = build_spheres(frame, opts, origin, &mut self.scratch.spheres);
        uploaded += self
            .spheres
            .upload(device, queue, bytemuck::cast_slice(&self.scratch.spheres))?;
        self.counts[SPHERES] = self.scratch.spheres.len() as u32;
        let mut legends = vec![element_legend];

        self.counts[FORCES] = 0;
        if opts.show_forces {
            let s = &mut self.scratch;
            legends.push(build_forces(frame, opts, origin, &mut s.forces));
            uploaded += self.forces.upload(device, queue, bytemuck::cast_slice(&s.forces))?;
            self.counts[FORCES] = s.forces.len() as u32;
        }

        uploaded += self.update_scenery(device, queue, frame, origin)?;
        let globals = globals_for(&camera, &matrices, frame, opts, origin, size, self.color_format);
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        uploaded += std::mem::size_of::<GpuGlobals>() as u64;
        self.ensure_depth(device, size);

        let clear = clear_color(opts.background_srgb, self.color_format);
        self.prepared = Some(Prepared {
            size,
            camera,
            legends,
            draw_roller: opts.show_roller && frame.roller.is_some_and(|r| r.is_drawable()),
            draw_substrate: opts.show_substrate,
            draw_lines: opts.show_domain,
            clear,
        });
        self.stats = PrepareStats {
            spheres: self.counts[SPHERES],
            contacts: self.counts[FORCES],
            bytes_uploaded: uploaded,
            sphere_capacity_bytes: self.spheres.capacity(),
        };
        Ok(())
    }

    /// Rebuilds the substrate and domain lines when the domain or the origin changed.
    fn update_scenery(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &RenderFrame,
        origin: DVec3,
    ) -> Result<u64, RenderError> {
        let d = &frame.domain;
        let key = [
            d.x_min_m.to_bits(),
            d.x_max_m.to_bits(),
            d.y_width_m.to_bits(),
            d.layer_m.to_bits(),
            (origin.x as f32).to_bits(),
            (origin.y as f32).to_bits(),
            (origin.z as f32).to_bits(),
        ];
        if self.scenery_key == Some(key) {
            return Ok(0);
        }
        let s = &mut self.scratch;
        s.mesh.clear();
        substrate_mesh(d, origin, &mut s.mesh);
        s.lines.clear();
        domain_lines(d, origin, &mut s.lines);
        let mut uploaded = self.substrate.upload(device, queue, bytemuck::cast_slice(&s.mesh))?;
        uploaded += self.lines.upload(device, queue, bytemuck::cast_slice(&s.lines))?;
        self.counts[SUBSTRATE] = s.mesh.len() as u32;
        self.counts[LINES] = s.lines.len() as u32;
        self.scenery_key = Some(key);
        Ok(uploaded)
    }

    fn ensure_depth(&mut self, device: &wgpu::Device, size: (u32, u32)) {
        if self.depth.as_ref().is_some_and(|(_, s)| *s == size) {
            return;
        }
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("spreadscope depth"),
            size: wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        self.depth = Some((view, size));
    }

    /// Records the pass that draws the prepared frame into `target`, which must have the
    /// size given to `prepare` and the renderer's colour format.
    pub fn render(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) -> Result<(), RenderError> {
        let (Some(p), Some((depth, _))) = (&self.prepared, &self.depth) else {
            return Err(RenderError::NotPrepared);
        };
        check_target(target, p.size, self.color_format)?;
        let pl = &self.pipelines;
        {
            let mut pass = begin_pass(encoder, target, depth, wgpu::LoadOp::Clear(p.clear));
            pass.set_bind_group(0, &self.bind_group, &[]);
            if p.draw_substrate {
                draw(&mut pass, &pl.mesh, &self.substrate, self.counts[SUBSTRATE], false);
            }
            if p.draw_roller {
                pass.set_pipeline(&pl.roller);
                pass.draw(0..36, 0..1);
            }
            draw(&mut pass, &pl.spheres, &self.spheres, self.counts[SPHERES], true);
            if p.draw_lines {
                draw(&mut pass, &pl.lines, &self.lines, self.counts[LINES], true);
            }
        }
        if self.counts[FORCES] > 0 {
            // A second pass with a fresh depth buffer: the overlay's depth is its force, so
            // strong contacts cover weak ones whatever the order (no sort on the CPU).
            let mut pass = begin_pass(encoder, target, depth, wgpu::LoadOp::Load);
            pass.set_bind_group(0, &self.bind_group, &[]);
            draw(&mut pass, &pl.force_overlay, &self.forces, self.counts[FORCES], true);
        }
        Ok(())
    }
}

/// A pass over `target` (loaded or cleared) with a cleared reverse-depth buffer.
fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    depth: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("spreadscope frame"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(0.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// One draw of `count` vertices (a mesh) or `count` instances of a 6-vertex quad.
fn draw(
    pass: &mut wgpu::RenderPass<'_>,
    pipeline: &wgpu::RenderPipeline,
    buffer: &GrowBuffer,
    count: u32,
    instanced: bool,
) {
    let Some(buf) = buffer.buffer() else {
        return;
    };
    if count == 0 {
        return;
    }
    pass.set_pipeline(pipeline);
    pass.set_vertex_buffer(0, buf.slice(..buffer.len_bytes()));
    if instanced {
        pass.draw(0..6, 0..count);
    } else {
        pass.draw(0..count, 0..1);
    }
}

/// Checks an image size against the device before anything is created.
pub(crate) fn check_size(device: &wgpu::Device, (width, height): (u32, u32)) -> Result<(), RenderError> {
    if width == 0 || height == 0 {
        return Err(RenderError::EmptySize { width, height });
    }
    let max = device.limits().max_texture_dimension_2d;
    if width > max || height > max {
        return Err(RenderError::SizeTooLarge { width, height, max });
    }
    Ok(())
}

fn check_target(target: &wgpu::TextureView, size: (u32, u32), format: wgpu::TextureFormat) -> Result<(), RenderError> {
    let tex = target.texture();
    if (tex.width(), tex.height()) != size {
        return Err(RenderError::TargetMismatch(format!(
            "target is {}×{}, prepare was told {}×{}",
            tex.width(),
            tex.height(),
            size.0,
            size.1
        )));
    }
    if tex.format().remove_srgb_suffix() != format.remove_srgb_suffix() {
        return Err(RenderError::TargetMismatch(format!(
            "target format {:?}, renderer built for {:?}",
            tex.format(),
            format
        )));
    }
    Ok(())
}

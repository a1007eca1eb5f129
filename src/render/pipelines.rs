//! [`Pipelines`]: the long-lived render pipelines (spheres, force overlay, domain lines,
//! mesh, roller) and the one bind-group layout they share.

use crate::render::gpu_types::{MeshVertex, SegmentInstance, SphereInstance};
use crate::render::shaders::create_module;

/// Depth format of the renderer's own depth texture (reverse depth: clear 0, pass Greater).
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// All pipelines of the renderer, built once for one colour format.
#[derive(Debug)]
pub(crate) struct Pipelines {
    pub bind_group_layout: wgpu::BindGroupLayout,
    pub spheres: wgpu::RenderPipeline,
    pub force_overlay: wgpu::RenderPipeline,
    pub lines: wgpu::RenderPipeline,
    pub mesh: wgpu::RenderPipeline,
    pub roller: wgpu::RenderPipeline,
}

/// How a pipeline uses the depth buffer.
#[derive(Clone, Copy)]
enum DepthUse {
    /// Test and write (opaque surfaces; the overlay in its own pass).
    TestWrite,
    /// Test against what is drawn, keep it (lines lying on surfaces).
    TestOnly,
}

impl Pipelines {
    /// Builds every pipeline for targets of `color_format`.
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat) -> Self {
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("spreadscope globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("spreadscope"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let spheres_module = create_module(device, "spheres.wgsl");
        let segments_module = create_module(device, "segments.wgsl");
        let mesh_module = create_module(device, "mesh.wgsl");
        let roller_module = create_module(device, "roller.wgsl");
        let build = |label, module, entry: [&'static str; 2], buffers, depth, cull| {
            build_pipeline(
                device,
                &layout,
                color_format,
                PipelineSpec {
                    label,
                    module,
                    entry,
                    buffers,
                    depth,
                    cull,
                },
            )
        };
        Self {
            spheres: build(
                "spheres",
                &spheres_module,
                ["vs_sphere", "fs_sphere"],
                &[Some(SphereInstance::layout())],
                DepthUse::TestWrite,
                None,
            ),
            force_overlay: build(
                "force overlay",
                &segments_module,
                ["vs_force", "fs_segment"],
                &[Some(SegmentInstance::layout())],
                DepthUse::TestWrite,
                None,
            ),
            lines: build(
                "domain lines",
                &segments_module,
                ["vs_segment", "fs_segment"],
                &[Some(SegmentInstance::layout())],
                DepthUse::TestOnly,
                None,
            ),
            mesh: build(
                "mesh",
                &mesh_module,
                ["vs_mesh", "fs_mesh"],
                &[Some(MeshVertex::layout())],
                DepthUse::TestWrite,
                None,
            ),
            roller: build(
                "roller",
                &roller_module,
                ["vs_roller", "fs_roller"],
                &[],
                DepthUse::TestWrite,
                Some(wgpu::Face::Front),
            ),
            bind_group_layout,
        }
    }
}

struct PipelineSpec<'a> {
    label: &'static str,
    module: &'a wgpu::ShaderModule,
    entry: [&'static str; 2],
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    depth: DepthUse,
    /// Faces not drawn (the roller's box impostor draws only its far faces, so each pixel is
    /// ray-traced once, also with the camera inside the box).
    cull: Option<wgpu::Face>,
}

fn build_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    color_format: wgpu::TextureFormat,
    spec: PipelineSpec<'_>,
) -> wgpu::RenderPipeline {
    let (write, compare) = match spec.depth {
        DepthUse::TestWrite => (true, wgpu::CompareFunction::Greater),
        DepthUse::TestOnly => (false, wgpu::CompareFunction::GreaterEqual),
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.entry[0]),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: spec.buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: spec.cull,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(spec.entry[1]),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: color_format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

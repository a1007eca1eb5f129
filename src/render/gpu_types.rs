//! GPU-side structs (`#[repr(C)]`, Pod) and their vertex layouts. Keep each in sync with the
//! WGSL struct named in its doc; the size assertions below catch a field added on one side.

use bytemuck::{Pod, Zeroable};

/// One sphere impostor; keep in sync with `SphereIn` in shaders/spheres.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct SphereInstance {
    /// Centre minus the frame origin, metres.
    pub centre: [f32; 3],
    /// Radius, metres.
    pub radius: f32,
    /// sRGB colour, packed little-endian RGBA.
    pub color: u32,
}
const _: () = assert!(std::mem::size_of::<SphereInstance>() == 20);

/// One screen-space segment; keep in sync with `SegmentIn` in shaders/segments.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct SegmentInstance {
    /// First end minus the frame origin, metres.
    pub a: [f32; 3],
    /// Width on screen, pixels.
    pub width_px: f32,
    /// Second end minus the frame origin, metres.
    pub b: [f32; 3],
    /// sRGB colour, packed little-endian RGBA.
    pub color: u32,
}
const _: () = assert!(std::mem::size_of::<SegmentInstance>() == 32);

/// One mesh vertex; keep in sync with `MeshIn` in shaders/mesh.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct MeshVertex {
    /// Position minus the frame origin, metres.
    pub position: [f32; 3],
    /// Unit normal, world frame.
    pub normal: [f32; 3],
    /// sRGB colour, packed little-endian RGBA.
    pub color: u32,
}
const _: () = assert!(std::mem::size_of::<MeshVertex>() == 28);

/// The per-frame uniform; keep in sync with `Globals` in shaders/common.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuGlobals {
    pub view: [[f32; 4]; 4],
    pub proj: [[f32; 4]; 4],
    pub view_proj: [[f32; 4]; 4],
    /// xyz eye (world-relative), w = 1 for orthographic.
    pub eye: [f32; 4],
    /// xyz unit view direction, w = near-plane distance.
    pub forward: [f32; 4],
    /// width, height, 1/width, 1/height.
    pub viewport: [f32; 4],
    /// Linear RGB background.
    pub background: [f32; 4],
    /// Roller axis x, axis z (world-relative), radius, angle.
    pub roller: [f32; 4],
    /// Roller y from, y to (world-relative); metres per pixel = z + w × distance from eye.
    pub roller_y: [f32; 4],
    /// x: encode sRGB in the shader; y: particle fade.
    pub params: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<GpuGlobals>() == 3 * 64 + 7 * 16);

const SPHERE_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Uint32];
const SEGMENT_ATTRIBUTES: [wgpu::VertexAttribute; 4] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x3, 3 => Uint32];
const MESH_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32];

impl SphereInstance {
    /// Per-instance vertex layout.
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Self>() as wgpu::BufferAddress,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &SPHERE_ATTRIBUTES,
        }
    }
}

impl SegmentInstance {
    /// Per-instance vertex layout.
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Self>() as wgpu::BufferAddress,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &SEGMENT_ATTRIBUTES,
        }
    }
}

impl MeshVertex {
    /// Per-vertex layout.
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Self>() as wgpu::BufferAddress,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &MESH_ATTRIBUTES,
        }
    }
}

//! The WGSL sources (shaders/*.wgsl, embedded with `include_str!`) and how they are put
//! together: every pipeline's file is compiled with shaders/common.wgsl in front of it.

/// shaders/common.wgsl: the uniform and the shared helpers.
pub const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");

/// Every pipeline shader file as (file name, source without the common prefix).
pub const PIPELINE_WGSL: [(&str, &str); 4] = [
    ("spheres.wgsl", include_str!("../../shaders/spheres.wgsl")),
    ("segments.wgsl", include_str!("../../shaders/segments.wgsl")),
    ("mesh.wgsl", include_str!("../../shaders/mesh.wgsl")),
    ("roller.wgsl", include_str!("../../shaders/roller.wgsl")),
];

/// The full WGSL module of a pipeline file (common prefix included), or `None` for an
/// unknown file name. `common.wgsl` itself is a complete module on its own.
pub fn module_source(file_name: &str) -> Option<String> {
    if file_name == "common.wgsl" {
        return Some(COMMON_WGSL.to_owned());
    }
    PIPELINE_WGSL
        .iter()
        .find(|(name, _)| *name == file_name)
        .map(|(_, body)| format!("{COMMON_WGSL}\n{body}"))
}

/// Creates the shader module of a pipeline file (common prefix included).
pub(crate) fn create_module(device: &wgpu::Device, file_name: &'static str) -> wgpu::ShaderModule {
    let source = module_source(file_name).unwrap_or_default();
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(file_name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

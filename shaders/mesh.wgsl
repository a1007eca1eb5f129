// Lit triangle meshes with per-vertex colour: the substrate slab.
// Keep `MeshIn` in sync with `MeshVertex` in src/render/gpu_types.rs.
// (common.wgsl is prepended.)

struct MeshIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: u32,
}

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal_view: vec3<f32>,
    @location(1) ray_view: vec3<f32>,
    @location(2) color: vec4<f32>,
}

@vertex
fn vs_mesh(v: MeshIn) -> MeshOut {
    var out: MeshOut;
    out.clip = globals.view_proj * vec4<f32>(v.position, 1.0);
    out.normal_view = to_view_dir(v.normal);
    let p_view = (globals.view * vec4<f32>(v.position, 1.0)).xyz;
    out.ray_view = select(p_view, vec3<f32>(0.0, 0.0, -1.0), is_orthographic());
    out.color = unpack_color(v.color);
    return out;
}

@fragment
fn fs_mesh(in: MeshOut) -> @location(0) vec4<f32> {
    return finish(shade(in.color.rgb, in.normal_view, in.ray_view));
}

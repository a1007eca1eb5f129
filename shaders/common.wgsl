// Shared by every pipeline of spreadscope's renderer: the per-frame uniform and the
// colour / lighting helpers. The renderer prepends this file to each pipeline's shader.
// Keep `Globals` in sync with `GpuGlobals` in src/render/gpu_types.rs.
//
// Positions are world metres minus a camera-near origin (subtracted on the CPU in f64).
// Depth is reversed: 1 at the near plane, 0 far away.

struct Globals {
    // world-relative -> view (right-handed, looking down -z)
    view: mat4x4<f32>,
    // view -> clip
    proj: mat4x4<f32>,
    // world-relative -> clip
    view_proj: mat4x4<f32>,
    // xyz: eye (world-relative); w: 1 for an orthographic camera
    eye: vec4<f32>,
    // xyz: unit view direction (world); w: near-plane distance
    forward: vec4<f32>,
    // width, height, 1/width, 1/height in pixels
    viewport: vec4<f32>,
    // linear RGB background (for fading), a unused
    background: vec4<f32>,
    // roller axis x, axis z (world-relative), radius, angle about +y
    roller: vec4<f32>,
    // roller y from, y to (world-relative); metres per pixel = z + w * distance from the eye
    roller_y: vec4<f32>,
    // x: 1 when the target is not sRGB (encode in the shader); y: particle fade 0..1
    params: vec4<f32>,
}

@group(0) @binding(0)
var<uniform> globals: Globals;

// Direction towards the light in view space: upper left, towards the viewer.
const LIGHT_VIEW: vec3<f32> = vec3<f32>(-0.40, 0.55, 0.73);

fn is_orthographic() -> bool {
    return globals.eye.w > 0.5;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + vec3<f32>(0.055)) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - vec3<f32>(0.055);
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// An sRGB8 colour packed little-endian RGBA into a u32, as linear RGB + alpha.
fn unpack_color(packed: u32) -> vec4<f32> {
    let c = unpack4x8unorm(packed);
    return vec4<f32>(srgb_to_linear(c.rgb), c.a);
}

// Lambert with ambient and a small specular highlight; normal and eye ray in view space.
fn shade(base: vec3<f32>, normal_view: vec3<f32>, ray_view: vec3<f32>) -> vec3<f32> {
    let n = normalize(normal_view);
    let l = normalize(LIGHT_VIEW);
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l - normalize(ray_view));
    let specular = pow(max(dot(n, h), 0.0), 40.0);
    return base * (0.30 + 0.70 * diffuse) + vec3<f32>(0.22 * specular);
}

// A world direction in view space.
fn to_view_dir(d: vec3<f32>) -> vec3<f32> {
    return (globals.view * vec4<f32>(d, 0.0)).xyz;
}

// Final colour for the target: sRGB-encoded by hand when the target does not encode.
fn finish(linear: vec3<f32>) -> vec4<f32> {
    let c = clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0));
    if globals.params.x > 0.5 {
        return vec4<f32>(linear_to_srgb(c), 1.0);
    }
    return vec4<f32>(c, 1.0);
}

// Depth of a world-relative point.
fn depth_of_world(p: vec3<f32>) -> f32 {
    let clip = globals.view_proj * vec4<f32>(p, 1.0);
    return clip.z / clip.w;
}

// A clip position outside the view volume, for primitives that must not be drawn.
const CLIPPED_OUT: vec4<f32> = vec4<f32>(2.0, 2.0, 2.0, 1.0);

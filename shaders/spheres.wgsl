// Instanced sphere impostors: a camera-facing quad per element, expanded in the vertex
// shader; the fragment shader intersects the eye ray with the sphere and writes its depth.
// Keep `SphereIn` in sync with `SphereInstance` in src/render/gpu_types.rs.
// (common.wgsl is prepended.)

struct SphereIn {
    @location(0) centre: vec3<f32>,
    @location(1) radius: f32,
    @location(2) color: u32,
}

struct SphereOut {
    @builtin(position) clip: vec4<f32>,
    // corner minus centre, view space (interpolated: small numbers, precise)
    @location(0) offset: vec3<f32>,
    @location(1) @interpolate(flat) centre: vec3<f32>,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) color: vec4<f32>,
}

struct FragOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

const QUAD: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0),
    vec2<f32>(1.0, -1.0),
    vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0),
    vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_sphere(@builtin(vertex_index) vi: u32, inst: SphereIn) -> SphereOut {
    var out: SphereOut;
    let c = (globals.view * vec4<f32>(inst.centre, 1.0)).xyz;
    let r = inst.radius;
    var axis_u = vec3<f32>(1.0, 0.0, 0.0);
    var axis_v = vec3<f32>(0.0, 1.0, 0.0);
    var half = r;
    if !is_orthographic() {
        // Perpendicular to the line of sight, the outline is a circle of this radius.
        let d2 = dot(c, c);
        if d2 <= r * r * 1.0001 {
            out.clip = CLIPPED_OUT;
            return out;
        }
        let d = sqrt(d2);
        let n = c / d;
        let helper = select(vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), abs(n.y) > 0.9);
        axis_u = normalize(cross(helper, n));
        axis_v = cross(n, axis_u);
        half = r * d / sqrt(d2 - r * r);
    }
    // 2 % margin so that pixels on the outline are not lost to the quad's edge.
    let k = QUAD[vi] * 1.02 * half;
    let offset = axis_u * k.x + axis_v * k.y;
    out.clip = globals.proj * vec4<f32>(c + offset, 1.0);
    out.offset = offset;
    out.centre = c;
    out.radius = r;
    out.color = unpack_color(inst.color);
    return out;
}

@fragment
fn fs_sphere(in: SphereOut) -> FragOut {
    var dir = vec3<f32>(0.0, 0.0, -1.0);
    if !is_orthographic() {
        dir = normalize(in.centre + in.offset);
    }
    // Ray from the quad point (close to the sphere, so no cancellation): o = c + offset.
    let b = dot(dir, in.offset);
    let cc = dot(in.offset, in.offset) - in.radius * in.radius;
    let disc = b * b - cc;
    if disc < 0.0 {
        discard;
    }
    let t = -b - sqrt(disc);
    let local = in.offset + dir * t;
    let hit = in.centre + local;
    let clip = globals.proj * vec4<f32>(hit, 1.0);
    var out: FragOut;
    out.depth = clip.z / clip.w;
    let lit = shade(in.color.rgb, local / in.radius, dir);
    out.color = finish(mix(lit, globals.background.rgb, globals.params.y));
    return out;
}

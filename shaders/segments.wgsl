// Screen-space line segments of a given pixel width: the contact-force network (drawn on
// top in a pass of its own) and the domain's boundary lines (depth-tested, not written).
// Keep `SegmentIn` in sync with `SegmentInstance` in src/render/gpu_types.rs.
// (common.wgsl is prepended.)

struct SegmentIn {
    @location(0) a: vec3<f32>,
    @location(1) width_px: f32,
    @location(2) b: vec3<f32>,
    @location(3) color: u32,
}

struct SegmentOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) color: vec4<f32>,
}

// x: which end (0 = a, 1 = b); y: which side of the centre line.
const ENDS: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(0.0, -1.0),
    vec2<f32>(1.0, -1.0),
    vec2<f32>(1.0, 1.0),
    vec2<f32>(0.0, -1.0),
    vec2<f32>(1.0, 1.0),
    vec2<f32>(0.0, 1.0),
);

// Lines of the scenery: depth from their position.
@vertex
fn vs_segment(@builtin(vertex_index) vi: u32, seg: SegmentIn) -> SegmentOut {
    return segment(vi, seg);
}

// The force overlay, drawn in its own pass over a cleared depth buffer: the depth is the
// contact's place in the force range (the colour's alpha byte), so stronger contacts win.
@vertex
fn vs_force(@builtin(vertex_index) vi: u32, seg: SegmentIn) -> SegmentOut {
    var out = segment(vi, seg);
    let strength = unpack4x8unorm(seg.color).a;
    out.clip.z = (0.01 + 0.98 * strength) * out.clip.w;
    return out;
}

fn segment(vi: u32, seg: SegmentIn) -> SegmentOut {
    var out: SegmentOut;
    out.color = unpack_color(seg.color);
    let ca = globals.view_proj * vec4<f32>(seg.a, 1.0);
    let cb = globals.view_proj * vec4<f32>(seg.b, 1.0);
    if ca.w <= 0.0 || cb.w <= 0.0 {
        out.clip = CLIPPED_OUT;
        return out;
    }
    let half_viewport = 0.5 * globals.viewport.xy;
    let sa = ca.xy / ca.w * half_viewport;
    let sb = cb.xy / cb.w * half_viewport;
    let d = sb - sa;
    let len = length(d);
    var dir = vec2<f32>(1.0, 0.0);
    if len > 1e-4 {
        dir = d / len;
    }
    let perp = vec2<f32>(-dir.y, dir.x);
    let end = ENDS[vi];
    let c = select(ca, cb, end.x > 0.5);
    let offset_ndc = perp * (end.y * 0.5 * seg.width_px) / half_viewport;
    out.clip = vec4<f32>(c.xy + offset_ndc * c.w, c.z, c.w);
    return out;
}

@fragment
fn fs_segment(in: SegmentOut) -> @location(0) vec4<f32> {
    return finish(in.color.rgb);
}

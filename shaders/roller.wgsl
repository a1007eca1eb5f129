// The roller: an analytic cylinder (axis along y, from roller_y.x to roller_y.y) drawn as a
// ray-traced impostor inside its bounding box, with end caps, a teal marker at the rotation
// angle (a stripe along the surface and a spoke on each cap) and dark ticks every 10°.
// Angle convention: at angle 0 the marker points straight down (-z); a positive angle is a
// rotation about +y by the right-hand rule, so the marker's point moves to
// (x, z) = centre + R (-sin a, -cos a). (common.wgsl is prepended.)

struct RollerOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
}

struct FragOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

// Corners of the unit box, two triangles per face.
const BOX: array<vec3<f32>, 36> = array<vec3<f32>, 36>(
    vec3<f32>(0.0, 0.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(1.0, 0.0, 1.0),
    vec3<f32>(0.0, 0.0, 0.0), vec3<f32>(1.0, 0.0, 1.0), vec3<f32>(0.0, 0.0, 1.0),
    vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 1.0, 1.0), vec3<f32>(1.0, 1.0, 0.0),
    vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 1.0, 1.0), vec3<f32>(1.0, 1.0, 1.0),
    vec3<f32>(0.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 1.0), vec3<f32>(0.0, 1.0, 0.0),
    vec3<f32>(0.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(0.0, 1.0, 1.0),
    vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(1.0, 1.0, 0.0), vec3<f32>(1.0, 1.0, 1.0),
    vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(1.0, 1.0, 1.0), vec3<f32>(1.0, 0.0, 1.0),
    vec3<f32>(0.0, 0.0, 0.0), vec3<f32>(1.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0),
    vec3<f32>(0.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 1.0, 0.0),
    vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(1.0, 0.0, 1.0), vec3<f32>(1.0, 1.0, 1.0),
    vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(1.0, 1.0, 1.0), vec3<f32>(0.0, 1.0, 1.0),
);

const STEEL: vec3<f32> = vec3<f32>(0.34, 0.36, 0.40);
const TICK: vec3<f32> = vec3<f32>(0.16, 0.17, 0.19);
const MARKER: vec3<f32> = vec3<f32>(0.00, 0.62, 0.78);
// Angle between ticks, radians (10°).
const TICK_STEP_RAD: f32 = 0.17453292;
// Marker widths as fractions of the radius, kept between 2 and 8 pixels wide on screen
// (half-widths below), so they read in the whole-roller view and in the gap close-up.
const MARKER_HALF: f32 = 0.02;
const MARKER_MIN_HALF_PX: f32 = 2.0;
const MARKER_MAX_HALF_PX: f32 = 8.0;
// Ticks: 1.5 px half-width; on the caps 2 % of the radius (at least 6 px) long.
const TICK_HALF_PX: f32 = 1.5;
const CAP_TICK_LENGTH: f32 = 0.02;
const CAP_TICK_MIN_PX: f32 = 6.0;

@vertex
fn vs_roller(@builtin(vertex_index) vi: u32) -> RollerOut {
    let r = globals.roller.z;
    let lo = vec3<f32>(globals.roller.x - r, globals.roller_y.x, globals.roller.y - r);
    let hi = vec3<f32>(globals.roller.x + r, globals.roller_y.y, globals.roller.y + r);
    let p = mix(lo, hi, BOX[vi]);
    var out: RollerOut;
    out.clip = globals.view_proj * vec4<f32>(p, 1.0);
    out.world = p;
    return out;
}

// The marker direction in the x-z plane (x, z components).
fn marker_dir() -> vec2<f32> {
    let a = globals.roller.w;
    return vec2<f32>(-sin(a), -cos(a));
}

// Metres covered by one pixel at world-relative point p.
fn metres_per_px(p: vec3<f32>) -> f32 {
    return globals.roller_y.z + globals.roller_y.w * length(p - globals.eye.xyz);
}

fn marker_half_m(px: f32) -> f32 {
    return clamp(MARKER_HALF * globals.roller.z, MARKER_MIN_HALF_PX * px, MARKER_MAX_HALF_PX * px);
}

// Colour of the cylinder surface at q (relative to the axis, x-z), px metres per pixel.
fn surface_color(q: vec2<f32>, px: f32) -> vec3<f32> {
    let r = globals.roller.z;
    let u = q / r;
    let m = marker_dir();
    // Arc length from the marker line along the surface.
    let arc = atan2(u.x * m.y - u.y * m.x, dot(u, m)) * r;
    if abs(arc) < marker_half_m(px) {
        return MARKER;
    }
    let step = TICK_STEP_RAD * r;
    if abs(arc - round(arc / step) * step) < TICK_HALF_PX * px {
        return TICK;
    }
    return STEEL;
}

// Colour of an end cap at q (relative to the axis, x-z): the spoke, rim ticks, the hub.
fn cap_color(q: vec2<f32>, px: f32) -> vec3<f32> {
    let r = globals.roller.z;
    let m = marker_dir();
    let along = dot(q, m);
    let across = q.x * m.y - q.y * m.x;
    let radial = length(q);
    if along > 0.0 && abs(across) < marker_half_m(px) {
        return MARKER;
    }
    let tick_length = max(CAP_TICK_LENGTH * r, CAP_TICK_MIN_PX * px);
    let step = TICK_STEP_RAD * radial;
    let arc = atan2(across, along) * radial;
    if radial > r - tick_length && abs(arc - round(arc / step) * step) < TICK_HALF_PX * px {
        return TICK;
    }
    if radial < 0.06 * r {
        return TICK;
    }
    return STEEL * 1.15;
}

@fragment
fn fs_roller(in: RollerOut) -> FragOut {
    let eye = globals.eye.xyz;
    let f = globals.forward.xyz;
    var d = f;
    if !is_orthographic() {
        d = normalize(in.world - eye);
    }
    let o = in.world;
    // Only hits in front of the near plane count.
    let t_min = (globals.forward.w - dot(o - eye, f)) / dot(d, f);
    let centre = vec2<f32>(globals.roller.x, globals.roller.y);
    let r = globals.roller.z;
    let y0 = globals.roller_y.x;
    let y1 = globals.roller_y.y;
    var best_t = 3.0e38;
    var normal = vec3<f32>(0.0);
    var base = STEEL;
    // Side of the cylinder.
    let q0 = vec2<f32>(o.x, o.z) - centre;
    let e = vec2<f32>(d.x, d.z);
    let a = dot(e, e);
    if a > 1e-12 {
        let b = dot(q0, e);
        let disc = b * b - a * (dot(q0, q0) - r * r);
        if disc >= 0.0 {
            let s = sqrt(disc);
            for (var i = 0; i < 2; i++) {
                let t = (-b + select(-s, s, i == 1)) / a;
                let y = o.y + t * d.y;
                if t >= t_min && t < best_t && y >= y0 && y <= y1 {
                    best_t = t;
                    let q = q0 + t * e;
                    normal = vec3<f32>(q.x, 0.0, q.y) / r;
                    base = surface_color(q, metres_per_px(o + t * d));
                }
            }
        }
    }
    // End caps.
    if abs(d.y) > 1e-12 {
        for (var i = 0; i < 2; i++) {
            let yc = select(y0, y1, i == 1);
            let t = (yc - o.y) / d.y;
            let q = q0 + t * e;
            if t >= t_min && t < best_t && dot(q, q) <= r * r {
                best_t = t;
                normal = vec3<f32>(0.0, select(-1.0, 1.0, i == 1), 0.0);
                base = cap_color(q, metres_per_px(o + t * d));
            }
        }
    }
    if best_t > 1.0e38 {
        discard;
    }
    let hit = o + best_t * d;
    var out: FragOut;
    out.depth = depth_of_world(hit);
    out.color = finish(shade(base, to_view_dir(normal), to_view_dir(d)));
    return out;
}

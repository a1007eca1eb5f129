// The roller: an analytic cylinder (axis along y, from roller_y.x to roller_y.y) drawn as a
// ray-traced impostor inside its bounding box, with end caps, a red marker at the rotation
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
const MARKER: vec3<f32> = vec3<f32>(0.80, 0.02, 0.02);
// Half-width of the surface stripe, radians, and of the ticks.
const STRIPE_HALF_RAD: f32 = 0.012;
const TICK_HALF_RAD: f32 = 0.003;
const TICK_STEP_RAD: f32 = 0.17453292;
// Half-width of the cap spoke as a fraction of the radius.
const SPOKE_HALF: f32 = 0.03;
// Rim ticks on the caps: length and half-width as fractions of the radius.
const CAP_TICK_LENGTH: f32 = 0.02;
const CAP_TICK_HALF: f32 = 0.0025;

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

fn surface_color(q: vec2<f32>) -> vec3<f32> {
    let u = q / globals.roller.z;
    let m = marker_dir();
    let delta = atan2(u.x * m.y - u.y * m.x, dot(u, m));
    if abs(delta) < STRIPE_HALF_RAD {
        return MARKER;
    }
    let k = delta / TICK_STEP_RAD;
    if abs(k - round(k)) * TICK_STEP_RAD < TICK_HALF_RAD {
        return TICK;
    }
    return STEEL;
}

fn cap_color(q: vec2<f32>) -> vec3<f32> {
    let r = globals.roller.z;
    let m = marker_dir();
    let along = dot(q, m);
    let across = q.x * m.y - q.y * m.x;
    let radial = length(q);
    if along > 0.0 && abs(across) < SPOKE_HALF * r {
        return MARKER;
    }
    // Short radial ticks at the rim every 10°, turning with the roller.
    let k = atan2(across, along) / TICK_STEP_RAD;
    if radial > (1.0 - CAP_TICK_LENGTH) * r && abs(k - round(k)) * TICK_STEP_RAD * radial < CAP_TICK_HALF * r {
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
                    base = surface_color(q);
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
                base = cap_color(q);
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

//! Renderer tests: shader validation (naga), analytic checks that trust no golden
//! (projection of spheres per preset, depth order, colour-bar ends, force segments, the
//! roller's rotation marker), buffer reuse, errors instead of panics, and golden images.
//!
//! They need a GPU adapter; CI has lavapipe (`mesa-vulkan-drivers`, `WGPU_BACKEND=vulkan`).
//! Without one every GPU test fails with a message saying so; none passes silently.
//! Re-bless the goldens with `SPREADSCOPE_BLESS=1 cargo test --release --test render`.

#[allow(dead_code)]
mod common;
use common::repo_dir;
use std::sync::{Mutex, MutexGuard, OnceLock};

use glam::{DVec2, DVec3};
use spreadscope::render::golden::{check_golden, ImageTolerance};
use spreadscope::render::{
    camera_for, orbit_for, padded_row_bytes, projected_radius_px, shaders, synthetic, world_to_pixel, CameraChoice,
    ColorMap, ColorMode, ContactSegment, DomainBox, ElementData, Legend, Offscreen, OrbitCamera, Projection,
    RenderError, RenderFrame, Renderer, RollerPose, Species, ViewOptions, ViewPreset, CARBON_FIBRE_SRGB, PA12_SRGB,
};

// ---------------------------------------------------------------- helpers

/// One offscreen device shared by every test (device creation costs ~0.5 s on lavapipe).
fn offscreen() -> MutexGuard<'static, Offscreen> {
    static SHARED: OnceLock<Result<Mutex<Offscreen>, String>> = OnceLock::new();
    let shared = SHARED.get_or_init(|| Offscreen::new().map(Mutex::new).map_err(|e| e.to_string()));
    match shared {
        Ok(m) => m.lock().unwrap_or_else(|poisoned| poisoned.into_inner()),
        Err(e) => panic!(
            "the renderer tests need a GPU adapter and found none: {e}\n\
             CI uses lavapipe: apt-get install mesa-vulkan-drivers libvulkan1, WGPU_BACKEND=vulkan"
        ),
    }
}

const SIZE: (u32, u32) = (400, 300);

/// Options that draw only the elements (and forces when asked): no scenery, no legend.
fn bare(preset: ViewPreset) -> ViewOptions {
    ViewOptions {
        show_substrate: false,
        show_domain: false,
        show_roller: false,
        legend: false,
        ..ViewOptions::preset(preset, ColorMode::Species)
    }
}

fn frame_of(spheres: &[([f32; 3], f32, Species)]) -> RenderFrame {
    let mut elements = ElementData::default();
    for (p, r, s) in spheres {
        elements.push(*p, *r, *s, [0.0; 3]);
    }
    RenderFrame {
        elements,
        domain: DomainBox::default(),
        ..RenderFrame::default()
    }
}

fn differs(a: [u8; 4], b: [u8; 4], by: u8) -> bool {
    (0..3).any(|k| a[k].abs_diff(b[k]) > by)
}

/// Count and centroid (pixel units, pixel centres at +0.5) of the pixels that differ from
/// the background colour (taken at the top-left corner).
fn foreground(img: &image::RgbaImage) -> (usize, DVec2) {
    let bg = img.get_pixel(0, 0).0;
    let (mut n, mut sum) = (0usize, DVec2::ZERO);
    for (x, y, p) in img.enumerate_pixels() {
        if differs(p.0, bg, 3) {
            n += 1;
            sum += DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
        }
    }
    (n, if n > 0 { sum / n as f64 } else { sum })
}

fn pixel(img: &image::RgbaImage, p: DVec2) -> [u8; 4] {
    let x = (p.x.floor().max(0.0) as u32).min(img.width() - 1);
    let y = (p.y.floor().max(0.0) as u32).min(img.height() - 1);
    img.get_pixel(x, y).0
}

// ---------------------------------------------------------------- shaders

#[test]
fn every_wgsl_file_parses_and_validates_with_naga() {
    let dir = repo_dir().join("shaders");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| {
            std::path::Path::new(n)
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("wgsl"))
        })
        .collect();
    names.sort();
    assert!(names.len() >= 5, "expected the renderer's shaders in {}", dir.display());
    for name in &names {
        let on_disk = std::fs::read_to_string(dir.join(name)).expect("readable shader");
        let source = shaders::module_source(name)
            .unwrap_or_else(|| panic!("{name} is not used by the renderer (add it to shaders.rs)"));
        assert!(source.contains(&on_disk), "{name}: the embedded copy is stale");
        let module =
            naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
    }
}

// ---------------------------------------------------------------- cameras (no GPU)

#[test]
fn orbit_camera_reproduces_presets_and_moves_as_documented() {
    let frame = synthetic::gap_with_forces(7);
    let aspect = 4.0 / 3.0;
    for preset in ViewPreset::ALL {
        let cam = camera_for(&preset, &frame, aspect);
        let back = OrbitCamera::from_camera(&cam).to_camera();
        assert!((back.eye_m - cam.eye_m).length() < 1e-12, "{preset:?} eye");
        assert!(back.forward().dot(cam.forward()) > 1.0 - 1e-12, "{preset:?} forward");
        assert!(back.true_up().dot(cam.true_up()) > 1.0 - 1e-9, "{preset:?} up");
        let centre = world_to_pixel(&cam, cam.target_m, SIZE).expect("target in front");
        assert!((centre - DVec2::new(200.0, 150.0)).length() < 1e-6, "{preset:?} centre");
    }
    // Side view: +x right, +z up on screen; top view: +x right, +y up.
    let side = camera_for(&ViewPreset::Side, &frame, aspect);
    assert!(side.right().dot(DVec3::X) > 0.999 && side.true_up().dot(DVec3::Z) > 0.999);
    let top = camera_for(&ViewPreset::Top, &frame, aspect);
    assert!(top.right().dot(DVec3::X) > 0.999 && top.true_up().dot(DVec3::Y) > 0.999);

    let mut orbit = orbit_for(&ViewPreset::Iso, &frame, aspect);
    let d0 = orbit.distance_m;
    orbit.zoom(0.5);
    assert!((orbit.distance_m - 0.5 * d0).abs() < 1e-15);
    let t0 = orbit.target_m;
    orbit.orbit(40.0, -25.0);
    assert_eq!(orbit.target_m, t0, "orbiting keeps the target");
    orbit.pan(10.0, 0.0, 300);
    let moved = orbit.target_m - t0;
    assert!(moved.dot(orbit.forward()).abs() < 1e-12 && moved.length() > 0.0);
    // Dragging right moves the scene right: the target moves to the camera's left.
    assert!(moved.dot(orbit.right()) < 0.0);
}

// ---------------------------------------------------------------- analytic GPU checks

#[test]
fn a_sphere_lands_at_its_projected_centre_and_radius_in_every_preset() {
    // The domain's centre is the sphere's centre, so the perspective (iso) view has it on
    // the view axis, where its outline is a circle.
    let centre = [1.0e-3, 0.25e-3, 0.05e-3];
    let r = 60e-6;
    let frame = frame_of(&[(centre, r, Species::Pa12)]);
    let mut off = offscreen();
    for preset in ViewPreset::ALL {
        let out = off.render(&frame, &bare(preset), SIZE.0, SIZE.1).expect("render");
        let c = DVec3::from_array(centre.map(f64::from));
        let expect_c = world_to_pixel(&out.camera, c, SIZE).expect("in front");
        let expect_r = projected_radius_px(&out.camera, c, f64::from(r), SIZE.1);
        let (n, got_c) = foreground(&out.image);
        let got_r = (n as f64 / std::f64::consts::PI).sqrt();
        assert!(
            expect_r > 5.0,
            "{preset:?}: sphere too small to measure ({expect_r} px)"
        );
        assert!(
            (got_c - expect_c).length() <= 1.0,
            "{preset:?}: centre at {got_c}, projected {expect_c}"
        );
        assert!(
            (got_r - expect_r).abs() <= 1.0,
            "{preset:?}: radius {got_r} px, projected {expect_r} px"
        );
    }
}

#[test]
fn a_nearer_sphere_hides_a_farther_one_in_either_draw_order() {
    let mut off = offscreen();
    let small = 40e-6;
    let big = 80e-6;
    // Orthographic side view (looking along +y) and a perspective camera.
    let persp = OrbitCamera {
        target_m: DVec3::new(1e-3, 0.25e-3, 0.1e-3),
        yaw_rad: 0.5,
        pitch_rad: 0.3,
        distance_m: 2e-3,
        projection: Projection::Perspective { fov_y_rad: 0.6 },
    };
    let views = [
        (CameraChoice::Preset(ViewPreset::Side), DVec3::Y),
        (CameraChoice::Orbit(persp), persp.forward()),
    ];
    for (camera, forward) in views {
        let near = DVec3::new(1e-3, 0.25e-3, 0.1e-3);
        let far = near + forward * 0.2e-3;
        let near_p = near.as_vec3().to_array();
        let far_p = far.as_vec3().to_array();
        for near_first in [true, false] {
            let a = (near_p, small, Species::Pa12);
            let b = (far_p, big, Species::CarbonFibre);
            let spheres = if near_first { [a, b] } else { [b, a] };
            let frame = frame_of(&spheres);
            let opts = ViewOptions {
                camera,
                ..bare(ViewPreset::Side)
            };
            let out = off.render(&frame, &opts, SIZE.0, SIZE.1).expect("render");
            let c = world_to_pixel(&out.camera, near, SIZE).expect("in front");
            let centre = pixel(&out.image, c);
            // The near PA12 sphere is light, the far carbon-fibre one dark.
            assert!(
                centre[0] > 120 && centre[0] > CARBON_FIBRE_SRGB[0] + 60,
                "{camera:?} near_first={near_first}: centre pixel {centre:?} is not the near sphere"
            );
            let far_c = world_to_pixel(&out.camera, far, SIZE).expect("in front");
            let ring = far_c
                + (far_c - c).normalize_or(DVec2::X)
                    * 0.8
                    * projected_radius_px(&out.camera, far, f64::from(big), SIZE.1);
            assert!(
                pixel(&out.image, ring)[0] < 90,
                "far sphere visible around the near one"
            );
        }
    }
}

#[test]
fn color_bar_ends_are_the_color_map_ends() {
    let frame = synthetic::pile(300, 3);
    let mut off = offscreen();
    for mode in [
        ColorMode::Speed,
        ColorMode::Ux,
        ColorMode::Height,
        ColorMode::Coordination,
    ] {
        let opts = ViewOptions {
            show_forces: true,
            ..ViewOptions::preset(ViewPreset::Iso, mode)
        };
        let out = off.render(&frame, &opts, SIZE.0, SIZE.1).expect("render");
        assert_eq!(out.legend_panels.len(), 2, "{mode:?}: colour bar and force bar");
        let maps = [mode.colormap().expect("value mode"), ColorMap::Force];
        for (panel, map) in out.legend_panels.iter().zip(maps) {
            let bar = panel.bar.expect("a colour bar");
            let y = bar.y + bar.height / 2;
            let lo = out.image.get_pixel(bar.x, y).0;
            let hi = out.image.get_pixel(bar.x + bar.width - 1, y).0;
            assert_eq!(&lo[..3], &map.low_end(), "{mode:?} {map:?} low end");
            assert_eq!(&hi[..3], &map.high_end(), "{mode:?} {map:?} high end");
        }
        let Legend::Bar(bar) = &out.legends[0] else {
            panic!("{mode:?}: expected a colour bar");
        };
        assert_eq!(bar.unit, mode.display_unit().0);
    }
    // Species mode: swatches of the species colours.
    let out = off
        .render(
            &frame,
            &ViewOptions::preset(ViewPreset::Iso, ColorMode::Species),
            400,
            300,
        )
        .expect("render");
    let Legend::Swatches { entries, .. } = &out.legends[0] else {
        panic!("species mode: expected swatches");
    };
    assert_eq!(entries[0].1, PA12_SRGB);
}

#[test]
fn a_force_segment_joins_the_projected_centres() {
    let (a, b) = ([0.8e-3f32, 0.25e-3, 0.08e-3], [1.4e-3f32, 0.25e-3, 0.2e-3]);
    let mut frame = frame_of(&[(a, 30e-6, Species::Pa12), (b, 30e-6, Species::Pa12)]);
    frame.contacts.push(ContactSegment {
        a_m: a,
        b_m: b,
        force_n: 3e-7,
    });
    let mut off = offscreen();
    for preset in [ViewPreset::Gap, ViewPreset::Iso] {
        let opts = ViewOptions {
            show_forces: true,
            // Spheres faded into the background: only the segment stands out.
            particle_fade: 1.0,
            force_max_width_px: 5.0,
            ..bare(preset)
        };
        let out = off.render(&frame, &opts, SIZE.0, SIZE.1).expect("render");
        let pa = world_to_pixel(&out.camera, DVec3::from_array(a.map(f64::from)), SIZE).unwrap();
        let pb = world_to_pixel(&out.camera, DVec3::from_array(b.map(f64::from)), SIZE).unwrap();
        let dir = (pb - pa).normalize();
        let perp = DVec2::new(-dir.y, dir.x);
        // A single contact has the top of the force range: the map's high end, full width.
        let colour = ColorMap::Force.high_end();
        let is_segment = |p: DVec2| !differs(pixel(&out.image, p), [colour[0], colour[1], colour[2], 255], 4);
        for t in [0.1, 0.5, 0.9] {
            let p = pa + (pb - pa) * t;
            assert!(is_segment(p), "{preset:?}: no segment at t = {t} ({p})");
            assert!(!is_segment(p + perp * 6.0), "{preset:?}: segment too wide at t = {t}");
            assert!(!is_segment(p - perp * 6.0), "{preset:?}: segment too wide at t = {t}");
        }
        assert!(!is_segment(pa - dir * 6.0), "{preset:?}: segment runs past a");
        assert!(!is_segment(pb + dir * 6.0), "{preset:?}: segment runs past b");
    }
}

#[test]
fn the_force_threshold_hides_weak_contacts() {
    let frame = synthetic::gap_with_forces(7);
    let mut forces: Vec<f32> = frame.contacts.iter().map(|c| c.force_n.abs()).collect();
    forces.sort_by(f32::total_cmp);
    let threshold = forces[forces.len() / 2];
    let expected = forces.iter().filter(|f| **f >= threshold).count();
    let opts = ViewOptions {
        show_forces: true,
        force_threshold_n: threshold,
        ..ViewOptions::preset(ViewPreset::Gap, ColorMode::Species)
    };
    let out = offscreen().render(&frame, &opts, 320, 240).expect("render");
    assert_eq!(out.stats.contacts as usize, expected);
    let Legend::Bar(bar) = &out.legends[1] else {
        panic!("expected the force bar");
    };
    let note = format!("{expected} of {} contacts shown", frame.contacts.len());
    assert_eq!(bar.note.as_deref(), Some(note.as_str()));
    // The bar starts at the threshold, in the legend's unit.
    let scale = spreadscope::render::force_unit(f64::from(forces[forces.len() - 1])).1;
    assert!((bar.min - f64::from(threshold) * scale).abs() < 1e-6 * scale);
}

/// Centroid of the roller marker's teal pixels (a colour no force, species or the steel
/// has: little red, much blue).
fn marker_centroid(img: &image::RgbaImage) -> Option<DVec2> {
    let (mut n, mut sum) = (0usize, DVec2::ZERO);
    for (x, y, p) in img.enumerate_pixels() {
        if p.0[0] < 60 && p.0[1] > 90 && p.0[2] > 130 {
            n += 1;
            sum += DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
        }
    }
    (n > 20).then(|| sum / n as f64)
}

#[test]
fn roller_marker_turns_clockwise_in_the_side_view_for_a_positive_angle() {
    // The side view looks along +y with +x right and +z up. A positive angle_rad is a
    // rotation about +y by the right-hand rule, which seen from −y is clockwise: the marker,
    // straight down at 0, swings towards −x (to the left), to centre + R (−sin a, −cos a).
    let mut off = offscreen();
    let roller = RollerPose {
        centre_x_m: 1.0e-3,
        centre_z_m: 5.1e-3,
        radius_m: 5e-3,
        angle_rad: 0.0,
    };
    let mut centroids = Vec::new();
    let mut axis = DVec2::ZERO;
    for angle in [0.0f32, 0.6, 1.2] {
        let frame = RenderFrame {
            roller: Some(RollerPose {
                angle_rad: angle,
                ..roller
            }),
            ..frame_of(&[])
        };
        let opts = ViewOptions {
            show_roller: true,
            ..bare(ViewPreset::Side)
        };
        let out = off.render(&frame, &opts, SIZE.0, SIZE.1).expect("render");
        let got = marker_centroid(&out.image).expect("marker visible");
        // The spoke runs from the axis to the rim: its centroid is half-way out.
        let [mx, mz] = RollerPose {
            angle_rad: angle,
            ..roller
        }
        .marker_point_m();
        let mid = DVec3::new(
            0.5 * f64::from(roller.centre_x_m + mx),
            0.0,
            0.5 * f64::from(roller.centre_z_m + mz),
        );
        let expect = world_to_pixel(&out.camera, mid, SIZE).expect("in front");
        assert!(
            (got - expect).length() < 2.0,
            "angle {angle}: marker at {got}, expected {expect}"
        );
        let c = DVec3::new(f64::from(roller.centre_x_m), 0.0, f64::from(roller.centre_z_m));
        axis = world_to_pixel(&out.camera, c, SIZE).expect("in front");
        centroids.push(got);
    }
    assert!(centroids[0].y > axis.y + 20.0, "at angle 0 the marker points down");
    assert!((centroids[0].x - axis.x).abs() < 1.0, "straight down");
    assert!(
        centroids[1].x < axis.x - 5.0,
        "a positive angle moves the marker left (−x)"
    );
    // Clockwise on screen: with pixel y pointing down, successive arms have a positive
    // cross product.
    for k in 0..2 {
        let (u, v) = (centroids[k] - axis, centroids[k + 1] - axis);
        assert!(u.x * v.y - u.y * v.x > 0.0, "arm {k} -> {}: not clockwise", k + 1);
    }
}

// ---------------------------------------------------------------- buffers, errors

#[test]
fn unchanged_frames_upload_only_the_uniforms_and_buffers_only_grow() {
    let mut off = offscreen();
    let frame = synthetic::pile(400, 11);
    let opts = ViewOptions::preset(ViewPreset::Iso, ColorMode::Height);
    let first = off.render(&frame, &opts, 320, 240).expect("render").stats;
    let again = off.render(&frame, &opts, 320, 240).expect("render").stats;
    assert_eq!(again.bytes_uploaded, 304, "only the 304-byte uniform block changes");
    let mut moved = frame.clone();
    moved.elements.position_m[0][2] += 1e-6;
    let one = off.render(&moved, &opts, 320, 240).expect("render").stats;
    assert!(
        one.bytes_uploaded <= 304 + 64 * 1024,
        "one element re-uploads one chunk"
    );
    let small = synthetic::pile(20, 11);
    let after = off.render(&small, &opts, 320, 240).expect("render").stats;
    assert!(
        after.sphere_capacity_bytes >= first.sphere_capacity_bytes,
        "capacity only grows"
    );
}

#[test]
fn bad_sizes_and_inconsistent_frames_are_errors_not_panics() {
    let mut off = offscreen();
    let frame = synthetic::pile(10, 1);
    let opts = ViewOptions::default();
    let max = off.max_image_side();
    match off.render(&frame, &opts, max + 1, 16) {
        Err(RenderError::SizeTooLarge { width, max: m, .. }) => {
            assert_eq!((width, m), (max + 1, max));
        }
        other => panic!("expected SizeTooLarge, got {other:?}"),
    }
    assert!(matches!(
        off.render(&frame, &opts, 0, 16),
        Err(RenderError::EmptySize { .. })
    ));
    let mut broken = frame.clone();
    broken.elements.radius_m.pop();
    assert!(matches!(
        off.render(&broken, &opts, 64, 64),
        Err(RenderError::InconsistentFrame {
            field: "elements.radius_m",
            ..
        })
    ));
    let bad_opts = ViewOptions {
        particle_fade: 2.0,
        ..ViewOptions::default()
    };
    assert!(matches!(
        off.render(&frame, &bad_opts, 64, 64),
        Err(RenderError::InvalidOption {
            field: "particle_fade",
            ..
        })
    ));
    // Non-finite data is skipped (elements) or yields an empty picture, never a panic.
    let mut odd = frame.clone();
    odd.elements.position_m[0] = [f32::NAN, 0.0, f32::INFINITY];
    odd.elements.radius_m[1] = -1.0;
    odd.contacts[0].force_n = f32::NAN;
    odd.roller = Some(RollerPose {
        centre_x_m: f32::NAN,
        centre_z_m: 1.0,
        radius_m: f32::INFINITY,
        angle_rad: f32::NAN,
    });
    let out = off.render(
        &odd,
        &ViewOptions {
            show_forces: true,
            ..opts.clone()
        },
        64,
        64,
    );
    assert_eq!(out.expect("renders").stats.spheres as usize, frame.elements.len() - 2);
    odd.domain = DomainBox {
        x_min_m: f32::NAN,
        x_max_m: f32::NEG_INFINITY,
        y_width_m: 0.0,
        layer_m: f32::NAN,
    };
    for preset in ViewPreset::ALL {
        let _ = off.render(&odd, &ViewOptions::preset(preset, ColorMode::Height), 64, 64);
    }
    // The device still works afterwards.
    assert!(off.render(&frame, &opts, 64, 64).is_ok());
}

#[test]
fn no_adapter_is_an_error_value_with_a_clear_message() {
    // A backend this build does not include yields no adapter.
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::METAL;
    match Offscreen::with_instance(desc) {
        Err(e @ RenderError::NoAdapter(_)) => {
            assert!(e.to_string().contains("mesa-vulkan-drivers"), "{e}");
        }
        other => panic!("expected NoAdapter, got {other:?}"),
    }
}

/// Renders through the public `Renderer` into a caller-owned texture of `format`.
fn render_into_own_texture(
    off: &Offscreen,
    format: wgpu::TextureFormat,
    frame: &RenderFrame,
    opts: &ViewOptions,
) -> image::RgbaImage {
    let (device, queue) = (off.device(), off.queue());
    let (w, h) = (160u32, 120u32);
    let mut renderer = Renderer::new(device, queue, format);
    renderer.prepare(device, queue, frame, opts, (w, h)).expect("prepare");
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test target"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    let row = padded_row_bytes(w);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("test readback"),
        size: u64::from(row * h),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    renderer.render(&mut encoder, &view).expect("render");
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: Some(h),
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    buffer.slice(..).map_async(wgpu::MapMode::Read, |r| r.expect("map"));
    device.poll(wgpu::PollType::wait_indefinitely()).expect("poll");
    let data = buffer.slice(..).get_mapped_range().expect("mapped");
    let mut pixels = Vec::new();
    for chunk in data.chunks(row as usize).take(h as usize) {
        pixels.extend_from_slice(&chunk[..(w * 4) as usize]);
    }
    image::RgbaImage::from_raw(w, h, pixels).expect("size")
}

#[test]
fn srgb_and_plain_targets_show_the_same_colours() {
    // An explorer's surface is often not sRGB; the shader then encodes by hand.
    let off = offscreen();
    let frame = synthetic::pile(200, 2);
    let opts = ViewOptions {
        legend: false,
        ..ViewOptions::preset(ViewPreset::Iso, ColorMode::Speed)
    };
    let srgb = render_into_own_texture(&off, wgpu::TextureFormat::Rgba8UnormSrgb, &frame, &opts);
    let plain = render_into_own_texture(&off, wgpu::TextureFormat::Rgba8Unorm, &frame, &opts);
    let worst = srgb
        .pixels()
        .zip(plain.pixels())
        .map(|(a, b)| (0..3).map(|k| a.0[k].abs_diff(b.0[k])).max().unwrap_or(0))
        .max()
        .unwrap_or(0);
    // Hardware encoding and the shader's formula round differently by a level or two.
    assert!(worst <= 3, "sRGB and plain targets differ by up to {worst}");
    // A target of the wrong size is an error, not a panic.
    let mut renderer = Renderer::new(off.device(), off.queue(), wgpu::TextureFormat::Rgba8UnormSrgb);
    let mut encoder = off
        .device()
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    let view = off
        .device()
        .create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width: 8,
                height: 8,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default());
    assert!(matches!(
        renderer.render(&mut encoder, &view),
        Err(RenderError::NotPrepared)
    ));
    renderer
        .prepare(off.device(), off.queue(), &frame, &opts, (16, 16))
        .expect("prepare");
    assert!(matches!(
        renderer.render(&mut encoder, &view),
        Err(RenderError::TargetMismatch(_))
    ));
}

// ---------------------------------------------------------------- golden images

/// Per-channel threshold 2: the same backend gives byte-identical pictures run to run, but
/// Vulkan (lavapipe) and GL (llvmpipe) differ by ±1 on a few pixels, and so may another
/// LLVM version or CPU vector width. Up to 0.25 % of the pixels may differ beyond that: a
/// rounding change can flip single impostor-edge pixels, each a whole colour step.
const GOLDEN_TOLERANCE: ImageTolerance = ImageTolerance {
    channel_threshold: 2,
    max_differing_pixels: 320 * 240 / 400,
};

/// Renders one golden case at 320×240; a mismatch is returned so every case is checked.
fn golden(name: &str, frame: &RenderFrame, opts: &ViewOptions, off: &mut Offscreen) -> Option<String> {
    let img = off.render_image(frame, opts, 320, 240).expect("render");
    let path = repo_dir().join("screenshots").join(format!("golden_{name}.png"));
    check_golden(&img, &path, GOLDEN_TOLERANCE).err().map(|e| e.to_string())
}

#[test]
fn golden_images_match() {
    let mut off = offscreen();
    let pile = synthetic::pile(400, 3);
    let fibres = synthetic::fibre_bundle(40, 5);
    let gap = synthetic::gap_with_forces(7);
    let view = ViewOptions::preset;
    let forces = ViewOptions {
        show_forces: true,
        particle_fade: 0.6,
        ..view(ViewPreset::Gap, ColorMode::Species)
    };
    let cases: [(&str, &RenderFrame, ViewOptions); 10] = [
        ("pile_species_iso", &pile, view(ViewPreset::Iso, ColorMode::Species)),
        ("pile_speed_iso", &pile, view(ViewPreset::Iso, ColorMode::Speed)),
        ("pile_ux_side", &pile, view(ViewPreset::Side, ColorMode::Ux)),
        ("pile_height_top", &pile, view(ViewPreset::Top, ColorMode::Height)),
        (
            "pile_coordination_iso",
            &pile,
            view(ViewPreset::Iso, ColorMode::Coordination),
        ),
        ("fibres_species_iso", &fibres, view(ViewPreset::Iso, ColorMode::Species)),
        ("gap_species", &gap, view(ViewPreset::Gap, ColorMode::Species)),
        ("gap_forces", &gap, forces),
        ("gap_speed_side", &gap, view(ViewPreset::Side, ColorMode::Speed)),
        ("gap_species_pass", &gap, view(ViewPreset::Pass, ColorMode::Species)),
    ];
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|(name, frame, opts)| golden(name, frame, opts, &mut off))
        .collect();
    assert!(failures.is_empty(), "golden mismatches:\n{}", failures.join("\n"));
}

/// `render --compare` on the shipped `default` pile: the two passes from one pile, forward
/// above counter, 7.2 ms into the pass (the rollers in the pile's front), at 640 × 360 — the
/// compare layout, the captions and both simulations in one golden. The engine is
/// deterministic, so the picture changes only with the engine or the renderer (re-bless
/// then, as for the other goldens).
#[test]
fn golden_render_compare_on_the_shipped_pile() {
    let _off = offscreen(); // one GPU user at a time
    let out = std::env::temp_dir().join(format!("spreadscope-compare-{}.png", std::process::id()));
    let pile = repo_dir().join("ui/assets/default_pile.json");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_spreadscope"))
        .args(["render", "--state"])
        .arg(&pile)
        .args(["--compare", "forward,counter", "--view", "gap", "--forces"])
        .args(["--size", "640x360", "--time", "0.0200", "--threads", "1", "--out"])
        .arg(&out)
        .output()
        .expect("spreadscope runs");
    assert!(
        status.status.success(),
        "render --compare failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let img = image::open(&out).expect("the PNG reads").to_rgba8();
    let _ = std::fs::remove_file(&out);
    assert_eq!((img.width(), img.height()), (640, 360));
    let tolerance = ImageTolerance {
        channel_threshold: GOLDEN_TOLERANCE.channel_threshold,
        max_differing_pixels: 640 * 360 / 400,
    };
    let path = repo_dir().join("screenshots").join("golden_compare_default.png");
    if let Err(e) = check_golden(&img, &path, tolerance) {
        panic!("{e}");
    }
}

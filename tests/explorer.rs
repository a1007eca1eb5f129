//! The explorer: the snapshot hand-over between the simulation thread and the render loop
//! (no window), the errors it gives without a display or with bad input, and a window test
//! under Xvfb that drives the controls' command path and compares screenshots.
//!
//! The window test starts its own Xvfb (on a free display number, :99 if free) when
//! DISPLAY is unset and Xvfb is installed
//! (packages: xvfb libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0 and a Vulkan or GL
//! driver, e.g. mesa-vulkan-drivers); it is skipped, loudly, only when Xvfb is missing and
//! CI is not `true` (under CI=true a missing Xvfb fails the test).

use spreadscope_ui::explorer;
use spreadscope_ui::live_spread;
#[allow(dead_code)]
#[path = "common/window.rs"]
mod window;

use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use explorer::{
    hook_pair, Command, ExplorerError, ExplorerOptions, Latest, Pattern, SceneSource, SimCommand, SimThread, UiAction,
};

/// The scene the window test opens: the real `quick` preset through the CLI's opener.
const WINDOW_SCENE: &str = "quick";
/// The window test's opener: the engine's spreading run on one simulation thread, as the
/// CLI opens it on 2 cores.
fn window_opener() -> explorer::Opener {
    live_spread::opener(1)
}
/// The stand-in simulation, for the tests of the hand-over and the simulation thread (they
/// test the threading, not the physics, and need steps in microseconds).
fn opener() -> explorer::Opener {
    explorer::synthetic::opener()
}

/// Tests that read or change DISPLAY and friends take this lock (tests run in parallel).
static ENV: Mutex<()> = Mutex::new(());
fn env_lock() -> MutexGuard<'static, ()> {
    ENV.lock().unwrap_or_else(|p| p.into_inner())
}

/// A published value whose every part is derived from its sequence number, so a torn read
/// would show as a mismatch.
struct Stamped {
    sequence: u64,
    payload: Vec<u64>,
}

impl Stamped {
    fn new(sequence: u64) -> Self {
        Self {
            sequence,
            payload: vec![sequence; 1000 + (sequence % 97) as usize],
        }
    }
    fn is_whole(&self) -> bool {
        self.payload.len() == 1000 + (self.sequence % 97) as usize && self.payload.iter().all(|&v| v == self.sequence)
    }
}

#[test]
fn slow_consumer_never_blocks_the_producer() {
    let slot = Arc::new(Latest::new());
    let done = Arc::new(AtomicBool::new(false));
    let published = Arc::new(AtomicU64::new(0));
    let producer = {
        let (slot, done, published) = (Arc::clone(&slot), Arc::clone(&done), Arc::clone(&published));
        std::thread::spawn(move || {
            let mut worst = Duration::ZERO;
            let mut seq = 0;
            while !done.load(Ordering::Relaxed) {
                seq += 1;
                let value = Stamped::new(seq);
                let t = Instant::now();
                slot.publish(value);
                worst = worst.max(t.elapsed());
                published.store(seq, Ordering::Relaxed);
            }
            worst
        })
    };
    // The consumer holds each snapshot for 100 ms, as a very slow frame would.
    let mut held = 0;
    let started = Instant::now();
    while started.elapsed() < Duration::from_millis(600) {
        if let Some(v) = slot.latest() {
            assert!(v.is_whole());
            std::thread::sleep(Duration::from_millis(100));
            held += 1;
        }
    }
    done.store(true, Ordering::Relaxed);
    let worst = producer.join().expect("producer panicked");
    let n = published.load(Ordering::Relaxed);
    // Blocked on the consumer, the producer could publish at most one value per hold (6);
    // free, it publishes thousands. 100 leaves room for a loaded CI machine.
    assert!(held >= 3, "the consumer held only {held} snapshots");
    assert!(n > 100, "the producer published only {n} values in 600 ms");
    // One publish is a pointer swap under a lock; 50 ms allows for preemption on a busy machine.
    assert!(worst < Duration::from_millis(50), "a publish took {worst:?}");
}

#[test]
fn fast_consumer_never_sees_a_torn_snapshot() {
    let slot = Arc::new(Latest::new());
    let done = Arc::new(AtomicBool::new(false));
    let start = Arc::new(std::sync::Barrier::new(2));
    let producer = {
        let (slot, done, start) = (Arc::clone(&slot), Arc::clone(&done), Arc::clone(&start));
        std::thread::spawn(move || {
            start.wait();
            let t = Instant::now();
            let mut seq = 0;
            while t.elapsed() < Duration::from_millis(300) {
                seq += 1;
                assert_eq!(slot.publish(Stamped::new(seq)), seq);
            }
            done.store(true, Ordering::Release);
            seq
        })
    };
    start.wait();
    let (mut seen, mut last) = (0u64, 0u64);
    loop {
        let finished = done.load(Ordering::Acquire);
        if let Some((sequence, v)) = slot.newer_than(last) {
            assert!(v.is_whole(), "torn snapshot at {}", v.sequence);
            assert_eq!(sequence, v.sequence, "slot sequence and value disagree");
            assert!(sequence > last, "went back from {last} to {sequence}");
            last = sequence;
            seen += 1;
        }
        if finished && slot.newer_than(last).is_none() {
            break;
        }
    }
    let published = producer.join().expect("producer panicked");
    assert_eq!(last, published, "the newest value was not the last published");
    assert!(seen >= 10, "saw {seen} of {published} snapshots");
}

#[test]
fn simulation_thread_runs_on_while_a_frame_holds_its_snapshot_and_takes_commands() {
    let opener = Arc::new(opener());
    let sim = SimThread::spawn(SceneSource::Preset("quick".to_owned()), opener, 0).expect("synthetic quick opens");
    let first = sim
        .latest()
        .latest()
        .expect("a snapshot is published before spawn returns");
    // A frame that takes half a second: the simulation must not wait for it.
    std::thread::sleep(Duration::from_millis(500));
    let later = sim.latest().latest().expect("snapshot");
    assert!(
        later.snapshot.stats.steps > first.snapshot.stats.steps,
        "no steps while the consumer held a snapshot ({} -> {})",
        first.snapshot.stats.steps,
        later.snapshot.stats.steps
    );
    drop(first);

    sim.send(Command::Sim(SimCommand::SetPattern(Pattern::Counter)));
    sim.send(Command::Sim(SimCommand::SetOmegaRadS(3.0 * PI)));
    let omega = wait_snapshot(&sim, |p| {
        (p.snapshot.stats.roller_omega_y_rad_s + 3.0 * PI).abs() < 1e-9
    });
    assert!(
        omega.is_some(),
        "the counter-rotating 3π rad/s never showed in a snapshot"
    );

    // `none` is refused while |ω| > 0, and the refusal reaches the UI as a notice.
    sim.send(Command::Sim(SimCommand::SetPattern(Pattern::None)));
    let refused = wait_snapshot(&sim, |p| p.run.notice.as_ref().is_some_and(|n| n.is_error));
    assert!(refused.is_some(), "no refusal notice for `none` with |ω| > 0");

    sim.send(Command::Pause);
    let paused = wait_snapshot(&sim, |p| p.run.paused).expect("pause shows");
    std::thread::sleep(Duration::from_millis(200));
    let still = sim.latest().latest().expect("snapshot");
    assert_eq!(
        still.snapshot.stats.steps, paused.snapshot.stats.steps,
        "steps while paused"
    );
    sim.send(Command::Step);
    let stepped = wait_snapshot(&sim, |p| p.snapshot.stats.steps > paused.snapshot.stats.steps);
    assert!(stepped.is_some(), "single step did not advance");
    sim.send(Command::Reset);
    let reset = wait_snapshot(&sim, |p| p.run.generation == 1).expect("reset re-opens");
    assert!(reset.snapshot.stats.steps < stepped.map_or(u64::MAX, |s| s.snapshot.stats.steps + 1000));
}

fn wait_snapshot(sim: &SimThread, accept: impl Fn(&explorer::Published) -> bool) -> Option<Arc<explorer::Published>> {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        if let Some(p) = sim.latest().latest().filter(|p| accept(p)) {
            return Some(p);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

#[test]
fn no_display_is_a_clear_error_not_a_panic() {
    let _env = env_lock();
    let saved: Vec<_> = ["DISPLAY", "WAYLAND_DISPLAY"].map(|k| (k, std::env::var_os(k))).into();
    for (k, _) in &saved {
        std::env::remove_var(k);
    }
    let result = explorer::run_explorer(ExplorerOptions::default(), opener());
    for (k, v) in saved {
        if let Some(v) = v {
            std::env::set_var(k, v);
        }
    }
    let err = result.expect_err("no display must be an error");
    assert!(matches!(err, ExplorerError::NoDisplay(_)), "{err:?}");
    let text = err.to_string();
    assert!(
        text.contains("DISPLAY") && text.contains("spreadscope run") && text.contains("spreadscope render"),
        "{text}"
    );
    assert_eq!(err.exit_code(), 1);
}

#[test]
fn bad_input_is_exit_status_2_before_any_window() {
    let _env = env_lock();
    let saved = std::env::var_os("DISPLAY");
    // Any DISPLAY passes the first check; the scene fails before a window is opened.
    std::env::set_var("DISPLAY", saved.clone().unwrap_or_else(|| ":99".into()));
    let opts = ExplorerOptions {
        scene: SceneSource::Preset("no-such-preset".to_owned()),
        ..ExplorerOptions::default()
    };
    let scene = explorer::run_explorer(opts, window_opener());
    let timing = explorer::run_explorer(
        ExplorerOptions {
            exit_after_s: Some(f64::NAN),
            ..ExplorerOptions::default()
        },
        opener(),
    );
    match saved {
        Some(v) => std::env::set_var("DISPLAY", v),
        None => std::env::remove_var("DISPLAY"),
    }
    let scene = scene.expect_err("unknown preset");
    assert!(matches!(scene, ExplorerError::Scene { .. }), "{scene:?}");
    assert!(scene.to_string().contains("no-such-preset"), "{scene}");
    assert_eq!(scene.exit_code(), 2);
    let timing = timing.expect_err("NaN seconds");
    assert!(timing.to_string().contains("exit_after_s"), "{timing}");
    assert_eq!(timing.exit_code(), 2);
}

#[test]
fn window_takes_roller_commands_keeps_drawing_and_its_3d_view_changes() {
    // Held throughout: the other tests change DISPLAY.
    let _env = env_lock();
    let Some(_display) = window::display() else {
        return;
    };
    let (hooks, mut driver) = hook_pair();
    let opts = ExplorerOptions {
        scene: SceneSource::Preset(WINDOW_SCENE.to_owned()),
        // A safety net: the test quits the window itself long before.
        exit_after_s: Some(900.0),
        verbose: true,
        test_hooks: Some(hooks),
        ..ExplorerOptions::default()
    };
    let window = std::thread::spawn(move || explorer::run_explorer(opts, window_opener()));
    let secs = Duration::from_secs;
    let Ok(first) = driver.wait_for(secs(120), |r| r.frame >= 3) else {
        let result = window.join().expect("explorer thread panicked");
        panic!("no frames from the explorer: {result:?}");
    };
    let shot_a = driver.screenshot(secs(30)).expect("first screenshot");

    // The same path as the pattern buttons and the sliders.
    assert!(driver.act(UiAction::SetPattern(Pattern::Counter)));
    assert!(driver.act(UiAction::SetSpeedMmS(150.0)));
    assert!(driver.act(UiAction::SetOmegaRadS(3.0 * PI)));
    // The pile settles first (~37 000 steps of `quick`): a minute on an idle core, several
    // beside other work, so the wait is a ceiling for a loaded machine, not a speed target.
    let took = driver.wait_for(secs(480), |r| {
        let s = &r.stats;
        (s.roller_omega_y_rad_s + 3.0 * PI).abs() < 1e-6
            && s.stage == "spreading"
            && (s.roller_v_m_s - 0.150).abs() < 1e-9
    });
    let took = match took {
        Ok(r) => r,
        Err(last) => panic!("the simulation never showed counter-rotation at 3π rad/s and 150 mm/s: {last}"),
    };
    // A few seconds on, the roller and the powder have moved: more than 0.5 % of the 3D
    // view's pixels differ. A slow scene gets more time (a screenshot every 2 s, 60 s at most).
    let started = Instant::now();
    let (shot_b, changed, area) = loop {
        std::thread::sleep(secs(2));
        let shot = driver.screenshot(secs(30)).expect("second screenshot");
        let (changed, area) = window::changed_pixels(&shot_a.image, &shot.image, shot.viewport_px);
        if changed * 200 > area || started.elapsed() > secs(60) {
            break (shot, changed, area);
        }
    };
    let later = driver.latest().expect("reports");
    driver.quit();
    let result = window.join().expect("explorer thread panicked");
    result.expect("the explorer closes cleanly");

    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let _ = shot_a.image.save(dir.join("explorer-a.png"));
    let _ = shot_b.image.save(dir.join("explorer-b.png"));
    let frames = later.frame - took.frame;
    let fps = frames as f64 / (later.wall_s - took.wall_s);
    eprintln!(
        "explorer window test: {frames} frames in {:.1} s ({fps:.1} frames/s, window's own meter {:.1}), \
         first frame after {:.1} s, {changed} of {area} 3D-view pixels changed, screenshots in {}",
        later.wall_s - took.wall_s,
        later.fps,
        first.wall_s,
        dir.display()
    );
    // Frames kept coming while the simulation ran (a loose bound: CI machines vary).
    assert!(fps >= 5.0, "only {fps:.1} frames/s");
    // The panels are a cached layer, redrawn on input, for a screenshot or 5× a second — not
    // every frame (egui's repaint request for the frame's own RedrawRequested event once
    // counted as input and redrew them every frame). At ≥ 15 frames/s that is at most every
    // other frame, screenshots (one per 2 s) included; slower, 5× a second is most frames.
    let panel_draws = later.panel_draws - took.panel_draws;
    if fps >= 15.0 {
        assert!(
            panel_draws * 2 <= frames,
            "the panels were redrawn {panel_draws} times in {frames} frames"
        );
    }
    assert!(later.stats.steps > took.stats.steps, "the simulation stopped");

    let [x, y, w, h] = shot_b.viewport_px;
    assert!(w > 100 && h > 100, "3D view rect {:?}", shot_b.viewport_px);
    assert!(x + w <= shot_b.image.width() && y + h <= shot_b.image.height());
    assert_eq!(shot_a.viewport_px, shot_b.viewport_px, "the layout moved");
    assert!(
        changed * 200 > area,
        "only {changed} of {area} 3D-view pixels changed between the screenshots ({:.0} s apart)",
        started.elapsed().as_secs_f64() + 2.0
    );
    // The 3D view is drawn: not a flat fill.
    let mut colours: Vec<[u8; 4]> = (y..y + h)
        .step_by(7)
        .flat_map(|yy| (x..x + w).step_by(7).map(move |xx| (xx, yy)))
        .map(|(xx, yy)| shot_b.image.get_pixel(xx, yy).0)
        .collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 20, "the 3D view has only {} colours", colours.len());
}

// ---------------------------------------------------------------- compare mode and fork

/// The compare and fork tests open the engine's `default` scene from its shipped pile (no
/// settling: the pass starts at once), one thread per simulation.
fn default_scene() -> SceneSource {
    SceneSource::Preset("default".to_owned())
}

/// Advances `sim` by `calls` single `advance(0)` slices (25 steps each).
fn step_live(sim: &mut dyn explorer::LiveSim, calls: usize) {
    for _ in 0..calls {
        sim.advance(Duration::ZERO).expect("advance");
    }
}

#[test]
fn compare_sides_start_bit_identical_and_part_only_by_their_patterns() {
    let opener = Arc::new(window_opener());
    // Equal patterns: the two copies start in one state and stay in it, step for step.
    let [mut a, mut b] = explorer::open_compare(&default_scene(), &opener, [Pattern::Forward; 2], 0).expect("opens");
    let digest = |s: &dyn explorer::LiveSim| s.state_digest().expect("the engine has a digest");
    assert_eq!(digest(a.as_ref()), digest(b.as_ref()));
    step_live(a.as_mut(), 8);
    step_live(b.as_mut(), 8);
    assert_eq!(a.snapshot().stats.steps, b.snapshot().stats.steps);
    assert_eq!(digest(a.as_ref()), digest(b.as_ref()), "equal patterns drifted apart");

    // Different patterns: the same powder, the roller turning the other way.
    let [mut f, mut c] =
        explorer::open_compare(&default_scene(), &opener, [Pattern::Forward, Pattern::Counter], 0).expect("opens");
    step_live(f.as_mut(), 8);
    step_live(c.as_mut(), 8);
    let (sf, sc) = (f.snapshot().stats, c.snapshot().stats);
    assert_eq!(sf.steps, sc.steps);
    assert!(
        sf.roller_omega_y_rad_s > 0.0,
        "forward side ω_y {}",
        sf.roller_omega_y_rad_s
    );
    assert_eq!(sc.roller_omega_y_rad_s, -sf.roller_omega_y_rad_s, "counter side");
    assert_eq!(sf.roller_x_m, sc.roller_x_m, "the rollers travel alike");
    assert_ne!(digest(f.as_ref()), digest(c.as_ref()));
}

#[test]
fn a_fork_is_the_running_simulation_at_the_fork_step_bit_for_bit() {
    let opener = Arc::new(window_opener());
    let sim = SimThread::spawn(default_scene(), Arc::clone(&opener), 0).expect("default opens");
    wait_snapshot(&sim, |p| p.snapshot.stats.steps >= 50).expect("it runs");
    // Paused, the running state stands still: two forks of it are the same state, at the
    // step the thread shows.
    sim.send(Command::Pause);
    let paused = wait_snapshot(&sim, |p| p.run.paused).expect("pauses");
    let mut one = sim.fork().expect("fork");
    let mut two = sim.fork().expect("fork");
    assert_eq!(one.snapshot().stats.steps, paused.snapshot.stats.steps);
    assert_eq!(one.state_digest(), two.state_digest());
    // The child goes its own way: another pattern reaches it alone.
    explorer::set_pattern(two.as_mut(), Pattern::Counter).expect("counter");
    step_live(one.as_mut(), 4);
    step_live(two.as_mut(), 4);
    assert!(one.snapshot().stats.roller_omega_y_rad_s > 0.0);
    assert!(two.snapshot().stats.roller_omega_y_rad_s < 0.0);
    let still = sim.latest().latest().expect("snapshot");
    assert_eq!(
        still.snapshot.stats.steps, paused.snapshot.stats.steps,
        "the parent moved while paused"
    );
    assert!(
        still.snapshot.stats.roller_omega_y_rad_s > 0.0,
        "the parent's pattern changed"
    );
    // A forked simulation runs on its own thread like any other.
    let child = SimThread::spawn_sim(one, default_scene(), opener, 0).expect("the fork runs");
    wait_snapshot(&child, |p| p.snapshot.stats.steps > paused.snapshot.stats.steps + 100).expect("the fork advances");
}

/// First impression (the explorer's opening view): on the shipped `default` pile the
/// explorer opens on the pass view, which holds the roller's lowest line (where the
/// teaching marks are) and the pile the roller is about to meet, at the 3D view's aspect of
/// a 960 × 540 window; the gap view shows no powder at all then. The packing density is not
/// reported at opening (the bed behind the roller is empty), and the snapshot says from
/// where it will be.
#[test]
fn the_explorer_opens_on_a_view_of_the_gap_and_the_pile() {
    let opener = window_opener();
    let sim = opener(&default_scene()).expect("default opens");
    let snap = sim.snapshot();
    let frame = &snap.frame;
    let view = ExplorerOptions::default().view;
    assert_eq!(view, spreadscope::render::ViewPreset::Pass);
    let aspect = 698.0 / 330.0;
    let x_range = |preset| {
        let o = spreadscope::render::orbit_for(&preset, frame, aspect);
        let spreadscope::render::Projection::Orthographic { height_m } = o.projection else {
            panic!("side views are orthographic");
        };
        let w = height_m * aspect;
        (o.target_m.x - 0.5 * w, o.target_m.x + 0.5 * w)
    };
    let lowest = f64::from(frame.roller.expect("a roller").centre_x_m);
    let xs: Vec<f64> = (0..frame.elements.len())
        .map(|i| f64::from(frame.elements.position_m[i][0]))
        .collect();
    let in_view = |(a, b): (f64, f64)| xs.iter().filter(|&&x| (a..=b).contains(&x)).count();
    let pass = x_range(view);
    assert!(
        pass.0 < lowest && lowest < pass.1,
        "lowest line {lowest} outside {pass:?}"
    );
    assert!(
        in_view(pass) >= 100,
        "{} of {} elements in the pass view {pass:?}",
        in_view(pass),
        xs.len()
    );
    assert_eq!(in_view(x_range(spreadscope::render::ViewPreset::Gap)), 0);
    let s = &snap.stats;
    assert!(s.packing_density.is_nan(), "{}", s.packing_density);
    assert!(
        s.packing_from_x_m > s.roller_x_m,
        "{} vs {}",
        s.packing_from_x_m,
        s.roller_x_m
    );
}

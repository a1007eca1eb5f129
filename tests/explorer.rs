//! The explorer: the snapshot hand-over between the simulation thread and the render loop
//! (no window), the errors it gives without a display or with bad input, and a window test
//! under Xvfb that drives the controls' command path and compares screenshots.
//!
//! The window test starts its own Xvfb (on a free display number, :99 if free) when
//! DISPLAY is unset and Xvfb is installed
//! (packages: xvfb libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0 and a Vulkan or GL
//! driver, e.g. mesa-vulkan-drivers); it is skipped, loudly, only when Xvfb is missing and
//! CI is not `true` (under CI=true a missing Xvfb fails the test).

#[allow(dead_code, unused_imports)]
#[path = "../ui/explorer/mod.rs"]
mod explorer;
#[allow(dead_code)]
#[path = "../ui/live_spread.rs"]
mod live_spread;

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

/// A display for the window test: DISPLAY as set, or an Xvfb of our own on a free display
/// number (`-displayfd`; :99 when free), stopped with SIGTERM on drop so it removes its
/// lock and socket. `None` (with a loud message) when Xvfb is not installed.
struct Display {
    xvfb: Option<std::process::Child>,
}

impl Drop for Display {
    fn drop(&mut self) {
        if let Some(child) = &mut self.xvfb {
            let pid = child.id().to_string();
            let terminated = std::process::Command::new("kill").args(["-TERM", &pid]).status();
            if !terminated.is_ok_and(|s| s.success()) {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }
}

fn display() -> Option<Display> {
    if std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty()) {
        return Some(Display { xvfb: None });
    }
    use std::io::BufRead;
    let spawned = std::process::Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn();
    let mut child = match spawned {
        Ok(c) => c,
        Err(e) => {
            // CI installs Xvfb (.ci/run): there a missing one is a failure, not a skip.
            assert!(
                std::env::var("CI").map_or(true, |v| v != "true"),
                "CI=true but Xvfb cannot be started ({e}): the explorer window test must run in CI"
            );
            // Written to the process's stderr, not through eprintln!, which the test
            // harness captures: the skip shows in the test output.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "\n*** SKIPPED the explorer window test: cannot start Xvfb ({e}); install xvfb ***\n"
            );
            return None;
        }
    };
    // Xvfb writes the display number once it accepts connections.
    let mut line = String::new();
    if let Some(out) = child.stdout.take() {
        let _ = std::io::BufReader::new(out).read_line(&mut line);
    }
    let number = line.trim();
    assert!(!number.is_empty(), "Xvfb did not report a display number");
    std::env::set_var("DISPLAY", format!(":{number}"));
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join("spreadscope-xdg");
        let _ = std::fs::create_dir_all(&dir);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
    Some(Display { xvfb: Some(child) })
}

/// Pixels (of the rect x, y, w, h) that differ by more than 8 in any channel.
fn changed_pixels(a: &image::RgbaImage, b: &image::RgbaImage, rect: [u32; 4]) -> (u64, u64) {
    let [x0, y0, w, h] = rect;
    let mut changed = 0;
    for y in y0..(y0 + h).min(a.height()) {
        for x in x0..(x0 + w).min(a.width()) {
            let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            if (0..3).any(|c| p[c].abs_diff(q[c]) > 8) {
                changed += 1;
            }
        }
    }
    (changed, u64::from(w) * u64::from(h))
}

#[test]
fn window_takes_roller_commands_keeps_drawing_and_its_3d_view_changes() {
    // Held throughout: the other tests change DISPLAY.
    let _env = env_lock();
    let Some(_display) = display() else {
        return;
    };
    let (hooks, mut driver) = hook_pair();
    let opts = ExplorerOptions {
        scene: SceneSource::Preset(WINDOW_SCENE.to_owned()),
        // A safety net: the test quits the window itself long before.
        exit_after_s: Some(300.0),
        verbose: true,
        test_hooks: Some(hooks),
        ..ExplorerOptions::default()
    };
    let window = std::thread::spawn(move || explorer::run_explorer(opts, window_opener()));
    let secs = Duration::from_secs;
    let first = match driver.wait_for(secs(120), |r| r.frame >= 3) {
        Ok(r) => r,
        Err(_) => {
            let result = window.join().expect("explorer thread panicked");
            panic!("no frames from the explorer: {result:?}");
        }
    };
    let shot_a = driver.screenshot(secs(30)).expect("first screenshot");

    // The same path as the pattern buttons and the sliders.
    assert!(driver.act(UiAction::SetPattern(Pattern::Counter)));
    assert!(driver.act(UiAction::SetSpeedMmS(150.0)));
    assert!(driver.act(UiAction::SetOmegaRadS(3.0 * PI)));
    let took = driver.wait_for(secs(120), |r| {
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
        let (changed, area) = changed_pixels(&shot_a.image, &shot.image, shot.viewport_px);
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

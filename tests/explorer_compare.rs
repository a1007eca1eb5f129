//! The explorer's compare mode in a window, under Xvfb as tests/explorer.rs's window test
//! (its own test binary: winit allows one event loop per process): two views, each side
//! with its own pattern, a change that reaches one side only, frames that keep coming.

use spreadscope_ui::explorer;
use spreadscope_ui::live_spread;
#[allow(dead_code)]
#[path = "common/window.rs"]
mod window;

use std::f64::consts::PI;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use explorer::{hook_pair, ExplorerOptions, Pattern, SceneSource, UiAction};

/// The engine's `default` scene from its shipped pile (the pass starts at once).
fn default_scene() -> SceneSource {
    SceneSource::Preset("default".to_owned())
}

#[test]
fn compare_window_draws_two_views_and_a_pattern_change_reaches_one_side() {
    let Some(_display) = window::display() else {
        return;
    };
    let (hooks, mut driver) = hook_pair();
    let opts = ExplorerOptions {
        scene: default_scene(),
        exit_after_s: Some(300.0),
        verbose: true,
        test_hooks: Some(hooks),
        compare: Some([Pattern::Forward, Pattern::Counter]),
        ..ExplorerOptions::default()
    };
    let window = std::thread::spawn(move || explorer::run_explorer(opts, live_spread::opener(1)));
    let secs = Duration::from_secs;
    if driver
        .wait_for(secs(120), |r| r.frame >= 3 && !r.others.is_empty())
        .is_err()
    {
        let result = window.join().expect("explorer thread panicked");
        panic!("no compare frames from the explorer: {result:?}");
    }
    let shot_a = driver.screenshot(secs(30)).expect("first screenshot");
    assert_eq!(shot_a.viewports_px.len(), 2, "two views");
    let [top, bottom] = [shot_a.viewports_px[0], shot_a.viewports_px[1]];
    assert!(
        top[2] > 100 && top[3] > 60 && bottom[3] > 60,
        "views {top:?} {bottom:?}"
    );
    assert!(bottom[1] >= top[1] + top[3], "the second view is below the first");

    // Each side shows its own pattern; a change on the bottom side reaches only it.
    let both = driver
        .wait_for(secs(60), |r| {
            r.stats.roller_omega_y_rad_s > 0.0 && r.others.first().is_some_and(|o| o.stats.roller_omega_y_rad_s < 0.0)
        })
        .unwrap_or_else(|last| panic!("the two sides never showed forward above counter: {last}"));
    let top_omega = both.stats.roller_omega_y_rad_s;
    assert!(driver.act(UiAction::ForSide(1, Box::new(UiAction::SetOmegaRadS(3.0 * PI)))));
    let took = driver
        .wait_for(secs(60), |r| {
            r.others
                .first()
                .is_some_and(|o| (o.stats.roller_omega_y_rad_s + 3.0 * PI).abs() < 1e-6)
        })
        .unwrap_or_else(|last| panic!("the bottom side never showed −3π rad/s: {last}"));
    assert_eq!(took.stats.roller_omega_y_rad_s, top_omega, "the top side changed too");

    // Frames keep coming and both views change, and differ from each other.
    let started = Instant::now();
    let (shot_b, changed) = loop {
        std::thread::sleep(secs(2));
        let shot = driver.screenshot(secs(30)).expect("second screenshot");
        let changed: Vec<(u64, u64)> = shot
            .viewports_px
            .iter()
            .map(|r| window::changed_pixels(&shot_a.image, &shot.image, *r))
            .collect();
        if changed.iter().all(|(c, a)| c * 200 > *a) || started.elapsed() > secs(60) {
            break (shot, changed);
        }
    };
    let later = driver.latest().expect("reports");
    // Paused, the views stand still: switching the teaching marks off is then the only
    // change, and it shows in both views (the arrows at the rollers' lowest lines).
    assert!(driver.act(UiAction::Pause));
    driver
        .wait_for(secs(30), |r| r.paused && r.others.first().is_some_and(|o| o.paused))
        .expect("both sides pause");
    std::thread::sleep(Duration::from_millis(500));
    let marks_on = driver.screenshot(secs(30)).expect("screenshot, marks on");
    assert!(driver.act(UiAction::SetTeachingMarks(false)));
    std::thread::sleep(Duration::from_millis(500));
    let marks_off = driver.screenshot(secs(30)).expect("screenshot, marks off");
    for r in &marks_on.viewports_px {
        let (c, _) = window::changed_pixels(&marks_on.image, &marks_off.image, *r);
        assert!(c > 50, "the teaching marks changed only {c} pixels of view {r:?}");
    }
    // Back to one view, then the fork button's path: the top side copied, going on below
    // with counter-rotation.
    assert!(driver.act(UiAction::EndCompare));
    driver
        .wait_for(secs(30), |r| r.others.is_empty())
        .expect("compare ends");
    assert!(driver.act(UiAction::Fork(Pattern::Counter)));
    let forked = driver
        .wait_for(secs(60), |r| {
            r.others
                .first()
                .is_some_and(|o| o.stats.roller_omega_y_rad_s < 0.0 && o.stats.steps > r.stats.steps)
        })
        .unwrap_or_else(|last| panic!("no counter-rotating fork ran below: {last}"));
    assert!(forked.stats.roller_omega_y_rad_s > 0.0, "the parent's pattern changed");
    driver.quit();
    window
        .join()
        .expect("explorer thread panicked")
        .expect("closes cleanly");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let _ = shot_b.image.save(dir.join("explorer-compare.png"));
    let fps = (later.frame - took.frame) as f64 / (later.wall_s - took.wall_s);
    eprintln!(
        "explorer compare test: {fps:.1} frames/s, view pixels changed {changed:?}, steps {} / {}",
        later.stats.steps, later.others[0].stats.steps
    );
    assert!(fps >= 5.0, "only {fps:.1} frames/s");
    for (k, (c, a)) in changed.iter().enumerate() {
        assert!(c * 200 > *a, "view {k}: only {c} of {a} pixels changed");
    }
    // The two views show different states: compare them pixel by pixel at equal size.
    let [t, b] = [shot_b.viewports_px[0], shot_b.viewports_px[1]];
    let h = t[3].min(b[3]);
    let top_img = image::imageops::crop_imm(&shot_b.image, t[0], t[1], t[2], h).to_image();
    let bottom_img = image::imageops::crop_imm(&shot_b.image, b[0], b[1], b[2], h).to_image();
    let (differ, area) = window::changed_pixels(&top_img, &bottom_img, [0, 0, t[2].min(b[2]), h]);
    assert!(
        differ * 100 > area,
        "the two views look alike: {differ} of {area} pixels differ"
    );
    assert!(later.stats.steps > took.stats.steps && later.others[0].stats.steps > took.others[0].stats.steps);
}

//! What the explorer's window tests share: a display (DISPLAY, or an Xvfb of their own)
//! and a pixel-change count. Each window test runs in its own test binary: winit allows
//! one event loop per process.

/// A display for the window test: DISPLAY as set, or an Xvfb of our own on a free display
/// number (`-displayfd`; :99 when free), stopped with SIGTERM on drop so it removes its
/// lock and socket. `None` (with a loud message) when Xvfb is not installed.
pub struct Display {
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

pub fn display() -> Option<Display> {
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
pub fn changed_pixels(a: &image::RgbaImage, b: &image::RgbaImage, rect: [u32; 4]) -> (u64, u64) {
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

//! [`ExplorerError`]: why the explorer could not start or finish, each message naming what is
//! missing and pointing at the headless commands; and [`create_event_loop`], which checks
//! for a display first and turns winit's panics (a missing libXcursor or libxkbcommon-x11)
//! into errors.

use std::panic::{catch_unwind, AssertUnwindSafe};

use winit::event_loop::EventLoop;

/// The hint every environment error ends with.
pub const HEADLESS_HINT: &str =
    "`spreadscope run` and `spreadscope render` work without a window (headless, PNG output)";

/// Debian packages a window under X11 needs (PLATFORM.md).
pub const X11_PACKAGES: &str = "libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0";

/// Why the explorer could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum ExplorerError {
    /// An option is out of range (exit status 2).
    #[error("{field}: {message}")]
    InvalidOption {
        /// The option, e.g. `exit_after_s`.
        field: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The initial scene could not be opened (exit status 2).
    #[error("could not open {source_label}: {message}")]
    Scene {
        /// What was asked for, e.g. `preset quick`.
        source_label: String,
        /// The opener's message.
        message: String,
    },
    /// Neither DISPLAY nor WAYLAND_DISPLAY is set, or the display cannot be used.
    #[error("no display: {0}; start the explorer inside a desktop session or under Xvfb (`Xvfb :99 & DISPLAY=:99 spreadscope explore`); {HEADLESS_HINT}")]
    NoDisplay(String),
    /// The window system could not be initialised (typically a missing X library).
    #[error("cannot open a window: {0}; on Debian/Ubuntu install {X11_PACKAGES}; {HEADLESS_HINT}")]
    WindowSystem(String),
    /// No GPU adapter (no Vulkan or GL driver, not even a software one).
    #[error("no GPU driver: {0}; install a Vulkan or GL driver (for a software one, Debian's `mesa-vulkan-drivers libvulkan1`); {HEADLESS_HINT}")]
    NoGpu(String),
    /// A GPU operation failed after start-up.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// The screenshot could not be taken or written.
    #[error("screenshot: {0}")]
    Screenshot(String),
    /// The simulation thread could not be started.
    #[error("simulation thread: {0}")]
    Thread(String),
}

impl ExplorerError {
    /// The exit status INTERFACE.md gives it: 2 for bad input (an option, the scene), else 1.
    pub fn exit_code(&self) -> i32 {
        match self {
            ExplorerError::InvalidOption { .. } | ExplorerError::Scene { .. } => 2,
            _ => 1,
        }
    }
}

/// Checks that a display is reachable in principle (this build speaks X11; on a Wayland
/// desktop it goes through XWayland's DISPLAY).
pub fn check_display() -> Result<(), ExplorerError> {
    if cfg!(any(
        target_os = "windows",
        target_os = "macos",
        target_os = "ios",
        target_os = "android"
    )) {
        return Ok(());
    }
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") {
        return Ok(());
    }
    if set("WAYLAND_DISPLAY") {
        return Err(ExplorerError::NoDisplay(
            "WAYLAND_DISPLAY is set but DISPLAY is not, and this build opens windows through X11 \
             (enable XWayland so that DISPLAY is set)"
                .to_owned(),
        ));
    }
    Err(ExplorerError::NoDisplay(
        "neither DISPLAY nor WAYLAND_DISPLAY is set".to_owned(),
    ))
}

/// Creates winit's event loop (allowed off the main thread, so tests can open the
/// explorer), turning its errors and panics into [`ExplorerError::WindowSystem`]. winit's
/// X11 backend loads libX11, libXcursor, libXrandr, libXi and libxkbcommon-x11 at run time
/// and panics when one is missing; the default panic message is silenced meanwhile.
pub fn create_event_loop() -> Result<EventLoop<()>, ExplorerError> {
    check_display()?;
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let built = catch_unwind(AssertUnwindSafe(|| {
        let mut builder = EventLoop::builder();
        #[cfg(all(unix, not(any(target_os = "macos", target_os = "ios", target_os = "android"))))]
        {
            use winit::platform::x11::EventLoopBuilderExtX11;
            builder.with_any_thread(true);
        }
        builder.build()
    }));
    std::panic::set_hook(hook);
    match built {
        Ok(Ok(event_loop)) => Ok(event_loop),
        Ok(Err(e)) => Err(classify(e.to_string())),
        Err(payload) => {
            let text = if let Some(s) = payload.downcast_ref::<&str>() {
                (*s).to_owned()
            } else if let Some(s) = payload.downcast_ref::<String>() {
                s.clone()
            } else {
                "winit panicked without a message".to_owned()
            };
            Err(classify(text))
        }
    }
}

/// A display that refuses connections is a display problem; anything else (a library that
/// failed to load) is the window system's, with the missing libraries named when found.
fn classify(message: String) -> ExplorerError {
    let lower = message.to_lowercase();
    if lower.contains("xopendisplay") || lower.contains("connection") && !lower.contains("library") {
        let display = std::env::var("DISPLAY").unwrap_or_default();
        return ExplorerError::NoDisplay(format!("cannot connect to DISPLAY={display} ({message})"));
    }
    let missing = missing_x11_libraries();
    if missing.is_empty() {
        ExplorerError::WindowSystem(message)
    } else {
        let names: Vec<String> = missing
            .iter()
            .map(|(lib, pkg)| format!("{lib} (Debian package {pkg})"))
            .collect();
        ExplorerError::WindowSystem(format!("missing {} ({message})", names.join(", ")))
    }
}

/// The libraries winit's X11 backend loads at run time, with their Debian packages.
const X11_LIBRARIES: [(&str, &str); 6] = [
    ("libX11.so.6", "libx11-6"),
    ("libXcursor.so.1", "libxcursor1"),
    ("libXrandr.so.2", "libxrandr2"),
    ("libXi.so.6", "libxi6"),
    ("libxkbcommon.so.0", "libxkbcommon0"),
    ("libxkbcommon-x11.so.0", "libxkbcommon-x11-0"),
];

/// Those of [`X11_LIBRARIES`] that cannot be loaded.
fn missing_x11_libraries() -> Vec<(&'static str, &'static str)> {
    #[cfg(target_os = "linux")]
    {
        X11_LIBRARIES
            .into_iter()
            .filter(|(lib, _)| {
                let Ok(name) = std::ffi::CString::new(*lib) else {
                    return false;
                };
                // SAFETY: dlopen gets a valid NUL-terminated name; a handle it returns is
                // closed at once, and loading these X client libraries runs no user code.
                unsafe {
                    let handle = libc::dlopen(name.as_ptr(), libc::RTLD_LAZY | libc::RTLD_LOCAL);
                    if handle.is_null() {
                        return true;
                    }
                    libc::dlclose(handle);
                }
                false
            })
            .collect()
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = X11_LIBRARIES;
        Vec::new()
    }
}

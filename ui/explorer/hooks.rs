//! [`TestHooks`]: how a test (or a script) drives a running explorer: it injects
//! [`UiAction`]s, which take the same path as the controls' own, asks for screenshots of the
//! window as drawn, and receives a [`FrameReport`] after every frame. [`HookDriver`] is the
//! other end, with blocking helpers.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use super::controls::UiAction;
use super::live::SimStats;

/// The explorer's end of the hooks (put it in `ExplorerOptions::test_hooks`).
#[derive(Debug)]
pub struct TestHooks {
    /// Requests, applied at the start of the next frame.
    pub requests: Receiver<HookRequest>,
    /// A report after every drawn frame (sending stops silently once the receiver is gone).
    pub reports: Sender<FrameReport>,
}

/// A request to the running explorer.
#[derive(Debug)]
pub enum HookRequest {
    /// Apply an action exactly as if a control had produced it.
    Ui(UiAction),
    /// Capture the next frame as drawn (egui included) and send it back.
    Screenshot(Sender<Result<Screenshot, String>>),
    /// Close the window (run_explorer returns Ok).
    Quit,
}

/// A captured frame.
#[derive(Clone, Debug)]
pub struct Screenshot {
    /// The window as drawn, RGBA.
    pub image: image::RgbaImage,
    /// The (first) 3D view's rect in the image: x, y, width, height in pixels.
    pub viewport_px: [u32; 4],
    /// Every 3D view's rect, top to bottom (two in compare mode).
    pub viewports_px: Vec<[u32; 4]>,
}

/// What one frame showed.
#[derive(Clone, Debug)]
pub struct FrameReport {
    /// Frames drawn so far (1 for the first).
    pub frame: u64,
    /// Frames per second over the last second.
    pub fps: f64,
    /// Wall seconds since the window opened.
    pub wall_s: f64,
    /// Sequence number of the snapshot drawn.
    pub snapshot_sequence: u64,
    /// Its statistics.
    pub stats: SimStats,
    /// The simulation thread was paused.
    pub paused: bool,
    /// The simulation thread's latest message.
    pub notice: Option<String>,
    /// Times the 3D scene itself was redrawn (it is skipped when nothing changed).
    pub scene_draws: u64,
    /// Times the cached panel layer was redrawn (on input, a screenshot, or 5× a second).
    pub panel_draws: u64,
    /// Frames that presented the last composed picture again (nothing in it changed).
    pub reused_frames: u64,
    /// The other sides of compare mode (the fields above are the top one's).
    pub others: Vec<SideReport>,
}

/// What a frame showed of a further side of compare mode.
#[derive(Clone, Debug)]
pub struct SideReport {
    /// Sequence number of its snapshot drawn.
    pub snapshot_sequence: u64,
    /// Its statistics.
    pub stats: SimStats,
    /// Its simulation thread was paused.
    pub paused: bool,
    /// Its simulation thread's latest message.
    pub notice: Option<String>,
}

/// The test's end of the hooks.
#[derive(Debug)]
pub struct HookDriver {
    requests: Sender<HookRequest>,
    reports: Receiver<FrameReport>,
    last: Option<FrameReport>,
}

/// A connected pair: give the [`TestHooks`] to the explorer, keep the [`HookDriver`].
pub fn hook_pair() -> (TestHooks, HookDriver) {
    let (req_tx, req_rx) = mpsc::channel();
    let (rep_tx, rep_rx) = mpsc::channel();
    (
        TestHooks {
            requests: req_rx,
            reports: rep_tx,
        },
        HookDriver {
            requests: req_tx,
            reports: rep_rx,
            last: None,
        },
    )
}

impl HookDriver {
    /// Sends an action down the controls' path; false once the explorer has closed.
    pub fn act(&self, action: UiAction) -> bool {
        self.requests.send(HookRequest::Ui(action)).is_ok()
    }

    /// Asks the window to close.
    pub fn quit(&self) {
        let _ = self.requests.send(HookRequest::Quit);
    }

    /// Captures the next frame, waiting at most `timeout`.
    pub fn screenshot(&self, timeout: Duration) -> Result<Screenshot, String> {
        let (tx, rx) = mpsc::channel();
        self.requests
            .send(HookRequest::Screenshot(tx))
            .map_err(|_| "the explorer has closed".to_owned())?;
        rx.recv_timeout(timeout)
            .map_err(|e| format!("no screenshot within {timeout:?} ({e})"))?
    }

    /// Waits up to `timeout` for a frame whose report satisfies `accept`; returns it, or
    /// (Err) what the last report seen said when time runs out or the explorer closes.
    pub fn wait_for(
        &mut self,
        timeout: Duration,
        accept: impl Fn(&FrameReport) -> bool,
    ) -> Result<FrameReport, String> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.reports.recv_timeout(left) {
                Ok(r) => {
                    let ok = accept(&r);
                    self.last = Some(r.clone());
                    if ok {
                        return Ok(r);
                    }
                }
                Err(e) => {
                    let why = match e {
                        RecvTimeoutError::Timeout => format!("no matching frame within {timeout:?}"),
                        RecvTimeoutError::Disconnected => "the explorer closed".to_owned(),
                    };
                    return Err(format!("{why}; last report: {:?}", self.last));
                }
            }
        }
    }

    /// Drains the reports that arrived and returns the newest one seen so far.
    pub fn latest(&mut self) -> Option<FrameReport> {
        while let Ok(r) = self.reports.try_recv() {
            self.last = Some(r);
        }
        self.last.clone()
    }
}

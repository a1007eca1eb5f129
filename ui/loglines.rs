//! Progress off a terminal (a batch job, a pipe): one log line every ~10 s of wall time or
//! every 1 % of the work, like a thermo line, where a terminal gets the progress bar.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Seconds between lines when the work moves slowly (`SPREADSCOPE_LOG_INTERVAL_S` overrides
/// it, e.g. for a test; 10 by default).
fn interval() -> Duration {
    let s = std::env::var("SPREADSCOPE_LOG_INTERVAL_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(10.0);
    Duration::from_secs_f64(s)
}

/// Decides when a line is due: off a terminal only, at most every 1 % of the work or
/// after the interval, whichever comes first.
pub struct LogLines {
    on: bool,
    start: Instant,
    last: Instant,
    last_fraction: f64,
    /// The fraction at the first call (a run from a saved pile starts part-way).
    first_fraction: Option<f64>,
    every: Duration,
}

impl LogLines {
    /// Lines only when stderr is not a terminal.
    pub fn new() -> LogLines {
        LogLines::with(!std::io::stderr().is_terminal())
    }

    fn with(on: bool) -> LogLines {
        let now = Instant::now();
        LogLines {
            on,
            start: now,
            last: now,
            last_fraction: 0.0,
            first_fraction: None,
            every: interval(),
        }
    }

    /// Whether a line is due at `fraction` (0–1) of the work; if so, the clock restarts.
    pub fn due(&mut self, fraction: f64) -> bool {
        if !self.on {
            return false;
        }
        if self.first_fraction.is_none() {
            self.first_fraction = Some(fraction);
            self.last_fraction = fraction;
        }
        let now = Instant::now();
        if now - self.last >= self.every || fraction - self.last_fraction >= 0.01 {
            self.last = now;
            self.last_fraction = fraction;
            true
        } else {
            false
        }
    }

    /// "[elapsed] pp.p % … ETA": the head of a line at `fraction` of the work.
    pub fn head(&self, fraction: f64) -> String {
        head_from(self.start.elapsed(), self.first_fraction.unwrap_or(0.0), fraction)
    }
}

/// The head of a line for work that went from `first` to `fraction` in `elapsed`: the ETA
/// at the rate so far.
fn head_from(elapsed: Duration, first: f64, fraction: f64) -> String {
    head_rate(elapsed, elapsed, first, fraction)
}

/// The same, the rate measured over `rate_elapsed` (the time since the work stood at
/// `first`), the line stamped with `elapsed`.
fn head_rate(elapsed: Duration, rate_elapsed: Duration, first: f64, fraction: f64) -> String {
    let el = elapsed.as_secs_f64();
    let eta = if fraction > first {
        format!(
            "{:.0} s",
            rate_elapsed.as_secs_f64() * (1.0 - fraction).max(0.0) / (fraction - first)
        )
    } else {
        "?".into()
    };
    format!("[{el:7.1} s] {:5.1} % ETA {eta}", 100.0 * fraction.clamp(0.0, 1.0))
}

/// Off a terminal, a thread that prints `label` with the work done so far every interval,
/// for work whose units (cases, tasks) can each take minutes. Stops when dropped.
pub struct Heartbeat {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Units done, in thousandths of the total (set by the caller).
    pub done_per_mille: Arc<AtomicU64>,
    label: Arc<std::sync::Mutex<String>>,
    /// Where the rate behind the ETA is measured from: a time and the fraction done then
    /// (the start and 0 until [`Heartbeat::restart_rate`]).
    origin: Arc<std::sync::Mutex<(Instant, f64)>>,
}

impl Heartbeat {
    /// Starts the thread when stderr is not a terminal (does nothing on one).
    pub fn start(label: String) -> Heartbeat {
        let stop = Arc::new(AtomicBool::new(false));
        let done = Arc::new(AtomicU64::new(0));
        let label = Arc::new(std::sync::Mutex::new(label));
        let start = Instant::now();
        let origin = Arc::new(std::sync::Mutex::new((start, 0.0)));
        let thread = (!std::io::stderr().is_terminal()).then(|| {
            let (stop, done, label, origin) = (stop.clone(), done.clone(), label.clone(), origin.clone());
            let every = interval();
            std::thread::spawn(move || {
                let mut next = start + every;
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(100).min(every));
                    if Instant::now() >= next {
                        next += every;
                        let f = done.load(Ordering::Relaxed) as f64 / 1000.0;
                        let l = label.lock().map(|l| l.clone()).unwrap_or_default();
                        let (from, first) = origin.lock().map(|o| *o).unwrap_or((start, 0.0));
                        eprintln!("{} {l}", head_rate(start.elapsed(), from.elapsed(), first, f));
                    }
                }
            })
        });
        Heartbeat {
            stop,
            thread,
            done_per_mille: done,
            label,
            origin,
        }
    }

    /// Measures the rate behind the ETA from now on (e.g. once the piles are settled and
    /// the cases start: their minutes say nothing about the cases').
    pub fn restart_rate(&self) {
        let f = self.done_per_mille.load(Ordering::Relaxed) as f64 / 1000.0;
        if let Ok(mut o) = self.origin.lock() {
            *o = (Instant::now(), f);
        }
    }

    /// Changes what the lines say (the stage of the work).
    pub fn relabel(&self, label: String) {
        if let Ok(mut l) = self.label.lock() {
            *l = label;
        }
    }

    /// Records that `done` of `total` units are finished.
    pub fn set(&self, done: usize, total: usize) {
        let f = (1000 * done).checked_div(total).unwrap_or(0) as u64;
        self.done_per_mille.store(f, Ordering::Relaxed);
    }

    /// Records that `fraction` (0–1) of the work is done (whole units and the shares of
    /// those in flight, [`InFlight`]).
    pub fn set_fraction(&self, fraction: f64) {
        let f = (1000.0 * fraction.clamp(0.0, 1.0)).floor() as u64;
        self.done_per_mille.store(f, Ordering::Relaxed);
    }
}

/// The units of work in flight (runs of a sweep or a figure, each minutes long) and the
/// share of each done, by name: the progress of `done` finished units out of `total` counts
/// them too, so the bar and the ETA move before the first unit ends.
#[derive(Default)]
pub struct InFlight(std::sync::Mutex<Vec<(String, f64)>>);

impl InFlight {
    /// `key` has done `fraction` (0–1) of its work.
    pub fn update(&self, key: &str, fraction: f64) {
        if let Ok(mut v) = self.0.lock() {
            let f = fraction.clamp(0.0, 1.0);
            match v.iter_mut().find(|(k, _)| k == key) {
                Some(e) => e.1 = f,
                None => v.push((key.to_string(), f)),
            }
        }
    }

    /// `key` is finished (or failed): it counts among the done units from now on.
    pub fn finish(&self, key: &str) {
        if let Ok(mut v) = self.0.lock() {
            v.retain(|(k, _)| k != key);
        }
    }

    /// The share (0–1) of `total` units done: `done` whole ones and those in flight.
    pub fn fraction(&self, done: usize, total: usize) -> f64 {
        if total == 0 {
            return 1.0;
        }
        let partial: f64 = self.0.lock().map(|v| v.iter().map(|(_, f)| f).sum()).unwrap_or(0.0);
        ((done as f64 + partial) / total as f64).clamp(0.0, 1.0)
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_every_percent_and_none_on_a_terminal() {
        let mut off = LogLines::with(false);
        assert!(!off.due(0.5));
        let mut on = LogLines::with(true);
        on.every = Duration::from_secs(3600);
        let lines = (1..=1000).filter(|k| on.due(*k as f64 / 1000.0)).count();
        // One per 1 % of the work after the first call (0.1 %): every 10th or, where the
        // difference of two fractions rounds below 0.01, 11th thousandth.
        assert!((90..=99).contains(&lines), "{lines}");
        assert!(
            head_from(Duration::from_secs(10), 0.0, 0.25).contains("ETA 30 s"),
            "{}",
            head_from(Duration::from_secs(10), 0.0, 0.25)
        );
        // From a saved pile the work starts part-way: the rate is of the work done here.
        assert!(head_from(Duration::from_secs(10), 0.4, 0.5).contains("ETA 50 s"));
        // The rate from a later origin: 10 % in the last 20 s of 100 s, 50 % left.
        let l = head_rate(Duration::from_secs(100), Duration::from_secs(20), 0.4, 0.5);
        assert!(l.contains("[  100.0 s]") && l.contains("ETA 100 s"), "{l}");
    }

    /// Units in flight count by their share done; a finished one leaves the partial sum.
    #[test]
    fn units_in_flight_count_by_their_share() {
        let f = InFlight::default();
        assert_eq!(f.fraction(0, 4), 0.0);
        f.update("a seed 1", 0.5);
        f.update("b seed 1", 0.25);
        f.update("a seed 1", 0.75);
        assert_eq!(f.fraction(0, 4), 0.25);
        f.finish("a seed 1");
        assert_eq!(f.fraction(1, 4), 0.3125);
        f.update("c seed 1", 7.0); // clamped to a whole unit
        assert_eq!(f.fraction(1, 4), 0.5625);
        assert_eq!(f.fraction(0, 0), 1.0);
        let beat = Heartbeat::start("t".into());
        beat.set_fraction(0.5625);
        assert_eq!(beat.done_per_mille.load(Ordering::Relaxed), 562);
    }
}

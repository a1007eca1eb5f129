//! [`SimThread`]: the simulation's own thread. It owns the [`LiveSim`], advances it in
//! slices of a few milliseconds, applies [`Command`]s from the UI (received over a channel)
//! and publishes [`Published`] snapshots through a [`Latest`] slot. It never waits for a
//! frame: while running it only polls the channel; while paused it sleeps on it.
//!
//! Pause, resume, single step and reset live here (reset re-opens the current
//! [`SceneSource`] through the [`Opener`]). A panic inside the simulation is caught: the
//! simulation is dropped, the UI is told, and reset or open starts a new one.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::handover::Latest;
use super::live::{LiveSim, Opener, SceneSource, SimCommand, Snapshot};

/// Wall time given to each `LiveSim::advance` call.
pub const ADVANCE_BUDGET: Duration = Duration::from_millis(8);
/// Snapshots are published at most this often, 30 a second (and less often when building
/// one is slow: at most a tenth of the simulation thread's time goes to snapshots). The 3D
/// view is redrawn only for a new snapshot, so this also bounds its cost.
pub const MIN_PUBLISH_INTERVAL: Duration = Duration::from_millis(33);
/// How long a paused thread sleeps on the command channel before looking again.
const IDLE_WAIT: Duration = Duration::from_millis(50);
/// The window over which steps/s and simulated s per wall s are measured.
const RATE_WINDOW: Duration = Duration::from_millis(1000);

/// Where the thread sends a fork of its simulation.
pub type ForkReply = Sender<Result<Box<dyn LiveSim>, String>>;

/// A command from the UI to the simulation thread.
#[derive(Clone, Debug)]
pub enum Command {
    /// Pass a command to the simulation (pattern, speeds).
    Sim(SimCommand),
    /// Stop advancing (snapshots still follow commands).
    Pause,
    /// Advance again.
    Resume,
    /// Pause, then advance by one `advance(0)` call (at least one whole step).
    Step,
    /// Re-open the current scene source.
    Reset,
    /// Open another scene; the current one keeps running if that fails.
    Open(SceneSource),
    /// Copy the simulation as it stands between two steps ([`LiveSim::fork`]) and send
    /// the copy back.
    Fork(ForkReply),
    /// End the thread.
    Quit,
}

/// What the thread publishes: the simulation's snapshot and the thread's own state.
#[derive(Clone, Debug, Default)]
pub struct Published {
    /// The simulation's snapshot (shared: re-publishing it after a command copies nothing).
    pub snapshot: Arc<Snapshot>,
    /// The thread's state when it was taken.
    pub run: RunStatus,
}

/// The simulation thread's state, as of one snapshot.
#[derive(Clone, Debug, Default)]
pub struct RunStatus {
    /// Paused (or stopped by an error).
    pub paused: bool,
    /// False after the simulation panicked (until a reset or open succeeds).
    pub alive: bool,
    /// Time steps per wall second over the last second (0 while paused).
    pub steps_per_s: f64,
    /// Simulated seconds per wall second over the last second (0 while paused).
    pub sim_s_per_wall_s: f64,
    /// Snapshots built since the thread started, and the wall time they took, seconds
    /// (the 3D view is redrawn once per new snapshot).
    pub snapshots: u64,
    pub snapshot_s: f64,
    /// The scene being simulated.
    pub source: SceneSource,
    /// Incremented each time a scene is (re-)opened: 0 for the first.
    pub generation: u64,
    /// The scene's shortcuts, one line each.
    pub shortcuts: Arc<Vec<String>>,
    /// The newest message of the thread (a refusal, an error, a scene opened).
    pub notice: Option<Notice>,
}

/// A message from the simulation thread.
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    /// Increments with every new message.
    pub sequence: u64,
    /// One line.
    pub text: String,
    /// A refusal or failure (rather than information).
    pub is_error: bool,
}

/// Why [`SimThread::spawn`] failed.
#[derive(Debug)]
pub enum StartError {
    /// The opener refused the scene (its message).
    Open(String),
    /// The thread could not be started.
    Spawn(std::io::Error),
}

/// The handle of the running simulation thread; dropping it stops the thread.
#[derive(Debug)]
pub struct SimThread {
    commands: Sender<Command>,
    latest: Arc<Latest<Published>>,
    handle: Option<JoinHandle<()>>,
}

impl SimThread {
    /// Starts the thread, which lowers its own priority by `nice` (Linux; 0 leaves it) and
    /// opens `source` through `opener`; returns once the scene is open and the first
    /// snapshot published. Threads the opener starts (the simulation's pool) inherit the
    /// priority.
    pub fn spawn(source: SceneSource, opener: Arc<Opener>, nice: i32) -> Result<Self, StartError> {
        let first = Arc::clone(&opener);
        let label = source.clone();
        Self::start(move || first(&label), source, opener, nice)
    }

    /// Starts the thread on a simulation already open (a fork, or one side of a compare);
    /// `source` is what a reset re-opens through `opener`.
    pub fn spawn_sim(
        sim: Box<dyn LiveSim>,
        source: SceneSource,
        opener: Arc<Opener>,
        nice: i32,
    ) -> Result<Self, StartError> {
        Self::start(move || Ok(sim), source, opener, nice)
    }

    fn start(
        open: impl FnOnce() -> Result<Box<dyn LiveSim>, String> + Send + 'static,
        source: SceneSource,
        opener: Arc<Opener>,
        nice: i32,
    ) -> Result<Self, StartError> {
        let (commands, rx) = mpsc::channel();
        let latest = Arc::new(Latest::new());
        let (opened_tx, opened_rx) = mpsc::sync_channel(1);
        let slot = Arc::clone(&latest);
        let handle = std::thread::Builder::new()
            .name("spreadscope-sim".to_owned())
            .spawn(move || {
                lower_priority(nice);
                let opened = match catch_unwind(AssertUnwindSafe(open)) {
                    Ok(r) => r,
                    Err(payload) => Err(format!("it panicked ({})", panic_text(payload.as_ref()))),
                };
                match opened {
                    Ok(sim) => {
                        let mut worker = Worker::new(sim, source, opener, rx, slot);
                        worker.publish();
                        let _ = opened_tx.send(Ok(()));
                        worker.run();
                    }
                    Err(message) => {
                        let _ = opened_tx.send(Err(message));
                    }
                }
            })
            .map_err(StartError::Spawn)?;
        match opened_rx.recv() {
            Ok(Ok(())) => Ok(Self {
                commands,
                latest,
                handle: Some(handle),
            }),
            Ok(Err(message)) => {
                let _ = handle.join();
                Err(StartError::Open(message))
            }
            Err(_) => {
                let _ = handle.join();
                Err(StartError::Open("the simulation thread ended while opening".to_owned()))
            }
        }
    }

    /// A copy of the simulation as it stands now, between two of its steps (it goes on
    /// running); waits for the thread to finish its current slice.
    pub fn fork(&self) -> Result<Box<dyn LiveSim>, String> {
        let (tx, rx) = mpsc::channel();
        self.send(Command::Fork(tx));
        rx.recv()
            .map_err(|_| "the simulation thread ended before it could be copied".to_owned())?
    }

    /// Queues a command (ignored once the thread has ended).
    pub fn send(&self, command: Command) {
        // A send fails only after the thread ended; its last notice says why.
        let _ = self.commands.send(command);
    }

    /// The slot the snapshots are published in.
    pub fn latest(&self) -> &Arc<Latest<Published>> {
        &self.latest
    }

    /// Asks the thread to quit and waits for it (at most one `advance` slice).
    pub fn stop(&mut self) {
        self.send(Command::Quit);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for SimThread {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The state owned by the simulation thread.
struct Worker {
    sim: Option<Box<dyn LiveSim>>,
    opener: Arc<Opener>,
    rx: Receiver<Command>,
    latest: Arc<Latest<Published>>,
    run: RunStatus,
    last_snapshot: Arc<Snapshot>,
    dirty: bool,
    urgent: bool,
    last_publish: Instant,
    publish_interval: Duration,
    rates: VecDeque<(Instant, u64, f64)>,
}

impl Worker {
    fn new(
        sim: Box<dyn LiveSim>,
        source: SceneSource,
        opener: Arc<Opener>,
        rx: Receiver<Command>,
        latest: Arc<Latest<Published>>,
    ) -> Self {
        let run = RunStatus {
            alive: true,
            shortcuts: Arc::new(sim.shortcuts()),
            source,
            ..RunStatus::default()
        };
        Self {
            sim: Some(sim),
            opener,
            rx,
            latest,
            run,
            last_snapshot: Arc::new(Snapshot::default()),
            dirty: true,
            urgent: true,
            last_publish: Instant::now(),
            publish_interval: MIN_PUBLISH_INTERVAL,
            rates: VecDeque::new(),
        }
    }

    fn running(&self) -> bool {
        !self.run.paused && self.sim.is_some()
    }

    fn run(mut self) {
        loop {
            let next = if self.running() {
                match self.rx.try_recv() {
                    Ok(c) => Some(c),
                    Err(TryRecvError::Empty) => None,
                    Err(TryRecvError::Disconnected) => return,
                }
            } else {
                match self.rx.recv_timeout(IDLE_WAIT) {
                    Ok(c) => Some(c),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            };
            if let Some(command) = next {
                if matches!(command, Command::Quit) {
                    return;
                }
                self.handle(command);
                // Apply every queued command before stepping again.
                continue;
            }
            if self.running() {
                self.advance(ADVANCE_BUDGET);
            }
            let due = self.last_publish.elapsed() >= self.publish_interval;
            if self.dirty && (self.urgent || due) {
                self.publish();
            }
        }
    }

    fn handle(&mut self, command: Command) {
        self.dirty = true;
        self.urgent = true;
        match command {
            Command::Sim(cmd) => {
                let result = self.guarded(|sim| sim.apply(&cmd));
                if let Some(Err(message)) = result {
                    self.notice(format!("refused: {message}"), true);
                }
            }
            Command::Pause => self.set_paused(true),
            Command::Resume => self.set_paused(false),
            Command::Step => {
                self.set_paused(true);
                self.advance(Duration::ZERO);
            }
            Command::Reset => self.open(self.run.source.clone()),
            Command::Open(source) => self.open(source),
            Command::Fork(reply) => {
                let copy = self
                    .guarded(|sim| sim.fork())
                    .unwrap_or_else(|| Err("there is no running simulation to copy".to_owned()));
                let _ = reply.send(copy);
            }
            Command::Quit => {}
        }
    }

    fn set_paused(&mut self, paused: bool) {
        self.run.paused = paused;
        self.rates.clear();
    }

    fn advance(&mut self, budget: Duration) {
        let started = Instant::now();
        if let Some(Err(message)) = self.guarded(|sim| sim.advance(budget)) {
            self.set_paused(true);
            self.notice(format!("stopped: {message}"), true);
            self.urgent = true;
        }
        let spent = started.elapsed();
        if budget > Duration::ZERO && spent < budget / 4 {
            // Nothing to simulate (the pass is done): idle out the slice instead of
            // spinning, and publish nothing new (the 3D view is not redrawn for nothing).
            std::thread::sleep(budget.saturating_sub(spent));
        } else {
            self.dirty = true;
        }
    }

    /// Runs `f` on the simulation, catching a panic (which drops the simulation). `None`
    /// when there is no simulation or it panicked.
    fn guarded<R>(&mut self, f: impl FnOnce(&mut dyn LiveSim) -> R) -> Option<R> {
        let sim = self.sim.as_mut()?;
        match catch_unwind(AssertUnwindSafe(|| f(sim.as_mut()))) {
            Ok(r) => Some(r),
            Err(payload) => {
                self.sim = None;
                self.run.alive = false;
                self.set_paused(true);
                let what = panic_text(payload.as_ref());
                self.notice(format!("the simulation panicked ({what}); reset or open a scene"), true);
                None
            }
        }
    }

    fn open(&mut self, source: SceneSource) {
        let label = source.label();
        match catch_unwind(AssertUnwindSafe(|| (self.opener)(&source))) {
            Ok(Ok(sim)) => {
                self.run.shortcuts = Arc::new(sim.shortcuts());
                self.sim = Some(sim);
                self.run.source = source;
                self.run.alive = true;
                self.run.generation += 1;
                self.rates.clear();
                self.notice(format!("opened {label}"), false);
            }
            Ok(Err(message)) => self.notice(format!("could not open {label}: {message}"), true),
            Err(payload) => {
                let what = panic_text(payload.as_ref());
                self.notice(format!("could not open {label}: it panicked ({what})"), true);
            }
        }
    }

    fn notice(&mut self, text: String, is_error: bool) {
        let sequence = self.run.notice.as_ref().map_or(1, |n| n.sequence + 1);
        self.run.notice = Some(Notice {
            sequence,
            text,
            is_error,
        });
    }

    fn publish(&mut self) {
        let started = Instant::now();
        if let Some(snapshot) = self.guarded(|sim| sim.snapshot()) {
            self.last_snapshot = Arc::new(snapshot);
        }
        let cost = started.elapsed();
        self.run.snapshots += 1;
        self.run.snapshot_s += cost.as_secs_f64();
        self.update_rates();
        let published = Published {
            snapshot: Arc::clone(&self.last_snapshot),
            run: self.run.clone(),
        };
        self.latest.publish(published);
        self.last_publish = Instant::now();
        self.publish_interval = MIN_PUBLISH_INTERVAL.max(cost * 10);
        self.dirty = false;
        self.urgent = false;
    }

    fn update_rates(&mut self) {
        let now = Instant::now();
        let stats = &self.last_snapshot.stats;
        if !self.running() {
            self.run.steps_per_s = 0.0;
            self.run.sim_s_per_wall_s = 0.0;
            return;
        }
        self.rates.push_back((now, stats.steps, stats.time_s));
        while self.rates.len() > 2 && now - self.rates[1].0 > RATE_WINDOW {
            self.rates.pop_front();
        }
        if let (Some(first), Some(last)) = (self.rates.front(), self.rates.back()) {
            let wall = (last.0 - first.0).as_secs_f64();
            if wall > 0.05 && last.1 >= first.1 {
                self.run.steps_per_s = (last.1 - first.1) as f64 / wall;
                self.run.sim_s_per_wall_s = (last.2 - first.2) / wall;
            }
        }
    }
}

/// Lowers this thread's scheduling priority to nice `nice` (Linux only; never raises it).
/// On a CPU rasterizer the window's drawing then wins the cores it needs and the
/// simulation takes what is left, instead of both running at half speed.
pub fn lower_priority(nice: i32) {
    #[cfg(target_os = "linux")]
    if nice > 0 {
        // SAFETY: gettid and setpriority take and return plain integers; the call changes
        // only the calling thread's own nice value (a lower priority is always allowed).
        unsafe {
            let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
            libc::setpriority(libc::PRIO_PROCESS, tid, nice);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = nice;
}

/// The message of a panic payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "no message".to_owned()
    }
}

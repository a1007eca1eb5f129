//! Command-line parsing and dispatch. Exit status: 0 success, 2 bad input, 1 failed run.

use anyhow::Result;
use clap::{Parser, Subcommand};
use spreadscope::scene::{overrides::apply_sets, presets, Scene};
use spreadscope::spread::checkpoint::Driver;
use spreadscope::spread::{PileState, SpreadRun, Stage};
use spreadscope::verify::bench::{run_settle, SettleCase};
use spreadscope::verify::validate;
use spreadscope::SimError;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(
    name = "spreadscope",
    version,
    about = "DEM simulator and explorer of roller spreading of PA12 / carbon-fibre powder"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

/// Where a command's scene comes from: a scene file, a built-in preset, or a saved state.
#[derive(clap::Args, Debug, Default)]
struct SceneArgs {
    /// Scene file (TOML).
    scene: Option<PathBuf>,
    /// A built-in scene instead of a file (`spreadscope presets` lists them).
    #[arg(long)]
    preset: Option<String>,
    /// A saved pile or bed (`run --save-state`, a sweep's pile, a run's final.state) to
    /// start from; its scene is the preset named in it, or --preset / SCENE.
    #[arg(long)]
    state: Option<PathBuf>,
}

/// `spreadscope explore`'s arguments.
#[derive(clap::Args, Debug)]
struct ExploreArgs {
    #[command(flatten)]
    source: SceneArgs,
    /// Close after this many seconds of wall time from the first frame.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    exit_after: Option<f64>,
    /// Save the last frame as drawn (egui included) to this PNG when closing.
    #[arg(long, value_name = "PNG")]
    screenshot: Option<PathBuf>,
    /// Starting camera.
    #[arg(long, value_enum, default_value_t = ViewArg::Pass)]
    view: ViewArg,
    /// Window size WxH in logical pixels.
    #[arg(long, default_value = "960x540")]
    size: String,
    /// Threads of the simulation pool (default: 1 on up to 2 cores, else all but 2); in
    /// compare mode, of each of the two.
    #[arg(long)]
    threads: Option<usize>,
    /// Compare mode: two roller patterns (forward, counter, none), e.g. `forward,counter`.
    /// The scene is opened once and copied bit for bit; the two simulations run side by
    /// side, each on its own thread, drawn one above the other.
    #[arg(long, value_name = "PATTERN,PATTERN")]
    compare: Option<String>,
    /// Start with the contact-force network drawn.
    #[arg(long)]
    forces: bool,
    /// Nice value (0–19) of the simulation threads: higher leaves a CPU rasterizer more of
    /// the cores (more frames/s, fewer steps/s).
    #[arg(long, default_value_t = crate::explorer::DEFAULT_SIM_NICE)]
    sim_nice: i32,
    /// Print the adapter and the frame rate on stderr.
    #[arg(long)]
    verbose: bool,
}

/// `spreadscope render`'s arguments.
#[derive(clap::Args, Debug)]
struct RenderArgs {
    #[command(flatten)]
    source: SceneArgs,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Camera.
    #[arg(long, value_enum, default_value_t = ViewArg::Iso)]
    view: ViewArg,
    /// Colouring.
    #[arg(long, value_enum, default_value_t = ColorArg::Species)]
    color: ColorArg,
    /// Draw the contact force network.
    #[arg(long)]
    forces: bool,
    /// Image size WxH in pixels (with --compare: the two views together).
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Simulated time to draw (s); default: the end of settling.
    #[arg(long)]
    time: Option<f64>,
    /// Two roller patterns (forward, counter, none), e.g. `forward,counter`: the scene is
    /// settled once, the pass runs from that one pile with each pattern (the scene's v and
    /// |ω|), and the two frames at --time are drawn one above the other, captioned — the
    /// explorer's compare layout.
    #[arg(long, value_name = "PATTERN,PATTERN")]
    compare: Option<String>,
    /// Override a scene field, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Threads of the simulation pool.
    #[arg(long)]
    threads: Option<usize>,
}

/// `run`'s options.
#[derive(clap::Args, Debug)]
struct RunArgs {
    /// Scene file (TOML).
    scene: Option<PathBuf>,
    /// A built-in scene instead of a file.
    #[arg(long)]
    preset: Option<String>,
    /// Output directory.
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Threads of the simulation pool (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Override a scene field by its dotted path, e.g. roller.pattern=counter.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Write the settled pile (before spreading) to this file.
    #[arg(long)]
    save_state: Option<PathBuf>,
    /// Write DIR/checkpoint.state (atomically) every this many ms of simulated time,
    /// settling included; `--resume DIR` continues from it.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    checkpoint_interval_ms: Option<f64>,
    /// Continue the run in DIR from its checkpoint.state, into DIR: the outputs equal
    /// the uninterrupted run's, bit for bit (wall-clock fields aside). Takes --threads
    /// only; the scene, pile and options are the checkpoint's.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["scene", "preset", "out", "sets", "save_state", "from_state", "vtk_interval_ms", "checkpoint_interval_ms"]
    )]
    resume: Option<PathBuf>,
    /// Start from a settled pile saved by --save-state instead of generating one.
    #[arg(long)]
    from_state: Option<PathBuf>,
    /// Write a ParaView time series (vtk/*.vtp, *.pvd) every this many ms of simulated
    /// time during the pass, and at its end (sets output.vtk_interval_ms).
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    vtk_interval_ms: Option<f64>,
}

/// `bench spread`'s options.
#[derive(clap::Args, Debug)]
struct SpreadArgs {
    /// Scene file (TOML).
    scene: Option<PathBuf>,
    /// A built-in scene instead of a file (default: quick).
    #[arg(long)]
    preset: Option<String>,
    /// Start from this settled pile (else the scene's powder is generated and settled
    /// first, untimed but reported).
    #[arg(long)]
    from_state: Option<PathBuf>,
    /// Simulated milliseconds of the pass to time.
    #[arg(long)]
    ms: f64,
    /// Threads of the simulation pool (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Override a scene field, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// `bench settle`'s options.
#[derive(clap::Args, Debug)]
struct SettleArgs {
    /// Number of spheres.
    #[arg(long)]
    n: usize,
    /// Steps to time.
    #[arg(long)]
    steps: u64,
    /// Threads of the simulation pool (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// JKR cohesion.
    #[arg(long, value_enum, default_value = "off")]
    cohesion: OnOff,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Seed of the lattice jitter and diameters.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Fraction of the total mass in carbon fibres (0.3 = the paper's 7:3 mix).
    #[arg(long, default_value_t = 0.0)]
    fibre_mass_fraction: f64,
    /// Work (elements + neighbour-list pairs) each thread needs before a step is split
    /// for it; 0 splits every step. Only the speed depends on it.
    #[arg(long, default_value_t = spreadscope::sim::MIN_WORK_PER_THREAD)]
    min_work_per_thread: u64,
    /// Also write the initial state as a LIGGGHTS data file (spheres only), for
    /// benches/liggghts_settle.sh.
    #[arg(long)]
    export_lammps: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Opens the interactive explorer (the default with no command).
    /// Without a scene: `default`, from its shipped pile.
    Explore(ExploreArgs),
    /// Runs a spreading case headless and writes summary.json, CSVs and plots.
    Run(RunArgs),
    /// Writes one state (a settled pile, a run's final.state or its checkpoint.state) as
    /// ParaView files.
    ExportVtk {
        /// The state file (a pile, final.state, or a checkpoint.state).
        #[arg(long)]
        state: PathBuf,
        /// Scene file (TOML) of the state (default: the preset named in it).
        scene: Option<PathBuf>,
        /// A built-in scene instead.
        #[arg(long)]
        preset: Option<String>,
        /// Output directory (vtk/*.vtp and the .pvd collections).
        #[arg(long)]
        out: PathBuf,
    },
    /// The paper's sweeps (fig3, fig5) or a sweep file's axes over seeds, one settled pile
    /// per seed shared by every case of that seed; resumable into the same --out.
    Sweep {
        /// fig3, fig5, or a sweep file (TOML with one [axes] table of dotted scene paths).
        which: String,
        /// Scene file (TOML) the cases start from.
        scene: Option<PathBuf>,
        /// A built-in scene instead of a file.
        #[arg(long)]
        preset: Option<String>,
        /// Seeds (piles): the scene's seed, +1, …
        #[arg(long, default_value_t = 4)]
        seeds: usize,
        /// Cases run at once, each on its own pool (default: 1 on up to 2 cores, else
        /// cores / 2); threads per worker = cores / workers.
        #[arg(long)]
        workers: Option<usize>,
        /// Override a scene field of every case, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Sweep directory.
        #[arg(long)]
        out: PathBuf,
        /// Run only the cases with this axis value (PATH=VALUE, an axis of the sweep;
        /// repeated on one axis: either value, on two axes: both). The rest are left for a
        /// later invocation into the same DIR; the tables and claims cover every finished case.
        #[arg(long = "only", value_name = "PATH=VALUE")]
        only: Vec<String>,
        /// Add the runs of another directory's sweep of the same definition, read from the
        /// cases.csv it wrote (repeatable): each imported seed's pile is checked against a
        /// run of that seed here, and a run both hold must agree to the bit.
        #[arg(long = "import", value_name = "CASES.csv")]
        import: Vec<PathBuf>,
        /// Run at most this many cases now, then write the tables, figures and claims from
        /// every finished case (0: only write them); the rest are left for a re-run.
        #[arg(long, value_name = "N")]
        stop_after: Option<usize>,
        /// Also judge the claims and draw the figures on this measure of the bed instead of ρ_d
        /// over the whole bed area (repeatable): packing_density_by_half.rear (the half the
        /// roller crossed first), packing_density_by_half.front (the half it crossed last),
        /// solid_fraction. Writes claims_KEY.md and the figures with _KEY (dots as
        /// underscores) beside the default ones.
        #[arg(long = "metric", value_name = "KEY")]
        metrics: Vec<String>,
    },
    /// The paper's one-pile figures: fig4 (height maps), fig6 (force networks, coordination,
    /// mass flow), fig7 (roller-frame u_x profiles and deposition times against |ω|).
    /// Without a scene: `quick`; without --state its pile is generated and settled first.
    Figure {
        /// fig4, fig6 or fig7.
        which: String,
        #[command(flatten)]
        source: SceneArgs,
        /// Runs at once (default: one per core, each on one thread).
        #[arg(long)]
        workers: Option<usize>,
        /// Override a scene field of every run, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Size of each gap view of fig6a, WxH (wide: the gap view's height follows its
        /// width, and the layer is 0.1 mm thick).
        #[arg(long, default_value = "800x360")]
        size: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Simulates a scene up to a time and draws that frame offscreen to PNG.
    Render(RenderArgs),
    /// Lists the built-in scenes, or prints one as a complete scene file.
    Presets {
        /// Print this preset as a scene file.
        #[arg(long)]
        show: Option<String>,
    },
    /// Runs the physics verification suite (closed forms, converged solutions).
    Validate {
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
        /// Run only the cases whose name contains this text.
        #[arg(long)]
        only: Option<String>,
    },
    /// The speed-against-error report: every shortcut priced in wall time and error.
    Accuracy {
        /// The CI subset (two-body cases and the ~950-element pile, a few minutes).
        #[arg(long)]
        quick: bool,
        /// Output directory (accuracy.csv, accuracy.md, pareto.png).
        #[arg(long)]
        out: PathBuf,
        /// Seeds per pile setting (at least 3).
        #[arg(long, default_value_t = 3)]
        seeds: usize,
        /// Pile runs at a time, one thread each (default: all cores).
        #[arg(long)]
        workers: Option<usize>,
        /// Redraw pareto.png in --out from this accuracy.csv instead of running the report.
        #[arg(long, value_name = "CSV")]
        replot: Option<PathBuf>,
    },
    /// Throughput benchmarks.
    Bench {
        #[command(subcommand)]
        case: BenchCase,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCase {
    /// The roller pass itself: T ms of simulated spreading from a settled pile.
    Spread(SpreadArgs),
    /// N PA12 spheres settling in a periodic box (the case beside LIGGGHTS).
    Settle(SettleArgs),
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq)]
enum OnOff {
    On,
    Off,
}

/// Parses, runs, and maps errors to exit codes.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match dispatch(cli) {
        Ok(code) => code,
        Err(err) => {
            if let Some(sim) = err.downcast_ref::<SimError>() {
                eprintln!("error: {sim}");
                if sim.is_bad_input() {
                    return 2;
                }
                return 1;
            }
            eprintln!("error: {err:#}");
            1
        }
    }
}

/// The cameras `--view` takes (clap lists them in `--help` and suggests near misses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ViewArg {
    /// Along y, the roller and the bed side by side.
    Side,
    /// From above, the bed's surface.
    Top,
    /// Close on the gap under the roller.
    Gap,
    /// Along y, following the roller: its gap and the powder in front of it.
    Pass,
    /// Oblique.
    Iso,
}

impl ViewArg {
    fn name(self) -> &'static str {
        match self {
            ViewArg::Side => "side",
            ViewArg::Top => "top",
            ViewArg::Gap => "gap",
            ViewArg::Pass => "pass",
            ViewArg::Iso => "iso",
        }
    }
}

/// The colourings `--color` takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ColorArg {
    /// PA12 and carbon fibre.
    Species,
    /// |v|.
    Speed,
    /// u_x, the velocity along the spreading direction.
    Ux,
    /// Height above the substrate.
    Height,
    /// Contacts per body.
    Coordination,
}

impl ColorArg {
    fn name(self) -> &'static str {
        match self {
            ColorArg::Species => "species",
            ColorArg::Speed => "speed",
            ColorArg::Ux => "ux",
            ColorArg::Height => "height",
            ColorArg::Coordination => "coordination",
        }
    }
}

fn default_threads(threads: Option<usize>) -> Result<usize> {
    let t = threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if t == 0 || t > 1024 {
        return Err(SimError::invalid("--threads", format!("{t} must be in 1..=1024")).into());
    }
    Ok(t)
}

/// Loads the scene from a file or a preset and applies the --set overrides in order.
fn load_scene(file: Option<&Path>, preset: Option<&str>, sets: &[String]) -> Result<Scene> {
    let mut scene = match (file, preset) {
        (Some(_), Some(_)) => {
            return Err(SimError::invalid("--preset", "give a scene file or --preset, not both").into())
        }
        (Some(f), None) => {
            let text =
                std::fs::read_to_string(f).map_err(|e| SimError::invalid("SCENE", format!("{}: {e}", f.display())))?;
            Scene::from_toml_named(&text, &f.display().to_string())?
        }
        (None, Some(p)) => presets::preset(p)?,
        (None, None) => return Err(SimError::invalid("SCENE", "give a scene file or --preset NAME").into()),
    };
    if !sets.is_empty() {
        scene = apply_sets(&scene, sets)?;
    }
    Ok(scene)
}

fn run_cmd(
    scene: Scene,
    out: &Path,
    threads: usize,
    save_state: Option<&Path>,
    from_state: Option<&Path>,
    sets: &[String],
    checkpoint_s: f64,
) -> Result<i32> {
    if out.exists() && !out.is_dir() {
        return Err(SimError::invalid(
            "--out",
            format!("{} is a file; --out names a directory (new or existing)", out.display()),
        )
        .into());
    }
    let start = std::time::Instant::now();
    let mut run = match from_state {
        Some(p) => SpreadRun::from_state(scene, PileState::load(p)?, threads)?,
        None => SpreadRun::generate(scene, threads)?,
    };
    run.provenance = spreadscope::spread::Provenance::from_file(
        std::env::args().collect::<Vec<_>>().join(" "),
        sets.to_vec(),
        from_state,
    )?;
    let vtk_ms = run.scene.output.vtk_interval_ms;
    if vtk_ms > 0.0 {
        run.vtk = Some(spreadscope::spread::vtk::VtkSeries::new(
            out.join("vtk"),
            vtk_ms * 1e-3,
        )?);
    }
    let driver = Driver {
        interval_s: checkpoint_s,
        next_s: run.sim.time_s + checkpoint_s,
        // Absolute, so that a resumption from another directory writes the same file.
        save_state: save_state.map(|p| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())),
        state_saved: false,
        wall_s: 0.0,
    };
    drive_run(run, driver, out, start)
}

/// `run --resume DIR`: the run of DIR's checkpoint, continued into DIR.
fn resume_cmd(dir: &Path, threads: usize) -> Result<i32> {
    use spreadscope::spread::checkpoint::FILE;
    let start = std::time::Instant::now();
    let (mut run, driver) = SpreadRun::resume(&dir.join(FILE), dir, threads)?;
    run.provenance.resumed.push(format!(
        "step {} (t = {:.6} ms): {}",
        run.sim.steps,
        run.sim.time_s * 1e3,
        std::env::args().collect::<Vec<_>>().join(" ")
    ));
    eprintln!(
        "resuming {} at step {} (t = {:.3} ms, {} stage) on {threads} thread(s)",
        dir.display(),
        run.sim.steps,
        run.sim.time_s * 1e3,
        run.stage.name()
    );
    drive_run(run, driver, dir, start)
}

/// Runs `run` to its end with the progress bar (or log lines off a terminal), the
/// checkpoints and `--save-state` of `driver`, and writes the outputs into `out`.
fn drive_run(mut run: SpreadRun, mut driver: Driver, out: &Path, start: std::time::Instant) -> Result<i32> {
    let wall_before = driver.wall_s;
    let wall = |start: std::time::Instant| wall_before + start.elapsed().as_secs_f64();
    let bar = indicatif::ProgressBar::with_draw_target(Some(1000), indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {percent:>3}% {msg} (ETA {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut log = crate::loglines::LogLines::new();
    while run.stage != Stage::Done {
        if let Err(e) = run.advance(2000) {
            // A stopped run still shows why it may have gone wrong (e.g. a large Δt).
            bar.finish_and_clear();
            for w in &run.warnings {
                eprintln!("warning: {w}");
            }
            return Err(e.into());
        }
        if let (Some(p), false, Some(pile)) = (&driver.save_state, driver.state_saved, run.pile.as_ref()) {
            if run.stage != Stage::Settling {
                pile.save(p)?;
                driver.state_saved = true;
            }
        }
        if driver.interval_s > 0.0 && run.stage != Stage::Done && run.sim.time_s >= driver.next_s {
            while driver.next_s <= run.sim.time_s {
                driver.next_s += driver.interval_s;
            }
            driver.wall_s = wall(start);
            run.write_checkpoint(out, &driver)?;
        }
        let el = wall(start);
        let line = format!(
            "{} t={:.3} ms roller x={:.3} mm {:.2e} element-steps/s",
            run.stage.name(),
            run.sim.time_s * 1e3,
            run.roller().centre_x_m * 1e3,
            run.element_steps / el.max(1e-9)
        );
        bar.set_position((run.progress() * 1000.0) as u64);
        if log.due(run.progress()) {
            eprintln!("{} {line}", log.head(run.progress()));
        }
        bar.set_message(line);
    }
    bar.finish_and_clear();
    let wall_s = wall(start);
    let fin = run.write_outputs(out, wall_s)?;
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{}: {} pattern, v = {} mm/s, |ω| = {:.3} rad/s: packing density {:.4}, solid fraction {:.4}, roughness {:.2} µm, {} elements, {} steps, {:.1} s, {:.3e} element-steps/s; wrote {}",
        run.scene.name,
        run.scene.roller.pattern,
        run.scene.roller.speed_mm_s,
        run.scene.roller.omega_rad_s,
        fin.packing_density,
        fin.solid_fraction,
        fin.heightmap.rms_roughness() * 1e6,
        run.sim.elements().len(),
        run.steps,
        wall_s,
        run.element_steps / wall_s.max(1e-9),
        out.display()
    );
    Ok(0)
}

fn replot_cmd(csv: &Path, out: &Path) -> Result<i32> {
    use spreadscope::verify::accuracy::output::{pareto_points_from_csv, pareto_points_png};
    let text =
        std::fs::read_to_string(csv).map_err(|e| SimError::invalid("--replot", format!("{}: {e}", csv.display())))?;
    let pts = pareto_points_from_csv(&text);
    if pts.is_empty() {
        return Err(SimError::invalid(
            "--replot",
            format!("{}: no rows with a pile run (not an accuracy.csv?)", csv.display()),
        )
        .into());
    }
    std::fs::create_dir_all(out).map_err(|e| SimError::invalid("--out", format!("{}: {e}", out.display())))?;
    pareto_points_png(&pts, &out.join("pareto.png"))?;
    println!("wrote {}/pareto.png ({} settings)", out.display(), pts.len());
    Ok(0)
}

fn accuracy_cmd(quick: bool, out: &Path, seeds: usize, workers: Option<usize>) -> Result<i32> {
    use spreadscope::verify::accuracy::{output::write_report, run_report, AccuracyOptions};
    let workers = match workers {
        Some(w) if w == 0 || w > 256 => {
            return Err(SimError::invalid("--workers", format!("{w} must be in 1..=256")).into())
        }
        Some(w) => w,
        None => default_threads(None)?,
    };
    let opts = AccuracyOptions { quick, seeds, workers };
    let bar = indicatif::ProgressBar::with_draw_target(Some(1), indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg} (ETA {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let tty = std::io::stderr().is_terminal();
    let beat = crate::loglines::Heartbeat::start("accuracy: tasks running".into());
    let started = std::time::Instant::now();
    let report = run_report(&opts, &|done, total, what| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(format!("done: {what}"));
        beat.set(done, total);
        if !tty {
            eprintln!(
                "[{:7.1} s] accuracy: {done}/{total} tasks done: {what}",
                started.elapsed().as_secs_f64()
            );
        }
    })?;
    drop(beat);
    bar.finish_and_clear();
    let command = format!(
        "spreadscope accuracy{} --seeds {seeds} --workers {workers} --out {}",
        if quick { " --quick" } else { "" },
        out.display()
    );
    write_report(&report, out, &command)?;
    let failed = report.rows.iter().filter(|r| r.failure.is_some()).count();
    println!(
        "accuracy: {} settings ({} failed), {:.0} s; wrote {}/accuracy.csv, accuracy.md, pareto.png",
        report.rows.len(),
        failed,
        report.wall_s,
        out.display()
    );
    Ok(0)
}

#[allow(clippy::too_many_arguments)]
fn explore_cmd(args: ExploreArgs) -> Result<i32> {
    use crate::explorer::{self, ExplorerOptions, SceneSource};
    use spreadscope::render::ViewPreset;
    let ExploreArgs {
        source: scene_args,
        exit_after,
        screenshot,
        view,
        size,
        threads,
        compare,
        forces,
        sim_nice,
        verbose,
    } = args;
    let (view, size) = (view.name(), size.as_str());
    let source = match (scene_args.scene, scene_args.preset, scene_args.state) {
        (None, None, None) => SceneSource::default(),
        (Some(f), None, None) => SceneSource::File(f),
        (None, Some(p), None) => {
            presets::preset(&p)?; // an unknown name is bad input, named before any window opens
            SceneSource::Preset(p)
        }
        (None, None, Some(s)) => SceneSource::State(s),
        _ => {
            return Err(SimError::invalid("--preset", "give one of a scene file, --preset NAME or --state FILE").into())
        }
    };
    let compare = compare.as_deref().map(parse_compare).transpose()?;
    if !(0..=19).contains(&sim_nice) {
        return Err(SimError::invalid("--sim-nice", format!("{sim_nice}: a nice value is 0 to 19")).into());
    }
    let view = ViewPreset::from_name(view)
        .ok_or_else(|| SimError::invalid("--view", format!("`{view}` is not one of side, top, gap, iso")))?;
    let (w, h) = parse_size(size)?;
    if let Some(t) = exit_after {
        if !(t.is_finite() && t >= 0.0) {
            return Err(
                SimError::invalid("--exit-after", format!("{t} must be a finite number of seconds ≥ 0")).into(),
            );
        }
    }
    let sim_threads = match threads {
        Some(_) => default_threads(threads)?,
        None => explorer::default_sim_threads(),
    };
    let opts = ExplorerOptions {
        scene: source,
        exit_after_s: exit_after,
        screenshot,
        view,
        window_size: [w, h],
        sim_threads,
        verbose,
        compare,
        show_forces: forces,
        sim_nice,
        ..ExplorerOptions::default()
    };
    match explorer::run_explorer(opts, crate::live_spread::opener(sim_threads)) {
        Ok(()) => Ok(0),
        Err(e) => {
            eprintln!("error: {e}");
            Ok(e.exit_code())
        }
    }
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || {
        SimError::invalid(
            "--size",
            format!("`{s}` is not WxH with whole pixel counts, e.g. 1280x720"),
        )
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad().into());
    }
    Ok((w, h))
}

/// `--compare A,B`: two patterns of forward, counter, none.
fn parse_compare(text: &str) -> Result<[spreadscope::scene::Pattern; 2]> {
    let bad = || {
        SimError::invalid(
            "--compare",
            format!("`{text}`: give two patterns separated by a comma, each forward, counter or none (e.g. forward,counter)"),
        )
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b] = parts.as_slice() else {
        return Err(bad().into());
    };
    let p = |s: &str| spreadscope::scene::Pattern::parse(s).map_err(|_| bad());
    Ok([p(a)?, p(b)?])
}

/// Advances `run` to simulated time `t` (or to the end of the pass).
fn advance_to(run: &mut SpreadRun, t: f64) -> Result<()> {
    while run.sim.time_s < t && run.stage != Stage::Done {
        let left = ((t - run.sim.time_s) / run.sim.cfg.dt_s).ceil().max(1.0) as u64;
        run.advance(left.min(2000))?;
    }
    Ok(())
}

/// |ω| of `pattern` at the scene's |ω| (0 for `none`); refused when a turning pattern
/// would not turn.
fn pattern_magnitude(scene: &spreadscope::scene::Scene, pattern: spreadscope::scene::Pattern) -> Result<f64> {
    let w = scene.roller.omega_rad_s;
    if pattern == spreadscope::scene::Pattern::None {
        Ok(0.0)
    } else if w > 0.0 {
        Ok(w)
    } else {
        Err(SimError::invalid(
            "--compare",
            format!(
                "{}: the scene's roller.omega_rad_s is 0, so the roller would not turn; give |ω| with --set roller.omega_rad_s=VALUE",
                pattern.name()
            ),
        )
        .into())
    }
}

/// The roller's motion of `pattern` at the scene's v and |ω|.
fn with_pattern(run: &mut SpreadRun, pattern: spreadscope::scene::Pattern, magnitude: f64) -> Result<()> {
    let v = run.scene.roller.speed_mm_s;
    run.set_roller_motion(v, pattern, magnitude)?;
    Ok(())
}

fn render_cmd(args: &RenderArgs, threads: usize) -> Result<i32> {
    use spreadscope::render::{
        roller_caption, save_png, stack_views, ColorMode, RenderError, RenderFrame, ViewOptions, ViewPreset,
        SEPARATOR_PX,
    };
    let (view, color) = (args.view.name(), args.color.name());
    let (scene_file, preset, state) = (
        args.source.scene.as_deref(),
        args.source.preset.as_deref(),
        args.source.state.as_deref(),
    );
    let (sets, out, forces, time) = (&args.sets, &args.out, args.forces, args.time);
    let view_p = ViewPreset::from_name(view)
        .ok_or_else(|| SimError::invalid("--view", format!("`{view}` is not one of side, top, gap, iso")))?;
    let mode = ColorMode::from_name(color).ok_or_else(|| {
        SimError::invalid(
            "--color",
            format!("`{color}` is not one of species, speed, ux, height, coordination"),
        )
    })?;
    let (w, h) = parse_size(&args.size)?;
    let compare = args.compare.as_deref().map(parse_compare).transpose()?;
    if compare.is_some() && h < 2 * 8 + SEPARATOR_PX {
        return Err(SimError::invalid(
            "--size",
            format!(
                "{w}x{h}: --compare stacks two views, so the height must be at least {}",
                2 * 8 + SEPARATOR_PX
            ),
        )
        .into());
    }
    if let Some(t) = time {
        if !(t.is_finite() && t >= 0.0) {
            return Err(SimError::invalid("--time", format!("{t} must be a finite number of seconds ≥ 0")).into());
        }
    }
    if out.is_dir() {
        return Err(SimError::invalid(
            "--out",
            format!("{} is a directory; --out names the PNG to write", out.display()),
        )
        .into());
    }
    // The adapter and the size first: a machine that cannot draw, or a size no device
    // takes, is told so before the scene is simulated.
    let too_large = |e: RenderError| -> anyhow::Error {
        match e {
            e @ (RenderError::SizeTooLarge { .. }
            | RenderError::EmptySize { .. }
            | RenderError::ReadbackTooLarge { .. }
            | RenderError::BufferTooLarge { .. }) => SimError::invalid("--size", e.to_string()).into(),
            e => anyhow::anyhow!("rendering failed: {e}"),
        }
    };
    let mut off = spreadscope::render::Offscreen::new().map_err(|e| anyhow::anyhow!("rendering failed: {e}"))?;
    let side = off.max_image_side();
    if w > side || h > side {
        return Err(SimError::invalid(
            "--size",
            format!(
                "{w}x{h}: this device ({}) draws at most {side} pixels a side",
                off.adapter_info().name
            ),
        )
        .into());
    }
    off.render_image(&RenderFrame::default(), &ViewOptions::preset(view_p, mode), w, h)
        .map_err(too_large)?;
    let mut run = match state {
        Some(p) => {
            let pile = PileState::load_as(p, "--state")?;
            let name = preset.map(str::to_string).unwrap_or_else(|| pile.scene.clone());
            let scene = load_scene(scene_file, if scene_file.is_some() { None } else { Some(&name) }, sets)?;
            SpreadRun::from_state(scene, pile, threads)?
        }
        None => SpreadRun::generate(load_scene(scene_file, preset, sets)?, threads)?,
    };
    let magnitudes = compare
        .map(|pair| -> Result<[f64; 2]> {
            Ok([
                pattern_magnitude(&run.scene, pair[0])?,
                pattern_magnitude(&run.scene, pair[1])?,
            ])
        })
        .transpose()?;
    // Settle (or reach --time, if earlier): with --compare this is the one pile both passes
    // start from.
    match time {
        Some(t) => {
            while run.sim.time_s < t && run.stage == Stage::Settling {
                run.advance(2000.min(((t - run.sim.time_s) / run.sim.cfg.dt_s).ceil().max(1.0) as u64))?;
            }
        }
        None => {
            while run.stage == Stage::Settling {
                run.advance(2000)?;
            }
        }
    }
    let mut opts = ViewOptions::preset(view_p, mode);
    opts.show_forces = forces;
    // Seen from above, the roller would hide the bed under it (Fig. 4 shows the bed alone).
    opts.show_roller = view_p != ViewPreset::Top;
    let img = match compare {
        None => {
            if let Some(t) = time {
                advance_to(&mut run, t)?;
            }
            off.render_image(&run.render_frame(forces), &opts, w, h)
                .map_err(too_large)?
        }
        Some([a, b]) => {
            let mut second = run.fork(threads)?;
            let [wa, wb] = magnitudes.unwrap_or_default();
            with_pattern(&mut run, a, wa)?;
            with_pattern(&mut second, b, wb)?;
            let view_h = (h - SEPARATOR_PX) / 2;
            let mut views = Vec::with_capacity(2);
            for r in [&mut run, &mut second] {
                if let Some(t) = time {
                    advance_to(r, t)?;
                }
                let img = off
                    .render_image(&r.render_frame(forces), &opts, w, view_h)
                    .map_err(too_large)?;
                // The motion the scene sets (the roller stands still before and after the pass).
                let s = &r.scene.roller;
                let caption = roller_caption(
                    s.speed_mm_s * 1e-3,
                    s.pattern.omega_y(s.omega_rad_s),
                    r.roller().radius_m,
                );
                views.push((img, caption));
            }
            stack_views(&views[0].0, &views[1].0, [&views[0].1[..], &views[1].1[..]])
                .map_err(|e| anyhow::anyhow!("rendering failed: {e}"))?
        }
    };
    save_png(&img, out).map_err(|e| anyhow::anyhow!("{e}"))?;
    println!(
        "wrote {} ({}x{}, t = {:.4} ms, {} elements{})",
        out.display(),
        img.width(),
        img.height(),
        run.sim.time_s * 1e3,
        run.sim.elements().len(),
        match compare {
            Some([a, b]) => format!(", {} above {}", a.name(), b.name()),
            None => String::new(),
        }
    );
    Ok(0)
}

/// `run`: a case into --out, or `--resume DIR`.
fn run_entry(args: RunArgs) -> Result<i32> {
    let RunArgs {
        scene,
        preset,
        out,
        threads,
        sets,
        save_state,
        from_state,
        vtk_interval_ms,
        checkpoint_interval_ms,
        resume,
    } = args;
    let threads = default_threads(threads)?;
    if let Some(dir) = resume {
        return resume_cmd(&dir, threads);
    }
    let out = out.ok_or_else(|| SimError::invalid("--out", "give the output directory (or --resume DIR)"))?;
    let mut scene = load_scene(scene.as_deref(), preset.as_deref(), &sets)?;
    if let Some(t) = vtk_interval_ms {
        if !(t.is_finite() && t > 0.0) {
            return Err(
                SimError::invalid("--vtk-interval-ms", format!("{t} must be a finite number of ms > 0")).into(),
            );
        }
        scene.output.vtk_interval_ms = t;
    }
    let checkpoint_s = match checkpoint_interval_ms {
        Some(t) if !(t.is_finite() && t > 0.0) => {
            return Err(SimError::invalid(
                "--checkpoint-interval-ms",
                format!("{t} must be a finite number of ms > 0"),
            )
            .into())
        }
        Some(t) => t * 1e-3,
        None => 0.0,
    };
    run_cmd(
        scene,
        &out,
        threads,
        save_state.as_deref(),
        from_state.as_deref(),
        &sets,
        checkpoint_s,
    )
}

/// `bench spread`: T ms of the pass timed, text or JSON.
fn bench_spread_cmd(args: SpreadArgs) -> Result<i32> {
    let SpreadArgs {
        scene,
        preset,
        from_state,
        ms,
        threads,
        sets,
        json,
    } = args;
    let preset = if scene.is_none() && preset.is_none() {
        Some("quick".to_string())
    } else {
        preset
    };
    if !(ms.is_finite() && ms > 0.0) {
        return Err(SimError::invalid("--ms", format!("{ms} must be a positive number of ms")).into());
    }
    let scene = load_scene(scene.as_deref(), preset.as_deref(), &sets)?;
    let threads = default_threads(threads)?;
    let (mut run, settle_wall_s) = match from_state.as_deref() {
        Some(p) => (SpreadRun::from_state(scene, PileState::load(p)?, threads)?, None),
        None => {
            let t = std::time::Instant::now();
            let mut run = SpreadRun::generate(scene, threads)?;
            while run.stage == Stage::Settling {
                run.advance(2000)?;
            }
            (run, Some(t.elapsed().as_secs_f64()))
        }
    };
    let tty = std::io::stderr().is_terminal();
    let r = spreadscope::verify::bench::run_spread(&mut run, ms, settle_wall_s, |f| {
        if tty {
            eprint!("\rspread {:.0} %", 100.0 * f.min(1.0));
        }
    })?;
    if tty {
        eprintln!();
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let t = r.timings;
        println!(
                "elements {}  steps {}  threads {} (used {})  wall {:.3} s  simulated {:.3} ms  {:.4} sim ms per wall s  {:.3e} integrated element-steps/s ({:.3e} all)  contacts/element {:.3}  dt {:.3e} s",
                r.elements, r.steps, r.threads, r.threads_used, r.wall_s, r.simulated_ms, r.sim_ms_per_wall_s, r.element_steps_per_s, r.all_element_steps_per_s, r.contacts_per_element, r.dt_s
            );
        println!(
                "time: neighbour builds {:.3} s, contact forces {:.3} s, integration {:.3} s, measurements and rest {:.3} s (measurements {:.3} s, {:.1} % of the wall time){}",
                t.neighbour_builds_s,
                t.contact_forces_s,
                t.integration_s,
                t.measurements_and_rest_s,
                t.measurements_s,
                100.0 * t.measurements_fraction,
                settle_wall_s.map(|s| format!("; settling the pile took {s:.1} s (untimed)")).unwrap_or_default()
            );
    }
    Ok(0)
}

/// `bench settle`: the pour into a periodic box, timed.
fn bench_settle_cmd(args: SettleArgs) -> Result<i32> {
    let SettleArgs {
        n,
        steps,
        threads,
        cohesion,
        json,
        seed,
        fibre_mass_fraction,
        min_work_per_thread,
        export_lammps,
    } = args;
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if threads == 0 {
        return Err(SimError::invalid("--threads", "must be at least 1").into());
    }
    if n == 0 {
        return Err(SimError::invalid("--n", "must be at least 1").into());
    }
    let case = SettleCase {
        n,
        threads,
        cohesion: cohesion == OnOff::On,
        velocity_jitter_m_s: 0.0,
        seed,
        fibre_mass_fraction,
        min_work_per_thread,
    };
    if let Some(p) = export_lammps {
        if fibre_mass_fraction > 0.0 {
            return Err(
                SimError::invalid("--export-lammps", "exports spheres only: use --fibre-mass-fraction 0").into(),
            );
        }
        spreadscope::verify::bench::write_lammps_data(&case.build()?, &p)?;
    }
    let tty = std::io::stderr().is_terminal();
    let r = run_settle(&case, steps, |s| {
        if tty {
            eprint!("\rstep {s}/{steps}");
        }
    })?;
    if tty {
        eprintln!();
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
                "elements {}  fibres {}  steps {}  threads {}  wall {:.3} s  {:.3e} element-steps/s  contacts/element {:.3}  list pairs/element {:.3}  z_com {:.3e} m  {:.0} B/element  builds {}  dt {:.3e} s  {:.3e} s per (kg·simulated s)",
                r.elements, r.fibres, r.steps, r.threads, r.wall_s, r.element_steps_per_s, r.contacts_per_element, r.neighbour_pairs_per_element, r.centre_of_mass_z_m,
                r.heap_bytes_per_element, r.neighbour_builds, r.dt_s, r.wall_s / (r.powder_mass_kg * r.steps as f64 * r.dt_s)
            );
        let t = r.timings;
        println!(
            "time: rebuild {:.3} s, forces {:.3} s, integrate {:.3} s",
            t.rebuild_s, t.forces_s, t.integrate_s
        );
        for (name, h) in [("pour", r.phases.pour), ("dense", r.phases.dense)] {
            println!(
                "{name} half: steps {}  wall {:.3} s  {:.3e} element-steps/s  contacts/element at its end {:.3}  builds {}  (rebuild {:.3} s, forces {:.3} s, integrate {:.3} s)",
                h.steps, h.wall_s, h.element_steps_per_s, h.contacts_per_element, h.neighbour_builds,
                h.timings.rebuild_s, h.timings.forces_s, h.timings.integrate_s
            );
        }
    }
    Ok(0)
}

fn dispatch(cli: Cli) -> Result<i32> {
    match cli.command {
        Some(Command::Run(args)) => run_entry(args),
        Some(Command::ExportVtk {
            state,
            scene,
            preset,
            out,
        }) => export_vtk_cmd(&state, scene.as_deref(), preset.as_deref(), &out),
        Some(Command::Sweep {
            which,
            scene,
            preset,
            seeds,
            workers,
            sets,
            out,
            only,
            import,
            stop_after,
            metrics,
        }) => sweep_cmd(
            &which,
            scene.as_deref(),
            preset.as_deref(),
            seeds,
            workers,
            &sets,
            &out,
            &only,
            &import,
            stop_after,
            &metrics,
        ),
        Some(Command::Figure {
            which,
            source,
            workers,
            sets,
            size,
            out,
        }) => figure_cmd(
            &which,
            source.scene.as_deref(),
            source.preset.as_deref(),
            source.state.as_deref(),
            workers,
            &sets,
            &size,
            &out,
        ),
        Some(Command::Render(args)) => {
            let threads = default_threads(args.threads)?;
            render_cmd(&args, threads)
        }
        Some(Command::Presets { show }) => {
            match show {
                Some(name) => print!("{}", presets::preset(&name)?.to_toml()),
                None => {
                    for (name, desc) in presets::PRESETS {
                        println!("{name}  {desc}");
                    }
                }
            }
            Ok(0)
        }
        // No command: `explore` with every default, as clap declares them.
        None => {
            use clap::{Args as _, FromArgMatches as _};
            let matches = ExploreArgs::augment_args(clap::Command::new("explore")).get_matches_from(["explore"]);
            explore_cmd(ExploreArgs::from_arg_matches(&matches)?)
        }
        Some(Command::Explore(args)) => explore_cmd(args),
        Some(Command::Validate { json, only }) => validate_cmd(json, only),
        Some(Command::Accuracy {
            quick,
            out,
            seeds,
            workers,
            replot,
        }) => match replot {
            Some(csv) => replot_cmd(&csv, &out),
            None => accuracy_cmd(quick, &out, seeds, workers),
        },
        Some(Command::Bench {
            case: BenchCase::Spread(args),
        }) => bench_spread_cmd(args),
        Some(Command::Bench {
            case: BenchCase::Settle(args),
        }) => bench_settle_cmd(args),
    }
}

#[allow(clippy::too_many_arguments)]
fn sweep_cmd(
    which: &str,
    scene_file: Option<&Path>,
    preset: Option<&str>,
    seeds: usize,
    workers: Option<usize>,
    sets: &[String],
    out: &Path,
    only: &[String],
    import: &[PathBuf],
    stop_after: Option<usize>,
    metrics: &[String],
) -> Result<i32> {
    use spreadscope::study::{
        check_import, collect, read_import, run_sweep, unfinished, write_results, Event, Measure, SweepDef,
        SweepOptions,
    };
    let measures = metrics
        .iter()
        .map(|k| Measure::parse(k))
        .collect::<Result<Vec<_>, _>>()?;
    if out.exists() && !out.is_dir() {
        return Err(SimError::invalid("--out", format!("{} is a file; --out names a directory", out.display())).into());
    }
    let file_text = match which {
        "fig3" | "fig5" => None,
        f if Path::new(f).extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) => {
            Some(std::fs::read_to_string(f).map_err(|e| SimError::invalid("sweep", format!("{f}: {e}")))?)
        }
        other => {
            return Err(SimError::invalid(
                "sweep",
                format!("`{other}` is not fig3, fig5 or a sweep file (FILE.toml)"),
            )
            .into())
        }
    };
    let preset = if scene_file.is_none() && preset.is_none() {
        Some("quick")
    } else {
        preset
    };
    let scene = load_scene(scene_file, preset, sets)?;
    let def = SweepDef::new(which, file_text.as_deref(), &scene, sets, seeds)?;
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let workers = workers.unwrap_or(if cores <= 2 { 1 } else { cores / 2 });
    if workers == 0 || workers > 1024 {
        return Err(SimError::invalid("--workers", format!("{workers} must be in 1..=1024")).into());
    }
    let selected = def.select(only)?;
    // Read before the cases run (a bad file, or one beside another sweep's definition, is
    // refused at once); checked after them, against the runs of their seeds here. The
    // cases a file holds are not run here where their seed has a run here to check the
    // file against; the others run as usual.
    let mut import_rows = Vec::new();
    for f in import {
        let name = f.display().to_string();
        let text = std::fs::read_to_string(f).map_err(|e| SimError::invalid("--import", format!("{name}: {e}")))?;
        let beside = spreadscope::study::check_import_definition(&def, f)?;
        let rows = read_import(&def, &name, &text)?;
        import_rows.push((name, beside, rows));
    }
    let seeds_here: Vec<usize> = collect(&def, out)?.iter().map(|r| r.seed).collect();
    let mut imported_pairs: Vec<(usize, usize)> = import_rows
        .iter()
        .flat_map(|(_, _, rows)| rows.iter().map(|(_, r)| (r.case, r.seed)))
        .filter(|(_, k)| seeds_here.contains(k))
        .collect();
    imported_pairs.sort_unstable();
    imported_pairs.dedup();
    // A case that failed here cannot have a result elsewhere from the same definition (the
    // engine is deterministic): one of the two came from another build.
    let cases = def.cases();
    for (name, _, rows) in &import_rows {
        for (line, r) in rows {
            let dir = spreadscope::study::case_dir(out, &cases[r.case], r.seed);
            if spreadscope::study::CaseState::of(&dir) == spreadscope::study::CaseState::Failed {
                let failed = spreadscope::study::failed_file(&dir);
                return Err(SimError::invalid(
                    "--import",
                    format!(
                        "{name} line {line}: case {} seed {} has a result there but failed here ({}); the same definition gives the same run on one engine, so one of them is from another build: delete the .failed file to take the imported row",
                        cases[r.case].dir_name(),
                        r.seed + 1,
                        failed.display()
                    ),
                )
                .into());
            }
        }
    }
    let opts = SweepOptions {
        out: out.to_path_buf(),
        workers,
        threads_per_worker: (cores / workers).max(1),
        stop_after,
        selected: if only.is_empty() { Vec::new() } else { selected.clone() },
        imported: imported_pairs.clone(),
    };
    let all_runs = def.cases().len() * def.seeds;
    let total = selected.iter().filter(|&&s| s).count() * def.seeds
        - imported_pairs.iter().filter(|(c, _)| selected[*c]).count();
    let tty = std::io::stderr().is_terminal();
    // The bar counts thousandths of a case, so that the cases in flight move it.
    let bar = if tty {
        indicatif::ProgressBar::with_draw_target(Some(1000 * total as u64), indicatif::ProgressDrawTarget::stderr())
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {prefix} cases {msg} (ETA {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let start = std::time::Instant::now();
    eprintln!(
        "sweep {}: {}{} cases × {} seeds{} on {} worker(s) × {} thread(s), into {}",
        def.name,
        selected.iter().filter(|&&s| s).count(),
        if only.is_empty() {
            String::new()
        } else {
            format!(" of {} (--only {})", def.cases().len(), only.join(", "))
        },
        def.seeds,
        if imported_pairs.is_empty() {
            String::new()
        } else {
            format!(", {} runs imported (not run here)", imported_pairs.len())
        },
        opts.workers,
        opts.threads_per_worker,
        out.display()
    );
    let beat = crate::loglines::Heartbeat::start(format!("sweep {}: settling the seeds' piles", def.name));
    let piles = std::sync::atomic::AtomicUsize::new(0);
    // Cases found done or failed before: out of the bar and the ETA, which are of the
    // cases run now (a resumed sweep's first hundred cases pass in a second).
    let skipped = std::sync::atomic::AtomicUsize::new(0);
    let skip = || {
        let s = skipped.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        bar.set_length(1000 * total.saturating_sub(s) as u64);
        s
    };
    // Cases done (run, skipped or failed) as last reported, and the share of each running.
    let done_so_far = std::sync::atomic::AtomicUsize::new(0);
    let running = crate::loglines::InFlight::default();
    let progress = || {
        let s = skipped.load(std::sync::atomic::Ordering::Relaxed);
        let (d, n) = (
            done_so_far.load(std::sync::atomic::Ordering::Relaxed).saturating_sub(s),
            total.saturating_sub(s),
        );
        let f = running.fraction(d, n);
        bar.set_prefix(format!("{d}/{n}"));
        bar.set_position((1000.0 * f * n as f64) as u64);
        beat.set_fraction(f);
    };
    let key = |case: &str, seed: usize| format!("{case} seed {}", seed + 1);
    // A line above the bar on a terminal, else on stderr.
    let say = |line: String| {
        if tty {
            bar.println(line);
        } else {
            eprintln!("{line}");
        }
    };
    let report = |e: Event| match e {
        Event::Pile { seed, made, wall_s } => {
            let n = piles.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            beat.relabel(format!(
                "sweep {}: {n} pile{} ready",
                def.name,
                if n == 1 { "" } else { "s" }
            ));
            say(if made {
                format!("pile of seed {} settled in {wall_s:.1} s", seed + 1)
            } else {
                format!("pile of seed {} found", seed + 1)
            });
        }
        Event::PilesReady => {
            beat.relabel(format!("sweep {}: cases running", def.name));
            beat.restart_rate();
            bar.reset_eta();
        }
        Event::Running { case, seed, fraction } => {
            running.update(&key(&case, seed), fraction);
            progress();
        }
        Event::Failed {
            case,
            seed,
            message,
            before,
            done,
            total,
        } => {
            if before {
                skip();
            }
            running.finish(&key(&case, seed));
            done_so_far.fetch_max(done, std::sync::atomic::Ordering::Relaxed);
            progress();
            say(format!("[{done}/{total}] {case} seed {}: FAILED: {message}", seed + 1));
        }
        Event::Case {
            case,
            seed,
            ran,
            shared,
            packing_density,
            wall_s,
            done,
            total,
        } => {
            if !ran {
                skip();
            }
            running.finish(&key(&case, seed));
            done_so_far.fetch_max(done, std::sync::atomic::Ordering::Relaxed);
            progress();
            let line = format!(
                "[{done}/{total}] {case} seed {}: ρ_d {packing_density:.4}{}",
                seed + 1,
                match (ran, shared) {
                    (true, _) => format!(" ({wall_s:.1} s)"),
                    (false, Some(of)) => format!(" (the run of {of}: the same physics)"),
                    (false, None) => " (done before)".into(),
                }
            );
            if tty {
                bar.set_message(line);
            } else {
                eprintln!("{line}");
            }
        }
    };
    let outcome = run_sweep(&def, &opts, &report)?;
    drop(beat);
    let ran = outcome.ran;
    bar.finish_and_clear();
    let runtime = start.elapsed().as_secs_f64();
    let cmdline: Vec<String> = std::env::args().collect();
    let shortcuts = spreadscope::study::sweep_shortcuts(&def, crate::live_spread::ACCURACY_CSV)?;
    let base = def.base_scene()?;
    // The preset's description names its own shortcuts; what the sweep changes is said
    // after it (and the shortcut lines below are the cases' own).
    let changed: Vec<String> = def
        .sets
        .iter()
        .map(|s| format!("--set {s}"))
        .chain(
            def.axes
                .iter()
                .map(|a| format!("axis {} = {}", a.path, a.values.join(", "))),
        )
        .collect();
    let mut header = format!(
        "# Claims of SPEC §7: sweep `{}`\n\n- scene: `{}` ({}); changed by the sweep: {}; substrate: {}\n- seeds: {} (scene seeds {} … {}), one shared pile per seed\n- command: `{}`\n- runtime of this invocation: {:.1} s ({} cases run now, {} in all)\n",
        def.name,
        base.name,
        base.description,
        changed.join("; "),
        base.substrate.kind,
        def.seeds,
        base.seed,
        base.seed + def.seeds as u64 - 1,
        cmdline.join(" "),
        runtime,
        ran,
        all_runs
    );
    if shortcuts.is_empty() {
        header += "- shortcuts: none priced (see `spreadscope accuracy`)\n";
    } else {
        header += "- shortcuts and their priced errors (ui/assets/accuracy.csv):\n";
        for s in shortcuts {
            header += &format!("  - {s}\n");
        }
    }
    let mut known = collect(&def, out)?;
    let mut imported = Vec::new();
    for (name, beside, rows) in import_rows {
        let got = check_import(&def, &name, rows, &known)?;
        let left_out = if got.unchecked_seeds.is_empty() {
            String::new()
        } else {
            let seeds: Vec<String> = got.unchecked_seeds.iter().map(|k| (k + 1).to_string()).collect();
            let line = format!(
                "the rows of seed {} left out (no run of that seed here to check the pile against)",
                seeds.join(", ")
            );
            eprintln!("--import {name}: {line}");
            format!("; {line}")
        };
        header += &format!(
            "- imported from `{name}`: {} runs added, {} rows this directory ran too, reproduced to the bit{left_out}; each row checked against a run of its seed here on the pile and shortcut keys of `summary.json` (generated mass and counts, Δt, pull-off/weight, stiffness, modulus cap, fibre spacing, domain), to the bit; {}\n",
            got.runs.len(),
            got.reproduced,
            match &beside {
                Some(p) => format!("its definition `{}` is this sweep's", p.display()),
                None => "no sweep.json beside it, so a change the keys do not show (a friction, a restitution) is not checked".into(),
            }
        );
        known.extend(got.runs.iter().cloned());
        imported.extend(got.runs);
    }
    let (failed_all, not_run) = unfinished(&def, out, &imported);
    if !failed_all.is_empty() {
        header += "- runs that failed (left out of every comparison of their seed):\n";
        for (case, k) in &failed_all {
            header += &format!("  - {case}, seed {}\n", k + 1);
        }
    }
    if !not_run.is_empty() {
        header += &format!(
            "- not run yet: {} of {all_runs} runs (rows that need them have fewer seeds, or none):\n",
            not_run.len()
        );
        let mut by_case: Vec<(String, Vec<usize>)> = Vec::new();
        for (case, k) in &not_run {
            match by_case.iter_mut().find(|(c, _)| c == case) {
                Some((_, ks)) => ks.push(k + 1),
                None => by_case.push((case.clone(), vec![k + 1])),
            }
        }
        for (case, ks) in by_case {
            let seeds: Vec<String> = ks.iter().map(|k| k.to_string()).collect();
            header += &format!("  - {case}, seed {}\n", seeds.join(", "));
        }
    }
    let written = write_results(&def, out, &header, &imported, &measures)?;
    for p in &written {
        println!("wrote {}", p.display());
    }
    if !not_run.is_empty() {
        println!(
            "{} of {all_runs} cases finished; run the same command again (without --only for the rest) to go on",
            all_runs - not_run.len() - failed_all.len()
        );
    }
    if !outcome.failed.is_empty() {
        for (case, k) in &outcome.failed {
            eprintln!("failed: {case} seed {} (see its .failed file)", k + 1);
        }
        eprintln!(
            "{} of {total} cases failed; the tables and claims leave them out",
            outcome.failed.len()
        );
        return Ok(1);
    }
    Ok(0)
}

fn export_vtk_cmd(state: &Path, scene_file: Option<&Path>, preset: Option<&str>, out: &Path) -> Result<i32> {
    if out.exists() && !out.is_dir() {
        return Err(SimError::invalid("--out", format!("{} is a file; --out names a directory", out.display())).into());
    }
    let mut run = if spreadscope::spread::checkpoint::is_checkpoint(state) {
        // A run's checkpoint carries its own scene: the state it holds, mid-run.
        if scene_file.is_some() || preset.is_some() {
            return Err(SimError::invalid(
                "--state",
                format!(
                    "{} is a checkpoint, which holds its scene: give no SCENE or --preset",
                    state.display()
                ),
            )
            .into());
        }
        SpreadRun::resume(state, out, 1)
            .map_err(|e| match e {
                SimError::InvalidParameter { message, .. } => SimError::invalid("--state", message),
                e => e,
            })?
            .0
    } else {
        let pile = PileState::load_as(state, "--state")?;
        let name = preset.map(str::to_string).unwrap_or_else(|| pile.scene.clone());
        let scene = load_scene(scene_file, if scene_file.is_some() { None } else { Some(&name) }, &[])?;
        SpreadRun::from_state(scene, pile, 1)?
    };
    let n = run.sim.elements().len();
    let bytes = spreadscope::spread::vtk::export_state(&mut run, out)?;
    println!(
        "wrote {} (vtk/*_00000.vtp, substrate.vtp, {} .pvd collections): {} elements, {} bytes, {:.0} bytes per element",
        out.display(),
        spreadscope::spread::vtk::STREAMS.len(),
        n,
        bytes,
        bytes as f64 / n.max(1) as f64
    );
    Ok(0)
}

#[allow(clippy::too_many_arguments)]
fn figure_cmd(
    which: &str,
    scene_file: Option<&Path>,
    preset: Option<&str>,
    state: Option<&Path>,
    workers: Option<usize>,
    sets: &[String],
    size: &str,
    out: &Path,
) -> Result<i32> {
    use spreadscope::study::paper::{make_figure, Figure, FigureEvent, FigureOptions};
    let fig = Figure::parse(which)?;
    if out.exists() && !out.is_dir() {
        return Err(SimError::invalid("--out", format!("{} is a file; --out names a directory", out.display())).into());
    }
    let panel_size = parse_size(size)?;
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let workers = workers.unwrap_or(cores);
    if workers == 0 || workers > 1024 {
        return Err(SimError::invalid("--workers", format!("{workers} must be in 1..=1024")).into());
    }
    let threads = (cores / workers).max(1);
    let (scene, pile) = match state {
        Some(p) => {
            let pile = PileState::load_as(p, "--state")?;
            let name = preset.map(str::to_string).unwrap_or_else(|| pile.scene.clone());
            let scene = load_scene(scene_file, if scene_file.is_some() { None } else { Some(&name) }, sets)?;
            (scene, pile)
        }
        None => {
            let scene = load_scene(
                scene_file,
                if scene_file.is_some() {
                    preset
                } else {
                    Some(preset.unwrap_or("quick"))
                },
                sets,
            )?;
            eprintln!(
                "figure {}: settling the pile of `{}` (seed {})",
                fig.name(),
                scene.name,
                scene.seed
            );
            let beat = crate::loglines::Heartbeat::start(format!("figure {}: settling", fig.name()));
            let start = std::time::Instant::now();
            let mut run = SpreadRun::generate(scene.clone(), cores)?;
            while run.stage == Stage::Settling {
                run.advance(2000)?;
            }
            drop(beat);
            let pile = run
                .pile
                .take()
                .ok_or_else(|| SimError::invalid("figure", "the settled run holds no pile"))?;
            std::fs::create_dir_all(out).map_err(|e| SimError::invalid("--out", format!("{}: {e}", out.display())))?;
            let path = out.join("pile.state");
            pile.save(&path)?;
            eprintln!(
                "pile settled in {:.1} s; saved as {}",
                start.elapsed().as_secs_f64(),
                path.display()
            );
            (scene, pile)
        }
    };
    let runs = fig.runs(&scene).len();
    eprintln!(
        "figure {}: {runs} runs of `{}` from one pile on {workers} worker(s) × {threads} thread(s), into {}",
        fig.name(),
        scene.name,
        out.display()
    );
    let opts = FigureOptions {
        out: out.to_path_buf(),
        workers,
        threads_per_worker: threads,
        panel_size,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        sets: sets.to_vec(),
        state_file: state.map(Path::to_path_buf).or_else(|| Some(out.join("pile.state"))),
    };
    let beat = crate::loglines::Heartbeat::start(format!("figure {}: runs going", fig.name()));
    let running = crate::loglines::InFlight::default();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let report = |e: FigureEvent| match e {
        FigureEvent::Run {
            label,
            packing_density,
            wall_s,
            done,
            total,
        } => {
            running.finish(&label);
            finished.fetch_max(done, std::sync::atomic::Ordering::Relaxed);
            beat.set_fraction(running.fraction(done, total));
            eprintln!("[{done}/{total}] {label}: ρ_d {packing_density:.4} ({wall_s:.1} s)");
        }
        FigureEvent::Running { label, fraction } => {
            running.update(&label, fraction);
            beat.set_fraction(running.fraction(finished.load(std::sync::atomic::Ordering::Relaxed), runs));
        }
    };
    let written = make_figure(fig, &scene, &pile, &opts, &report)?;
    drop(beat);
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(0)
}

fn validate_cmd(json: bool, only: Option<String>) -> Result<i32> {
    if let Some(o) = only.as_deref() {
        let names: Vec<&str> = validate::all_cases().iter().map(|c| c.name).collect();
        if !names.iter().any(|n| n.contains(o)) {
            return Err(SimError::invalid(
                "--only",
                format!("no case name contains `{o}`; the cases are: {}", names.join(", ")),
            )
            .into());
        }
    }
    let mut rows = Vec::new();
    for case in validate::all_cases() {
        if only.as_deref().is_some_and(|o| !case.name.contains(o)) {
            continue;
        }
        if !json {
            eprintln!("running {}", case.name);
        }
        rows.extend((case.run)());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", validate::table(&rows));
        let failed = rows.iter().filter(|c| !c.pass).count();
        println!("{} passed, {} failed", rows.len() - failed, failed);
    }
    Ok(if rows.iter().all(|c| c.pass) { 0 } else { 1 })
}

//! Command-line parsing and dispatch. Exit status: 0 success, 2 bad input, 1 failed run.

use anyhow::Result;
use clap::{Parser, Subcommand};
use spreadscope::bench::{run_settle, SettleCase};
use spreadscope::validate;
use spreadscope::SimError;
use std::io::IsTerminal;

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

#[derive(Subcommand, Debug)]
enum Command {
    /// Runs the physics verification suite (closed forms, converged solutions).
    Validate {
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
        /// Run only the cases whose name contains this text.
        #[arg(long)]
        only: Option<String>,
    },
    /// Throughput benchmarks.
    Bench {
        #[command(subcommand)]
        case: BenchCase,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCase {
    /// N PA12 spheres settling in a periodic box (issue #2's case).
    Settle {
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
    },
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

fn dispatch(cli: Cli) -> Result<i32> {
    match cli.command {
        None => validate_cmd(false, None),
        Some(Command::Validate { json, only }) => validate_cmd(json, only),
        Some(Command::Bench {
            case:
                BenchCase::Settle {
                    n,
                    steps,
                    threads,
                    cohesion,
                    json,
                    seed,
                    fibre_mass_fraction,
                },
        }) => {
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
            };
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
                    "elements {}  fibres {}  steps {}  threads {}  wall {:.3} s  {:.3e} element-steps/s  contacts/element {:.3}  z_com {:.3e} m  {:.0} B/element  builds {}  dt {:.3e} s  {:.3e} s per (kg·simulated s)",
                    r.elements, r.fibres, r.steps, r.threads, r.wall_s, r.element_steps_per_s, r.contacts_per_element, r.centre_of_mass_z_m,
                    r.heap_bytes_per_element, r.neighbour_builds, r.dt_s, r.wall_s / (r.powder_mass_kg * r.steps as f64 * r.dt_s)
                );
                let t = r.timings;
                println!(
                    "time: rebuild {:.3} s, forces {:.3} s, integrate {:.3} s",
                    t.rebuild_s, t.forces_s, t.integrate_s
                );
            }
            Ok(0)
        }
    }
}

fn validate_cmd(json: bool, only: Option<String>) -> Result<i32> {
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

//! The paper's study (SPEC §7): sweeps of cases over seeds, one settled pile per seed shared
//! by every case of that seed (a paired design), run resumably in worker threads; then
//! `cases.csv`, `aggregate.csv`, the figures and `claims.md` with paired tests.
//!
//! Layout of a sweep directory (INTERFACE.md): `sweep.json` (the definition: a re-run into
//! the same directory must match it), `piles/seed_<k>.state`, `cases/<case>/seed_<k>/` (each
//! case's `run` outputs, written under a `.partial` name and renamed when complete, so a
//! killed sweep loses only the cases in flight), then the tables, figures and claims.

pub mod claims;
pub mod figures;
pub mod paper;
pub mod stats;

use crate::error::SimError;
use crate::scene::overrides::apply_sets;
use crate::scene::Scene;
use crate::spread::state::PileState;
use crate::spread::{SpreadRun, Stage};
use crate::table::{num as csv_num, Table};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One swept scene field: a dotted path and the values it takes (as `--set` takes them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Dotted scene path, e.g. `roller.speed_mm_s`.
    pub path: String,
    /// Values, in order.
    pub values: Vec<String>,
}

/// Everything a sweep's results depend on. A re-run into the same directory must give the
/// same definition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepDef {
    /// `fig3`, `fig5`, or the sweep file's name.
    pub name: String,
    /// The swept axes; the cases are their product, the first axis slowest.
    pub axes: Vec<Axis>,
    /// Seeds: the scene's seed, +1, … (one pile each).
    pub seeds: usize,
    /// The resolved base scene (every `--set` applied), as TOML.
    pub scene_toml: String,
    /// The `--set` list that made it.
    pub sets: Vec<String>,
}

/// SPEC §7's |ω| for Fig. 3 (2.4π rad/s).
pub const FIG3_OMEGA_RAD_S: f64 = 2.4 * std::f64::consts::PI;

/// The speeds of Fig. 3 (mm/s).
pub const FIG3_SPEEDS: [f64; 5] = [50.0, 75.0, 100.0, 125.0, 150.0];

/// The |ω| of Fig. 5, in multiples of π.
pub const FIG5_OMEGA_PI: [f64; 7] = [0.0, 0.8, 1.6, 2.4, 3.2, 4.0, 4.8];

/// The speeds of Fig. 5 (mm/s).
pub const FIG5_SPEEDS: [f64; 3] = [50.0, 100.0, 150.0];

fn num(v: f64) -> String {
    format!("{v}")
}

impl SweepDef {
    /// A built-in sweep (`fig3`, `fig5`) or a sweep file's `[axes]` table, on `scene`.
    pub fn new(
        which: &str,
        file_text: Option<&str>,
        scene: &Scene,
        sets: &[String],
        seeds: usize,
    ) -> Result<SweepDef, SimError> {
        if seeds == 0 {
            return Err(SimError::invalid("--seeds", "must be at least 1"));
        }
        let (name, axes) = match (which, file_text) {
            ("fig3", None) => (
                "fig3".to_string(),
                vec![
                    Axis {
                        path: "roller.pattern".into(),
                        values: vec!["forward".into(), "counter".into(), "none".into()],
                    },
                    Axis {
                        path: "roller.speed_mm_s".into(),
                        values: FIG3_SPEEDS.iter().map(|&v| num(v)).collect(),
                    },
                ],
            ),
            ("fig5", None) => (
                "fig5".to_string(),
                vec![
                    Axis {
                        path: "roller.pattern".into(),
                        values: vec!["forward".into(), "counter".into()],
                    },
                    Axis {
                        path: "roller.omega_rad_s".into(),
                        values: FIG5_OMEGA_PI.iter().map(|&k| num(k * std::f64::consts::PI)).collect(),
                    },
                    Axis {
                        path: "roller.speed_mm_s".into(),
                        values: FIG5_SPEEDS.iter().map(|&v| num(v)).collect(),
                    },
                ],
            ),
            (file, Some(text)) => (
                Path::new(file)
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| file.to_string()),
                parse_axes(file, text)?,
            ),
            (other, None) => {
                return Err(SimError::invalid(
                    "sweep",
                    format!("`{other}` is not fig3, fig5 or a sweep file (FILE.toml)"),
                ))
            }
        };
        let mut scene = scene.clone();
        if name == "fig3" {
            scene = apply_sets(&scene, &[format!("roller.omega_rad_s={}", num(FIG3_OMEGA_RAD_S))])?;
        }
        let def = SweepDef {
            name,
            axes,
            seeds,
            scene_toml: scene.to_toml(),
            sets: sets.to_vec(),
        };
        // Every case must be a valid scene: refuse a bad axis before any work.
        let base = def.base_scene()?;
        for case in def.cases() {
            case.scene(&base, &def, 0)?;
        }
        Ok(def)
    }

    /// The base scene.
    pub fn base_scene(&self) -> Result<Scene, SimError> {
        Scene::from_toml(&self.scene_toml)
    }

    /// The cases: the product of the axes, the first axis slowest.
    pub fn cases(&self) -> Vec<Case> {
        let mut cases = vec![Vec::<(String, String)>::new()];
        for a in &self.axes {
            cases = cases
                .into_iter()
                .flat_map(|c| {
                    a.values.iter().map(move |v| {
                        let mut c = c.clone();
                        c.push((a.path.clone(), v.clone()));
                        c
                    })
                })
                .collect();
        }
        cases.into_iter().map(|values| Case { values }).collect()
    }

    /// Which cases `--only PATH=VALUE`… selects: a case is selected when, for every path
    /// named, its value is one of the values given for that path (so `--only` repeated on
    /// one axis is an "or", across axes an "and"). Numbers match numerically (to a relative
    /// 1e-6, so that an |ω| can be typed to 7 digits). No `--only`: every case.
    pub fn select(&self, only: &[String]) -> Result<Vec<bool>, SimError> {
        let mut want: Vec<(usize, Vec<String>)> = Vec::new();
        for o in only {
            let Some((path, value)) = o.split_once('=') else {
                return Err(SimError::invalid("--only", format!("`{o}` is not PATH=VALUE")));
            };
            let (path, value) = (path.trim(), value.trim());
            let Some(a) = self.axes.iter().position(|a| a.path == path) else {
                let paths: Vec<&str> = self.axes.iter().map(|a| a.path.as_str()).collect();
                return Err(SimError::invalid(
                    "--only",
                    format!("`{path}` is not an axis of this sweep (axes: {})", paths.join(", ")),
                ));
            };
            let Some(v) = self.axes[a].values.iter().find(|v| same_value(v, value)) else {
                return Err(SimError::invalid(
                    "--only",
                    format!(
                        "{path} = {value} is not a value of the axis (values: {})",
                        self.axes[a].values.join(", ")
                    ),
                ));
            };
            match want.iter_mut().find(|(i, _)| *i == a) {
                Some((_, vs)) => vs.push(v.clone()),
                None => want.push((a, vec![v.clone()])),
            }
        }
        Ok(self
            .cases()
            .iter()
            .map(|c| want.iter().all(|(a, vs)| vs.contains(&c.values[*a].1)))
            .collect())
    }

    /// What differs between two definitions, in words (None when they run the same cases).
    /// The scenes are compared after the `--set`s, without their descriptions (prose): a
    /// preset that came to hold what a `--set` gave, run without it, is the same sweep.
    pub fn difference(&self, other: &SweepDef) -> Option<String> {
        if self.name != other.name {
            return Some(format!("the sweep was `{}`, now `{}`", self.name, other.name));
        }
        if self.axes != other.axes {
            let show = |d: &SweepDef| {
                d.axes
                    .iter()
                    .map(|a| format!("{} = [{}]", a.path, a.values.join(", ")))
                    .collect::<Vec<_>>()
                    .join("; ")
            };
            return Some(format!("the axes were {}, now {}", show(self), show(other)));
        }
        if self.seeds != other.seeds {
            return Some(format!("--seeds was {}, now {}", self.seeds, other.seeds));
        }
        // Compared as scenes, so that a field added to the program since (with its default)
        // does not count as a change.
        let described = |text: &str| -> Option<Scene> {
            let mut s = Scene::from_toml(text).ok()?;
            s.description.clear();
            Some(s)
        };
        let same_scene = match (described(&self.scene_toml), described(&other.scene_toml)) {
            (Some(a), Some(b)) => a == b,
            _ => self.scene_toml == other.scene_toml,
        };
        if !same_scene {
            let line = self
                .scene_toml
                .lines()
                .zip(other.scene_toml.lines())
                .filter(|(a, _)| !a.starts_with("description ="))
                .find(|(a, b)| a != b)
                .map(|(a, b)| format!("`{a}` is now `{b}`"))
                .unwrap_or_else(|| "its length changed".into());
            let sets = if self.sets == other.sets {
                String::new()
            } else {
                format!(" (the --set list was {:?}, now {:?})", self.sets, other.sets)
            };
            return Some(format!("the scene differs: {line}{sets}"));
        }
        None
    }
}

/// An axis value and a typed one are the same: equal as text, or as numbers to 1e-6.
fn same_value(axis: &str, typed: &str) -> bool {
    if axis == typed {
        return true;
    }
    match (axis.parse::<f64>(), typed.parse::<f64>()) {
        (Ok(a), Ok(b)) => (a - b).abs() <= 1e-6 * a.abs().max(b.abs()),
        _ => false,
    }
}

/// Reads a sweep file: one `[axes]` table of dotted scene paths to non-empty lists.
fn parse_axes(file: &str, text: &str) -> Result<Vec<Axis>, SimError> {
    let doc: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| SimError::invalid(file, e.to_string()))?;
    for key in doc.keys() {
        if key != "axes" {
            return Err(SimError::invalid(
                format!("{file}: {key}"),
                "unknown table; a sweep file has one table, [axes]",
            ));
        }
    }
    let axes = doc
        .get("axes")
        .and_then(|a| a.as_table())
        .ok_or_else(|| SimError::invalid(format!("{file}: axes"), "missing: a sweep file needs an [axes] table"))?;
    if axes.is_empty() {
        return Err(SimError::invalid(
            format!("{file}: axes"),
            "is empty: name at least one scene path",
        ));
    }
    let mut out = Vec::new();
    for (path, v) in axes {
        let list = v.as_array().ok_or_else(|| {
            SimError::invalid(
                format!("{file}: axes.\"{path}\""),
                "must be a list of values, e.g. [50, 100]",
            )
        })?;
        if list.is_empty() {
            return Err(SimError::invalid(
                format!("{file}: axes.\"{path}\""),
                "is an empty list",
            ));
        }
        let values = list
            .iter()
            .map(|x| match x {
                toml::Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .collect();
        out.push(Axis {
            path: path.clone(),
            values,
        });
    }
    Ok(out)
}

/// The shortcuts a sweep's cases take, each with its priced error from the accuracy report
/// `csv` (as [`crate::verify::accuracy::shortcut_costs`] gives them for one scene), from the
/// cases' own scenes: an axis or `--set` that removes a shortcut (say
/// `active_region.enabled = false`) removes its line, one that changes it changes the line.
/// A line that only some cases share ends with the cases it holds for.
pub fn sweep_shortcuts(def: &SweepDef, csv: &str) -> Result<Vec<String>, SimError> {
    let base = def.base_scene()?;
    let cases = def.cases();
    let mut lines: Vec<(String, Vec<String>)> = Vec::new();
    for case in &cases {
        for line in crate::verify::accuracy::shortcut_costs(&case.scene(&base, def, 0)?, csv) {
            match lines.iter_mut().find(|(l, _)| *l == line) {
                Some((_, holds)) => holds.push(case.dir_name()),
                None => lines.push((line, vec![case.dir_name()])),
            }
        }
    }
    Ok(lines
        .into_iter()
        .map(|(line, holds)| {
            if holds.len() == cases.len() {
                line
            } else {
                format!(
                    "{line} — only in {} of {} cases: {}",
                    holds.len(),
                    cases.len(),
                    holds.join(", ")
                )
            }
        })
        .collect())
}

/// One case of a sweep: a value for every axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// (dotted path, value), in axis order.
    pub values: Vec<(String, String)>,
}

impl Case {
    /// The directory name: `field-value` per axis (the path's last part), joined by `__`.
    pub fn dir_name(&self) -> String {
        self.values
            .iter()
            .map(|(p, v)| {
                let field = p.rsplit('.').next().unwrap_or(p);
                let clean = |s: &str| -> String {
                    s.chars()
                        .map(|c| {
                            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                                c
                            } else {
                                '_'
                            }
                        })
                        .collect()
                };
                format!("{}-{}", clean(field), clean(v))
            })
            .collect::<Vec<_>>()
            .join("__")
    }

    /// The `--set`s of this case for seed index `k` (0-based): the axes, |ω| = 0 for a
    /// `none` roller unless an axis sets it, and the seed.
    pub fn sets(&self, base: &Scene, k: usize) -> Vec<String> {
        let mut sets: Vec<String> = self.values.iter().map(|(p, v)| format!("{p}={v}")).collect();
        let none = self.values.iter().any(|(p, v)| p == "roller.pattern" && v == "none");
        if none && !self.values.iter().any(|(p, _)| p == "roller.omega_rad_s") {
            sets.push("roller.omega_rad_s=0".into());
        }
        sets.push(format!("seed={}", base.seed + k as u64));
        sets
    }

    /// The case's scene for seed index `k`.
    pub fn scene(&self, base: &Scene, def: &SweepDef, k: usize) -> Result<Scene, SimError> {
        let sets = self.sets(base, k);
        let s = apply_sets(base, &sets).map_err(|e| match e {
            SimError::InvalidParameter { field, message } => {
                let axis = def.axes.iter().any(|a| a.path == field);
                SimError::invalid(if axis { format!("axis {field}") } else { field }, message)
            }
            other => other,
        })?;
        s.validate()?;
        Ok(s)
    }
}

/// How a sweep runs.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The sweep directory.
    pub out: PathBuf,
    /// Worker threads, each running one case (or pile) at a time.
    pub workers: usize,
    /// Threads of each worker's simulation pool (W × threads ≤ cores).
    pub threads_per_worker: usize,
    /// Run at most this many cases (None: all; 0: none, and no pile is made).
    pub stop_after: Option<usize>,
    /// Which cases to run ([`SweepDef::select`]; empty: all). The others are left for a
    /// later invocation; the results cover every finished case.
    pub selected: Vec<bool>,
    /// (case, seed index) pairs not to run: runs imported from another directory.
    pub imported: Vec<(usize, usize)>,
}

/// What a sweep reports while it runs.
#[derive(Clone, Debug)]
pub enum Event {
    /// A seed's pile is ready (made now, or found).
    Pile {
        /// Seed index, 0-based.
        seed: usize,
        /// Made now (false: it was there).
        made: bool,
        /// Wall time spent (s).
        wall_s: f64,
    },
    /// A case finished (or was found finished).
    Case {
        /// Directory name.
        case: String,
        /// Seed index, 0-based.
        seed: usize,
        /// Run now (false: skipped as done, or shared).
        ran: bool,
        /// Shares this case's run (the same physics, [`Scene::physics`]), written now.
        shared: Option<String>,
        /// ρ_d of the case.
        packing_density: f64,
        /// Wall time of the run (s).
        wall_s: f64,
        /// Cases done so far (run or skipped) and in all.
        done: usize,
        /// Cases in all.
        total: usize,
    },
    /// Every pile the cases to run need is ready; the cases start.
    PilesReady,
    /// A case running now has done `fraction` (0–1) of its pass from the pile (reported
    /// every chunk of steps, so that progress and ETA move before the first case ends).
    Running {
        /// Directory name.
        case: String,
        /// Seed index, 0-based.
        seed: usize,
        /// Share of the run done.
        fraction: f64,
    },
    /// A case's run failed (now, or in an earlier invocation).
    Failed {
        /// Directory name.
        case: String,
        /// Seed index, 0-based.
        seed: usize,
        /// The error.
        message: String,
        /// Failed in an earlier invocation (found as a `.failed` file, not run now).
        before: bool,
        /// Cases done so far (run, skipped or failed).
        done: usize,
        /// Cases in all.
        total: usize,
    },
}

/// The path of seed `k`'s pile.
pub fn pile_path(out: &Path, k: usize) -> PathBuf {
    out.join("piles").join(format!("seed_{}.state", k + 1))
}

/// The output directory of a case and seed.
pub fn case_dir(out: &Path, case: &Case, k: usize) -> PathBuf {
    out.join("cases").join(case.dir_name()).join(format!("seed_{}", k + 1))
}

/// Where a case and seed stands in a sweep directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseState {
    /// Its run finished: `summary.json` in its directory (this wins over a `.failed` file).
    Finished,
    /// Its run failed: the `.failed` file beside its directory ([`failed_file`]).
    Failed,
    /// Neither: to run.
    NotRun,
}

impl CaseState {
    /// The state of the case whose directory ([`case_dir`]) is `dir`.
    pub fn of(dir: &Path) -> CaseState {
        if dir.join("summary.json").exists() {
            CaseState::Finished
        } else if failed_file(dir).exists() {
            CaseState::Failed
        } else {
            CaseState::NotRun
        }
    }
}

/// The file that records a failed run of the case whose directory is `dir` (its error).
pub fn failed_file(dir: &Path) -> PathBuf {
    dir.with_extension("failed")
}

fn io(p: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: p.display().to_string(),
        source,
    }
}

/// Checks or writes `sweep.json`: a directory made by another definition is refused,
/// naming the difference.
pub fn claim_directory(def: &SweepDef, out: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let path = out.join("sweep.json");
    if path.exists() {
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let old: SweepDef = serde_json::from_str(&text)
            .map_err(|e| SimError::invalid("--out", format!("{}: not a sweep definition ({e})", path.display())))?;
        if let Some(d) = old.difference(def) {
            return Err(SimError::invalid(
                "--out",
                format!(
                    "{} holds another sweep: {d}; resume it with its own definition or choose a new --out",
                    out.display()
                ),
            ));
        }
        return Ok(());
    }
    let text = serde_json::to_string_pretty(def).map_err(|e| SimError::invalid("sweep", e.to_string()))?;
    write_atomic(&path, text.as_bytes())
}

/// Writes `bytes` to `path` through a temporary file and a rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Runs jobs 0..n on `workers` threads, in order of index as each worker frees up; the
/// first error stops the hand-out and is returned.
pub(crate) fn on_workers(
    workers: usize,
    n: usize,
    job: impl Fn(usize) -> Result<(), SimError> + Sync,
) -> Result<(), SimError> {
    let next = AtomicUsize::new(0);
    let failed: Mutex<Option<SimError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..workers.max(1).min(n.max(1)) {
            s.spawn(|| loop {
                if failed.lock().map(|f| f.is_some()).unwrap_or(true) {
                    return;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= n {
                    return;
                }
                if let Err(e) = job(k) {
                    if let Ok(mut f) = failed.lock() {
                        f.get_or_insert(e);
                    }
                    return;
                }
            });
        }
    });
    match failed.into_inner() {
        Ok(Some(e)) => Err(e),
        Ok(None) => Ok(()),
        Err(_) => Err(SimError::invalid("sweep", "a worker panicked")),
    }
}

/// Makes (or finds) every seed's pile, then runs every case not yet done. A case whose run
/// fails (a numerical blow-up) is recorded as `<case>/seed_<k>.failed` and the rest go on.
pub fn run_sweep(
    def: &SweepDef,
    opts: &SweepOptions,
    report: &(dyn Fn(Event) + Sync),
) -> Result<SweepOutcome, SimError> {
    claim_directory(def, &opts.out)?;
    let base = def.base_scene()?;
    std::fs::create_dir_all(opts.out.join("piles")).map_err(io(&opts.out))?;
    let cases = def.cases();
    let selected = |c: usize| opts.selected.is_empty() || opts.selected.get(c).copied().unwrap_or(false);
    let all_jobs: Vec<(usize, usize)> = (0..def.seeds)
        .flat_map(|k| (0..cases.len()).map(move |c| (c, k)))
        .filter(|&(c, k)| selected(c) && !opts.imported.contains(&(c, k)))
        .collect();
    // Cases the engine reads as one scene ([`Scene::physics`]: forward and counter at |ω| = 0)
    // are one run: of each such group of a seed one case is run (or found finished) and the
    // others share its run ([`shared_runs`], [`write_shared`]); the rest are the jobs.
    let candidates: Vec<(usize, usize)> = (0..def.seeds)
        .flat_map(|k| (0..cases.len()).map(move |c| (c, k)))
        .filter(|c| !opts.imported.contains(c))
        .collect();
    let shared = shared_runs(
        def,
        &base,
        &candidates,
        |job| all_jobs.contains(&job),
        |(c, k)| CaseState::of(&case_dir(&opts.out, &cases[c], k)) == CaseState::Finished,
    )?;
    let jobs: Vec<(usize, usize)> = all_jobs
        .iter()
        .copied()
        .filter(|job| !shared.iter().any(|(alias, _)| alias == job))
        .collect();
    // A pile only for a seed with a case to run: none finished here, failed before or
    // imported (and none at all with `--stop-after 0`: only the tables).
    let mut pile_seeds: Vec<usize> = jobs
        .iter()
        .filter(|&&(c, k)| CaseState::of(&case_dir(&opts.out, &cases[c], k)) == CaseState::NotRun)
        .map(|&(_, k)| k)
        .collect();
    pile_seeds.dedup();
    if opts.stop_after == Some(0) {
        pile_seeds.clear();
    }
    on_workers(opts.workers, pile_seeds.len(), |j| {
        let k = pile_seeds[j];
        let path = pile_path(&opts.out, k);
        if path.exists() {
            report(Event::Pile {
                seed: k,
                made: false,
                wall_s: 0.0,
            });
            return Ok(());
        }
        let start = std::time::Instant::now();
        let scene = apply_sets(&base, &[format!("seed={}", base.seed + k as u64)])?;
        let mut run = SpreadRun::generate(scene, opts.threads_per_worker)?;
        while run.stage == Stage::Settling {
            run.advance(2000)?;
        }
        let pile = run
            .pile
            .as_ref()
            .ok_or_else(|| SimError::invalid("sweep", "the settled run holds no pile"))?;
        let tmp = path.with_extension("partial");
        pile.save(&tmp)?;
        std::fs::rename(&tmp, &path).map_err(io(&path))?;
        report(Event::Pile {
            seed: k,
            made: true,
            wall_s: start.elapsed().as_secs_f64(),
        });
        Ok(())
    })?;
    report(Event::PilesReady);
    let total = all_jobs.len();
    let done = AtomicUsize::new(0);
    let ran = AtomicUsize::new(0);
    let failures: Mutex<Vec<(String, usize)>> = Mutex::new(Vec::new());
    // A failed case: counted, reported and listed.
    let failed = |case: &Case, k: usize, message: String, before: bool| -> Result<(), SimError> {
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        report(Event::Failed {
            case: case.dir_name(),
            seed: k,
            message,
            before,
            done: d,
            total,
        });
        failures
            .lock()
            .map_err(|_| SimError::invalid("sweep", "a worker panicked"))?
            .push((case.dir_name(), k));
        Ok(())
    };
    // The cases that share the run of `source` at seed k, once that run is done: their
    // summaries written from it, or, where it failed, their `.failed` files naming it.
    let share = |source: usize, k: usize| -> Result<(), SimError> {
        let from = case_dir(&opts.out, &cases[source], k);
        for &((c, _), _) in shared.iter().filter(|&&((_, k2), s)| s == source && k2 == k) {
            let dir = case_dir(&opts.out, &cases[c], k);
            let d = || done.fetch_add(1, Ordering::Relaxed) + 1;
            match (CaseState::of(&dir), CaseState::of(&from)) {
                (CaseState::Finished, _) => report(Event::Case {
                    case: cases[c].dir_name(),
                    seed: k,
                    ran: false,
                    shared: None,
                    packing_density: read_summary(&dir)?["packing_density"].as_f64().unwrap_or(f64::NAN),
                    wall_s: 0.0,
                    done: d(),
                    total,
                }),
                (_, CaseState::Finished) => {
                    let scene = cases[c].scene(&base, def, k)?;
                    let mut sets = def.sets.clone();
                    sets.extend(cases[c].sets(&base, k));
                    let rho = write_shared(&from, &dir, &scene, &sets, &opts.out)?;
                    report(Event::Case {
                        case: cases[c].dir_name(),
                        seed: k,
                        ran: false,
                        shared: Some(cases[source].dir_name()),
                        packing_density: rho,
                        wall_s: 0.0,
                        done: d(),
                        total,
                    });
                }
                (state, CaseState::Failed) => {
                    let before = state == CaseState::Failed;
                    let message = format!(
                        "its run is {}'s, which failed ({}){}",
                        cases[source].dir_name(),
                        failed_file(&from).display(),
                        if before { " (before)" } else { "" }
                    );
                    if !before {
                        if let Some(parent) = dir.parent() {
                            std::fs::create_dir_all(parent).map_err(io(parent))?;
                        }
                        write_atomic(&failed_file(&dir), format!("{message}\n").as_bytes())?;
                    }
                    failed(&cases[c], k, message, before)?;
                }
                (_, CaseState::NotRun) => {}
            }
        }
        Ok(())
    };
    // Groups whose run is done already (here before, or a case outside `--only`).
    let mut sources: Vec<(usize, usize)> = shared.iter().map(|&((_, k), s)| (s, k)).collect();
    sources.sort();
    sources.dedup();
    for &(source, k) in &sources {
        if CaseState::of(&case_dir(&opts.out, &cases[source], k)) != CaseState::NotRun {
            share(source, k)?;
        }
    }
    on_workers(opts.workers, jobs.len(), |j| {
        let (c, k) = jobs[j];
        let case = &cases[c];
        let dir = case_dir(&opts.out, case, k);
        let failed_path = failed_file(&dir);
        match CaseState::of(&dir) {
            CaseState::Finished => {
                let rho = read_summary(&dir).map(|s| s["packing_density"].as_f64().unwrap_or(f64::NAN))?;
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                report(Event::Case {
                    case: case.dir_name(),
                    seed: k,
                    ran: false,
                    shared: None,
                    packing_density: rho,
                    wall_s: 0.0,
                    done: d,
                    total,
                });
                return Ok(());
            }
            CaseState::Failed => {
                let message = std::fs::read_to_string(&failed_path).unwrap_or_default();
                return failed(
                    case,
                    k,
                    format!(
                        "{} (before; delete {} to run it again)",
                        message.trim(),
                        failed_path.display()
                    ),
                    true,
                );
            }
            CaseState::NotRun => {}
        }
        // Count this case in before running it, so that W workers never start more than
        // `stop_after` between them.
        if ran.fetch_add(1, Ordering::Relaxed) >= opts.stop_after.unwrap_or(usize::MAX) {
            ran.fetch_sub(1, Ordering::Relaxed);
            return Ok(());
        }
        let start = std::time::Instant::now();
        let scene = case.scene(&base, def, k)?;
        let pile = PileState::load(&pile_path(&opts.out, k))?;
        let mut run = SpreadRun::from_state(scene, pile, opts.threads_per_worker)?;
        let mut sets = def.sets.clone();
        sets.extend(case.sets(&base, k));
        run.provenance = crate::spread::Provenance::from_file(
            std::env::args().collect::<Vec<_>>().join(" "),
            sets,
            Some(&pile_path(&opts.out, k)),
        )?;
        let from = run.progress();
        while run.stage != Stage::Done {
            match run.advance(2000) {
                Ok(_) => report(Event::Running {
                    case: case.dir_name(),
                    seed: k,
                    fraction: share_done(&run, from),
                }),
                // A run that fails (a blow-up) is recorded and the sweep goes on: the case
                // is left out of that seed's comparisons and the sweep exits 1 at the end.
                Err(e @ SimError::Blowup { .. }) => {
                    if let Some(parent) = dir.parent() {
                        std::fs::create_dir_all(parent).map_err(io(parent))?;
                    }
                    write_atomic(&failed_path, format!("{e}\n").as_bytes())?;
                    failed(case, k, e.to_string(), false)?;
                    return share(c, k);
                }
                Err(e) => return Err(e),
            }
        }
        let partial = dir.with_extension("partial");
        if partial.exists() {
            std::fs::remove_dir_all(&partial).map_err(io(&partial))?;
        }
        let wall_s = start.elapsed().as_secs_f64();
        let fin = run.write_outputs(&partial, wall_s)?;
        if let Some(parent) = dir.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        // (A directory without a summary: a shared summary's write, killed part-way.)
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
        std::fs::rename(&partial, &dir).map_err(io(&dir))?;
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        report(Event::Case {
            case: case.dir_name(),
            seed: k,
            ran: true,
            shared: None,
            packing_density: fin.packing_density,
            wall_s,
            done: d,
            total,
        });
        share(c, k)
    })?;
    let mut failed = failures
        .into_inner()
        .map_err(|_| SimError::invalid("sweep", "a worker panicked"))?;
    failed.sort();
    Ok(SweepOutcome {
        ran: ran.load(Ordering::Relaxed),
        failed,
    })
}

/// A case that shares another's run: ((case, seed index), the case whose run it is).
pub type SharedRun = ((usize, usize), usize);

/// The cases that share another case's run, each ((case, seed), source case). `candidates`
/// are the (case, seed) pairs of this directory (not imported), grouped by seed and by the
/// scene as the engine reads it ([`Scene::physics`]). A group's run is its first finished
/// case's, else its first job's (`is_job`); every other job of the group shares it.
pub fn shared_runs(
    def: &SweepDef,
    base: &Scene,
    candidates: &[(usize, usize)],
    is_job: impl Fn((usize, usize)) -> bool,
    is_finished: impl Fn((usize, usize)) -> bool,
) -> Result<Vec<SharedRun>, SimError> {
    let cases = def.cases();
    let mut groups: Vec<(usize, Scene, Vec<usize>)> = Vec::new();
    for &(c, k) in candidates {
        let physics = cases[c].scene(base, def, k)?.physics();
        match groups.iter_mut().find(|(k2, p, _)| *k2 == k && *p == physics) {
            Some((_, _, members)) => members.push(c),
            None => groups.push((k, physics, vec![c])),
        }
    }
    let mut shared = Vec::new();
    for (k, _, members) in groups {
        let source = members
            .iter()
            .copied()
            .find(|&c| is_finished((c, k)))
            .or_else(|| members.iter().copied().find(|&c| is_job((c, k))));
        let Some(source) = source else { continue };
        for &c in &members {
            if c != source && is_job((c, k)) {
                shared.push(((c, k), source));
            }
        }
    }
    shared.sort();
    Ok(shared)
}

/// Writes the `summary.json` of a case that shares the finished run in `from` (the same
/// physics, [`Scene::physics`]): that run's summary with this case's labels (`pattern`,
/// `omega_rad_s`, `omega_y_rad_s`, `sets`), `same_run_as` (the run's directory, relative to
/// the sweep's `out`) and `shared_run` = 1. Returns ρ_d.
pub fn write_shared(from: &Path, dir: &Path, scene: &Scene, sets: &[String], out: &Path) -> Result<f64, SimError> {
    let mut summary = read_summary(from)?;
    // A source that shares a run itself names that run.
    let rel = match summary.get("same_run_as").and_then(serde_json::Value::as_str) {
        Some(run) => run.to_string(),
        None => from.strip_prefix(out).unwrap_or(from).display().to_string(),
    };
    let fields = [
        ("pattern", serde_json::json!(scene.roller.pattern)),
        ("omega_rad_s", serde_json::json!(scene.roller.omega_rad_s)),
        ("omega_y_rad_s", serde_json::json!(scene.roller_omega_y())),
        ("sets", serde_json::json!(sets)),
        ("same_run_as", serde_json::json!(rel)),
        ("shared_run", serde_json::json!(1)),
    ];
    let map = summary
        .as_object_mut()
        .ok_or_else(|| SimError::invalid(from.join("summary.json").display().to_string(), "not a JSON object"))?;
    for (k, v) in fields {
        map.insert(k.to_string(), v);
    }
    let rho = map
        .get("packing_density")
        .and_then(serde_json::Value::as_f64)
        .unwrap_or(f64::NAN);
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let text = serde_json::to_string_pretty(&summary).map_err(|e| SimError::invalid("summary", e.to_string()))?;
    write_atomic(&dir.join("summary.json"), text.as_bytes())?;
    Ok(rho)
}

/// The share (0–1) of its work a run has done since it stood at `from` of its
/// [`SpreadRun::progress`] (a run from a saved pile starts part-way).
pub fn share_done(run: &SpreadRun, from: f64) -> f64 {
    if from >= 1.0 {
        return 1.0;
    }
    ((run.progress() - from) / (1.0 - from)).clamp(0.0, 1.0)
}

/// What [`run_sweep`] did.
#[derive(Clone, Debug, Default)]
pub struct SweepOutcome {
    /// Cases run now.
    pub ran: usize,
    /// Cases whose run failed (now or before): (directory name, seed index).
    pub failed: Vec<(String, usize)>,
}

/// A case's `summary.json`.
pub fn read_summary(dir: &Path) -> Result<serde_json::Value, SimError> {
    let p = dir.join("summary.json");
    let text = std::fs::read_to_string(&p).map_err(io(&p))?;
    serde_json::from_str(&text).map_err(|e| SimError::invalid(p.display().to_string(), e.to_string()))
}

/// Every numeric entry of a summary, nested objects flattened with `.` (sorted by key).
pub fn numeric_entries(v: &serde_json::Value) -> Vec<(String, f64)> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, f64)>) {
        match v {
            serde_json::Value::Number(n) => {
                if let Some(x) = n.as_f64() {
                    out.push((prefix.to_string(), x));
                }
            }
            serde_json::Value::Null => out.push((prefix.to_string(), f64::NAN)),
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, x, out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", v, &mut out);
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// The measure of the bed that a sweep's claims and figures judge: ρ_d over the whole bed
/// area (the default, the paper's), over the half of it that the roller crossed first or
/// last, or the true solid fraction over the whole area. The halves tell a bed still moving
/// when the run ends (the half next to the roller's last position) from one at rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Measure {
    /// Its key in `summary.json` and `cases.csv`.
    pub key: &'static str,
    /// What it is, for the claims' header and the figures' axis.
    pub what: &'static str,
    /// Its name in a figure's title.
    pub short: &'static str,
}

/// The measures a sweep can judge its claims on ([`Measure`]); the first is the default.
pub const MEASURES: [Measure; 4] = [
    Measure {
        key: "packing_density",
        what: "relative packing density ρ_d over the bed area",
        short: "ρ_d",
    },
    Measure {
        key: "packing_density_by_half.rear",
        what: "ρ_d over the half of the bed area the roller crossed first",
        short: "ρ_d (rear half)",
    },
    Measure {
        key: "packing_density_by_half.front",
        what: "ρ_d over the half of the bed area the roller crossed last",
        short: "ρ_d (front half)",
    },
    Measure {
        key: "solid_fraction",
        what: "true solid volume fraction over the bed area",
        short: "solid fraction",
    },
];

impl Measure {
    /// ρ_d over the whole bed area.
    pub const DEFAULT: Measure = MEASURES[0];

    /// The measure named `key` (`--metric`); anything else is refused, naming the allowed keys.
    pub fn parse(key: &str) -> Result<Measure, SimError> {
        MEASURES.iter().copied().find(|m| m.key == key).ok_or_else(|| {
            let keys: Vec<&str> = MEASURES.iter().map(|m| m.key).collect();
            SimError::invalid("--metric", format!("`{key}` is not one of {}", keys.join(", ")))
        })
    }

    /// What its files' names end with before the extension: nothing for the default,
    /// else `_` and the key with dots as underscores (`claims_packing_density_by_half_rear.md`).
    pub fn suffix(&self) -> String {
        if *self == Measure::DEFAULT {
            String::new()
        } else {
            format!("_{}", self.key.replace('.', "_"))
        }
    }
}

/// The metrics `aggregate.csv` summarises (INTERFACE.md).
pub const AGGREGATED: [&str; 7] = [
    "packing_density",
    "solid_fraction",
    "roughness_um",
    "empty_fraction",
    "coordination_number_mean",
    "mass_flow_mg_s",
    "deposition_time_ms",
];

/// One finished run of a case.
#[derive(Clone, Debug)]
pub struct CaseRun {
    /// Index of the case in [`SweepDef::cases`].
    pub case: usize,
    /// Seed index, 0-based.
    pub seed: usize,
    /// Numeric summary entries.
    pub values: Vec<(String, f64)>,
}

impl CaseRun {
    /// The value of `key` (NaN if absent or null).
    pub fn get(&self, key: &str) -> f64 {
        self.values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| *v)
            .unwrap_or(f64::NAN)
    }
}

/// A case's directory name and a seed index (0-based).
pub type CaseSeed = (String, usize);

/// The cases of the sweep not finished in `out` nor `imported`, (directory name, seed index)
/// each: those whose run failed (a `.failed` file), then those not run yet.
pub fn unfinished(def: &SweepDef, out: &Path, imported: &[CaseRun]) -> (Vec<CaseSeed>, Vec<CaseSeed>) {
    let (mut failed, mut not_run) = (Vec::new(), Vec::new());
    for (c, case) in def.cases().into_iter().enumerate() {
        for k in 0..def.seeds {
            if imported.iter().any(|r| r.case == c && r.seed == k) {
                continue;
            }
            match CaseState::of(&case_dir(out, &case, k)) {
                CaseState::Finished => {}
                CaseState::Failed => failed.push((case.dir_name(), k)),
                CaseState::NotRun => not_run.push((case.dir_name(), k)),
            }
        }
    }
    (failed, not_run)
}

/// Reads every finished case of the sweep.
pub fn collect(def: &SweepDef, out: &Path) -> Result<Vec<CaseRun>, SimError> {
    let mut runs = Vec::new();
    for (c, case) in def.cases().iter().enumerate() {
        for k in 0..def.seeds {
            let dir = case_dir(out, case, k);
            if CaseState::of(&dir) == CaseState::Finished {
                runs.push(CaseRun {
                    case: c,
                    seed: k,
                    values: numeric_entries(&read_summary(&dir)?),
                });
            }
        }
    }
    Ok(runs)
}

/// Summary keys that are facts of a seed's pile or of the scene's shortcuts, each with the
/// scene paths that can change it within one sweep (an axis starting with one of them makes
/// the key the case's, so it is not compared): an imported run must agree to the bit with
/// this directory's runs of its seed on each of the others. `generated.*` describe the pile,
/// which every case of a seed shares; `dt_s` and `pulloff_to_weight` follow from the
/// materials, the stiffness scale, the time-step rule and the powder.
pub const SAME_PILE_KEYS: [(&str, &[&str]); 11] = [
    ("generated.mass_mg", &[]),
    ("generated.pa12", &[]),
    ("generated.fibres", &[]),
    ("dt_s", &["physics.", "materials.", "powder.", "material_set"]),
    (
        "pulloff_to_weight",
        &["physics.", "materials.", "powder.", "material_set"],
    ),
    ("dt_fraction", &["physics.dt_fraction"]),
    ("stiffness_scale", &["physics.stiffness_scale"]),
    ("modulus_cap_gpa", &["physics.modulus_cap_gpa"]),
    ("fibre_spacing_um", &["powder.fibre_spacing_um"]),
    ("length_mm", &["domain.length_mm"]),
    ("width_mm", &["domain.width_mm"]),
];

/// Result keys an imported run must reproduce to the bit where this directory ran the same
/// case and seed (the engine is deterministic, so the same definition gives the same bits).
pub const SAME_RESULT_KEYS: [&str; 3] = ["packing_density", "solid_fraction", "coordination_number_mean"];

/// Runs of this sweep finished elsewhere, read back from the `cases.csv` that sweep wrote
/// (`sweep --import`): a sweep run in parts into several directories, or one whose case
/// directories are gone, can still be compared case against case on the shared piles.
/// `name` is the file's name (for messages), `finished` this directory's own runs.
///
/// The axis columns and `seed` are found by name, in any order (a sweep file's axes come
/// sorted by path, a built-in sweep's in the paper's order, and the two can hold the same
/// cases). Every row must name a case and a seed of this definition, once; a row must match a
/// finished run of its seed here on the pile and shortcut keys ([`SAME_PILE_KEYS`]) to the
/// bit (rows of a seed with no run here are left out and counted: nothing to check them
/// against); a row for a case and seed finished here must reproduce its results
/// ([`SAME_RESULT_KEYS`]) to the bit and is then not added (this directory's run counts).
/// What the keys cannot show (a friction or a restitution changed by `--set`) the
/// definition beside the file shows where there is one ([`check_import_definition`]).
pub fn import_cases(def: &SweepDef, name: &str, text: &str, finished: &[CaseRun]) -> Result<ImportOutcome, SimError> {
    check_import(def, name, read_import(def, name, text)?, finished)
}

/// Where the imported `cases.csv` has its sweep's `sweep.json` beside it (an imported sweep
/// directory's own table), the definitions must be the same; `None` when there is none.
pub fn check_import_definition(def: &SweepDef, file: &Path) -> Result<Option<PathBuf>, SimError> {
    let Some(json) = file.parent().map(|d| d.join("sweep.json")).filter(|p| p.exists()) else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(&json).map_err(io(&json))?;
    let other: SweepDef = serde_json::from_str(&text)
        .map_err(|e| SimError::invalid("--import", format!("{}: not a sweep definition ({e})", json.display())))?;
    match other.difference(def) {
        Some(d) => Err(SimError::invalid(
            "--import",
            format!("{} is another sweep's table: {d}", file.display()),
        )),
        None => Ok(Some(json)),
    }
}

/// A row of an imported `cases.csv`: its line and its run.
pub type ImportedRow = (usize, CaseRun);

/// The first half of [`import_cases`]: the file's rows as runs of this definition (each a
/// case and seed of it, once, every field a number or empty), before any is checked
/// against this directory's runs, so that a sweep can leave the imported cases unrun.
pub fn read_import(def: &SweepDef, name: &str, text: &str) -> Result<Vec<ImportedRow>, SimError> {
    let bad = |m: String| SimError::invalid("--import", format!("{name}: {m}"));
    let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(text.as_bytes());
    let head: Vec<String> = reader
        .headers()
        .map_err(|e| bad(format!("not a CSV file ({e})")))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut want: Vec<&str> = def.axes.iter().map(|a| a.path.as_str()).collect();
    want.push("seed");
    // The axis columns by name, in any order: a sweep file's axes come sorted by path, a
    // built-in sweep's in the paper's order, and the two can hold the same cases.
    let at: Vec<usize> = want
        .iter()
        .map(|w| {
            head.iter().position(|h| h == w).ok_or_else(|| {
                bad(format!(
                    "it has no column `{w}`; a cases.csv of this sweep has the columns `{}` and the results",
                    want.join(",")
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let cases = def.cases();
    let base = def.base_scene()?;
    let n_axes = def.axes.len();
    let mut rows: Vec<ImportedRow> = Vec::new();
    let mut seen: Vec<(usize, usize)> = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| bad(format!("line {line}: {e}")))?;
        if rec.len() != head.len() {
            return Err(bad(format!(
                "line {line} has {} fields, the header {}",
                rec.len(),
                head.len()
            )));
        }
        let Some(c) = cases.iter().position(|case| {
            case.values
                .iter()
                .zip(&at[..n_axes])
                .all(|((_, v), &j)| same_value(v, rec[j].trim()))
        }) else {
            let row: Vec<String> = want[..n_axes]
                .iter()
                .zip(&at)
                .map(|(p, &j)| format!("{p} = {}", &rec[j]))
                .collect();
            return Err(bad(format!(
                "line {line}: {} is not a case of this sweep",
                row.join(", ")
            )));
        };
        let seed_text = &rec[at[n_axes]];
        let k = seed_text
            .trim()
            .parse::<u64>()
            .ok()
            .and_then(|s| s.checked_sub(base.seed))
            .filter(|&k| k < def.seeds as u64)
            .ok_or_else(|| {
                bad(format!(
                    "line {line}: seed `{seed_text}` is not one of this sweep's ({} … {})",
                    base.seed,
                    base.seed + def.seeds as u64 - 1
                ))
            })? as usize;
        if seen.contains(&(c, k)) {
            return Err(bad(format!(
                "line {line}: {} seed {} appears twice",
                cases[c].dir_name(),
                k + 1
            )));
        }
        seen.push((c, k));
        let mut values = vec![("seed".to_string(), (base.seed + k as u64) as f64)];
        let results = head.iter().zip(rec.iter()).enumerate().filter(|(j, _)| !at.contains(j));
        for (_, (key, field)) in results {
            let field = field.trim();
            let v = if field.is_empty() {
                f64::NAN
            } else {
                field
                    .parse::<f64>()
                    .map_err(|_| bad(format!("line {line}: `{key}` = `{field}` is not a number")))?
            };
            values.push((key.clone(), v));
        }
        values.sort_by(|a, b| a.0.cmp(&b.0));
        rows.push((
            line,
            CaseRun {
                case: c,
                seed: k,
                values,
            },
        ));
    }
    Ok(rows)
}

/// The second half of [`import_cases`]: the rows' piles and shared runs checked against
/// `finished`; the runs to add, sorted by case and seed.
pub fn check_import(
    def: &SweepDef,
    name: &str,
    rows: Vec<ImportedRow>,
    finished: &[CaseRun],
) -> Result<ImportOutcome, SimError> {
    let bad = |m: String| SimError::invalid("--import", format!("{name}: {m}"));
    let cases = def.cases();
    let mut out = ImportOutcome::default();
    for (line, run) in rows {
        let (c, k) = (run.case, run.seed);
        let mine = |key: &str, other: &CaseRun| {
            let (a, b) = (run.get(key), other.get(key));
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
        };
        let Some(here) = finished.iter().find(|r| r.seed == k) else {
            // Nothing here to show that the pile is the same: left out, and said.
            if !out.unchecked_seeds.contains(&k) {
                out.unchecked_seeds.push(k);
            }
            continue;
        };
        let compared = SAME_PILE_KEYS
            .iter()
            .filter(|(_, by)| !def.axes.iter().any(|a| by.iter().any(|b| a.path.starts_with(b))))
            .map(|(key, _)| *key);
        if let Some(key) = compared.into_iter().find(|key| !mine(key, here)) {
            return Err(bad(format!(
                "line {line}: `{key}` is {} in the file and {} in {} seed {} here: another pile or scene",
                run.get(key),
                here.get(key),
                cases[here.case].dir_name(),
                k + 1
            )));
        }
        if let Some(same) = finished.iter().find(|r| r.case == c && r.seed == k) {
            if let Some(key) = SAME_RESULT_KEYS.iter().find(|key| !mine(key, same)) {
                return Err(bad(format!(
                    "line {line}: {} seed {}: `{key}` is {} in the file and {} here: not the same sweep or engine",
                    cases[c].dir_name(),
                    k + 1,
                    run.get(key),
                    same.get(key)
                )));
            }
            out.reproduced += 1;
            continue;
        }
        out.runs.push(run);
    }
    out.runs.sort_by_key(|r| (r.case, r.seed));
    out.unchecked_seeds.sort_unstable();
    Ok(out)
}

/// What [`check_import`] took from a file.
#[derive(Clone, Debug, Default)]
pub struct ImportOutcome {
    /// The runs added, sorted by case and seed.
    pub runs: Vec<CaseRun>,
    /// Rows for runs this directory holds too, each reproduced to the bit (not added).
    pub reproduced: usize,
    /// Seed indices whose rows were left out: no finished run of the seed here to check
    /// the pile against.
    pub unchecked_seeds: Vec<usize>,
}

/// `cases.csv`: one row per case and seed: the axes, `seed` (the scene's), every numeric
/// summary key.
pub fn cases_csv(def: &SweepDef, runs: &[CaseRun]) -> Result<String, SimError> {
    let cases = def.cases();
    let base = def.base_scene()?;
    // Every key any run has (`shared_run` is only a shared case's), sorted.
    let keys: Vec<String> = runs
        .iter()
        .flat_map(|r| r.values.iter().map(|(k, _)| k.clone()))
        .filter(|k| k != "seed")
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut head: Vec<String> = def.axes.iter().map(|a| a.path.clone()).collect();
    head.push("seed".into());
    head.extend(keys.iter().cloned());
    let mut t = Table::new("cases.csv", &head)?;
    for r in runs {
        let mut row: Vec<String> = cases[r.case].values.iter().map(|(_, v)| v.clone()).collect();
        row.push(format!("{}", base.seed + r.seed as u64));
        row.extend(keys.iter().map(|k| csv_num(r.get(k))));
        t.row(&row)?;
    }
    t.into_string()
}

/// `aggregate.csv`: one row per case: the axes, `n`, and mean, SD, SE over seeds of each
/// [`AGGREGATED`] metric.
pub fn aggregate_csv(def: &SweepDef, runs: &[CaseRun]) -> Result<String, SimError> {
    let mut head: Vec<String> = def.axes.iter().map(|a| a.path.clone()).collect();
    head.push("n".into());
    for m in AGGREGATED {
        head.extend([format!("mean_{m}"), format!("sd_{m}"), format!("se_{m}")]);
    }
    let mut t = Table::new("aggregate.csv", &head)?;
    for (c, case) in def.cases().iter().enumerate() {
        let mine: Vec<&CaseRun> = runs.iter().filter(|r| r.case == c).collect();
        let mut row: Vec<String> = case.values.iter().map(|(_, v)| v.clone()).collect();
        row.push(mine.len().to_string());
        for m in AGGREGATED {
            let s = stats::summary(&mine.iter().map(|r| r.get(m)).collect::<Vec<_>>());
            row.extend([csv_num(s.mean), csv_num(s.sd), csv_num(s.se)]);
        }
        t.row(&row)?;
    }
    t.into_string()
}

/// claims.md's line on the bodies `physics.on_wall_jam = "remove"` took out (docs/watchdog.md):
/// how many finished runs removed any, how many bodies, and the largest share of a run's
/// generated powder mass, naming that run; "none" when no run removed one.
pub fn jammed_line(def: &SweepDef, runs: &[CaseRun]) -> String {
    let cases = def.cases();
    // A shared case's bodies are its run's, counted with that run.
    let runs: Vec<&CaseRun> = runs.iter().filter(|r| r.get("shared_run") != 1.0).collect();
    let mut with = 0;
    let mut bodies = 0.0;
    let mut worst: Option<(f64, &CaseRun)> = None;
    for &r in &runs {
        let n = r.get("removed_jammed.pa12") + r.get("removed_jammed.fibres");
        if !(n > 0.0) {
            continue;
        }
        with += 1;
        bodies += n;
        let share = r.get("removed_jammed.mass_mg") / r.get("generated.mass_mg");
        if worst.is_none_or(|(w, _)| share > w) {
            worst = Some((share, r));
        }
    }
    match worst {
        None => format!("- removed as jammed (`physics.on_wall_jam`): none in {} finished runs\n", runs.len()),
        Some((share, r)) => format!(
            "- removed as jammed (`physics.on_wall_jam`, docs/watchdog.md): {bodies:.0} bodies in {with} of {} finished runs; at most {:.2} % of a run's generated mass ({}, seed {})\n",
            runs.len(),
            100.0 * share,
            cases.get(r.case).map(Case::dir_name).unwrap_or_default(),
            r.seed + 1
        ),
    }
}

/// claims.md's line on what the finished runs cost: their own wall times summed (over every
/// invocation of a sweep run in stages, which the invocation's runtime is not), with the
/// median and range per run; runs without a wall time are counted apart.
pub fn runs_time_line(runs: &[CaseRun]) -> String {
    // A shared case's summary carries its run's wall time: that run is counted once.
    let shared = runs.iter().filter(|r| r.get("shared_run") == 1.0).count();
    let runs: Vec<&CaseRun> = runs.iter().filter(|r| r.get("shared_run") != 1.0).collect();
    let shared_note = if shared > 0 {
        format!(
            "; {shared} case{} shared another case's run (the same physics: forward and counter at |ω| = 0)",
            if shared == 1 { "" } else { "s" }
        )
    } else {
        String::new()
    };
    let mut walls: Vec<f64> = runs.iter().map(|r| r.get("wall_s")).filter(|w| w.is_finite()).collect();
    if walls.is_empty() {
        return format!(
            "- wall time of the finished runs: not recorded ({} runs){shared_note}\n",
            runs.len()
        );
    }
    walls.sort_by(f64::total_cmp);
    let n = walls.len();
    let median = if n % 2 == 1 {
        walls[n / 2]
    } else {
        0.5 * (walls[n / 2 - 1] + walls[n / 2])
    };
    let total: f64 = walls.iter().sum();
    let missing = runs.len() - n;
    format!(
        "- wall time of the finished runs: {:.2} h summed over {n} runs (median {median:.0} s, {:.0}–{:.0} s; each on its worker's threads, the piles not counted){}{shared_note}\n",
        total / 3600.0,
        walls[0],
        walls[n - 1],
        if missing > 0 {
            format!("; {missing} without a recorded wall time")
        } else {
            String::new()
        }
    )
}

/// Writes `cases.csv`, `aggregate.csv`, the figures and `claims.md` from the finished cases
/// and the `imported` runs ([`import_cases`]), and for each of `also` (other [`Measure`]s)
/// its own claims and figures (`claims_KEY.md`, `fig5a_KEY.png`, …). `header` is the claims'
/// header (scene, shortcuts, substrate, command, runtime).
pub fn write_results(
    def: &SweepDef,
    out: &Path,
    header: &str,
    imported: &[CaseRun],
    also: &[Measure],
) -> Result<Vec<PathBuf>, SimError> {
    let mut runs = collect(def, out)?;
    runs.extend(imported.iter().cloned());
    runs.sort_by_key(|r| (r.case, r.seed));
    let header = format!("{header}{}{}", runs_time_line(&runs), jammed_line(def, &runs));
    let header = header.as_str();
    let mut written = Vec::new();
    let p = out.join("cases.csv");
    write_atomic(&p, cases_csv(def, &runs)?.as_bytes())?;
    written.push(p);
    let p = out.join("aggregate.csv");
    write_atomic(&p, aggregate_csv(def, &runs)?.as_bytes())?;
    written.push(p);
    // The default first, then each other measure once (`--metric K --metric K` writes K once).
    let mut measures = vec![Measure::DEFAULT];
    for m in also {
        if !measures.contains(m) {
            measures.push(*m);
        }
    }
    for m in measures {
        written.extend(figures::write(def, &runs, out, m)?);
        let p = out.join(format!("claims{}.md", m.suffix()));
        let header = format!("{header}- measure judged: {} (`{}`)\n", m.what, m.key);
        write_atomic(&p, claims::markdown(def, &runs, &header, m).as_bytes())?;
        written.push(p);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn def(scene: &Scene, sets: &[&str]) -> SweepDef {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let scene = apply_sets(scene, &sets).expect("sets");
        SweepDef::new("fig3", None, &scene, &sets, 2).expect("fig3")
    }

    /// In fig5 the one pair of cases per seed and speed that the engine reads the same is
    /// forward and counter at |ω| = 0: counter's shares forward's run; fig3 shares none (its
    /// non-rotating roller is its own case); a turning roller's patterns never share.
    #[test]
    fn only_the_patterns_at_rest_share_a_run() {
        let scene = crate::scene::presets::default_scene();
        let fig5 = SweepDef::new("fig5", None, &scene, &[], 2).expect("fig5");
        let cases = fig5.cases();
        let jobs: Vec<(usize, usize)> = (0..2).flat_map(|k| (0..cases.len()).map(move |c| (c, k))).collect();
        let shared = shared_runs(&fig5, &fig5.base_scene().expect("base"), &jobs, |_| true, |_| false).expect("shared");
        let value = |c: usize, p: &str| cases[c].values.iter().find(|(q, _)| q == p).expect("axis").1.clone();
        assert_eq!(shared.len(), 2 * FIG5_SPEEDS.len(), "{shared:?}");
        for &((alias, k), source) in &shared {
            assert_eq!(value(alias, "roller.pattern"), "counter");
            assert_eq!(value(source, "roller.pattern"), "forward");
            assert_eq!(value(alias, "roller.omega_rad_s"), "0");
            assert_eq!(value(source, "roller.omega_rad_s"), "0");
            assert_eq!(value(alias, "roller.speed_mm_s"), value(source, "roller.speed_mm_s"));
            assert!(k < 2);
        }
        // Seed 2's pair is seed 2's: a source is a case of the alias's seed, listed before it.
        assert!(shared.iter().all(|&((a, _), s)| s < a));
        let fig3 = SweepDef::new("fig3", None, &scene, &[], 1).expect("fig3");
        let fig3_jobs: Vec<(usize, usize)> = (0..fig3.cases().len()).map(|c| (c, 0)).collect();
        assert!(shared_runs(
            &fig3,
            &fig3.base_scene().expect("base"),
            &fig3_jobs,
            |_| true,
            |_| false
        )
        .expect("shared")
        .is_empty());
        // A finished case is the source before a job; a case outside the jobs (`--only`,
        // imported) is shared into by none, and shares nothing unless it is finished.
        let base = fig5.base_scene().expect("base");
        let counter = |c: usize| value(c, "roller.pattern") == "counter";
        let flipped = shared_runs(&fig5, &base, &jobs, |_| true, |(c, k)| k == 0 && counter(c)).expect("shared");
        assert_eq!(flipped.len(), shared.len());
        for &((alias, k), source) in &flipped {
            assert_eq!(
                counter(source),
                k == 0,
                "seed {k}: the finished counter run is the source"
            );
            assert_eq!(counter(alias), k != 0);
        }
        let counters_only = shared_runs(&fig5, &base, &jobs, |(c, _)| counter(c), |_| false).expect("shared");
        assert!(counters_only.is_empty(), "{counters_only:?}");
        let from_finished = shared_runs(&fig5, &base, &jobs, |(c, _)| counter(c), |(c, _)| !counter(c)).expect("s");
        assert_eq!(from_finished.len(), shared.len());
        assert!(from_finished.iter().all(|&((a, _), s)| counter(a) && !counter(s)));
        // The scene as the engine reads it: counter at rest is +0, not −0.
        let mut rest = scene.clone();
        rest.roller.pattern = crate::scene::Pattern::Counter;
        rest.roller.omega_rad_s = 0.0;
        assert_eq!(rest.roller_omega_y().to_bits(), 0.0f64.to_bits());
        assert_eq!(rest.physics().roller.pattern, crate::scene::Pattern::None);
        rest.roller.omega_rad_s = 2.0;
        assert_eq!(rest.roller_omega_y(), -2.0);
        assert_eq!(rest.physics(), rest);
    }

    /// A case's state from its files: none → to run, a `.failed` file → failed, a
    /// `summary.json` → finished, also beside a `.failed` file (the tables take it).
    #[test]
    fn a_cases_state_is_read_from_its_files() {
        let out = std::env::temp_dir().join(format!("spreadscope-case-state-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let d = def(&crate::scene::presets::default_scene(), &[]);
        let dir = case_dir(&out, &d.cases()[0], 1);
        assert_eq!(CaseState::of(&dir), CaseState::NotRun);
        std::fs::create_dir_all(dir.parent().expect("parent")).expect("dir");
        std::fs::write(failed_file(&dir), "blow-up\n").expect("write");
        assert_eq!(CaseState::of(&dir), CaseState::Failed);
        assert!(
            failed_file(&dir).ends_with("seed_2.failed"),
            "{}",
            failed_file(&dir).display()
        );
        std::fs::create_dir_all(&dir).expect("dir");
        assert_eq!(
            CaseState::of(&dir),
            CaseState::Failed,
            "an empty directory is no result"
        );
        std::fs::write(dir.join("summary.json"), "{}").expect("write");
        assert_eq!(CaseState::of(&dir), CaseState::Finished);
        let (failed, not_run) = unfinished(&d, &out, &[]);
        assert!(!failed.is_empty() || !not_run.is_empty());
        assert!(!failed
            .iter()
            .chain(&not_run)
            .any(|(c, k)| *c == d.cases()[0].dir_name() && *k == 1));
        let _ = std::fs::remove_dir_all(&out);
    }

    /// The default measure's tables come first and each measure's once, however often it is
    /// named (`--metric K --metric K`, or the default named too).
    #[test]
    fn each_measure_is_written_once() {
        let out = std::env::temp_dir().join(format!("spreadscope-measures-once-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).expect("dir");
        let d = def(&crate::scene::presets::default_scene(), &[]);
        let rear = Measure::parse("packing_density_by_half.rear").expect("rear");
        let written = write_results(&d, &out, "# header\n", &[], &[rear, Measure::DEFAULT, rear]).expect("write");
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().expect("name").to_string_lossy().into_owned())
            .collect();
        let claims: Vec<&String> = names.iter().filter(|n| n.starts_with("claims")).collect();
        assert_eq!(
            claims,
            ["claims.md", "claims_packing_density_by_half_rear.md"],
            "{names:?}"
        );
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "{names:?}");
        let _ = std::fs::remove_dir_all(&out);
    }

    /// `--import` takes the rows of the same sweep and refuses, naming it, a row that is not
    /// a case or seed of it, twice, without a run of its seed here, or from another pile.
    #[test]
    fn an_import_takes_the_same_sweeps_rows_and_refuses_the_rest() {
        let d = def(&crate::scene::presets::default_scene(), &[]);
        let cases = d.cases();
        let seed0 = d.base_scene().expect("scene").seed;
        let mut head: Vec<String> = d.axes.iter().map(|a| a.path.clone()).collect();
        head.extend(["seed", "generated.mass_mg", "packing_density"].map(String::from));
        let row = |c: usize, seed: u64, mass: &str, rho: &str| -> String {
            let mut r: Vec<String> = cases[c].values.iter().map(|(_, v)| v.clone()).collect();
            r.extend([seed.to_string(), mass.into(), rho.into()]);
            r.join(",")
        };
        let text = |rows: &[String]| format!("{}\n{}\n", head.join(","), rows.join("\n"));
        let here = |c: usize, k: usize, rho: f64| CaseRun {
            case: c,
            seed: k,
            values: vec![("generated.mass_mg".into(), 0.5), ("packing_density".into(), rho)],
        };
        let finished = vec![here(0, 0, 0.3), here(0, 1, 0.31)];
        // Case 0 is here (and agrees), case 1 is new; an empty field reads as NaN.
        let got = import_cases(
            &d,
            "f.csv",
            &text(&[
                row(1, seed0 + 1, "0.5", ""),
                row(0, seed0, "0.5", "0.3"),
                row(1, seed0, "0.5", "0.28"),
            ]),
            &finished,
        )
        .expect("imports");
        assert_eq!((got.reproduced, got.unchecked_seeds.len()), (1, 0));
        let got = got.runs;
        assert_eq!(
            got.iter().map(|r| (r.case, r.seed)).collect::<Vec<_>>(),
            vec![(1, 0), (1, 1)]
        );
        assert_eq!(got[0].get("packing_density"), 0.28);
        assert!(got[1].get("packing_density").is_nan());
        assert_eq!(got[0].get("seed"), seed0 as f64);
        // The columns are found by name, in any order (a sweep file's axes come sorted by
        // path, fig3's and fig5's in the paper's order): reversed, the same runs.
        let reverse = |line: &str| line.split(',').rev().collect::<Vec<_>>().join(",");
        let rows = [
            row(1, seed0 + 1, "0.5", ""),
            row(0, seed0, "0.5", "0.3"),
            row(1, seed0, "0.5", "0.28"),
        ];
        let reversed = format!(
            "{}\n{}\n",
            reverse(&head.join(",")),
            rows.iter().map(|r| reverse(r)).collect::<Vec<_>>().join("\n")
        );
        let again = import_cases(&d, "f.csv", &reversed, &finished).expect("imports in any column order");
        assert_eq!(format!("{:?}", again.runs), format!("{got:?}"));
        assert_eq!(again.reproduced, 1);
        // A seed with no run here to check its pile against: its rows left out, and counted.
        let got = import_cases(&d, "f.csv", &text(&[row(1, seed0, "0.5", "0.3")]), &finished[1..]).expect("imports");
        assert!(got.runs.is_empty() && got.unchecked_seeds == vec![0], "{got:?}");
        let refused = |rows: &[String], finished: &[CaseRun], needle: &str| {
            let e = import_cases(&d, "f.csv", &text(rows), finished)
                .expect_err(needle)
                .to_string();
            assert!(
                e.contains("--import") && e.contains("f.csv") && e.contains(needle),
                "{needle}: {e}"
            );
        };
        refused(
            &[row(1, seed0 + 7, "0.5", "0.3")],
            &finished,
            "is not one of this sweep's",
        );
        refused(
            &[row(1, seed0, "0.5", "0.3"), row(1, seed0, "0.5", "0.3")],
            &finished,
            "appears twice",
        );
        refused(
            &[row(1, seed0, "0.6", "0.3")],
            &finished,
            "`generated.mass_mg` is 0.6 in the file and 0.5",
        );
        refused(
            &[row(0, seed0, "0.5", "0.2")],
            &finished,
            "`packing_density` is 0.2 in the file and 0.3 here",
        );
        refused(
            &[row(1, seed0, "0.5", "x")],
            &finished,
            "`packing_density` = `x` is not a number",
        );
        let mut r = row(1, seed0, "0.5", "0.3");
        r.replace_range(..r.find(',').expect("comma"), "sideways");
        refused(&[r], &finished, "is not a case of this sweep");
        let e = import_cases(&d, "f.csv", "seed,packing_density\n1,0.3\n", &finished)
            .expect_err("header")
            .to_string();
        assert!(
            e.contains(&format!("it has no column `{}`", d.axes[0].path))
                && e.contains("a cases.csv of this sweep has the columns `roller."),
            "{e}"
        );

        // A shortcut key is the pile's unless an axis can change it: Δt must agree in a
        // sweep over the roller, not in one over the time-step fraction.
        let scene = crate::scene::presets::default_scene();
        let over_dt = SweepDef::new(
            "dt.toml",
            Some("[axes]\n\"physics.dt_fraction\" = [0.2, 0.25]\n"),
            &scene,
            &[],
            1,
        )
        .expect("sweep");
        let dt_here = |c: usize| CaseRun {
            case: c,
            seed: 0,
            values: vec![("dt_s".into(), 1e-7 * (c + 1) as f64)],
        };
        let dt_text = format!("physics.dt_fraction,seed,dt_s\n0.25,{seed0},2e-7\n");
        let got = import_cases(&over_dt, "dt.csv", &dt_text, &[dt_here(0)]).expect("Δt is the case's");
        assert_eq!(got.runs.len(), 1);
        let d_text = format!(
            "{}\n{}\n",
            [&head[..head.len() - 2], &["dt_s".to_string()]].concat().join(","),
            {
                let mut r: Vec<String> = cases[1].values.iter().map(|(_, v)| v.clone()).collect();
                r.extend([seed0.to_string(), "2e-7".into()]);
                r.join(",")
            }
        );
        let e = import_cases(&d, "f.csv", &d_text, &[dt_here(0)])
            .expect_err("Δt is the pile's")
            .to_string();
        assert!(e.contains("`dt_s` is 0.0000002 in the file and 0.0000001"), "{e}");
    }

    /// A definition is what it runs: the same resolved scene reached by a `--set` or by a
    /// preset that holds it (its description changed) is the same sweep; a changed field
    /// is named, with the `--set` lists when they differ.
    #[test]
    fn a_definition_is_its_resolved_scene_not_its_wording() {
        let old = crate::scene::presets::default_scene();
        let mut new = old.clone();
        new.active_region.enabled = false;
        new.description = "another wording".into();
        let by_set = def(&old, &["active_region.enabled=false"]);
        assert_eq!(by_set.difference(&def(&new, &[])), None);
        let frozen = def(&old, &[]);
        let d = frozen.difference(&def(&new, &[])).expect("a changed field");
        assert!(d.contains("enabled = true` is now `enabled = false"), "{d}");
        let d = frozen.difference(&by_set).expect("a changed field");
        assert!(
            d.ends_with("(the --set list was [], now [\"active_region.enabled=false\"])"),
            "{d}"
        );
    }
}

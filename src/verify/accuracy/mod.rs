//! The speed-against-error report (`spreadscope accuracy`, issue #7): every shortcut a scene
//! can take (SPEC §6) priced in wall time and in error on the same cases, one knob at a time
//! from a stated baseline.
//!
//! Cases:
//! - the **pile**: [`pile_case`], `quick`'s shortcuts on a shorter bed (about 950 elements,
//!   the fibres' ~10 elements each setting the floor at the narrowest valid periodic width):
//!   generate, settle, one roller pass, then packing density, solid fraction, coordination
//!   number, mass flow, roughness and the largest overlap seen. Run for every seed;
//! - the **two-body** impacts (PA12 pair at 0.2 m/s, CF element pair): restitution and contact
//!   duration, cheap enough that their reference can be the real material;
//! - the **elastic gas** (energy drift), for the time-step knob.
//!
//! Error of a metric = (mean over seeds − mean of the knob's reference) / |reference mean|;
//! its spread = the standard error of that difference. An error below its spread is called
//! that (`≈` in the table, `below_spread` in the CSV): the knob's effect is not resolved.

pub mod output;

use crate::error::SimError;
use crate::scene::{overrides::apply_sets, presets, Scene};
use crate::spread::{SpreadRun, Stage};
use crate::verify::validate::cases::gas_drift_run;
use crate::verify::validate::impact::{Impact, HERTZ_DURATION_INTEGRAL};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How to run the report.
#[derive(Clone, Debug)]
pub struct AccuracyOptions {
    /// The CI subset: fewer settings, cheaper references (said in each row).
    pub quick: bool,
    /// Seeds per pile setting (≥ 3).
    pub seeds: usize,
    /// Pile runs at a time (each on one thread).
    pub workers: usize,
}

/// The pile case every pile setting starts from: `quick` on a 0.25 mm bed.
pub fn pile_case() -> Scene {
    let mut s = presets::quick();
    s.name = "accuracy-pile".into();
    s.description =
        "the accuracy report's pile: quick's shortcuts on a 0.25 mm bed, 0.15 mm pile, 4 ms settling cap".into();
    s.domain.length_mm = 0.25;
    s.domain.bed_margin_mm = 0.04;
    s.powder.pile_length_mm = 0.15;
    s.powder.settle_max_time_ms = 4.0;
    s
}

/// One value of a knob.
#[derive(Clone, Debug)]
pub struct Setting {
    /// Shown value, e.g. `0.25` or `off`.
    pub label: String,
    /// Scene overrides (`--set` syntax) applied to [`pile_case`].
    pub sets: Vec<String>,
    /// Run the pile at this value (else two-body / gas only: too expensive, or no effect).
    pub pile: bool,
    /// Run the two-body impacts and the gas at this value.
    pub pair: bool,
}

/// A knob: its values, the baseline (the pile case's own value) and its references.
#[derive(Clone, Debug)]
pub struct Knob {
    /// Name, e.g. `dt_fraction`.
    pub name: String,
    /// What it is, one line.
    pub what: String,
    /// Values in order.
    pub settings: Vec<Setting>,
    /// Label of the pile reference (the finest affordable value).
    pub pile_ref: String,
    /// Label of the two-body reference (None: the pair is not affected by this knob).
    pub pair_ref: Option<String>,
    /// How the reference was chosen, said plainly.
    pub reference_note: String,
}

fn setting(label: &str, sets: &[String], pile: bool, pair: bool) -> Setting {
    Setting {
        label: label.to_string(),
        sets: sets.to_vec(),
        pile,
        pair,
    }
}

/// The knobs, one at a time from the pile case's baseline (quick's settings).
pub fn knobs(quick: bool) -> Vec<Knob> {
    let mut out = Vec::new();
    dt_knob(quick, &mut out);
    stiffness_knobs(quick, &mut out);
    cap_knob(quick, &mut out);
    if !quick {
        // Fibre element spacing, domain length and width: not in --quick (each costs
        // 1.5-4× a baseline pile per seed).
        geometry_knobs(&mut out);
    }
    skin_knob(quick, &mut out);
    active_knob(quick, &mut out);
    model_knobs(quick, &mut out);
    out
}

/// One `--set KEY=VALUE`.
fn setter(k: &str, v: &str) -> Vec<String> {
    vec![format!("{k}={v}")]
}

/// The time step, as a fraction of the Rayleigh step.
fn dt_knob(quick: bool, out: &mut Vec<Knob>) {
    let set = setter;
    // Time step.
    let dts: &[(f64, bool)] = if quick {
        &[
            (0.05, false),
            (0.1, false),
            (0.2, false),
            (0.25, true),
            (0.4, false),
            (0.5, true),
        ]
    } else {
        &[
            (0.05, false),
            (0.1, true),
            (0.2, true),
            (0.25, true),
            (0.4, true),
            (0.5, true),
        ]
    };
    let finest_pile = dts.iter().filter(|d| d.1).map(|d| d.0).fold(f64::INFINITY, f64::min);
    out.push(Knob {
        name: "dt_fraction".into(),
        what: "time step as a fraction of the Rayleigh step Δt_R".into(),
        settings: dts
            .iter()
            .map(|&(v, pile)| setting(&fmt(v), &set("physics.dt_fraction", &fmt(v)), pile, true))
            .collect(),
        pile_ref: fmt(finest_pile),
        pair_ref: Some("richardson".into()),
        reference_note: format!(
            "pile: the finest step run ({} Δt_R); two-body: Richardson extrapolation (order 2) of 0.05 and 0.1 Δt_R",
            fmt(finest_pile)
        ),
    });
}

/// The stiffness scale under each rule for W.
fn stiffness_knobs(quick: bool, out: &mut Vec<Knob>) {
    let set = setter;
    // Stiffness under each W rule.
    for rule in ["E", "E^2/5"] {
        let scales: &[(f64, bool)] = if quick && rule == "E" {
            &[
                (1.0, false),
                (10.0, false),
                (100.0, false),
                (1000.0, true),
                (10000.0, true),
            ]
        } else if quick {
            &[(1.0, false), (100.0, false), (1000.0, true)]
        } else {
            &[
                (1.0, false),
                (10.0, false),
                (100.0, true),
                (300.0, true),
                (1000.0, true),
                (10000.0, true),
            ]
        };
        let finest = scales.iter().filter(|s| s.1).map(|s| s.0).fold(f64::INFINITY, f64::min);
        out.push(Knob {
            name: format!("stiffness_scale (W rule {rule})"),
            what: format!("E divided by the scale; W scaled by rule {rule} (SPEC §4)"),
            settings: scales
                .iter()
                .map(|&(v, pile)| {
                    let mut s = set("physics.stiffness_scale", &fmt(v));
                    s.push(format!("physics.work_rule={rule}"));
                    setting(&format!("E/{}", fmt(v)), &s, pile, true)
                })
                .collect(),
            pile_ref: format!("E/{}", fmt(finest)),
            pair_ref: Some("E/1".into()),
            reference_note: format!(
                "pile: E/{}, the stiffest affordable (Δt ∝ E^(-1/2)); the real modulus is out of reach for the pile, so the trend towards it is shown; two-body: the real modulus (E/1)",
                fmt(finest)
            ),
        });
    }
}

/// The per-species modulus cap.
fn cap_knob(quick: bool, out: &mut Vec<Knob>) {
    let set = setter;
    // Modulus cap.
    let caps: &[(&str, f64, bool)] = if quick {
        &[
            ("230 (none)", 0.0, false),
            ("23", 23.0, false),
            ("7.3", 7.3, true),
            ("2.3", 2.3, true),
        ]
    } else {
        &[
            ("230 (none)", 0.0, false),
            ("23", 23.0, true),
            ("7.3", 7.3, true),
            ("2.3", 2.3, true),
        ]
    };
    let cap_ref = if quick { "7.3" } else { "23" };
    out.push(Knob {
        name: "modulus_cap_gpa".into(),
        what: "per-species cap on E (GPa): CF's 230 GPa capped".into(),
        settings: caps
            .iter()
            .map(|&(l, v, pile)| setting(l, &set("physics.modulus_cap_gpa", &fmt(v)), pile, true))
            .collect(),
        pile_ref: cap_ref.into(),
        pair_ref: Some("230 (none)".into()),
        reference_note: format!("pile: cap {cap_ref} GPa, the stiffest affordable (uncapped, the CF step is 10× smaller than at 2.3 GPa: out of reach, trend shown); two-body: no cap"),
    });
}

/// Fibre element spacing, domain length and width (not in --quick).
fn geometry_knobs(out: &mut Vec<Knob>) {
    let set = setter;
    let spacings: &[(&str, f64, bool)] = &[("D_f/4", 2.5, true), ("D_f/2", 5.0, true), ("D_f", 10.0, true)];
    out.push(Knob {
        name: "fibre_spacing".into(),
        what: "distance between a fibre's element centres".into(),
        settings: spacings
            .iter()
            .map(|&(l, v, pile)| setting(l, &set("powder.fibre_spacing_um", &fmt(v)), pile, false))
            .collect(),
        pile_ref: spacings[0].0.into(),
        pair_ref: None,
        reference_note: format!("the finest spacing run ({})", spacings[0].0),
    });

    // Domain length and width.
    let lengths: &[f64] = &[0.25, 0.35, 0.5];
    out.push(Knob {
        name: "domain_length_mm".into(),
        what: "bed length (mm), powder mass in proportion".into(),
        settings: lengths
            .iter()
            .map(|&v| {
                let mut s = set("domain.length_mm", &fmt(v));
                s.push(format!("powder.pile_length_mm={}", fmt(0.6 * v)));
                setting(&fmt(v), &s, true, false)
            })
            .collect(),
        pile_ref: fmt(*lengths.last().unwrap_or(&0.25)),
        pair_ref: None,
        reference_note: "the longest bed run (the paper's 100 mm is out of reach: trend)".into(),
    });
    let widths: &[f64] = &[0.21, 0.3, 0.42];
    out.push(Knob {
        name: "width_mm".into(),
        what: "periodic width (mm)".into(),
        settings: widths
            .iter()
            .map(|&v| setting(&fmt(v), &set("domain.width_mm", &fmt(v)), true, false))
            .collect(),
        pile_ref: fmt(*widths.last().unwrap_or(&0.21)),
        pair_ref: None,
        reference_note: "the widest run (the paper's 0.5 mm is out of reach: trend)".into(),
    });
}

/// The Verlet skin.
fn skin_knob(quick: bool, out: &mut Vec<Knob>) {
    let set = setter;
    // Skin.
    let skins: &[f64] = if quick { &[2.0, 5.0] } else { &[1.0, 2.0, 5.0, 10.0] };
    out.push(Knob {
        name: "skin_um".into(),
        what: "Verlet skin (µm): changes only when lists are rebuilt, not the laws".into(),
        settings: skins
            .iter()
            .map(|&v| setting(&fmt(v), &set("physics.skin_um", &fmt(v)), true, false))
            .collect(),
        pile_ref: fmt(skins[0]),
        pair_ref: None,
        reference_note: format!("the smallest skin run ({} µm; the skin changes no physics: differences are chaos, expected within the spread)", fmt(skins[0])),
    });
}

/// The active region's freeze distance, and no freezing.
fn active_knob(quick: bool, out: &mut Vec<Knob>) {
    let set = setter;
    // Active region.
    let mut active = vec![setting("off", &set("active_region.enabled", "false"), true, false)];
    let dists: &[f64] = if quick { &[0.3] } else { &[0.6, 0.3, 0.15] };
    for &d in dists {
        active.push(setting(
            &format!("{} mm", fmt(d)),
            &[
                "active_region.enabled=true".to_string(),
                format!("active_region.freeze_distance_mm={}", fmt(d)),
            ],
            true,
            false,
        ));
    }
    out.push(Knob {
        name: "active_region".into(),
        what: "freeze resting bodies this far behind the roller (or out of its reach ahead)".into(),
        settings: active,
        pile_ref: "off".into(),
        pair_ref: None,
        reference_note: "no freezing (every body integrated)".into(),
    });
}

/// Cohesion, rolling resistance and the normal-force clip.
fn model_knobs(quick: bool, out: &mut Vec<Knob>) {
    let set = setter;
    // Cohesion, rolling, clip.
    let mut cohesion = vec![setting(
        "table W",
        &set("physics.work_of_adhesion", "table"),
        true,
        false,
    )];
    if !quick {
        cohesion.push(setting(
            "W = 2γ",
            &set("physics.work_of_adhesion", "2gamma"),
            true,
            false,
        ));
    }
    cohesion.push(setting("off", &set("physics.cohesion", "false"), true, false));
    out.push(Knob {
        name: "cohesion".into(),
        what: "JKR cohesion: W from the table, W = 2γ, or off".into(),
        settings: cohesion,
        pile_ref: "table W".into(),
        pair_ref: None,
        reference_note: "the model's W (SPEC §2 table)".into(),
    });
    out.push(Knob {
        name: "rolling_resistance".into(),
        what: "rolling resistance on / off".into(),
        settings: vec![
            setting("on", &set("physics.rolling_resistance", "true"), true, false),
            setting("off", &set("physics.rolling_resistance", "false"), true, false),
        ],
        pile_ref: "on".into(),
        pair_ref: None,
        reference_note: "on (the model)".into(),
    });
    out.push(Knob {
        name: "clip_normal_force".into(),
        what: "zero clip of the net repulsive normal force".into(),
        settings: vec![
            setting("off", &set("physics.clip_normal_force", "false"), true, true),
            setting("on", &set("physics.clip_normal_force", "true"), true, true),
        ],
        pile_ref: "off".into(),
        pair_ref: Some("off".into()),
        reference_note: "unclipped (the restitution law as derived)".into(),
    });
}

/// A compact decimal for labels and `--set` values.
pub fn fmt(v: f64) -> String {
    let s = format!("{v}");
    if s.contains('e') {
        format!("{v:.6}")
    } else {
        s
    }
}

/// What one pile run measured.
#[derive(Clone, Copy, Debug, Default)]
pub struct PileResult {
    /// Packing density (Eq. 8).
    pub packing_density: f64,
    /// Solid fraction.
    pub solid_fraction: f64,
    /// Mean coordination number in the region of interest.
    pub coordination: f64,
    /// Mass flow (mg/s).
    pub mass_flow_mg_s: f64,
    /// RMS roughness (µm).
    pub roughness_um: f64,
    /// Largest overlap seen, as a fraction of the smaller radius.
    pub max_overlap: f64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Element-steps.
    pub element_steps: f64,
    /// Elements at the start.
    pub elements: usize,
}

/// The pile metrics, in table order.
pub const PILE_METRICS: [&str; 6] = [
    "packing_density",
    "solid_fraction",
    "coordination",
    "mass_flow",
    "roughness",
    "max_overlap",
];

impl PileResult {
    fn metric(&self, k: usize) -> f64 {
        match k {
            0 => self.packing_density,
            1 => self.solid_fraction,
            2 => self.coordination,
            3 => self.mass_flow_mg_s,
            4 => self.roughness_um,
            _ => self.max_overlap,
        }
    }
}

/// Runs the pile case with these overrides and seed, on one thread.
pub fn run_pile(sets: &[String], seed: u64) -> Result<PileResult, SimError> {
    let mut all = sets.to_vec();
    all.push(format!("seed={seed}"));
    let scene = apply_sets(&pile_case(), &all)?;
    let start = Instant::now();
    let mut run = SpreadRun::generate(scene, 1)?;
    let elements = run.sim.elements.len();
    let mut max_overlap: f64 = 0.0;
    while run.stage != Stage::Done {
        run.advance(500)?;
        max_overlap = max_overlap.max(run.sim.max_overlap_fraction());
    }
    let fin = run.measure();
    Ok(PileResult {
        packing_density: fin.packing_density,
        solid_fraction: fin.solid_fraction,
        coordination: fin.coordination_mean,
        mass_flow_mg_s: fin.mass_flow_kg_s * 1e6,
        roughness_um: fin.heightmap.rms_roughness() * 1e6,
        max_overlap,
        wall_s: start.elapsed().as_secs_f64(),
        element_steps: run.element_steps,
        elements,
    })
}

/// What the two-body impacts and the gas measured at one setting.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairResult {
    /// PA12 pair (R 25 and 20 µm, 0.2 m/s head-on): coefficient of restitution.
    pub restitution: f64,
    /// PA12 pair: contact duration (s).
    pub duration_s: f64,
    /// CF element pair (R 5 µm, 0.2 m/s): contact duration (s).
    pub cf_duration_s: f64,
    /// Elastic gas at this setting's step: relative energy drift (None when not run).
    pub energy_drift: Option<f64>,
    /// Wall time of these cases (s).
    pub wall_s: f64,
}

/// The pair metrics, in table order.
pub const PAIR_METRICS: [&str; 3] = ["restitution", "contact_duration", "cf_contact_duration"];

impl PairResult {
    fn metric(&self, k: usize) -> f64 {
        match k {
            0 => self.restitution,
            1 => self.duration_s,
            _ => self.cf_duration_s,
        }
    }
}

/// Runs the two-body impacts (and the gas when `gas`) with these overrides.
pub fn run_pair(sets: &[String], gas: bool) -> Result<PairResult, SimError> {
    let scene = apply_sets(&pile_case(), sets)?;
    let start = Instant::now();
    let [pa, cf] = scene.simulated_species();
    let mut model = crate::contact::ContactModel::PLAIN;
    model.clip_normal = scene.physics.clip_normal_force;
    let v = 0.2;
    let mut imp = Impact::pair((pa, 25e-6), (pa, 20e-6), v);
    imp.dt_fraction = scene.physics.dt_fraction;
    imp.model = model;
    let r = imp.run();
    let mut cf_imp = Impact::pair((cf, 5e-6), (cf, 5e-6), v);
    cf_imp.dt_fraction = scene.physics.dt_fraction;
    cf_imp.model = model;
    let rc = cf_imp.run();
    let restitution = (r.v_b.x - r.v_a.x) / v;
    let energy_drift = gas.then(|| gas_drift_run(scene.physics.dt_fraction, 6, 20).worst);
    Ok(PairResult {
        restitution,
        duration_s: r.duration_s,
        cf_duration_s: rc.duration_s,
        energy_drift,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Hertz contact duration of the PA12 pair at the real modulus (the closed form of SPEC §8),
/// a check on the two-body reference.
pub fn real_pair_duration_s() -> f64 {
    let s = pile_case();
    let mut real = s.clone();
    real.physics.stiffness_scale = 1.0;
    real.physics.modulus_cap_gpa = 0.0;
    let [pa, _] = real.simulated_species();
    let imp = Impact::pair((pa, 25e-6), (pa, 20e-6), 0.2);
    let (m, r, e, v0) = imp.effective();
    2.0 * HERTZ_DURATION_INTEGRAL * crate::contact::normal::hertz_max_overlap(m, r, e, v0) / v0
}

/// Mean and sample standard deviation.
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let sd = if x.len() > 1 {
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd)
}

fn median(x: &mut [f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.sort_by(|a, b| a.total_cmp(b));
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

/// One metric of one row.
#[derive(Clone, Copy, Debug)]
pub struct MetricError {
    /// Mean over seeds (or the single value).
    pub mean: f64,
    /// Seed-to-seed standard deviation (0 for deterministic single cases).
    pub sd: f64,
    /// (mean − reference) / |reference|.
    pub error: f64,
    /// Standard error of that difference, relative to |reference|.
    pub spread: f64,
}

impl MetricError {
    /// |error| below its spread: the effect is not resolved by these seeds.
    pub fn below_spread(&self) -> bool {
        self.error.abs() <= self.spread && self.spread > 0.0
    }
}

/// One row of the report: a knob at one value.
#[derive(Clone, Debug)]
pub struct Row {
    /// Knob name.
    pub knob: String,
    /// Value label.
    pub value: String,
    /// This is the pile case's own value.
    pub baseline: bool,
    /// This is the knob's pile reference / pair reference.
    pub is_pile_ref: bool,
    /// Pair reference.
    pub is_pair_ref: bool,
    /// How the reference was chosen.
    pub reference_note: String,
    /// Median wall time of a pile run (s), if the pile ran.
    pub pile_wall_s: Option<f64>,
    /// Median element-steps/s of the pile runs.
    pub element_steps_per_s: Option<f64>,
    /// Elements of the pile (first seed).
    pub elements: Option<usize>,
    /// Seeds run.
    pub seeds: usize,
    /// Pile metrics (PILE_METRICS order).
    pub pile: Option<Vec<MetricError>>,
    /// Wall time of the two-body cases and the gas (s).
    pub pair_wall_s: Option<f64>,
    /// Two-body metrics (PAIR_METRICS order).
    pub pair: Option<Vec<MetricError>>,
    /// Energy drift of the elastic gas at this step (a value, expected 0).
    pub energy_drift: Option<f64>,
    /// A run that failed (blow-up, bad value): the message.
    pub failure: Option<String>,
}

/// The whole report.
#[derive(Clone, Debug)]
pub struct Report {
    /// Rows, knob by knob.
    pub rows: Vec<Row>,
    /// Options it ran with.
    pub options: AccuracyOptions,
    /// Total wall time (s).
    pub wall_s: f64,
    /// Baseline settings, one line.
    pub baseline: String,
    /// The real-modulus Hertz duration of the PA12 pair (s), closed form.
    pub real_pair_duration_s: f64,
    /// Reference values the errors are taken against, per knob (for the notes).
    pub knobs: Vec<Knob>,
}

/// A unit of work.
#[derive(Clone, Debug)]
enum Job {
    Pile { knob: usize, setting: usize, seed: u64 },
    Pair { knob: usize, setting: usize, gas: bool },
}

enum Outcome {
    Pile(Result<PileResult, String>),
    Pair(Result<PairResult, String>),
}

/// The jobs of a report: each knob setting's two-body run, and every distinct pile scene
/// once per seed (a scene that several knobs share, the baseline above all, runs once).
struct Plan {
    jobs: Vec<Job>,
    /// Distinct pile scenes: (the scene as TOML, the first knob and setting that has it).
    unique: Vec<(String, usize, usize)>,
    /// Per knob and setting: its entry of `unique`, if it runs piles.
    scene_of: Vec<Vec<Option<usize>>>,
}

/// What the jobs gave, per knob and setting.
struct Gathered {
    piles: Vec<Vec<Vec<PileResult>>>,
    pairs: Vec<Vec<Option<PairResult>>>,
    failures: Vec<Vec<Option<String>>>,
}

/// Runs the report, calling `progress(done, total, what)` after each job.
pub fn run_report(opts: &AccuracyOptions, progress: &(dyn Fn(usize, usize, &str) + Sync)) -> Result<Report, SimError> {
    if opts.seeds < 3 {
        return Err(SimError::invalid(
            "--seeds",
            format!("{}: at least 3 seeds (the spread needs them)", opts.seeds),
        ));
    }
    if opts.workers == 0 || opts.workers > 256 {
        return Err(SimError::invalid(
            "--workers",
            format!("{}: must be 1 to 256", opts.workers),
        ));
    }
    let start = Instant::now();
    let knobs = knobs(opts.quick);
    let plan = plan_jobs(&knobs, opts.seeds)?;
    let results = run_jobs(&plan.jobs, &knobs, opts.workers, progress);
    let gathered = gather(&knobs, &plan, results);
    let base = pile_case();
    let mut rows = Vec::new();
    for (ki, k) in knobs.iter().enumerate() {
        knob_rows(k, ki, &gathered, &base, &mut rows);
    }
    Ok(Report {
        rows,
        options: opts.clone(),
        wall_s: start.elapsed().as_secs_f64(),
        baseline: format!(
            "pile case: quick's settings (Δt = {} Δt_R, E/{} with W rule {}, CF cap {} GPa, fibre spacing {} µm, skin {} µm, active region {} mm, cohesion table W, rolling on, clip off) on a {} mm × {} mm bed",
            base.physics.dt_fraction,
            base.physics.stiffness_scale,
            base.physics.work_rule,
            base.physics.modulus_cap_gpa,
            base.powder.fibre_spacing_um,
            base.physics.skin_um,
            base.active_region.freeze_distance_mm,
            base.domain.length_mm,
            base.domain.width_mm
        ),
        real_pair_duration_s: real_pair_duration_s(),
        knobs,
    })
}

/// Every setting's scene checked, then the jobs listed.
fn plan_jobs(knobs: &[Knob], seeds: usize) -> Result<Plan, SimError> {
    // Check every setting's scene up front: a bad one is a bug here, not a run failure.
    for k in knobs {
        for s in &k.settings {
            apply_sets(&pile_case(), &s.sets)?;
        }
    }
    let mut jobs = Vec::new();
    for (ki, k) in knobs.iter().enumerate() {
        for (si, s) in k.settings.iter().enumerate() {
            if s.pair {
                jobs.push(Job::Pair {
                    knob: ki,
                    setting: si,
                    gas: k.name == "dt_fraction",
                });
            }
        }
    }
    // A scene that several knobs share (the baseline above all) runs once per seed.
    let mut unique: Vec<(String, usize, usize)> = Vec::new();
    let mut scene_of: Vec<Vec<Option<usize>>> = knobs.iter().map(|k| vec![None; k.settings.len()]).collect();
    for (ki, k) in knobs.iter().enumerate() {
        for (si, s) in k.settings.iter().enumerate() {
            if s.pile {
                let key = apply_sets(&pile_case(), &s.sets)?.to_toml();
                let u = match unique.iter().position(|(k2, _, _)| *k2 == key) {
                    Some(u) => u,
                    None => {
                        unique.push((key, ki, si));
                        unique.len() - 1
                    }
                };
                scene_of[ki][si] = Some(u);
            }
        }
    }
    for seed in 1..=seeds as u64 {
        for &(_, ki, si) in &unique {
            jobs.push(Job::Pile {
                knob: ki,
                setting: si,
                seed,
            });
        }
    }
    Ok(Plan { jobs, unique, scene_of })
}

/// Runs the jobs on `workers` threads, in the order they are taken.
fn run_jobs(
    jobs: &[Job],
    knobs: &[Knob],
    workers: usize,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Vec<Option<Outcome>> {
    let total = jobs.len();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new((0..total).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..workers.min(total.max(1)) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::SeqCst);
                if j >= total {
                    return;
                }
                let (outcome, what) = match &jobs[j] {
                    Job::Pile { knob, setting, seed } => {
                        let s = &knobs[*knob].settings[*setting];
                        (
                            Outcome::Pile(run_pile(&s.sets, *seed).map_err(|e| format!("seed {seed}: {e}"))),
                            format!("{} = {} seed {seed}", knobs[*knob].name, s.label),
                        )
                    }
                    Job::Pair { knob, setting, gas } => {
                        let s = &knobs[*knob].settings[*setting];
                        (
                            Outcome::Pair(run_pair(&s.sets, *gas).map_err(|e| e.to_string())),
                            format!("{} = {} two-body", knobs[*knob].name, s.label),
                        )
                    }
                };
                if let Ok(mut r) = results.lock() {
                    r[j] = Some(outcome);
                }
                let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                progress(d, total, &what);
            });
        }
    });
    results.into_inner().unwrap_or_default()
}

/// The jobs' outcomes per knob and setting (a pile scene's runs go to every setting that
/// shares it, and so does its first failure).
fn gather(knobs: &[Knob], plan: &Plan, results: Vec<Option<Outcome>>) -> Gathered {
    let Plan { jobs, unique, scene_of } = plan;
    let mut piles: Vec<Vec<Vec<PileResult>>> = knobs.iter().map(|k| vec![Vec::new(); k.settings.len()]).collect();
    let mut pairs: Vec<Vec<Option<PairResult>>> = knobs.iter().map(|k| vec![None; k.settings.len()]).collect();
    let mut failures: Vec<Vec<Option<String>>> = knobs.iter().map(|k| vec![None; k.settings.len()]).collect();
    let mut unique_piles: Vec<Vec<PileResult>> = vec![Vec::new(); unique.len()];
    let mut unique_fail: Vec<Option<String>> = vec![None; unique.len()];
    let unique_index = |ki: usize, si: usize| unique.iter().position(|&(_, k, s)| k == ki && s == si);
    for (job, outcome) in jobs.iter().zip(results) {
        match (job, outcome) {
            (Job::Pile { knob, setting, .. }, Some(Outcome::Pile(Ok(r)))) => {
                if let Some(u) = unique_index(*knob, *setting) {
                    unique_piles[u].push(r);
                }
            }
            (Job::Pile { knob, setting, .. }, other) => {
                if let Some(u) = unique_index(*knob, *setting) {
                    let e = match other {
                        Some(Outcome::Pile(Err(e))) => e,
                        _ => "the run did not report".into(),
                    };
                    unique_fail[u].get_or_insert(e);
                }
            }
            (Job::Pair { knob, setting, .. }, Some(Outcome::Pair(Ok(r)))) => pairs[*knob][*setting] = Some(r),
            (Job::Pair { knob, setting, .. }, Some(Outcome::Pair(Err(e)))) => {
                failures[*knob][*setting].get_or_insert(e);
            }
            (Job::Pair { knob, setting, .. }, _) => {
                failures[*knob][*setting].get_or_insert_with(|| "the run did not report".into());
            }
        }
    }
    for (ki, k) in knobs.iter().enumerate() {
        for si in 0..k.settings.len() {
            if let Some(u) = scene_of[ki][si] {
                piles[ki][si].clone_from(&unique_piles[u]);
                if let Some(e) = &unique_fail[u] {
                    failures[ki][si].get_or_insert_with(|| e.clone());
                }
            }
        }
    }

    Gathered { piles, pairs, failures }
}

/// The rows of knob `ki`: each setting's errors against the knob's references.
fn knob_rows(k: &Knob, ki: usize, g: &Gathered, base: &Scene, rows: &mut Vec<Row>) {
    let Gathered { piles, pairs, failures } = g;
    let find = |label: &str| k.settings.iter().position(|s| s.label == label);
    let pile_ref = find(&k.pile_ref).map(|i| &piles[ki][i]).filter(|v| !v.is_empty());
    // The pair reference: a setting, or the Richardson extrapolation of the two finest steps.
    let pair_ref: Option<[f64; 3]> = match k.pair_ref.as_deref() {
        Some("richardson") => {
            let (a, b) = (find("0.05"), find("0.1"));
            match (a.and_then(|i| pairs[ki][i]), b.and_then(|i| pairs[ki][i])) {
                (Some(fine), Some(coarse)) => {
                    let x = |k: usize| (4.0 * fine.metric(k) - coarse.metric(k)) / 3.0;
                    Some([x(0), x(1), x(2)])
                }
                _ => None,
            }
        }
        Some(l) => find(l)
            .and_then(|i| pairs[ki][i])
            .map(|p| [p.metric(0), p.metric(1), p.metric(2)]),
        None => None,
    };
    for (si, s) in k.settings.iter().enumerate() {
        let runs = &piles[ki][si];
        let pile = (!runs.is_empty()).then(|| {
            (0..PILE_METRICS.len())
                .map(|m| {
                    let xs: Vec<f64> = runs.iter().map(|r| r.metric(m)).collect();
                    let (mean, sd) = mean_sd(&xs);
                    let (error, spread) = match pile_ref {
                        Some(rr) => {
                            let rx: Vec<f64> = rr.iter().map(|r| r.metric(m)).collect();
                            let (rm, rsd) = mean_sd(&rx);
                            let se = (sd * sd / xs.len() as f64 + rsd * rsd / rx.len() as f64).sqrt();
                            if rm.abs() > 0.0 {
                                ((mean - rm) / rm.abs(), se / rm.abs())
                            } else {
                                (mean - rm, se)
                            }
                        }
                        None => (f64::NAN, f64::NAN),
                    };
                    MetricError {
                        mean,
                        sd,
                        error,
                        spread,
                    }
                })
                .collect::<Vec<_>>()
        });
        let pair = pairs[ki][si].map(|p| {
            (0..PAIR_METRICS.len())
                .map(|m| {
                    let v = p.metric(m);
                    let error = match pair_ref {
                        Some(r) if r[m].abs() > 0.0 => (v - r[m]) / r[m].abs(),
                        _ => f64::NAN,
                    };
                    MetricError {
                        mean: v,
                        sd: 0.0,
                        error,
                        spread: 0.0,
                    }
                })
                .collect::<Vec<_>>()
        });
        let mut walls: Vec<f64> = runs.iter().map(|r| r.wall_s).collect();
        let mut speeds: Vec<f64> = runs.iter().map(|r| r.element_steps / r.wall_s.max(1e-9)).collect();
        rows.push(Row {
            knob: k.name.clone(),
            value: s.label.clone(),
            baseline: is_baseline(base, s),
            is_pile_ref: s.label == k.pile_ref,
            is_pair_ref: k.pair_ref.as_deref() == Some(s.label.as_str()),
            reference_note: k.reference_note.clone(),
            pile_wall_s: (!runs.is_empty()).then(|| median(&mut walls)),
            element_steps_per_s: (!runs.is_empty()).then(|| median(&mut speeds)),
            elements: runs.first().map(|r| r.elements),
            seeds: runs.len(),
            pile,
            pair_wall_s: pairs[ki][si].map(|p| p.wall_s),
            pair,
            energy_drift: pairs[ki][si].and_then(|p| p.energy_drift),
            failure: failures[ki][si].clone(),
        });
    }
}

/// True when the setting leaves the pile case as it is.
fn is_baseline(base: &Scene, s: &Setting) -> bool {
    match apply_sets(base, &s.sets) {
        Ok(sc) => sc.to_toml() == base.to_toml(),
        Err(_) => false,
    }
}

/// Rows of an `accuracy.csv` as column → text maps (quoted fields may hold commas).
pub fn parse_csv(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    crate::table::read_rows(text)
}

/// The paper's periodic width (mm, SPEC §1).
pub const PAPER_WIDTH_MM: f64 = 0.5;

/// For each shortcut `scene` takes (SPEC §6), one line: what it is and what it costs in
/// error according to the report `csv` (the committed `accuracy.csv`): the packing-density
/// and coordination errors of the pile case and, where the two-body cases see the knob, the
/// contact-duration or restitution error. A shortcut the report has no row for says so.
pub fn shortcut_costs(scene: &Scene, csv: &str) -> Vec<String> {
    let rows = parse_csv(csv);
    let find = |knob: &str, value: &str| {
        rows.iter().find(|r| {
            r.get("knob").map(String::as_str) == Some(knob) && r.get("value").map(String::as_str) == Some(value)
        })
    };
    let pct = |r: &std::collections::HashMap<String, String>, m: &str| -> Option<String> {
        let e: f64 = r.get(&format!("{m}_error"))?.parse().ok()?;
        let s: f64 = r
            .get(&format!("{m}_spread"))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0);
        let tag = if e.abs() <= s && s > 0.0 {
            " (within the seed spread)"
        } else {
            ""
        };
        Some(if s > 0.0 {
            format!("{:+.1} ± {:.1} %{tag}", 100.0 * e, 100.0 * s)
        } else {
            format!("{:+.1} %", 100.0 * e)
        })
    };
    let reference_of = |knob: &str, column: &str| -> Option<String> {
        rows.iter()
            .find(|q| {
                q.get("knob").map(String::as_str) == Some(knob) && q.get(column).map(String::as_str) == Some("true")
            })
            .and_then(|q| q.get("value").cloned())
    };
    let priced = |knob: &str, value: &str, pair: Option<(&str, &str)>| -> String {
        let Some(r) = find(knob, value) else {
            return "not priced in the report".to_string();
        };
        let mut pile = Vec::new();
        if let Some(v) = pct(r, "packing_density") {
            pile.push(format!("packing density {v}"));
        }
        if let Some(v) = pct(r, "coordination") {
            pile.push(format!("coordination {v}"));
        }
        let mut parts = Vec::new();
        if !pile.is_empty() {
            let against = reference_of(knob, "pile_reference").unwrap_or_else(|| "the knob's reference".into());
            parts.push(format!("{} (pile, against {against})", pile.join(", ")));
        }
        if let Some((m, name)) = pair {
            if let Some(v) = pct(r, m) {
                let against = reference_of(knob, "pair_reference").unwrap_or_else(|| "the Richardson value".into());
                parts.push(format!("{name} {v} (two-body, against {against})"));
            }
        }
        if parts.is_empty() {
            "not priced in the report".to_string()
        } else {
            parts.join("; ")
        }
    };
    let p = &scene.physics;
    let mut out = Vec::new();
    if p.stiffness_scale != 1.0 {
        out.push(format!(
            "stiffness E/{} with W rule {}: {}",
            fmt(p.stiffness_scale),
            p.work_rule,
            priced(
                &format!("stiffness_scale (W rule {})", p.work_rule),
                &format!("E/{}", fmt(p.stiffness_scale)),
                Some(("contact_duration", "contact duration"))
            )
        ));
    }
    if p.modulus_cap_gpa > 0.0 {
        out.push(format!(
            "CF modulus capped at {} GPa (real {}): {}",
            fmt(p.modulus_cap_gpa),
            fmt(scene.materials.cf.youngs_modulus_gpa),
            priced(
                "modulus_cap_gpa",
                &fmt(p.modulus_cap_gpa),
                Some(("cf_contact_duration", "CF contact duration"))
            )
        ));
    }
    match p.time_step {
        crate::scene::TimeStepRule::Rayleigh => out.push(format!(
            "Δt = {} Δt_R: {}",
            fmt(p.dt_fraction),
            priced("dt_fraction", &fmt(p.dt_fraction), Some(("restitution", "restitution")))
        )),
        crate::scene::TimeStepRule::ContactTime => out.push(format!(
            "Δt = the shortest pair contact time at {:.3} m/s over {} steps: not in the report; priced on quick's pile in docs/accuracy.md (\"The contact-time step\")",
            scene.impact_speed_m_s(),
            fmt(p.steps_per_contact)
        )),
    }
    if scene.powder.fibres {
        let d = scene.powder.fibre_diameter_um;
        let s = scene.powder.fibre_spacing_um;
        let label = if (s - d).abs() < 1e-9 {
            "D_f".to_string()
        } else if (s - d / 2.0).abs() < 1e-9 {
            "D_f/2".into()
        } else if (s - d / 4.0).abs() < 1e-9 {
            "D_f/4".into()
        } else {
            format!("{} µm", fmt(s))
        };
        out.push(format!(
            "fibre elements spaced {label}: {}",
            priced("fibre_spacing", &label, None)
        ));
    }
    // (At the paper's width or wider there is no width shortcut to price.)
    if scene.domain.width_mm < PAPER_WIDTH_MM {
        out.push(format!(
            "periodic width {} mm (paper {}): {}",
            fmt(scene.domain.width_mm),
            fmt(PAPER_WIDTH_MM),
            priced("width_mm", &fmt(scene.domain.width_mm), None)
        ));
    }
    out.push(format!(
        "bed {} mm (paper 100): the report's domain-length trend (0.25 → 0.5 mm): {}",
        fmt(scene.domain.length_mm),
        priced("domain_length_mm", "0.25", None)
    ));
    if scene.active_region.enabled {
        out.push(format!(
            "active region, resting bodies frozen {} mm behind the roller: {}",
            fmt(scene.active_region.freeze_distance_mm),
            priced(
                "active_region",
                &format!("{} mm", fmt(scene.active_region.freeze_distance_mm)),
                None
            )
        ));
    }
    out
}

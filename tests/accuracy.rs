//! `spreadscope accuracy --quick` (issue #7): the report's files and what its figures must
//! show where a closed form exists. Budget: the quick report, ~4 minutes on 2 cores
//! (about 40 pile runs of ~1.5e9 element-steps in all, plus the two-body cases and gases).

use std::collections::HashMap;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spreadscope"))
}

/// The header and the rows (every line must parse to the header's width).
fn parse_csv(text: &str) -> (Vec<String>, Vec<HashMap<String, String>>) {
    let head: Vec<String> = text
        .lines()
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = spreadscope::verify::accuracy::parse_csv(text);
    assert_eq!(rows.len(), text.lines().count() - 1, "a row of another width");
    (head, rows)
}

fn val(r: &HashMap<String, String>, k: &str) -> f64 {
    r.get(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

fn row<'a>(rows: &'a [HashMap<String, String>], knob: &str, value: &str) -> &'a HashMap<String, String> {
    rows.iter()
        .find(|r| r["knob"] == knob && r["value"] == value)
        .unwrap_or_else(|| panic!("no row {knob} = {value}"))
}

#[test]
fn quick_report_writes_its_files_and_its_figures_match_the_closed_forms() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("accuracy-quick");
    let _ = std::fs::remove_dir_all(&dir);
    let out = bin()
        .args(["accuracy", "--quick", "--workers", "2", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // Off a terminal (this pipe): a log line per finished task, the last one at total/total.
    let done: Vec<&str> = stderr.lines().filter(|l| l.contains("] accuracy: ")).collect();
    let last = done.last().unwrap_or_else(|| panic!("no log lines:\n{stderr}"));
    let total = last
        .split("accuracy: ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .expect("k/n");
    let (k, n) = total.split_once('/').expect("k/n");
    assert_eq!(k, n, "{last}");
    assert_eq!(done.len(), n.parse::<usize>().expect("n"), "{stderr}");
    let csv = std::fs::read_to_string(dir.join("accuracy.csv")).expect("accuracy.csv");
    let md = std::fs::read_to_string(dir.join("accuracy.md")).expect("accuracy.md");
    let png = image::open(dir.join("pareto.png")).expect("pareto.png is an image");
    assert!(png.width() >= 800 && png.height() >= 500);
    let (head, rows) = parse_csv(&csv);
    for k in [
        "knob",
        "value",
        "pile_wall_s",
        "element_steps_per_s",
        "packing_density_error",
        "packing_density_spread",
        "solid_fraction_error",
        "coordination_error",
        "mass_flow_error",
        "roughness_error",
        "max_overlap_mean",
        "restitution_error",
        "contact_duration_error",
        "energy_drift",
    ] {
        assert!(head.iter().any(|h| h == k), "missing column {k}");
    }
    for knob in [
        "dt_fraction",
        "stiffness_scale (W rule E)",
        "stiffness_scale (W rule E^2/5)",
        "modulus_cap_gpa",
        "skin_um",
        "active_region",
        "cohesion",
        "rolling_resistance",
        "clip_normal_force",
    ] {
        assert!(rows.iter().any(|r| r["knob"] == knob), "no rows for {knob}");
        assert!(md.contains(&format!("| {knob} |")), "table lacks {knob}");
    }
    for r in &rows {
        assert!(
            r["failure"].is_empty(),
            "{} = {} failed: {}",
            r["knob"],
            r["value"],
            r["failure"]
        );
    }

    // The baseline is one scene shared by the knobs: the same figures in every knob's row.
    let base: Vec<_> = rows.iter().filter(|r| r["baseline"] == "true").collect();
    assert!(base.len() >= 8, "baseline rows: {}", base.len());
    for r in &base {
        assert_eq!(
            r["packing_density_mean"], base[0]["packing_density_mean"],
            "{}",
            r["knob"]
        );
        assert_eq!(val(r, "seeds"), 3.0);
    }
    // A reference has zero error by construction; every pile row has a spread from 3 seeds.
    let dt_ref = row(&rows, "dt_fraction", "0.25");
    assert_eq!(val(dt_ref, "packing_density_error"), 0.0);
    assert!(val(dt_ref, "packing_density_spread") > 0.0);

    // Two-body, Δt: against the Richardson value (from 0.05 and 0.1 Δt_R) the duration error
    // is second order: ≈ 4× from 0.1 to 0.2 Δt_R (tolerance 35 %, as for the Hertz duration
    // ratio in `validate`), and it grows on to 0.5.
    let e10 = val(row(&rows, "dt_fraction", "0.1"), "contact_duration_error").abs();
    let e20 = val(row(&rows, "dt_fraction", "0.2"), "contact_duration_error").abs();
    let e50 = val(row(&rows, "dt_fraction", "0.5"), "contact_duration_error").abs();
    assert!(e50 > e20 && e20 > e10, "duration errors {e10} {e20} {e50}");
    assert!((e20 / e10 - 4.0).abs() < 0.35 * 4.0, "order: {}", e20 / e10);
    // Energy drift of the elastic gas falls with the step.
    let d05 = val(row(&rows, "dt_fraction", "0.05"), "energy_drift");
    let d50 = val(row(&rows, "dt_fraction", "0.5"), "energy_drift");
    assert!(d05 < 1e-4 && d05 < d50, "energy drift {d05} vs {d50}");

    // Stiffness: Hertz t_c ∝ E^(-2/5), so E/1000 lasts 1000^(2/5) times the real contact
    // (error 1000^0.4 − 1 = 14.85 against the real-modulus pair), within 2 %.
    let t = val(
        row(&rows, "stiffness_scale (W rule E)", "E/1000"),
        "contact_duration_error",
    );
    let want = 1000f64.powf(0.4) - 1.0;
    assert!((t - want).abs() < 0.02 * want, "E/1000 duration error {t} vs {want}");
    // The restitution law does not depend on E (within 1 % of the real-modulus pair's).
    let e = val(row(&rows, "stiffness_scale (W rule E)", "E/10000"), "restitution_error");
    assert!(e.abs() < 0.01, "restitution changed with E: {e}");
    // The clip changes the restitution of a 0.8 pair (it drops the net tensile force the
    // dashpot exerts as the spheres part, so e_out rises above e_in: SPEC §4's figures).
    let c = val(row(&rows, "clip_normal_force", "on"), "restitution_error");
    assert!(c > 1e-3, "the clip did not raise the restitution: {c}");

    // Speed: the stiffer scale costs more wall time (Δt ∝ E^(-1/2)).
    let w_soft = val(row(&rows, "stiffness_scale (W rule E)", "E/10000"), "pile_wall_s");
    let w_base = val(row(&rows, "stiffness_scale (W rule E)", "E/1000"), "pile_wall_s");
    assert!(w_soft < w_base, "E/10000 {w_soft} s vs E/1000 {w_base} s");
}

#[test]
fn bad_options_exit_2_naming_them() {
    for (args, needle) in [
        (
            vec!["accuracy", "--quick", "--seeds", "2", "--out", "/tmp/x"],
            "--seeds",
        ),
        (
            vec!["accuracy", "--quick", "--workers", "0", "--out", "/tmp/x"],
            "--workers",
        ),
    ] {
        let out = bin().args(&args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// The committed full report prices every shortcut the `default` preset (the explorer's
/// scene) takes: the explorer shows these lines.
#[test]
fn the_committed_report_prices_every_shortcut_of_the_default_scene() {
    let csv = include_str!("../ui/assets/accuracy.csv");
    let scene = spreadscope::scene::presets::default_scene();
    let lines = spreadscope::verify::accuracy::shortcut_costs(&scene, csv);
    for needle in [
        "stiffness E/1000",
        "CF modulus capped",
        "Δt = 0.25",
        "fibre elements spaced D_f",
        "periodic width",
        "active region",
    ] {
        let line = lines
            .iter()
            .find(|l| l.starts_with(needle) || l.contains(needle))
            .unwrap_or_else(|| panic!("no line for {needle}: {lines:#?}"));
        assert!(!line.contains("not priced"), "{line}");
        assert!(
            line.contains("packing density") || line.contains("restitution"),
            "{line}"
        );
    }
}

/// At the paper's width there is no width shortcut: `study` (0.5 mm) lists none, while
/// `default` (0.21 mm) lists it.
#[test]
fn no_width_shortcut_is_listed_at_the_papers_width() {
    let csv = include_str!("../ui/assets/accuracy.csv");
    let study = spreadscope::scene::presets::preset("study").expect("study preset");
    assert_eq!(study.domain.width_mm, spreadscope::verify::accuracy::PAPER_WIDTH_MM);
    let lines = spreadscope::verify::accuracy::shortcut_costs(&study, csv);
    assert!(!lines.iter().any(|l| l.contains("periodic width")), "{lines:#?}");
    let default = spreadscope::verify::accuracy::shortcut_costs(&spreadscope::scene::presets::default_scene(), csv);
    assert!(
        default.iter().any(|l| l.starts_with("periodic width 0.21 mm")),
        "{default:#?}"
    );
}

/// A sweep's claims header lists the shortcuts of its cases' own scenes (`study` with its
/// active region turned on): an axis that turns the active region off removes that line, one that turns it on in some cases says which,
/// and a changed stiffness changes the stiffness line.
#[test]
fn a_sweeps_shortcuts_are_its_cases_own() {
    use spreadscope::study::{sweep_shortcuts, SweepDef};
    let csv = include_str!("../ui/assets/accuracy.csv");
    let mut study = spreadscope::scene::presets::preset("study").expect("study preset");
    assert!(
        !spreadscope::verify::accuracy::shortcut_costs(&study, csv)
            .iter()
            .any(|l| l.starts_with("active region")),
        "`study` integrates every body: no active-region line"
    );
    study.active_region.enabled = true;
    let def = |axes: &str, scene: &spreadscope::scene::Scene| {
        SweepDef::new("axes.toml", Some(axes), scene, &[], 2).expect("sweep definition")
    };
    let active = |lines: &[String]| {
        lines
            .iter()
            .filter(|l| l.starts_with("active region"))
            .cloned()
            .collect::<Vec<_>>()
    };
    let plain = sweep_shortcuts(&def("[axes]\n\"roller.speed_mm_s\" = [50, 150]\n", &study), csv).expect("lines");
    assert_eq!(
        plain,
        spreadscope::verify::accuracy::shortcut_costs(&study, csv),
        "no axis touches a shortcut"
    );
    let off = sweep_shortcuts(&def("[axes]\n\"active_region.enabled\" = [false]\n", &study), csv).expect("lines");
    assert!(active(&off).is_empty(), "{off:#?}");
    assert_eq!(
        off.len() + 1,
        plain.len(),
        "only the active region's line goes: {off:#?}"
    );
    let both =
        sweep_shortcuts(&def("[axes]\n\"active_region.enabled\" = [true, false]\n", &study), csv).expect("lines");
    let line = active(&both);
    assert_eq!(line.len(), 1, "{both:#?}");
    assert!(line[0].ends_with("— only in 1 of 2 cases: enabled-true"), "{}", line[0]);
    let mut stiff = study.clone();
    stiff.physics.stiffness_scale = 100.0;
    let e100 = sweep_shortcuts(&def("[axes]\n\"roller.speed_mm_s\" = [50, 150]\n", &stiff), csv).expect("lines");
    assert!(e100.iter().any(|l| l.starts_with("stiffness E/100 ")), "{e100:#?}");
    assert!(!e100.iter().any(|l| l.starts_with("stiffness E/1000")), "{e100:#?}");
}

//! `spreadscope sweep` (INTERFACE.md): a 2 × 2 sweep (2 cases, 2 seeds) on a scene small
//! enough for CI — shared piles, resuming after a stop, refusing a changed definition, the
//! tables — and its bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spreadscope"))
}

mod common;
use common::TINY;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spreadscope-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sweep_file(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).expect("dir");
    let f = dir.join("patterns.toml");
    std::fs::write(&f, "[axes]\n\"roller.pattern\" = [\"forward\", \"counter\"]\n").expect("write");
    f
}

/// Adds TINY's `--set`s.
fn tiny(c: &mut Command) -> &mut Command {
    for s in TINY {
        c.args(["--set", s]);
    }
    c
}

/// `run --preset quick` on TINY from `pile` with `sets`, 1 thread, into `out`: its summary.
fn run_alone(pile: &Path, sets: &[String], out: &Path) -> serde_json::Value {
    let mut c = bin();
    tiny(c.args(["run", "--preset", "quick"]));
    for s in sets {
        c.args(["--set", s]);
    }
    let r = c
        .arg("--from-state")
        .arg(pile)
        .args(["--threads", "1", "--out"])
        .arg(out)
        .output()
        .expect("runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    read_json(out.join("summary.json"))
}

fn sweep_seeds(file: &Path, out: &Path, seeds: &str, extra: &[&str]) -> std::process::Output {
    sweep_command(file, out, seeds, extra).output().expect("runs")
}

fn sweep_command(file: &Path, out: &Path, seeds: &str, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args([
        "sweep",
        file.to_str().expect("utf-8"),
        "--preset",
        "quick",
        "--seeds",
        seeds,
        "--workers",
        "1",
    ]);
    tiny(&mut c);
    c.args(["--out", out.to_str().expect("utf-8")]);
    c.args(extra);
    c
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    sweep_seeds(file, out, "2", extra)
}

/// cases.csv without the wall-clock columns (they differ run to run).
fn without_wall_clock(csv: &str) -> Vec<Vec<String>> {
    let rows: Vec<Vec<String>> = csv
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let keep: Vec<bool> = rows[0]
        .iter()
        .map(|h| !(h == "wall_s" || h == "element_steps_per_s" || h.starts_with("time_breakdown_s")))
        .collect();
    rows.iter()
        .map(|r| {
            r.iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(v, _)| v.clone())
                .collect()
        })
        .collect()
}

#[test]
fn a_two_by_two_sweep_shares_piles_resumes_and_refuses_a_changed_definition() {
    let work = tmp("2x2");
    let file = sweep_file(&work);
    let full = work.join("full");
    let out = sweep(&file, &full, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = String::from_utf8_lossy(&out.stderr);
    // Off a terminal: one line per finished case.
    // (Heartbeat lines, `[  10.0 s] …`, come too on a loaded machine.)
    assert_eq!(
        log.lines().filter(|l| l.starts_with('[') && l.contains("/4] ")).count(),
        4,
        "{log}"
    );

    // The two cases of a seed start from that seed's pile: the pile run alone through
    // `run --from-state` gives the sweep's case, bit for bit.
    let pile = full.join("piles").join("seed_1.state");
    assert!(pile.exists() && full.join("piles").join("seed_2.state").exists());
    let again = work.join("again");
    let lone = run_alone(&pile, &["roller.pattern=counter".into()], &again);
    let case = read_json(
        full.join("cases")
            .join("pattern-counter")
            .join("seed_1")
            .join("summary.json"),
    );
    for k in [
        "packing_density",
        "coordination_number_mean",
        "steps",
        "removed_mass_mg",
    ] {
        assert_eq!(lone[k], case[k], "{k}");
    }
    // Different patterns on one pile give different beds.
    let fwd = read_json(
        full.join("cases")
            .join("pattern-forward")
            .join("seed_1")
            .join("summary.json"),
    );
    assert_ne!(fwd["packing_density"], case["packing_density"]);
    // Provenance: both cases name the pile and its hash, which is the file's.
    let hash = spreadscope::spread::state::sha256_hex(&std::fs::read(&pile).expect("pile"));
    for s in [&fwd, &case, &lone] {
        assert_eq!(s["from_state_sha256"], serde_json::json!(hash));
        assert!(s["command"].as_str().is_some_and(|c| !c.is_empty()));
        assert!(s["sets"].as_array().is_some_and(|v| v
            .iter()
            .any(|x| x == "roller.pattern=counter" || x == "roller.pattern=forward")));
    }
    // The resolved scene a run writes runs again to the same result.
    let third = work.join("third");
    let r = bin()
        .arg("run")
        .arg(again.join("scene.toml"))
        .args(["--from-state", pile.to_str().expect("utf-8"), "--threads", "1", "--out"])
        .arg(&third)
        .output()
        .expect("runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let rerun = read_json(third.join("summary.json"));
    for k in [
        "packing_density",
        "coordination_number_mean",
        "steps",
        "removed_mass_mg",
    ] {
        assert_eq!(rerun[k], lone[k], "{k}");
    }

    // cases.csv: one row per case and seed; aggregate.csv: n = 2 per case.
    let cases = std::fs::read_to_string(full.join("cases.csv")).expect("cases.csv");
    assert_eq!(cases.lines().count(), 5, "{cases}");
    assert!(cases.starts_with("roller.pattern,seed,"));
    let agg = std::fs::read_to_string(full.join("aggregate.csv")).expect("aggregate.csv");
    let head: Vec<&str> = agg.lines().next().expect("header").split(',').collect();
    let n = head.iter().position(|h| *h == "n").expect("n column");
    let mean = head
        .iter()
        .position(|h| *h == "mean_packing_density")
        .expect("mean column");
    for line in agg.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[n], "2", "{line}");
        // The mean is the mean of that case's two rows in cases.csv.
        let table = without_wall_clock(&cases);
        let col = table[0].iter().position(|h| h == "packing_density").expect("column");
        let rho: Vec<f64> = table
            .iter()
            .skip(1)
            .filter(|r| r[0] == f[0])
            .map(|r| r[col].parse::<f64>().expect("number"))
            .collect();
        let want = 0.5 * (rho[0] + rho[1]);
        let got: f64 = f[mean].parse().expect("number");
        assert!((got - want).abs() <= 1e-15 * want.abs().max(1.0), "{got} vs {want}");
    }
    let claims = std::fs::read_to_string(full.join("claims.md")).expect("claims.md");
    assert!(claims.contains("forward > counter"), "{claims}");
    // The header says what the sweep changes in the scene its description names.
    assert!(
        claims.contains("; changed by the sweep: ") && claims.contains("axis roller.pattern = forward, counter"),
        "{claims}"
    );
    assert!(full.join("sweep.png").exists());

    // Stopped after its first case and run again: the same cases.csv.
    let part = work.join("part");
    let out = sweep(&file, &part, &["--stop-after", "1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_dir(part.join("cases")).expect("cases").count(), 1);
    let out = sweep(&file, &part, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains("(done before)"), "{log}");
    let resumed = std::fs::read_to_string(part.join("cases.csv")).expect("cases.csv");
    assert_eq!(without_wall_clock(&resumed), without_wall_clock(&cases));

    // Run in stages with --only: one pattern first (its claims say what is not run yet),
    // then the rest; the same cases.csv as the sweep run at once.
    let staged = work.join("staged");
    let out = sweep(&file, &staged, &["--only", "roller.pattern=counter"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let names: Vec<String> = std::fs::read_dir(staged.join("cases"))
        .expect("cases")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["pattern-counter".to_string()]);
    let claims = std::fs::read_to_string(staged.join("claims.md")).expect("claims.md");
    assert!(
        claims.contains("not run yet: 2 of 4 runs") && claims.contains("pattern-forward, seed 1, 2"),
        "{claims}"
    );
    // The other pattern's runs imported from the full sweep's cases.csv: not run here, the
    // same table, nothing left to run; an import whose pile facts or shared results differ
    // is refused.
    let full_csv = full.join("cases.csv");
    let import = full_csv.to_str().expect("utf-8");
    // With nothing left to run, no pile is made (and none is there to be found).
    std::fs::remove_dir_all(staged.join("piles")).expect("piles");
    let out = sweep(&file, &staged, &["--import", import]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains("4 runs imported (not run here)"), "{log}");
    assert!(!log.contains("pile of seed"), "{log}");
    assert_eq!(std::fs::read_dir(staged.join("piles")).expect("piles").count(), 0);
    let imported = std::fs::read_to_string(staged.join("cases.csv")).expect("cases.csv");
    assert_eq!(without_wall_clock(&imported), without_wall_clock(&cases));
    let claims = std::fs::read_to_string(staged.join("claims.md")).expect("claims.md");
    assert!(
        !claims.contains("not run yet")
            && claims.contains(&format!(
                "imported from `{import}`: 2 runs added, 2 rows this directory ran too, reproduced to the bit;"
            ))
            && claims.contains("is this sweep's"),
        "{claims}"
    );
    assert_eq!(std::fs::read_dir(staged.join("cases")).expect("cases").count(), 1);
    let table: Vec<Vec<String>> = cases
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    for (key, pattern, why) in [
        ("packing_density", "counter", "not the same sweep or engine"),
        ("generated.mass_mg", "forward", "another pile or scene"),
    ] {
        let col = table[0].iter().position(|h| h == key).expect("column");
        let mut t = table.clone();
        let row = t.iter_mut().find(|r| r[0] == pattern && r[1] == "1").expect("row");
        row[col] = format!("{}", row[col].parse::<f64>().expect("number") * (1.0 + 1e-12));
        let bad = work.join(format!("bad-{key}.csv"));
        let text: Vec<String> = t.iter().map(|r| r.join(",")).collect();
        std::fs::write(&bad, text.join("\n") + "\n").expect("write");
        let out = sweep(&file, &staged, &["--import", bad.to_str().expect("utf-8")]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{key}: {err}");
        assert!(
            err.contains("--import") && err.contains(&format!("`{key}`")) && err.contains(why),
            "{err}"
        );
    }
    // A case that failed here and has a result in the file: one of the two is from another
    // build; refused, naming the case and the file to delete.
    let failed = staged.join("cases").join("pattern-forward").join("seed_2.failed");
    std::fs::create_dir_all(failed.parent().expect("parent")).expect("dir");
    std::fs::write(&failed, "blow-up\n").expect("write");
    let out = sweep(&file, &staged, &["--import", import]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("pattern-forward seed 2 has a result there but failed here") && err.contains("seed_2.failed"),
        "{err}"
    );
    std::fs::remove_dir_all(failed.parent().expect("parent")).expect("remove");
    // A cases.csv beside another sweep's definition is refused before anything runs.
    let other = work.join("other");
    std::fs::create_dir_all(&other).expect("dir");
    std::fs::copy(&full_csv, other.join("cases.csv")).expect("copy");
    let json = std::fs::read_to_string(full.join("sweep.json")).expect("sweep.json");
    assert!(json.contains("\"seeds\": 2"), "{json}");
    std::fs::write(other.join("sweep.json"), json.replace("\"seeds\": 2", "\"seeds\": 3")).expect("write");
    let out = sweep(
        &file,
        &staged,
        &["--import", other.join("cases.csv").to_str().expect("utf-8")],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--import") && err.contains("another sweep's table: --seeds was 3, now 2"),
        "{err}"
    );
    // --stop-after 0 runs nothing and writes the tables of what is finished here.
    let out = sweep(&file, &staged, &["--stop-after", "0"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let claims = std::fs::read_to_string(staged.join("claims.md")).expect("claims.md");
    assert!(claims.contains("not run yet: 2 of 4 runs"), "{claims}");
    assert_eq!(std::fs::read_dir(staged.join("cases")).expect("cases").count(), 1);
    let out = sweep(&file, &staged, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let staged_cases = std::fs::read_to_string(staged.join("cases.csv")).expect("cases.csv");
    assert_eq!(without_wall_clock(&staged_cases), without_wall_clock(&cases));
    let claims = std::fs::read_to_string(staged.join("claims.md")).expect("claims.md");
    assert!(!claims.contains("not run yet"), "{claims}");
    assert!(
        claims.contains("- measure judged: relative packing density ρ_d over the bed area (`packing_density`)"),
        "{claims}"
    );
    // Another measure of the bed: its own claims and figure beside the default ones, which
    // stay as they were.
    let out = sweep(
        &file,
        &staged,
        &["--stop-after", "0", "--metric", "packing_density_by_half.rear"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rear = std::fs::read_to_string(staged.join("claims_packing_density_by_half_rear.md")).expect("rear claims");
    assert!(
        rear.contains("- measure judged: ρ_d over the half of the bed area the roller crossed first (`packing_density_by_half.rear`)"),
        "{rear}"
    );
    assert!(staged.join("sweep_packing_density_by_half_rear.png").exists());
    let tables = |c: &str| c[c.find("\nTest:").expect("the tables")..].to_string();
    let again = std::fs::read_to_string(staged.join("claims.md")).expect("claims.md");
    assert_eq!(tables(&again), tables(&claims));
    // (A sweep without a v axis names its one row by the patterns alone.)
    assert!(
        claims.contains("| forward > counter | ρ_d(forward) − ρ_d(counter) |"),
        "{claims}"
    );

    // A changed definition into the same directory: refused, naming what changed.
    let out = sweep_seeds(&file, &part, "3", &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--seeds was 2, now 3"), "{err}");
    let _ = std::fs::remove_dir_all(&work);
}

/// Forward and counter at |ω| = 0 are one run (`Scene::physics`): the sweep runs forward's
/// and writes counter's summary from it, naming the run. The rule held to the bit: counter at
/// rest run alone from the same pile gives every result of that summary; counter turning is
/// run, and differs.
#[test]
fn the_patterns_at_rest_share_one_run_equal_to_each_alone() {
    let work = tmp("shared");
    std::fs::create_dir_all(&work).expect("dir");
    let file = work.join("rest.toml");
    std::fs::write(
        &file,
        "[axes]\n\"roller.pattern\" = [\"forward\", \"counter\"]\n\"roller.omega_rad_s\" = [0.0, 6.0]\n",
    )
    .expect("write");
    let out_dir = work.join("out");
    let out = sweep_seeds(&file, &out_dir, "1", &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let cases_dir = out_dir.join("cases");
    let mut names: Vec<String> = std::fs::read_dir(&cases_dir)
        .expect("cases")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 4, "{names:?}");
    let name = |pattern: &str, rest: bool| -> String {
        names
            .iter()
            .find(|n| n.contains(pattern) && n.contains("omega_rad_s-6") != rest)
            .expect("case")
            .clone()
    };
    let (fwd_rest, ctr_rest, ctr_turning) = (name("forward", true), name("counter", true), name("counter", false));
    // Three runs, one shared case, each named in the log.
    let ran = err
        .lines()
        .filter(|l| l.starts_with('[') && l.contains("/4] ") && l.ends_with(" s)"))
        .count();
    assert_eq!(ran, 3, "{err}");
    assert!(
        err.contains(&format!("{ctr_rest} seed 1: ρ_d"))
            && err.contains(&format!("(the run of {fwd_rest}: the same physics)")),
        "{err}"
    );
    // Written as soon as its run is done: the line comes before the next run's.
    let at = |needle: &str| err.find(needle).unwrap_or_else(|| panic!("{needle}: {err}"));
    let turning_line = at(&format!("{} seed 1: ρ_d", name("forward", false)));
    assert!(at(&format!("{fwd_rest} seed 1: ρ_d")) < at("(the run of "), "{err}");
    assert!(at("(the run of ") < turning_line, "{err}");
    let shared = read_json(cases_dir.join(&ctr_rest).join("seed_1").join("summary.json"));
    assert_eq!(shared["same_run_as"], format!("cases/{fwd_rest}/seed_1"));
    assert_eq!(shared["shared_run"], 1);
    assert_eq!(shared["pattern"], "counter");
    assert!(!cases_dir.join(&ctr_rest).join("seed_1").join("timeseries.csv").exists());

    // Counter at rest alone from the same pile: every result equal to the shared summary's.
    let pile = out_dir.join("piles").join("seed_1.state");
    let alone_dir = work.join("alone");
    let alone = run_alone(
        &pile,
        &["roller.pattern=counter".into(), "roller.omega_rad_s=0".into()],
        &alone_dir,
    );
    let provenance = [
        "wall_s",
        "element_steps_per_s",
        "time_breakdown_s",
        "command",
        "sets",
        "same_run_as",
        "shared_run",
    ];
    let alone_map = alone.as_object().expect("object");
    let mut compared = 0;
    for (k, v) in shared.as_object().expect("object") {
        if provenance.contains(&k.as_str()) {
            continue;
        }
        assert_eq!(alone_map.get(k), Some(v), "{k}");
        compared += 1;
    }
    assert!(compared > 30, "{compared} keys compared");
    assert!(alone["packing_density"].as_f64().is_some_and(f64::is_finite));
    // Turning, counter is its own run, and another bed.
    let turning = read_json(cases_dir.join(&ctr_turning).join("seed_1").join("summary.json"));
    assert!(turning.get("same_run_as").is_none());
    assert_ne!(turning["packing_density"], shared["packing_density"]);

    // The tables: four rows, `shared_run` 1 on counter at rest only, and the runtime line
    // counts three runs and the shared case.
    let csv = std::fs::read_to_string(out_dir.join("cases.csv")).expect("cases.csv");
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5, "{csv}");
    let col = rows[0]
        .iter()
        .position(|h| *h == "shared_run")
        .expect("shared_run column");
    let flagged: Vec<usize> = (1..rows.len()).filter(|&i| rows[i][col] == "1").collect();
    assert_eq!(flagged.len(), 1, "{csv}");
    assert!(rows[flagged[0]].contains(&"counter"), "{csv}");
    let claims = std::fs::read_to_string(out_dir.join("claims.md")).expect("claims.md");
    assert!(
        claims.contains("summed over 3 runs") && claims.contains("1 case shared another case's run"),
        "{claims}"
    );
    // A re-run finds all four done and runs nothing.
    let again = sweep_seeds(&file, &out_dir, "1", &[]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{err}");
    assert_eq!(err.matches("(done before)").count(), 4, "{err}");
    // Counter's cases alone (`--only`), its case at rest gone: it shares forward's finished
    // run (outside the selection) again, and nothing runs.
    std::fs::remove_dir_all(cases_dir.join(&ctr_rest)).expect("remove");
    let only = sweep_seeds(&file, &out_dir, "1", &["--only", "roller.pattern=counter"]);
    let err = String::from_utf8_lossy(&only.stderr);
    assert!(only.status.success(), "{err}");
    assert!(
        err.contains(&format!("(the run of {fwd_rest}: the same physics)")),
        "{err}"
    );
    assert_eq!(err.matches("(done before)").count(), 1, "{err}");
    assert_eq!(
        read_json(cases_dir.join(&ctr_rest).join("seed_1").join("summary.json"))["packing_density"],
        shared["packing_density"]
    );
    // A run that fails fails its sharers too: each gets a `.failed` naming the run, and a
    // re-run reports both as failed before.
    let failing = work.join("failing");
    let watchdog = ["--set", "physics.max_overlap_fraction=0.0001"];
    let out = sweep_seeds(&file, &failing, "1", &watchdog);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let note = std::fs::read_to_string(failing.join("cases").join(&ctr_rest).join("seed_1.failed")).expect(".failed");
    assert!(
        note.contains(&format!("its run is {fwd_rest}'s, which failed")),
        "{note}"
    );
    assert_eq!(err.matches("FAILED").count(), 4, "{err}");
    let again = sweep_seeds(&file, &failing, "1", &watchdog);
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("FAILED").count(), 4, "{err}");
    assert!(err.contains("which failed") && err.contains("(before)"), "{err}");
    let _ = std::fs::remove_dir_all(&work);
}

/// A case whose run fails (here: the overlap watchdog set far below any real overlap) is
/// recorded as `.failed` and the sweep goes on; it exits 1 naming it, the tables leave it
/// out, and a re-run skips it.
#[test]
fn a_failed_case_is_recorded_and_the_sweep_goes_on() {
    let work = tmp("fail");
    std::fs::create_dir_all(&work).expect("dir");
    let file = work.join("watchdog.toml");
    std::fs::write(&file, "[axes]\n\"physics.max_overlap_fraction\" = [1.0, 0.0001]\n").expect("write");
    let out_dir = work.join("out");
    let run = || sweep_seeds(&file, &out_dir, "1", &[]);
    let out = run();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("FAILED") && err.contains("max_overlap_fraction-0.0001"),
        "{err}"
    );
    let failed = out_dir
        .join("cases")
        .join("max_overlap_fraction-0.0001")
        .join("seed_1.failed");
    assert!(failed.exists(), "{err}");
    let cases = std::fs::read_to_string(out_dir.join("cases.csv")).expect("cases.csv");
    assert_eq!(cases.lines().count(), 2, "{cases}");
    let claims = std::fs::read_to_string(out_dir.join("claims.md")).expect("claims.md");
    assert!(claims.contains("runs that failed"), "{claims}");
    let again = run();
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{err}");
    assert!(err.contains("(before; delete"), "{err}");
    let _ = std::fs::remove_dir_all(&work);
}

#[test]
fn bad_sweep_input_exits_2_naming_it() {
    let work = tmp("bad");
    std::fs::create_dir_all(&work).expect("dir");
    let write = |name: &str, text: &str| -> String {
        let p = work.join(name);
        std::fs::write(&p, text).expect("write");
        p.to_str().expect("utf-8").to_string()
    };
    let not_a_field = write("nofield.toml", "[axes]\n\"roller.colour\" = [1, 2]\n");
    let empty = write("empty.toml", "[axes]\n\"roller.speed_mm_s\" = []\n");
    let bad_value = write(
        "badvalue.toml",
        "[axes]\n\"roller.pattern\" = [\"forward\", \"sideways\"]\n",
    );
    let no_axes = write("noaxes.toml", "[cases]\nx = 1\n");
    let out = work.join("out");
    let o = out.to_str().expect("utf-8");
    for (args, needle) in [
        (vec!["sweep", "fig9", "--out", o], "fig9"),
        (
            vec!["sweep", "fig3", "--import", "/nonexistent/cases.csv", "--out", o],
            "--import",
        ),
        (vec!["sweep", not_a_field.as_str(), "--out", o], "roller.colour"),
        (vec!["sweep", empty.as_str(), "--out", o], "empty"),
        (vec!["sweep", bad_value.as_str(), "--out", o], "roller.pattern"),
        (vec!["sweep", no_axes.as_str(), "--out", o], "cases"),
        (vec!["sweep", "fig3", "--seeds", "0", "--out", o], "--seeds"),
        (vec!["sweep", "fig3", "--workers", "0", "--out", o], "--workers"),
        (
            vec!["sweep", "fig3", "--metric", "roughness_um", "--out", o],
            "--metric",
        ),
        (
            vec!["sweep", "fig3", "--only", "roller.gap_um=100", "--out", o],
            "--only",
        ),
        (
            vec!["sweep", "fig3", "--only", "roller.speed_mm_s=90", "--out", o],
            "values: 50, 75",
        ),
        (
            vec!["sweep", "fig3", "--only", "roller.pattern", "--out", o],
            "PATH=VALUE",
        ),
    ] {
        let r = bin().args(&args).output().expect("runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out.exists(), "a refused sweep made its directory");
    let _ = std::fs::remove_dir_all(&work);
}

/// Off a terminal (the test's pipe), `run` prints a thermo-like line every 1 % of the work
/// (or ~10 s), and a sweep and a figure a heartbeat with the share of runs done every
/// interval, the runs in flight counted by their share.
#[test]
fn off_a_terminal_run_and_sweep_print_log_lines() {
    let dir = tmp("loglines");
    let out = tiny(bin().args(["run", "--preset", "quick", "--threads", "1"]))
        .args(["--out", dir.join("run").to_str().expect("utf-8")])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("% ETA")).collect();
    // (This run takes ~20 chunks of 2 000 steps, each over 1 % of the work: a line each.)
    assert!(lines.len() >= 15, "{} lines:\n{err}", lines.len());
    for l in &lines {
        assert!(
            l.contains(" t=") && l.contains("roller x=") && l.contains("element-steps/s"),
            "{l}"
        );
    }
    assert!(
        lines.iter().any(|l| l.contains("settling")) && lines.iter().any(|l| l.contains("spreading")),
        "{err}"
    );
    assert!(lines.last().expect("a line").contains("100.0 %"), "{err}");

    let file = sweep_file(&dir);
    let out = sweep_command(&file, &dir.join("sweep"), "1", &[])
        .env("SPREADSCOPE_LOG_INTERVAL_S", "0.1")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    moves_before_the_first_run_ends(&err, "sweep patterns: cases running", "[1/2]", 2);

    let mut c = bin();
    tiny(c.args(["figure", "fig4", "--preset", "quick", "--workers", "1"]));
    let out = c
        .arg("--out")
        .arg(dir.join("fig4"))
        .env("SPREADSCOPE_LOG_INTERVAL_S", "0.1")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    moves_before_the_first_run_ends(&err, "figure fig4: runs going", "[1/3]", 3);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The heartbeat lines `label` count the runs in flight by their share done: with one worker
/// one says more than 0 % and none more than one run's share (of `runs`) before the
/// line `first` of the first run ending. (Each tiny run takes ~20 chunks of steps and over a
/// second here; a line every 0.1 s.)
fn moves_before_the_first_run_ends(err: &str, label: &str, first: &str, runs: usize) {
    let before: Vec<f64> = err
        .lines()
        .take_while(|l| !l.starts_with(first))
        .filter(|l| l.contains("% ETA") && l.contains(label))
        .filter_map(|l| l.split(']').nth(1)?.split('%').next()?.trim().parse().ok())
        .collect();
    assert!(
        before.iter().any(|&p| p > 0.0) && before.iter().all(|&p| p <= 100.0 / runs as f64),
        "{before:?}\n{err}"
    );
}

/// Runs `figure WHICH` on TINY from `pile` (or generating one) into `out`.
fn figure(which: &str, pile: Option<&Path>, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut c = bin();
    tiny(c.args(["figure", which, "--preset", "quick", "--workers", "2"]));
    if let Some(p) = pile {
        c.arg("--state").arg(p);
    }
    c.arg("--out").arg(out).args(extra).output().expect("runs")
}

fn read_json(p: PathBuf) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).expect("json")
}

/// fig4 settles one pile, runs the three patterns from it, and each run is `run
/// --from-state` of that pile with the pattern set, bit for bit; the table has their rows.
#[test]
fn figure_fig4_runs_the_three_patterns_on_one_pile_as_run_does() {
    let work = tmp("fig4");
    let out = work.join("fig4");
    let o = figure("fig4", None, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pile = out.join("pile.state");
    assert!(out.join("fig4.png").exists() && pile.exists());
    let table = std::fs::read_to_string(out.join("figure.csv")).expect("figure.csv");
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 4, "{table}");
    assert!(rows[0].starts_with("run,pattern,omega_pi,") && rows[0].contains("packing_density"));
    let col = rows[0].split(',').position(|h| h == "packing_density").expect("column");
    let w = 2.4 * std::f64::consts::PI;
    for (label, pattern, omega) in [
        ("forward_2.4pi", "forward", w),
        ("counter_2.4pi", "counter", w),
        ("none", "none", 0.0),
    ] {
        let sets = [
            format!("roller.pattern={pattern}"),
            format!("roller.omega_rad_s={omega}"),
        ];
        let lone = run_alone(&pile, &sets, &work.join(label));
        let fig = read_json(out.join("runs").join(label).join("summary.json"));
        for k in ["packing_density", "roughness_um", "steps", "coordination_number_mean"] {
            assert_eq!(lone[k], fig[k], "{label} {k}");
        }
        let row = rows.iter().find(|r| r.starts_with(&format!("{label},"))).expect("row");
        let rho: f64 = row.split(',').nth(col).expect("cell").parse().expect("number");
        assert_eq!(Some(rho), lone["packing_density"].as_f64(), "{label}");
    }
    let _ = std::fs::remove_dir_all(&work);
}

/// fig7 runs |ω| = 0 once and 0.8π … 4.8π for both patterns from the given pile, and
/// writes the profiles (each |ω| its own line), the distributions and their numbers.
#[test]
fn figure_fig7_runs_every_omega_from_the_given_pile() {
    let work = tmp("fig7");
    let first = work.join("fig4");
    let o = figure("fig4", None, &first, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = work.join("fig7");
    let o = figure("fig7", Some(&first.join("pile.state")), &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["fig7b1.png", "fig7b2.png", "fig7c1.png", "fig7c2.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let table = std::fs::read_to_string(out.join("figure.csv")).expect("figure.csv");
    assert_eq!(table.lines().count(), 14, "{table}");
    let profiles = std::fs::read_to_string(out.join("fig7_profiles.csv")).expect("profiles");
    let runs: std::collections::BTreeSet<&str> = profiles.lines().skip(1).filter_map(|l| l.split(',').next()).collect();
    assert_eq!(runs.len(), 13, "{profiles}");
    // The pile is the one given: its hash is in every run's provenance.
    let s = read_json(out.join("runs").join("forward_4.8pi").join("summary.json"));
    let f = read_json(first.join("runs").join("none").join("summary.json"));
    assert_eq!(s["from_state_sha256"], f["from_state_sha256"]);
    assert!((s["omega_y_rad_s"].as_f64().expect("ω") - 4.8 * std::f64::consts::PI).abs() < 1e-12);
    // The same pile and pattern: fig7's |ω| = 0 run is fig4's `none`, bit for bit.
    let z = read_json(out.join("runs").join("none").join("summary.json"));
    assert_eq!(z["packing_density"], f["packing_density"]);
    let _ = std::fs::remove_dir_all(&work);
}

#[test]
fn bad_figure_input_exits_2_naming_it() {
    let work = tmp("figbad");
    for (args, needle) in [
        (vec!["fig5"], "fig4, fig6, fig7"),
        (vec!["fig4", "--workers", "0"], "--workers"),
        (vec!["fig4", "--size", "0x5"], "--size"),
        (vec!["fig4", "--set", "roller.nonsense=1"], "roller.nonsense"),
    ] {
        let o = figure(args[0], None, &work.join("x"), &args[1..]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let missing = work.join("no.state");
    let o = figure("fig4", Some(&missing), &work.join("y"), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&work);
}

/// fig6 (on the renderer: lavapipe in CI): the three gap views side by side at one roller
/// position, each different, and the coordination and mass-flow overlays.
#[test]
fn figure_fig6_draws_three_gap_views_and_the_overlays() {
    let work = tmp("fig6");
    let out = work.join("fig6");
    let o = figure("fig6", None, &out, &["--size", "320x240"]);
    let log = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(log.contains("force networks at roller x = "), "{log}");
    for f in ["fig6b.png", "fig6c.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let img = image::open(out.join("fig6a.png")).expect("fig6a.png").to_rgb8();
    assert_eq!(img.width(), 3 * 320);
    assert!(img.height() > 240);
    let img = &img;
    let panel = |k: u32| -> Vec<u8> {
        (img.height() - 240..img.height())
            .flat_map(|y| (0..320).flat_map(move |x| img.get_pixel(k * 320 + x, y).0))
            .collect()
    };
    let (a, b, c) = (panel(0), panel(1), panel(2));
    assert!(a != b && b != c && a != c, "the three patterns' views differ");
    let _ = std::fs::remove_dir_all(&work);
}

/// docs/sweeps/paired.py, the paired comparison of two sweeps' cases.csv that
/// docs/study.md quotes: per case and seed B − A, mean ± SE, the paired t and its p (Student
/// t, the same p as the claims' test), and the contrast mode. Skipped without python3.
#[test]
fn the_paired_comparison_script_pairs_cases_by_seed() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/sweeps/paired.py");
    if std::process::Command::new("python3").arg("--version").output().is_err() {
        eprintln!("python3 not found: skipped");
        return;
    }
    let dir = std::env::temp_dir().join(format!("spreadscope-paired-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let a = dir.join("a.csv");
    let b = dir.join("b.csv");
    std::fs::write(
        &a,
        "roller.pattern,seed,packing_density\nforward,1,0.30\nforward,2,0.32\nforward,3,0.31\ncounter,1,0.28\ncounter,2,0.29\ncounter,3,0.30\n",
    )
    .expect("write");
    // B: forward higher by 0.01, 0.02, 0.03 (mean 0.02, SD 0.01, t = 0.02/(0.01/√3) = 3.46,
    // two-sided p with 2 degrees of freedom 0.074); counter the same.
    std::fs::write(
        &b,
        "roller.pattern,seed,packing_density,active_region.enabled\nforward,1,0.31,false\nforward,2,0.34,false\nforward,3,0.34,false\ncounter,1,0.28,false\ncounter,2,0.29,false\ncounter,3,0.30,false\n",
    )
    .expect("write");
    let run = |extra: &[&str]| {
        let out = std::process::Command::new("python3")
            .arg(script)
            .arg(&a)
            .arg(&b)
            .args(extra)
            .output()
            .expect("python3");
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, text, err) = run(&["--where-b", "active_region.enabled=false"]);
    assert_eq!(code, Some(0), "{err}");
    let forward = text.lines().find(|l| l.contains("'forward'")).expect("forward row");
    assert!(
        forward.contains("+0.0200 ± 0.0058 (SE), SD 0.0100, n 3, t +3.46, p 0.074"),
        "{forward}"
    );
    let counter = text.lines().find(|l| l.contains("'counter'")).expect("counter row");
    assert!(
        counter.contains("+0.0000 ± 0.0000 (SE), SD 0.0000, n 3, t +0.00, p 1.000"),
        "{counter}"
    );
    // The contrast forward − counter: in A 0.02, 0.03, 0.01; in B 0.03, 0.05, 0.04.
    let (code, text, err) = run(&["--contrast", "roller.pattern=forward,counter"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(text.contains("(forward - counter): B - A: +0.0200 ± 0.0058"), "{text}");
    assert!(text.contains("(forward - counter) in A: +0.0200 ± 0.0058"), "{text}");
    assert!(text.contains("(forward - counter) in B: +0.0400 ± 0.0058"), "{text}");
    // Two rows on one case and seed (A given twice) are refused, not silently overwritten.
    let both = format!("{}+{}", a.display(), a.display());
    let out = std::process::Command::new("python3")
        .arg(script)
        .arg(&both)
        .arg(&b)
        .output()
        .expect("python3");
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("two rows for"));
    let _ = std::fs::remove_dir_all(&dir);
}

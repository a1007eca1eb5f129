//! The command line's contract (INTERFACE.md): exit codes and JSON shapes.

mod common;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spreadscope"))
}

#[test]
fn bench_settle_json_has_the_contract_keys() {
    let out = bin()
        .args([
            "bench",
            "settle",
            "--n",
            "500",
            "--steps",
            "50",
            "--threads",
            "1",
            "--json",
        ])
        .output()
        .expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for k in [
        "elements",
        "steps",
        "threads",
        "wall_s",
        "element_steps_per_s",
        "contacts_per_element",
        "centre_of_mass_z_m",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["elements"], 500);
    assert_eq!(v["threads"], 1);
    // The two halves, timed apart: 25 + 25 steps, their walls summing to the whole's.
    let (pour, dense) = (&v["phases"]["pour"], &v["phases"]["dense"]);
    for (name, h) in [("pour", pour), ("dense", dense)] {
        for k in ["steps", "wall_s", "element_steps_per_s", "contacts_per_element"] {
            assert!(h.get(k).is_some(), "phases.{name} misses {k}");
        }
        assert_eq!(h["steps"], 25, "{name}");
    }
    let halves = pour["wall_s"].as_f64().unwrap() + dense["wall_s"].as_f64().unwrap();
    let whole = v["wall_s"].as_f64().unwrap();
    assert!(
        (halves - whole).abs() <= 0.01 * whole + 1e-3,
        "{halves} against {whole}"
    );
    let rate = 500.0 * 25.0 / dense["wall_s"].as_f64().unwrap();
    assert!((dense["element_steps_per_s"].as_f64().unwrap() / rate - 1.0).abs() < 1e-9);
}

/// `bench spread --json` (INTERFACE.md keys) on a scene small enough to settle in a second:
/// the pass is timed and its figures are consistent.
#[test]
fn bench_spread_json_has_the_contract_keys() {
    let mut c = bin();
    c.args([
        "bench",
        "spread",
        "--preset",
        "quick",
        "--ms",
        "2",
        "--threads",
        "1",
        "--json",
    ]);
    // The tiny scene's geometry (its step and speed settings left at quick's).
    for s in &common::TINY[..6] {
        c.args(["--set", s]);
    }
    let out = c.output().expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    for k in [
        "elements",
        "steps",
        "threads",
        "wall_s",
        "simulated_ms",
        "sim_ms_per_wall_s",
        "element_steps_per_s",
        "contacts_per_element",
        "timings",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    let f = |k: &str| v[k].as_f64().expect("number");
    assert!((f("simulated_ms") - 2.0).abs() < 0.01, "{v}");
    assert!((f("sim_ms_per_wall_s") - f("simulated_ms") / f("wall_s")).abs() <= 1e-9 * f("sim_ms_per_wall_s"));
    let t = &v["timings"];
    let parts: f64 = [
        "neighbour_builds_s",
        "contact_forces_s",
        "integration_s",
        "measurements_and_rest_s",
    ]
    .iter()
    .map(|k| t[*k].as_f64().expect("number"))
    .sum();
    assert!((parts - f("wall_s")).abs() <= 1e-6 * f("wall_s").max(1e-3), "{v}");
    let m = t["measurements_s"].as_f64().expect("number");
    assert!(
        m > 0.0 && m <= t["measurements_and_rest_s"].as_f64().unwrap() + 1e-9,
        "{v}"
    );
    assert!(
        (t["measurements_fraction"].as_f64().unwrap() - m / f("wall_s")).abs() < 1e-9,
        "{v}"
    );
    let bad = bin()
        .args(["bench", "spread", "--preset", "quick", "--ms", "0"])
        .output()
        .expect("runs");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--ms"));
}

#[test]
fn bad_flags_exit_2_with_a_message_naming_them() {
    for (args, needle) in [
        (vec!["bench", "settle", "--n", "0", "--steps", "1"], "--n"),
        (
            vec!["bench", "settle", "--n", "10", "--steps", "1", "--threads", "0"],
            "--threads",
        ),
        (vec!["bench", "settle", "--n", "ten", "--steps", "1"], "--n"),
        (
            vec!["bench", "settle", "--n", "10", "--steps", "1", "--cohesion", "maybe"],
            "--cohesion",
        ),
        (vec!["validate", "--bogus"], "--bogus"),
        (vec!["explore", "--preset", "no-such-preset"], "no-such-preset"),
        (vec!["explore", "--preset", "quick", "--view", "sideways"], "--view"),
        (vec!["explore", "--preset", "quick", "--size", "0x540"], "--size"),
        (
            vec!["explore", "--preset", "quick", "--exit-after", "-1"],
            "--exit-after",
        ),
        (vec!["explore", "--preset", "quick", "--threads", "0"], "--threads"),
        (vec!["explore", "--compare", "forward"], "--compare"),
        (vec!["explore", "--sim-nice", "25"], "--sim-nice"),
        (
            vec!["figure", "fig4", "--state", "/no/such.state", "--out", "/tmp/x"],
            "--state",
        ),
        (vec!["render", "--state", "/no/such.state", "--out", "x.png"], "--state"),
        (vec!["explore", "--compare", "forward,sideways"], "--compare"),
        (
            vec!["render", "--preset", "quick", "--compare", "a,b,c", "--out", "x.png"],
            "--compare",
        ),
    ] {
        let out = bin().args(&args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// Bad values that used to start (or finish) a run: each is refused before any work, with
/// exit 2 and the field named, and no output directory is made.
#[test]
fn bad_values_are_refused_before_any_work() {
    let dir = std::env::temp_dir().join(format!("spreadscope-cli-refuse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").expect("file");
    let out_dir = dir.join("out");
    let (f, o) = (file.to_str().expect("utf-8"), out_dir.to_str().expect("utf-8"));
    for (args, needle) in [
        (vec!["run", "--preset", "quick", "--out", f], "--out"),
        (
            vec!["run", "--preset", "quick", "--set", "roller.gap_um=0", "--out", o],
            "roller.gap_um",
        ),
        (
            vec!["run", "--preset", "quick", "--set", "roller.gap_um=5", "--out", o],
            "roller.gap_um",
        ),
        (
            vec![
                "run",
                "--preset",
                "quick",
                "--set",
                "output.roi_x_min_mm=nan",
                "--out",
                o,
            ],
            "output.roi_x_min_mm",
        ),
        (
            vec!["run", "--preset", "quick", "--set", "roller.speed_mm_s=inf", "--out", o],
            "roller.speed_mm_s",
        ),
        (
            vec!["run", "--preset", "quick", "--set", "seed=1.5", "--out", o],
            "an integer",
        ),
        (vec!["validate", "--only", "no-such-case"], "--only"),
        (
            vec!["render", "--preset", "quick", "--out", o, "--size", "100000x100"],
            "--size",
        ),
        (
            vec![
                "render",
                "--preset",
                "quick",
                "--compare",
                "forward,counter",
                "--set",
                "roller.pattern=none",
                "--set",
                "roller.omega_rad_s=0",
                "--out",
                o,
            ],
            "roller.omega_rad_s",
        ),
    ] {
        let out = bin().args(&args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out_dir.exists(), "a refused run wrote its output directory");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scene file with a syntax or type error: the message names the file, line and column
/// and the field by its dotted path.
#[test]
fn scene_file_errors_name_file_line_and_dotted_path() {
    let quick = bin().args(["presets", "--show", "quick"]).output().expect("runs");
    let text = String::from_utf8(quick.stdout).expect("utf-8");
    let dir = std::env::temp_dir().join(format!("spreadscope-cli-toml-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let line_of = |needle: &str| text.lines().position(|l| l.starts_with(needle)).expect("line") + 1;
    for (from, to, field) in [
        ("seed = 1", "seed = nan", "`seed`"),
        ("speed_mm_s = 100.0", "speed_mm_s = = 100", "`roller.speed_mm_s`"),
        ("gap_um = 100.0", "gap_um = \"wide\"", "`roller.gap_um`"),
        ("gap_um = 100.0", "gap_um = 100.0\nsped = 3", "`roller.sped`"),
    ] {
        let line = line_of(from) + usize::from(field == "`roller.sped`");
        let bad = text.replacen(from, to, 1);
        let f = dir.join("bad.toml");
        std::fs::write(&f, &bad).expect("write");
        let out = bin()
            .args(["run"])
            .arg(&f)
            .args(["--out"])
            .arg(dir.join("out"))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains(field), "{to}: {err}");
        assert!(err.contains(&format!("bad.toml:{line}:")), "{to}: line {line}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn validate_json_rows_have_the_contract_keys() {
    let out = bin()
        .args(["validate", "--json", "--only", "hertz"])
        .output()
        .expect("runs");
    assert!(out.status.success());
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).expect("json");
    assert!(!rows.is_empty());
    for r in rows {
        for k in ["name", "measured", "expected", "rel_error", "tolerance", "pass"] {
            assert!(r.get(k).is_some(), "missing {k}");
        }
    }
}

#[test]
fn explorer_without_a_display_says_what_is_missing_and_exits_1() {
    // No argument at all is the explorer on the default scene (INTERFACE.md).
    for args in [vec![], vec!["explore", "--preset", "quick"]] {
        let out = bin()
            .args(&args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("DISPLAY"), "{args:?}: {err}");
        assert!(
            err.contains("spreadscope run") && err.contains("spreadscope render"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn a_blow_up_exits_1_naming_element_step_and_contact_after_the_dt_warning() {
    // Δt = 0.9 Δt_R warns; the watchdog's overlap limit, lowered to 0.001 of the radius,
    // stops the run at the first firm landing.
    let dir = std::env::temp_dir().join(format!("spreadscope-cli-blowup-{}", std::process::id()));
    let out = bin()
        .args(["run", "--preset", "quick", "--threads", "1", "--out"])
        .arg(&dir)
        .args([
            "--set",
            "physics.dt_fraction=0.9",
            "--set",
            "physics.max_overlap_fraction=0.001",
            // (Bodies pressed into a wall past the limit stop the run too, not removed.)
            "--set",
            "physics.on_wall_jam=stop",
        ])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("warning: physics.dt_fraction = 0.9"), "{err}");
    assert!(err.contains("numerical blow-up at step"), "{err}");
    assert!(err.contains("in contact with"), "{err}");
    assert!(err.contains("limit of 0.001"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("NaN"), "{err}");
    assert!(!dir.join("summary.json").exists(), "a stopped run wrote outputs");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_overlap_limit_exits_2_naming_the_field() {
    for v in ["0", "-1", "3", "nan"] {
        let out = bin()
            .args(["run", "--preset", "quick", "--out", "/nonexistent-spreadscope", "--set"])
            .arg(format!("physics.max_overlap_fraction={v}"))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{v}: {err}");
        assert!(err.contains("physics.max_overlap_fraction"), "{v}: {err}");
    }
}

#[test]
fn a_bad_jam_rule_exits_2_naming_the_field_and_its_values() {
    let out = bin()
        .args(["run", "--preset", "quick", "--out", "/nonexistent-spreadscope", "--set"])
        .arg("physics.on_wall_jam=sometimes")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("physics.on_wall_jam") && err.contains("remove") && err.contains("stop"),
        "{err}"
    );
}

#[test]
fn bad_time_step_settings_exit_2_naming_the_field() {
    let cases = [
        ("physics.time_step=adaptive", "physics.time_step"),
        ("physics.steps_per_contact=2", "physics.steps_per_contact"),
        ("physics.steps_per_contact=nan", "physics.steps_per_contact"),
        ("physics.impact_speed_m_s=-1", "physics.impact_speed_m_s"),
        ("physics.impact_speed_m_s=inf", "physics.impact_speed_m_s"),
    ];
    for (set, field) in cases {
        let out = bin()
            .args(["run", "--preset", "quick", "--out", "/nonexistent-spreadscope", "--set"])
            .arg(set)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(field), "{set}: {err}");
    }
    // A contact-time step needs a speed: a roller that neither moves nor turns gives none.
    let out = bin()
        .args(["bench", "spread", "--preset", "quick", "--ms", "0.01"])
        .args([
            "--set",
            "physics.time_step=contact_time",
            "--set",
            "roller.speed_mm_s=0",
        ])
        .args(["--set", "roller.omega_rad_s=0", "--set", "roller.pattern=none"])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("physics.impact_speed_m_s"), "{err}");
}

/// `physics.time_step = "contact_time"`: Δt is the shortest Hertz contact time of the
/// scene's pair classes at the impact speed over `steps_per_contact`, computed here again
/// from the `default` preset's fields with the textbook t_c = 2.868 (m*²/(R* E*² v))^{1/5}
/// (2.868 is rounded: 2e-4), and the Rayleigh rule is untouched.
#[test]
fn the_contact_time_step_is_the_shortest_pair_contact_time_over_its_steps() {
    let dt_of = |sets: &[&str]| -> f64 {
        let mut cmd = bin();
        cmd.args([
            "bench",
            "spread",
            "--preset",
            "default",
            "--from-state",
            "ui/assets/default_pile.json",
        ]);
        cmd.args(["--ms", "0.001", "--threads", "1", "--json"]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let out = cmd.current_dir(common::repo_dir()).output().expect("runs");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        v["dt_s"].as_f64().expect("dt_s")
    };
    // The default preset's values (`presets --show default`), SI.
    let (e_s, nu_s, rho_s) = (2.3e9 / 1000.0, 0.4, 1010.0);
    let (e_f, nu_f, rho_f) = (2.3e9 / 1000.0, 0.3, 1760.0); // capped at PA12's 2.3 GPa
    let (e_w, nu_w) = (210e9 / 1000.0, 0.3);
    let (r_s, r_f, len): (f64, f64, f64) = (15e-6, 5e-6, 40e-6);
    let v = 0.1 + 5e-3 * 7.539_822_368_615_503_5; // |v| + R|ω|
    let pi = std::f64::consts::PI;
    let m_s = rho_s * 4.0 / 3.0 * pi * r_s.powi(3);
    let m_f = rho_f * (pi * r_f * r_f * (len - 2.0 * r_f) + 4.0 / 3.0 * pi * r_f.powi(3));
    let inv = |e: f64, nu: f64| (1.0 - nu * nu) / e;
    let t_c = |m: f64, r: f64, e_star: f64| 2.868 * (m * m / (r * e_star * e_star * v)).powf(0.2);
    let pair = |(m1, r1, e1, n1): (f64, f64, f64, f64), (m2, r2, e2, n2): (f64, f64, f64, f64)| {
        t_c(
            m1 * m2 / (m1 + m2),
            r1 * r2 / (r1 + r2),
            1.0 / (inv(e1, n1) + inv(e2, n2)),
        )
    };
    let (s, f) = ((m_s, r_s, e_s, nu_s), (m_f, r_f, e_f, nu_f));
    let wall = |(m, r, e, n): (f64, f64, f64, f64)| t_c(m, r, 1.0 / (inv(e, n) + inv(e_w, nu_w)));
    let shortest = [pair(s, s), pair(s, f), pair(f, f), wall(s), wall(f)]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    for (n, extra) in [(20.0, None), (10.0, Some("physics.steps_per_contact=10"))] {
        let mut sets = vec!["physics.time_step=contact_time"];
        sets.extend(extra);
        let dt = dt_of(&sets);
        assert!(
            (dt / (shortest / n) - 1.0).abs() < 2e-4,
            "N = {n}: dt {dt} against {}",
            shortest / n
        );
    }
    // A given impact speed replaces the roller's: t_c ∝ v^{-1/5}.
    let dt = dt_of(&["physics.time_step=contact_time", "physics.impact_speed_m_s=1"]);
    let want = shortest / 20.0 * (v / 1.0f64).powf(0.2);
    assert!((dt / want - 1.0).abs() < 2e-4, "{dt} {want}");
    // Rayleigh: 0.25 of the CF elements' step (the smallest).
    let g_f = e_f / (2.0 * (1.0 + nu_f));
    let dt_r = pi * r_f / (0.1631 * nu_f + 0.8766) * (rho_f / g_f).sqrt();
    let dt = dt_of(&[]);
    assert!((dt / (0.25 * dt_r) - 1.0).abs() < 1e-12, "{dt} {}", 0.25 * dt_r);
}

//! Checkpoints and `run --resume`: a run killed (SIGKILL) at a random moment after its
//! first checkpoint and resumed, on another thread count, writes the uninterrupted run's
//! outputs byte for byte — the time series, contacts, u_x field, final state, VTK frames
//! and summary (wall-clock fields aside) — and a truncated or foreign checkpoint is refused
//! with exit 2, naming the file, with nothing in the directory touched.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_spreadscope");

/// `quick` (spheres and fibres) on a 0.4 mm domain: ~15 s on one core, settling (1 ms)
/// then the pass, samples every 0.02 ms, VTK frames every 0.5 ms.
const SCENE: [&str; 6] = [
    "domain.length_mm=0.4",
    "domain.bed_margin_mm=0.05",
    "powder.pile_length_mm=0.25",
    "powder.settle_max_time_ms=1",
    "output.interval_ms=0.2",
    "roller.speed_mm_s=150",
];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spreadscope-ckpt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_args(out: &Path, threads: usize, checkpoint: bool) -> Vec<String> {
    let mut a: Vec<String> = ["run", "--preset", "quick", "--vtk-interval-ms", "0.5", "--threads"]
        .map(String::from)
        .to_vec();
    a.push(threads.to_string());
    a.push("--out".into());
    a.push(out.display().to_string());
    for s in SCENE {
        a.push("--set".into());
        a.push(s.into());
    }
    if checkpoint {
        a.push("--checkpoint-interval-ms".into());
        a.push("0.3".into());
    }
    a
}

fn run_ok(args: &[String]) -> String {
    let o = Command::new(BIN).args(args).output().expect("spreadscope runs");
    assert!(
        o.status.success(),
        "{args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A pseudo-random delay in [lo, hi) ms, different at each test run (reported on failure).
fn random_ms(lo: u64, hi: u64) -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() as u64)
        .unwrap_or(0);
    lo + (nanos.wrapping_mul(6_364_136_223_846_793_005) >> 33) % (hi - lo)
}

/// Starts the run, waits for its first checkpoint and `delay_ms` more, and SIGKILLs it
/// (asserting it was still running: a finished run would not test the resumption).
fn run_and_kill(args: &[String], out: &Path, delay_ms: u64) {
    let log = std::fs::File::create(out.with_extension("log")).expect("log");
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("spreadscope starts");
    let t0 = Instant::now();
    let ckpt = out.join("checkpoint.state");
    while !ckpt.exists() {
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the run ended before its first checkpoint"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint after 300 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(delay_ms));
    assert!(
        child.try_wait().expect("wait").is_none(),
        "the run finished within {delay_ms} ms of its first checkpoint: nothing to resume"
    );
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    assert!(!out.join("summary.json").exists(), "a killed run wrote no summary");
}

/// summary.json without the fields that measure wall-clock time or record the commands.
fn summary_sans_wall(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let m = v.as_object_mut().expect("object");
    for k in [
        "wall_s",
        "element_steps_per_s",
        "time_breakdown_s",
        "command",
        "resumed",
    ] {
        m.remove(k);
    }
    v
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).expect("dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn assert_same_outputs(a: &Path, b: &Path, what: &str) {
    for f in [
        "timeseries.csv",
        "contacts.csv",
        "ux_field.csv",
        "final.state",
        "scene.toml",
    ] {
        let (x, y) = (std::fs::read(a.join(f)).expect(f), std::fs::read(b.join(f)).expect(f));
        assert!(x == y, "{what}: {f} differs from the uninterrupted run's");
    }
    let vtk_a: Vec<_> = files_under(&a.join("vtk"));
    let vtk_b: Vec<_> = files_under(&b.join("vtk"));
    assert_eq!(vtk_a.len(), vtk_b.len(), "{what}: VTK frame count");
    for (x, y) in vtk_a.iter().zip(&vtk_b) {
        assert_eq!(x.file_name(), y.file_name());
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{what}: {} differs",
            x.display()
        );
    }
    for pvd in ["particles.pvd", "contacts.pvd"] {
        assert!(
            std::fs::read(a.join(pvd)).unwrap() == std::fs::read(b.join(pvd)).unwrap(),
            "{what}: {pvd}"
        );
    }
    assert_eq!(summary_sans_wall(a), summary_sans_wall(b), "{what}: summary.json");
}

#[test]
fn a_killed_run_resumed_gives_the_uninterrupted_outputs_bit_for_bit() {
    let whole = tmp("whole");
    run_ok(&run_args(&whole, 1, false));
    // Killed while settling (just after the first checkpoint, on 1 thread) and resumed on
    // 2; killed in the pass (seconds later, on 2 threads) and resumed on 1.
    for (threads, resume_threads, delay) in [(1, 2, random_ms(0, 400)), (2, 1, random_ms(5000, 8000))] {
        let dir = tmp(&format!("killed-{threads}"));
        run_and_kill(&run_args(&dir, threads, true), &dir, delay);
        let log = run_ok(&[
            "run".into(),
            "--resume".into(),
            dir.display().to_string(),
            "--threads".into(),
            resume_threads.to_string(),
        ]);
        assert!(log.contains("resuming"), "{log}");
        let what = format!(
            "killed {delay} ms after the first checkpoint on {threads} thread(s), resumed on {resume_threads}: {}",
            log.lines().find(|l| l.starts_with("resuming")).unwrap_or("")
        );
        assert_same_outputs(&whole, &dir, &what);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        assert_eq!(
            s["resumed"].as_array().map(Vec::len),
            Some(1),
            "{what}: the resumption is recorded"
        );
        if threads == 2 {
            // export-vtk takes a checkpoint: the state it holds, with its own scene.
            let vtk = dir.join("exported");
            let o = Command::new(BIN)
                .args([
                    "export-vtk",
                    "--state",
                    &dir.join("checkpoint.state").display().to_string(),
                ])
                .args(["--out", &vtk.display().to_string()])
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let text = std::fs::read(vtk.join("vtk/particles_00000.vtp")).expect("a particles frame");
            let head = String::from_utf8_lossy(&text[..400.min(text.len())]).into_owned();
            assert!(head.contains("NumberOfPoints=\""), "{head}");
            let o = Command::new(BIN)
                .args(["export-vtk", "--preset", "quick", "--out", &vtk.display().to_string()])
                .args(["--state", &dir.join("checkpoint.state").display().to_string()])
                .output()
                .unwrap();
            assert_eq!(
                o.status.code(),
                Some(2),
                "a checkpoint with a preset: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        if threads == 1 {
            // A checkpoint that is not whole: refused by name, the directory untouched.
            let before: Vec<_> = files_under(&dir)
                .iter()
                .map(|p| (p.clone(), std::fs::read(p).unwrap()))
                .collect();
            let ckpt = dir.join("checkpoint.state");
            let bytes = std::fs::read(&ckpt).unwrap();
            for (name, content) in [
                ("truncated", bytes[..bytes.len() / 2].to_vec()),
                (
                    "not a spreadscope checkpoint",
                    std::fs::read(whole.join("final.state")).unwrap(),
                ),
            ] {
                std::fs::write(&ckpt, &content).unwrap();
                let o = Command::new(BIN)
                    .args(["run", "--resume", &dir.display().to_string()])
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&o.stderr);
                assert_eq!(o.status.code(), Some(2), "{name}: {err}");
                assert!(err.contains("checkpoint.state") && err.contains(name), "{name}: {err}");
                assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
                std::fs::write(&ckpt, &bytes).unwrap();
                let after: Vec<_> = files_under(&dir)
                    .iter()
                    .map(|p| (p.clone(), std::fs::read(p).unwrap()))
                    .collect();
                assert!(before == after, "{name}: the refused resumption changed the directory");
            }
        }
    }
}

#[test]
fn bad_checkpoint_flags_exit_2_naming_them() {
    let dir = tmp("flags");
    let interval = |v: &'static str| vec!["run", "--preset", "quick", "--out", "X", "--checkpoint-interval-ms", v];
    for (args, field) in [
        (interval("0"), "--checkpoint-interval-ms"),
        (interval("-1"), "--checkpoint-interval-ms"),
        (vec!["run", "--resume", "Y", "--preset", "quick"], "--resume"),
        (vec!["run", "--resume", "no-such-dir"], "no-such-dir"),
    ] {
        let _ = std::fs::create_dir_all(&dir);
        let o = Command::new(BIN).args(&args).current_dir(&dir).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(field), "{args:?} names {field}: {err}");
        assert!(!dir.join("X").exists(), "{args:?} wrote nothing");
    }
}

//! ParaView output (`run --vtk-interval-ms`, `export-vtk`) read back by VTK's own XML reader
//! (Debian `python3-vtk9` with `python3-numpy`, which `.ci/run` installs): point and cell
//! counts, array names, and positions and forces equal to what the simulation holds, to the
//! bit (Float64 raw data).

use spreadscope::scene::presets;
use spreadscope::spread::{vtk, PileState, SpreadRun};
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::TINY;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spreadscope-vtk-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs a Python snippet under the system interpreter (the one python3-vtk9 installs into)
/// and returns its stdout; the test fails with VTK's message if the module is missing.
fn python(script: &str, dir: &Path) -> String {
    let o = Command::new("/usr/bin/python3")
        .arg("-c")
        .arg(script)
        .current_dir(dir)
        .output()
        .expect("/usr/bin/python3 runs (apt-get install python3-vtk9)");
    assert!(
        o.status.success(),
        "python3-vtk9 reader failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

const READ: &str = r#"
import sys
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
from vtkmodules.util.numpy_support import vtk_to_numpy
def read(f):
    r = vtkXMLPolyDataReader(); r.SetFileName(f); r.Update()
    assert r.GetErrorCode() == 0, f
    return r.GetOutput()
def names(d):
    return ",".join(d.GetArrayName(i) for i in range(d.GetNumberOfArrays()))
"#;

/// The shipped `default` pile, loaded into the `default` scene on one thread.
fn shipped_pile() -> SpreadRun {
    let text = include_str!("../ui/assets/default_pile.json");
    let pile: PileState = serde_json::from_str(text).expect("pile");
    SpreadRun::from_state(presets::default_scene(), pile, 1).expect("loads")
}

/// The shipped `default` pile (spheres and fibres, a dense pile with contacts) exported and
/// read back: every element, fibre and contact, with their values.
#[test]
fn an_exported_pile_reads_back_in_vtk_with_its_values() {
    let dir = tmp("pile");
    let mut run = shipped_pile();
    let bytes = vtk::export_state(&mut run, &dir).expect("exports");
    assert!(bytes > 0);
    let e = run.sim.elements();
    let records = run.sim.contact_records();
    assert!(records.len() > 100, "a settled pile has contacts");
    let strongest = records
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.force_n.total_cmp(&b.1.force_n))
        .expect("a contact");
    let script = format!(
        "{READ}
p = read('vtk/particles_00000.vtp')
print(p.GetNumberOfPoints(), p.GetNumberOfVerts(), names(p.GetPointData()))
x = p.GetPoint({probe})
print(repr(x[0]), repr(x[1]), repr(x[2]))
r = vtk_to_numpy(p.GetPointData().GetArray('radius'))
print(repr(float(r[{probe}])))
f = read('vtk/fibres_00000.vtp')
print(f.GetNumberOfLines(), f.GetNumberOfPoints(), names(f.GetCellData()))
c = read('vtk/contacts_00000.vtp')
m = vtk_to_numpy(c.GetCellData().GetArray('force_magnitude'))
fn = vtk_to_numpy(c.GetCellData().GetArray('normal_force'))
ft = vtk_to_numpy(c.GetCellData().GetArray('tangential_force'))
k = {k}
print(c.GetNumberOfLines(), names(c.GetCellData()), repr(float(m[k])))
print(repr(float(fn[k][0] + ft[k][0])), repr(float(fn[k][2] + ft[k][2])))
ro = read('vtk/roller_00000.vtp')
print(ro.GetNumberOfPolys(), read('vtk/substrate.vtp').GetNumberOfPolys())
",
        probe = e.len() / 2,
        k = strongest.0
    );
    let out = python(&script, &dir);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0],
        format!(
            "{n} {n} radius,species,body_id,velocity,angular_velocity,speed,frozen,coordination",
            n = e.len()
        )
    );
    let p = e.pos[e.len() / 2];
    let xyz: Vec<f64> = lines[1].split(' ').map(|v| v.parse().expect("float")).collect();
    assert_eq!(xyz, vec![p.x, p.y, p.z], "positions written bit for bit");
    assert_eq!(lines[2].parse::<f64>().expect("float"), e.radius[e.len() / 2]);
    let nf = run.sim.fibres.len();
    let fibre_elements: u32 = run.sim.fibres.count.iter().sum();
    assert!(nf > 0);
    assert_eq!(lines[3], format!("{nf} {fibre_elements} diameter,body_id"));
    let c: Vec<&str> = lines[4].split(' ').collect();
    assert_eq!(c[0], records.len().to_string());
    assert_eq!(c[1], "force_magnitude,normal_force,tangential_force,overlap");
    assert_eq!(c[2].parse::<f64>().expect("float"), strongest.1.force_n);
    // F_n + F_t is the contact's force (to rounding of the split).
    let sum: Vec<f64> = lines[5].split(' ').map(|v| v.parse().expect("float")).collect();
    let f = strongest.1.force;
    assert!((sum[0] - f.x).abs() <= 1e-12 * f.length() && (sum[1] - f.z).abs() <= 1e-12 * f.length());
    assert_eq!(lines[6], "72 1");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `run --vtk-interval-ms` writes a frame per interval of the pass and one at its end, the
/// collections list them at increasing times, the last frame holds the final bed, and
/// `export-vtk` of the run's `final.state` gives the same points.
#[test]
fn a_run_writes_a_time_series_that_ends_at_its_final_state() {
    let dir = tmp("run");
    let mut c = Command::new(env!("CARGO_BIN_EXE_spreadscope"));
    c.args(["run", "--preset", "quick", "--threads", "1", "--vtk-interval-ms", "0.5"]);
    for s in TINY {
        c.args(["--set", s]);
    }
    let o = c.arg("--out").arg(&dir).output().expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("json");
    let frames = summary["vtk"]["frames"].as_u64().expect("frames") as usize;
    let pass_ms = (summary["simulated_time_s"].as_f64().expect("t") * 1e3) - 4.0;
    assert!(
        frames >= 2 && frames as f64 <= pass_ms / 0.5 + 2.0,
        "{frames} frames over ~{pass_ms} ms"
    );
    let scene = std::fs::read_to_string(dir.join("scene.toml")).expect("scene");
    assert!(scene.contains("vtk_interval_ms = 0.5"), "the resolved scene records it");
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).expect("pvd");
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|s| s[..s.find('"').expect("quote")].parse().expect("time"))
        .collect();
    assert_eq!(times.len(), frames);
    // Every interval apart, but the last (the end of the pass) which only follows.
    assert!(
        times[..frames - 1]
            .windows(2)
            .all(|w| w[1] - w[0] >= 0.5e-3 * (1.0 - 1e-9)),
        "{times:?}"
    );
    assert!(times[frames - 1] > times[frames - 2]);
    // Writing frames (and rebuilding stale lists for them) leaves the run unchanged.
    let plain = dir.join("plain");
    let mut c = Command::new(env!("CARGO_BIN_EXE_spreadscope"));
    c.args(["run", "--preset", "quick", "--threads", "1"]);
    for s in TINY {
        c.args(["--set", s]);
    }
    assert!(c.arg("--out").arg(&plain).output().expect("runs").status.success());
    let read = |p: PathBuf| std::fs::read(p).expect("timeseries");
    assert!(read(plain.join("timeseries.csv")) == read(dir.join("timeseries.csv")));
    let exported = dir.join("final");
    let o = Command::new(env!("CARGO_BIN_EXE_spreadscope"))
        .args(["export-vtk", "--state"])
        .arg(dir.join("final.state"))
        .arg("--out")
        .arg(&exported)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = format!(
        "{READ}
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
a = read('vtk/particles_{last:05}.vtp'); b = read('final/vtk/particles_00000.vtp')
import numpy as np
pa = vtk_to_numpy(a.GetPoints().GetData()); pb = vtk_to_numpy(b.GetPoints().GetData())
ka = np.lexsort(pa.T); kb = np.lexsort(pb.T)
print(a.GetNumberOfPoints(), b.GetNumberOfPoints(), float(np.abs(pa[ka] - pb[kb]).max()))
",
        last = frames - 1
    );
    let out = python(&script, &dir);
    let v: Vec<&str> = out.split_whitespace().collect();
    let n = summary["particles"]["elements"].as_u64().expect("n").to_string();
    assert_eq!((v[0], v[1]), (n.as_str(), n.as_str()), "{out}");
    assert_eq!(
        v[2].parse::<f64>().expect("float"),
        0.0,
        "the last frame is the final state"
    );
    // Bad input: a zero interval, and a missing state file.
    let o = Command::new(env!("CARGO_BIN_EXE_spreadscope"))
        .args(["run", "--preset", "quick", "--vtk-interval-ms", "0", "--out"])
        .arg(dir.join("x"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--vtk-interval-ms"));
    let o = Command::new(env!("CARGO_BIN_EXE_spreadscope"))
        .args(["export-vtk", "--state"])
        .arg(dir.join("none.state"))
        .arg("--out")
        .arg(dir.join("y"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A frame taken while a removal has left the neighbour lists stale still holds every
/// contact (the lists are rebuilt first, as the next step would; before, such frames of a
/// pass had none).
#[test]
fn a_frame_after_a_removal_holds_every_contact() {
    let dir = tmp("stale");
    let mut run = shipped_pile();
    run.advance(200).expect("steps");
    let x_max = run.sim.elements().pos.iter().map(|p| p.x).fold(f64::MIN, f64::max);
    let removed = run.sim.remove_outside_x(-1.0, x_max - 50e-6);
    assert!(removed.spheres + removed.fibres > 0);
    let mut series = vtk::VtkSeries::new(dir.join("vtk"), 1e-3).expect("series");
    series.offer(&mut run, true).expect("frame");
    let expected = run.sim.contact_records().len();
    assert!(expected > 100);
    let script = format!("{READ}\nprint(read('vtk/contacts_00000.vtp').GetNumberOfLines())\n");
    assert_eq!(python(&script, &dir).trim(), expected.to_string());
    let _ = std::fs::remove_dir_all(&dir);
}

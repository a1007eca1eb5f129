//! Checkpoints of a spreading run (`run --checkpoint-interval-ms`) and their resumption
//! (`run --resume DIR`): everything the rest of the run depends on — the simulation's
//! whole state ([`SimSnapshot`]: bodies, contact histories, the neighbour list, the
//! roller's position and phase, the active region's frozen set, the step count), every
//! metric accumulator and the time series so far, the VTK series' bookkeeping and the
//! resolved scene. (No random numbers are drawn after the powder is generated, so there is
//! no generator state to keep.)
//!
//! File: the line `spreadscope-checkpoint-1`, the SHA-256 of the payload in hex and a
//! newline, then the payload (bincode: every f64 as its bits, NaN included). It is
//! written to a temporary file and renamed, so a kill leaves the previous checkpoint or
//! the new one, never a torn one; a truncated or foreign file is refused by name.

use super::{vtk::VtkSeries, Provenance, SpreadRun, Stage, TimeRow};
use crate::error::SimError;
use crate::metrics::flow::{Bins, FlowTracker};
use crate::scene::Scene;
use crate::sim::{Removed, SimSnapshot};
use crate::spread::state::{sha256_hex, PileState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// First line of every checkpoint file.
pub const MAGIC: &str = "spreadscope-checkpoint-1\n";

/// File name of a run's checkpoint in its output directory.
pub const FILE: &str = "checkpoint.state";

/// What the command running the pass keeps besides the run (so that a resumed command
/// behaves as the one it continues).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Driver {
    /// Simulated time between checkpoints (s).
    pub interval_s: f64,
    /// Simulated time of the next checkpoint (s).
    pub next_s: f64,
    /// `--save-state`: where the settled pile goes, and whether it has been written.
    pub save_state: Option<PathBuf>,
    /// The pile has been written to `save_state`.
    pub state_saved: bool,
    /// Wall-clock seconds the run had taken when the checkpoint was written.
    pub wall_s: f64,
}

#[derive(Serialize, Deserialize)]
struct Payload {
    scene_toml: String,
    sim: SimSnapshot,
    stage: Stage,
    warnings: Vec<String>,
    pile: Option<PileState>,
    generated: (usize, usize, f64),
    removed: Removed,
    jammed: Removed,
    timeseries: Vec<TimeRow>,
    flow: FlowTracker,
    ux_field: Bins,
    profile: Bins,
    z_ref_m: f64,
    spread_start_s: f64,
    samples: u64,
    crossed_in_row: f64,
    element_steps: f64,
    active_element_steps: f64,
    measure_s: f64,
    steps: u64,
    provenance: Provenance,
    vtk: Option<VtkSeries>,
    driver: Driver,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Whether `path` starts as a checkpoint does (so a command that takes a state file can
/// take a checkpoint too).
pub fn is_checkpoint(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; MAGIC.len()];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| head == MAGIC.as_bytes())
}

impl SpreadRun {
    /// The checkpoint's bytes (header and payload).
    pub fn checkpoint_bytes(&self, driver: &Driver) -> Result<Vec<u8>, SimError> {
        let p = Payload {
            scene_toml: self.scene.to_toml(),
            sim: self.sim.snapshot(),
            stage: self.stage,
            warnings: self.warnings.clone(),
            pile: self.pile.clone(),
            generated: self.generated,
            removed: self.removed,
            jammed: self.jammed,
            timeseries: self.timeseries.clone(),
            flow: self.flow.clone(),
            ux_field: self.ux_field.clone(),
            profile: self.profile.clone(),
            z_ref_m: self.z_ref_m,
            spread_start_s: self.spread_start_s,
            samples: self.samples,
            crossed_in_row: self.crossed_in_row,
            element_steps: self.element_steps,
            active_element_steps: self.active_element_steps,
            measure_s: self.measure_s,
            steps: self.steps,
            provenance: self.provenance.clone(),
            vtk: self.vtk.clone(),
            driver: driver.clone(),
        };
        let payload =
            bincode::serialize(&p).map_err(|e| SimError::invalid("--checkpoint-interval-ms", e.to_string()))?;
        let mut out = Vec::with_capacity(payload.len() + 100);
        out.extend_from_slice(MAGIC.as_bytes());
        out.extend_from_slice(sha256_hex(&payload).as_bytes());
        out.push(b'\n');
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Writes `dir/checkpoint.state` atomically (a temporary file renamed over it); returns
    /// the bytes written.
    pub fn write_checkpoint(&self, dir: &Path, driver: &Driver) -> Result<u64, SimError> {
        let bytes = self.checkpoint_bytes(driver)?;
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let tmp = dir.join(format!("{FILE}.tmp"));
        let path = dir.join(FILE);
        {
            use std::io::Write;
            let mut f = std::fs::File::create(&tmp).map_err(io_err(&tmp))?;
            f.write_all(&bytes).map_err(io_err(&tmp))?;
            f.sync_all().map_err(io_err(&tmp))?;
        }
        std::fs::rename(&tmp, &path).map_err(io_err(&path))?;
        Ok(bytes.len() as u64)
    }

    /// Reads the checkpoint `path` and rebuilds the run it was taken of, on `threads`
    /// threads, with its VTK series (if any) writing into `dir`/vtk. Refuses, naming the
    /// file, anything that is not a whole checkpoint of this program.
    pub fn resume(path: &Path, dir: &Path, threads: usize) -> Result<(SpreadRun, Driver), SimError> {
        let field = "--resume";
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| SimError::invalid(field, format!("{name}: {e}")))?;
        Self::from_checkpoint_bytes(&bytes, (field, &name), Some(dir), threads)
    }

    /// A second run in exactly this run's state, on its own pool of `threads` threads:
    /// stepped alike, the two stay bit-identical; given another roller motion, they part
    /// from this instant (the explorer's compare mode and fork). The copy keeps no VTK
    /// series (it writes nothing). It goes through the checkpoint's own bytes, so it holds
    /// exactly what a resumed run holds.
    pub fn fork(&self, threads: usize) -> Result<SpreadRun, SimError> {
        let bytes = self.checkpoint_bytes(&Driver::default())?;
        let (mut run, _) = Self::from_checkpoint_bytes(&bytes, ("fork", "the running state"), None, threads)?;
        run.vtk = None;
        Ok(run)
    }

    /// SHA-256 of the simulation's whole evolving state (every body and fibre, the contact
    /// histories, the neighbour list, the roller's position and phase, clocks; not the wall-clock timers): two runs
    /// with equal digests are in bit-identical states.
    pub fn state_sha256(&self) -> Result<String, SimError> {
        let bytes = bincode::serialize(&self.sim.snapshot().without_timings())
            .map_err(|e| SimError::invalid("state", e.to_string()))?;
        Ok(sha256_hex(&bytes))
    }

    /// Rebuilds a run from checkpoint `bytes` (`what` = the field and the name that an
    /// error names); a VTK series writes into `dir`/vtk (dropped without `dir`).
    fn from_checkpoint_bytes(
        bytes: &[u8],
        (field, name): (&str, &str),
        dir: Option<&Path>,
        threads: usize,
    ) -> Result<(SpreadRun, Driver), SimError> {
        let bad = |why: &str| SimError::invalid(field, format!("{name} {why}"));
        let rest = bytes.strip_prefix(MAGIC.as_bytes()).ok_or_else(|| {
            bad("is not a spreadscope checkpoint (it does not begin with `spreadscope-checkpoint-1`)")
        })?;
        if rest.len() < 65 || rest[64] != b'\n' {
            return Err(bad("is truncated (no content hash after the header)"));
        }
        let (hash, payload) = (&rest[..64], &rest[65..]);
        if sha256_hex(payload).as_bytes() != hash {
            return Err(bad(
                "is truncated or damaged: its content does not match the hash in its header",
            ));
        }
        let p: Payload = bincode::deserialize(payload).map_err(|e| {
            bad(&format!(
                "does not hold a checkpoint of this version of spreadscope: {e}"
            ))
        })?;
        let scene = Scene::from_toml_named(&p.scene_toml, &format!("{name} (its scene)"))?;
        scene.validate()?;
        let layout = scene.layout()?;
        let mut run = SpreadRun::empty(scene, layout, threads)?;
        run.sim.restore_snapshot(p.sim, &format!("{field} {name}"))?;
        run.stage = p.stage;
        run.warnings = p.warnings;
        run.pile = p.pile;
        run.generated = p.generated;
        run.removed = p.removed;
        run.jammed = p.jammed;
        run.timeseries = p.timeseries;
        run.flow = p.flow;
        if p.ux_field.n != run.ux_field.n || p.profile.n != run.profile.n {
            return Err(bad("holds u_x grids of another size than its scene's"));
        }
        run.ux_field = p.ux_field;
        run.profile = p.profile;
        run.z_ref_m = p.z_ref_m;
        run.spread_start_s = p.spread_start_s;
        run.samples = p.samples;
        run.crossed_in_row = p.crossed_in_row;
        run.element_steps = p.element_steps;
        run.active_element_steps = p.active_element_steps;
        run.measure_s = p.measure_s;
        run.steps = p.steps;
        run.provenance = p.provenance;
        run.vtk = match dir {
            Some(dir) => p.vtk.map(|mut v| {
                v.dir = dir.join("vtk");
                v
            }),
            None => None,
        };
        if let Some(v) = &run.vtk {
            std::fs::create_dir_all(&v.dir).map_err(io_err(&v.dir))?;
        }
        Ok((run, p.driver))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::presets;

    fn tiny_run() -> SpreadRun {
        tiny_run_with(&[])
    }

    fn tiny_run_with(more: &[&str]) -> SpreadRun {
        // `quick` with its fibres, on a short domain: settling, then the pass.
        let s = presets::preset("quick").unwrap();
        let mut sets: Vec<String> = [
            "domain.length_mm=0.4",
            "domain.bed_margin_mm=0.05",
            "powder.pile_length_mm=0.25",
            "powder.settle_max_time_ms=0.05",
            "output.interval_ms=0.02",
            "roller.speed_mm_s=150",
        ]
        .map(String::from)
        .to_vec();
        sets.extend(more.iter().map(|s| s.to_string()));
        SpreadRun::generate(crate::scene::overrides::apply_sets(&s, &sets).unwrap(), 1).unwrap()
    }

    /// A checkpoint written during the rest after the pass (`roller.rest_after_ms`) resumes
    /// resting, the roller stopped, and ends where the uninterrupted run ends, bit for bit.
    #[test]
    fn a_run_resumed_in_its_rest_ends_as_the_uninterrupted_one() {
        let dir = std::env::temp_dir().join(format!("spreadscope-ckpt-rest-{}", std::process::id()));
        let mut a = tiny_run_with(&["roller.rest_after_ms=0.1"]);
        while !matches!(a.stage, Stage::Resting { .. }) {
            assert_ne!(a.stage, Stage::Done, "the run ended without resting");
            a.advance(100).unwrap();
        }
        a.write_checkpoint(&dir, &Driver::default()).unwrap();
        let (mut b, _) = SpreadRun::resume(&dir.join(FILE), &dir, 2).unwrap();
        assert_eq!(b.stage, a.stage);
        assert_eq!(b.roller().velocity_m_s, glam::DVec3::ZERO);
        assert_eq!(b.roller().omega_y_rad_s, 0.0);
        a.run_to_end(|_| {}).unwrap();
        b.run_to_end(|_| {}).unwrap();
        assert_eq!((a.sim.steps, a.timeseries.len()), (b.sim.steps, b.timeseries.len()));
        assert_eq!(a.state_sha256().unwrap(), b.state_sha256().unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_resumed_run_continues_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("spreadscope-ckpt-unit-{}", std::process::id()));
        let mut a = tiny_run();
        while a.stage == Stage::Settling {
            a.advance(500).unwrap();
        }
        a.advance(300).unwrap();
        assert_eq!(a.stage, Stage::Spreading);
        let driver = Driver {
            interval_s: 1e-4,
            ..Driver::default()
        };
        a.write_checkpoint(&dir, &driver).unwrap();
        let (mut b, d) = SpreadRun::resume(&dir.join(FILE), &dir, 2).unwrap();
        assert_eq!(d, driver);
        for _ in 0..3 {
            a.advance(500).unwrap();
            b.advance(500).unwrap();
        }
        assert_eq!(a.sim.steps, b.sim.steps);
        assert_eq!(a.timeseries.len(), b.timeseries.len());
        let (ea, eb) = (a.sim.elements(), b.sim.elements());
        assert_eq!(ea.pos.len(), eb.pos.len());
        for i in 0..ea.pos.len() {
            assert_eq!(
                ea.pos[i].to_array().map(f64::to_bits),
                eb.pos[i].to_array().map(f64::to_bits)
            );
            assert_eq!(
                ea.vel[i].to_array().map(f64::to_bits),
                eb.vel[i].to_array().map(f64::to_bits)
            );
        }
        // Refusals: a foreign file, a truncated one.
        let bytes = std::fs::read(dir.join(FILE)).unwrap();
        std::fs::write(dir.join("short.state"), &bytes[..bytes.len() - 10]).unwrap();
        let e = SpreadRun::resume(&dir.join("short.state"), &dir, 1)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("short.state") && e.contains("truncated"), "{e}");
        std::fs::write(dir.join("other.state"), b"{\"format\": \"spreadscope-pile-1\"}").unwrap();
        let e = SpreadRun::resume(&dir.join("other.state"), &dir, 1)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("other.state") && e.contains("not a spreadscope checkpoint"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_fork_stays_bit_identical_until_its_roller_differs() {
        let mut a = tiny_run();
        while a.stage == Stage::Settling {
            a.advance(500).unwrap();
        }
        a.advance(200).unwrap();
        let mut b = a.fork(2).unwrap();
        assert_eq!(a.state_sha256().unwrap(), b.state_sha256().unwrap());
        assert_eq!((a.steps, a.sim.time_s.to_bits()), (b.steps, b.sim.time_s.to_bits()));
        a.advance(400).unwrap();
        b.advance(400).unwrap();
        assert_eq!(a.state_sha256().unwrap(), b.state_sha256().unwrap());
        assert_eq!(a.timeseries.len(), b.timeseries.len());
        // The other pattern from here: the fork's roller turns the other way, the states part.
        let r = b.scene.roller.clone();
        let other = match r.pattern {
            crate::scene::Pattern::Forward => crate::scene::Pattern::Counter,
            _ => crate::scene::Pattern::Forward,
        };
        b.set_roller_motion(r.speed_mm_s, other, r.omega_rad_s).unwrap();
        a.advance(400).unwrap();
        b.advance(400).unwrap();
        assert_eq!(a.roller().omega_y_rad_s, -b.roller().omega_y_rad_s);
        assert_ne!(a.state_sha256().unwrap(), b.state_sha256().unwrap());
    }
}

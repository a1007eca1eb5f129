//! A settled pile saved to disk (`run --save-state`) and loaded back (`--from-state`):
//! every body's state and every contact's history, so patterns can be compared on the
//! same powder. JSON, with exact f64 round trips.

use crate::contact::ContactHistory;
use crate::error::SimError;
use crate::particles::NO_BODY;
use crate::sim::Simulation;
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// Format tag written in every state file.
pub const FORMAT: &str = "spreadscope-pile-1";

/// A free or fixed sphere.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SphereState {
    /// Tag in the saving run.
    pub tag: u32,
    /// Position (m).
    pub pos: [f64; 3],
    /// Velocity (m/s).
    pub vel: [f64; 3],
    /// Angular velocity (rad/s).
    pub omega: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Species index.
    pub species: u16,
    /// A fixed substrate particle.
    pub fixed: bool,
}

/// A fibre.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FibreState {
    /// Tag of its first element in the saving run.
    pub first_tag: u32,
    /// Elements.
    pub n: usize,
    /// Element radius (m).
    pub radius: f64,
    /// Centre spacing (m).
    pub spacing: f64,
    /// Species index.
    pub species: u16,
    /// Centre of mass (m).
    pub com: [f64; 3],
    /// Velocity (m/s).
    pub vel: [f64; 3],
    /// Angular momentum (kg m²/s).
    pub ang_mom: [f64; 3],
    /// Orientation quaternion (x, y, z, w).
    pub quat: [f64; 4],
}

/// The saved pile.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PileState {
    /// [`FORMAT`].
    pub format: String,
    /// Scene the pile was made with.
    pub scene: String,
    /// Seed of the powder.
    pub seed: u64,
    /// Simulated time at saving (s).
    pub time_s: f64,
    /// Spheres.
    pub spheres: Vec<SphereState>,
    /// Fibres.
    pub fibres: Vec<FibreState>,
    /// Pair histories: (tag a, tag b, ξ seen from the lower tag, bonded).
    pub contacts: Vec<(u32, u32, [f64; 3], bool)>,
    /// Wall histories: (tag, wall, ξ, bonded).
    pub walls: Vec<(u32, u8, [f64; 3], bool)>,
    /// Whether each pair history's spring stuck at the saved step (one per `contacts` row;
    /// see `contact::tangential::mindlin`). Absent in files written before the flag
    /// existed: those contacts are restored as stuck, the rule those files were made with.
    #[serde(default)]
    pub contacts_stuck: Option<Vec<bool>>,
    /// The same for `walls`.
    #[serde(default)]
    pub walls_stuck: Option<Vec<bool>>,
    /// Bodies generated, and removed before saving: (spheres, fibres, mass kg) each.
    pub generated: (usize, usize, f64),
    /// Removed before saving.
    pub removed: (usize, usize, f64),
    /// The part of the removed mass (kg) that left at the rear (low-x) end; absent in files
    /// written before it was recorded (then counted as 0).
    #[serde(default)]
    pub removed_rear_mass_kg: f64,
}

/// The stick flags of `rows` history rows: as saved, or all stuck for a file written before
/// the flag existed.
fn stuck_flags(flags: &Option<Vec<bool>>, rows: usize, field: &str) -> Result<Vec<bool>, SimError> {
    match flags {
        None => Ok(vec![true; rows]),
        Some(f) if f.len() == rows => Ok(f.clone()),
        Some(f) => Err(SimError::invalid(
            format!("state file: {field}"),
            format!(
                "has {} entries for {rows} history rows; it must have one per row",
                f.len()
            ),
        )),
    }
}

/// SHA-256 of a file's bytes, as lowercase hex (for provenance).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    use std::fmt::Write;
    let mut hex = String::with_capacity(64);
    for b in sha2::Sha256::digest(bytes) {
        // Writing to a String cannot fail.
        let _ = write!(hex, "{b:02x}");
    }
    hex
}

fn arr(v: DVec3) -> [f64; 3] {
    v.to_array()
}

impl PileState {
    /// Captures the simulation's bodies and histories.
    pub fn capture(
        sim: &Simulation,
        scene: &str,
        seed: u64,
        generated: (usize, usize, f64),
        removed: (usize, usize, f64),
        removed_rear_mass_kg: f64,
    ) -> PileState {
        let e = &sim.elements;
        let mut spheres = Vec::new();
        for i in 0..e.len() {
            if e.body[i] == NO_BODY {
                spheres.push(SphereState {
                    tag: e.tag[i],
                    pos: arr(e.pos[i]),
                    vel: arr(e.vel[i]),
                    omega: arr(e.omega[i]),
                    radius: e.radius[i],
                    species: e.material[i],
                    fixed: e.inv_mass[i] == 0.0,
                });
            }
        }
        spheres.sort_by_key(|s| s.tag);
        let f = &sim.fibres;
        let mut fibres: Vec<FibreState> = (0..f.len())
            .map(|b| {
                let first = f.first[b] as usize;
                FibreState {
                    first_tag: e.tag[first],
                    n: f.count[b] as usize,
                    radius: e.radius[first],
                    spacing: if f.count[b] > 1 {
                        2.0 * f.half_extent_m[b] / (f.count[b] - 1) as f64
                    } else {
                        e.radius[first]
                    },
                    species: e.material[first],
                    com: arr(f.com[b]),
                    vel: arr(f.vel[b]),
                    ang_mom: arr(f.ang_mom[b]),
                    quat: f.quat[b].to_array(),
                }
            })
            .collect();
        fibres.sort_by_key(|f| f.first_tag);
        let (pairs, walls) = sim.export_history();
        PileState {
            format: FORMAT.into(),
            scene: scene.into(),
            seed,
            time_s: sim.time_s,
            spheres,
            fibres,
            contacts: pairs
                .iter()
                .map(|(k, h)| ((k >> 32) as u32, *k as u32, arr(h.xi), h.bonded))
                .collect(),
            walls: walls.iter().map(|(t, w, h)| (*t, *w, arr(h.xi), h.bonded)).collect(),
            contacts_stuck: Some(pairs.iter().map(|(_, h)| h.stuck).collect()),
            walls_stuck: Some(walls.iter().map(|(_, _, h)| h.stuck).collect()),
            generated,
            removed,
            removed_rear_mass_kg,
        }
    }

    /// Adds the pile's bodies to an empty simulation (walls already added) in tag order and
    /// restores the histories under the new tags.
    pub fn restore(&self, sim: &mut Simulation) -> Result<(), SimError> {
        let mut map = std::collections::BTreeMap::new();
        let (mut s, mut f) = (0, 0);
        while s < self.spheres.len() || f < self.fibres.len() {
            let take_sphere =
                f >= self.fibres.len() || (s < self.spheres.len() && self.spheres[s].tag < self.fibres[f].first_tag);
            if take_sphere {
                let b = &self.spheres[s];
                let new = if b.fixed {
                    sim.add_fixed_sphere(DVec3::from(b.pos), b.radius, b.species)?
                } else {
                    sim.add_sphere(
                        DVec3::from(b.pos),
                        DVec3::from(b.vel),
                        DVec3::from(b.omega),
                        b.radius,
                        b.species,
                    )?
                };
                map.insert(b.tag, new);
                s += 1;
            } else {
                let b = &self.fibres[f];
                let q = DQuat::from_array(b.quat).normalize();
                let first_new = sim.next_tag();
                let k = sim.add_fibre(
                    DVec3::from(b.com),
                    q * DVec3::Z,
                    DVec3::from(b.vel),
                    DVec3::ZERO,
                    b.n,
                    b.radius,
                    b.spacing,
                    b.species,
                )? as usize;
                let fb = &mut sim.fibres;
                fb.quat[k] = q;
                fb.ang_mom[k] = DVec3::from(b.ang_mom);
                fb.omega[k] = crate::bodies::omega_of(fb.ang_mom[k], q, fb.inertia_transverse[k], fb.inertia_axial[k]);
                for j in 0..b.n as u32 {
                    map.insert(b.first_tag + j, first_new + j);
                }
                f += 1;
            }
        }
        let remap = |t: u32| map.get(&t).copied();
        let contacts_stuck = stuck_flags(&self.contacts_stuck, self.contacts.len(), "contacts_stuck")?;
        let walls_stuck = stuck_flags(&self.walls_stuck, self.walls.len(), "walls_stuck")?;
        let mut pairs = Vec::with_capacity(self.contacts.len());
        for (&(a, b, xi, bonded), stuck) in self.contacts.iter().zip(contacts_stuck) {
            if let (Some(na), Some(nb)) = (remap(a), remap(b)) {
                // ξ was stored as seen from the lower old tag; tags keep their order.
                pairs.push((
                    Simulation::history_key(na, nb),
                    ContactHistory {
                        xi: DVec3::from(xi),
                        bonded,
                        stuck,
                    },
                ));
            }
        }
        let walls: Vec<(u32, u8, ContactHistory)> = self
            .walls
            .iter()
            .zip(walls_stuck)
            .filter_map(|(&(t, w, xi, bonded), stuck)| {
                remap(t).map(|n| {
                    (
                        n,
                        w,
                        ContactHistory {
                            xi: DVec3::from(xi),
                            bonded,
                            stuck,
                        },
                    )
                })
            })
            .collect();
        sim.import_history(pairs, &walls);
        Ok(())
    }

    /// Writes the state as JSON.
    pub fn save(&self, path: &std::path::Path) -> Result<(), SimError> {
        let text = serde_json::to_string(self).map_err(|e| SimError::invalid("--save-state", e.to_string()))?;
        std::fs::write(path, text).map_err(|source| SimError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads a state file, refusing anything that is not one.
    pub fn load(path: &std::path::Path) -> Result<PileState, SimError> {
        Self::load_as(path, "--from-state")
    }

    /// [`PileState::load`] for a command whose flag for the file is `field` (`--state`).
    pub fn load_as(path: &std::path::Path, field: &str) -> Result<PileState, SimError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| SimError::invalid(field, format!("{}: {e}", path.display())))?;
        let s: PileState = serde_json::from_str(&text).map_err(|e| {
            SimError::invalid(
                field,
                format!("{} is not a spreadscope pile state: {e}", path.display()),
            )
        })?;
        if s.format != FORMAT {
            return Err(SimError::invalid(
                field,
                format!("format `{}` is not {FORMAT}", s.format),
            ));
        }
        Ok(s)
    }
}

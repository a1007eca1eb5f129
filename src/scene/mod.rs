//! Scene files (TOML): every parameter of the spreading case, in the paper's units with the
//! unit in the field name, converted to SI at the edge (SPEC §1). Unknown fields are refused.
//!
//! `presets` holds the built-in scenes; `overrides` the `--set KEY=VALUE` dotted paths.

pub mod overrides;
pub mod presets;

use crate::error::{check_positive, check_range, SimError};
use crate::material::Material;
use serde::{Deserialize, Serialize};

/// A complete spreading scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Scene name (reported in summary.json).
    pub name: String,
    /// One line saying what the scene is for and which shortcuts it takes.
    pub description: String,
    /// Seed of the powder generation.
    pub seed: u64,
    /// `default` (SPEC §2, PA12 and CF columns swapped back) or `paper-as-printed`; setting
    /// it with `--set` reloads the material tables below from that set.
    pub material_set: String,
    /// Bulk and surface properties of both species (real, unscaled values).
    pub materials: Materials,
    /// Model switches and the stiffness shortcuts.
    pub physics: Physics,
    /// Powder: size distributions, mix and the pile.
    pub powder: Powder,
    /// Domain and bed region.
    pub domain: Domain,
    /// The roller.
    pub roller: RollerSpec,
    /// The substrate.
    pub substrate: Substrate,
    /// The active region (freezing bodies far behind the roller).
    pub active_region: ActiveRegion,
    /// Measurement settings.
    pub output: Output,
}

/// One species' real (unscaled) properties.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Species {
    /// Density (kg/m³).
    pub density_kg_m3: f64,
    /// Young's modulus, real (GPa); the simulated one is this / `physics.stiffness_scale`.
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
    /// Sliding friction with its own species.
    pub friction: f64,
    /// Rolling friction.
    pub rolling_friction: f64,
    /// Restitution.
    pub restitution: f64,
    /// Surface energy from the paper's table, real (mJ/m²), used as the work of adhesion W
    /// (or 2γ when `physics.work_of_adhesion = "2gamma"`).
    pub surface_energy_mj_m2: f64,
}

/// Both species and their pair friction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Materials {
    /// PA12 spheres.
    pub pa12: Species,
    /// Carbon fibres.
    pub cf: Species,
    /// Sliding friction PA12–CF.
    pub pair_friction: f64,
    /// Walls (substrate, roller): steel, real Young's modulus (GPa).
    pub wall_youngs_modulus_gpa: f64,
    /// Walls' Poisson's ratio.
    pub wall_poisson_ratio: f64,
}

/// Model switches and stiffness shortcuts (SPEC §4–§6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Physics {
    /// JKR cohesion between particles.
    pub cohesion: bool,
    /// Rolling resistance.
    pub rolling_resistance: bool,
    /// Clip the net repulsive normal force at zero.
    pub clip_normal_force: bool,
    /// E_simulated = E_real / stiffness_scale (the paper: 100).
    pub stiffness_scale: f64,
    /// How W follows the stiffness scale: `E` (W / scale, as the paper) or `E^2/5` (keeps the
    /// JKR separation energy).
    pub work_rule: WorkRule,
    /// `table` (W = the table's value) or `2gamma` (W = twice it).
    pub work_of_adhesion: WorkOfAdhesion,
    /// Cap on each species' real Young's modulus (GPa); 0 = no cap. E.g. 2.3 sets E_CF = E_PA12.
    pub modulus_cap_gpa: f64,
    /// Δt as a fraction of the Rayleigh step (≤ 1; above 0.4 is warned about), under
    /// `time_step = "rayleigh"`.
    pub dt_fraction: f64,
    /// How Δt is chosen: `rayleigh` (the default, the paper's: `dt_fraction` × the smallest
    /// species' Rayleigh step) or `contact_time` (the shortest Hertz contact time of any
    /// pair class — sphere or fibre element with sphere, fibre element or wall, m* of the
    /// whole body — at `impact_speed_m_s`, over `steps_per_contact`). Optional in scene files.
    #[serde(default)]
    pub time_step: TimeStepRule,
    /// Steps per shortest contact under `time_step = "contact_time"`, in [5, 1000]. Optional
    /// (default 20).
    #[serde(default = "default_steps_per_contact")]
    pub steps_per_contact: f64,
    /// The largest impact speed expected (m/s) under `time_step = "contact_time"`, in
    /// [0, 100]; 0 (the default) takes the roller's fastest surface point, |v| + R|ω|.
    #[serde(default)]
    pub impact_speed_m_s: f64,
    /// Verlet skin (µm).
    pub skin_um: f64,
    /// Gravity (m/s²).
    pub gravity_m_s2: f64,
    /// The watchdog's overlap limit, as a fraction of the smaller radius of a contact, in
    /// (0, 2]: a run whose deepest overlap passes it stops with exit 1 naming the element,
    /// the step and the contact. Optional in scene files (default 1: the centre reaches
    /// the partner's surface; a fibre jammed in the gap reaches ~0.77 and stays stable).
    #[serde(default = "default_max_overlap_fraction")]
    pub max_overlap_fraction: f64,
    /// Work (elements + neighbour-list pairs) each thread needs before a step is split for
    /// it; smaller steps run on fewer threads (on one, the quick scene's ~3 000 elements
    /// run faster than on two). 0 splits every step. Only the speed depends on it, never
    /// the results. Optional in scene files (default 8000).
    #[serde(default = "default_min_work_per_thread")]
    pub min_work_per_thread: u64,
    /// What a body pressed into a wall (the substrate or the roller) past
    /// `max_overlap_fraction` of its radius, or into another body past that fraction of the
    /// smaller radius in the roller's nip (where the roller is at most twice the gap above the
    /// substrate), does: `remove` (the default)
    /// takes it out of the run (of a pair, the smaller element's body), counts it in
    /// `summary.json`'s `removed_jammed` and warns, naming it; `stop` ends the run as the
    /// watchdog's blow-up (exit 1). Such a body is locked between the walls (a rigid fibre
    /// standing as a strut between the plate and the roller's front face, or a force chain
    /// of the heap under the descending front face): its overlap grows with the roller's
    /// travel, where a real fibre would break or bend. Optional in scene files.
    #[serde(default)]
    pub on_wall_jam: JamRule,
}

/// `physics.time_step`: `rayleigh` or `contact_time` (see the field).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStepRule {
    /// `dt_fraction` × the smallest Rayleigh step.
    #[default]
    Rayleigh,
    /// The shortest pair contact time at the impact speed, over `steps_per_contact`.
    ContactTime,
}

/// Default of `physics.steps_per_contact`.
pub fn default_steps_per_contact() -> f64 {
    20.0
}

/// `physics.on_wall_jam`: `remove` or `stop` (see the field).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JamRule {
    /// Remove the jammed body, count it and warn.
    #[default]
    Remove,
    /// Stop the run (the watchdog's blow-up).
    Stop,
}

/// Default of `physics.max_overlap_fraction`: one radius (see the field).
pub fn default_max_overlap_fraction() -> f64 {
    1.0
}

/// Default of `physics.min_work_per_thread` (see the field).
pub fn default_min_work_per_thread() -> u64 {
    crate::sim::MIN_WORK_PER_THREAD
}

/// The powder and its pile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Powder {
    /// PA12 diameter distribution: `uniform` (in diameter).
    pub pa12_distribution: String,
    /// Smallest PA12 diameter (µm).
    pub pa12_diameter_min_um: f64,
    /// Largest PA12 diameter (µm).
    pub pa12_diameter_max_um: f64,
    /// Include carbon fibres.
    pub fibres: bool,
    /// Fibre diameter D_f (µm).
    pub fibre_diameter_um: f64,
    /// Shortest fibre (µm).
    pub fibre_length_min_um: f64,
    /// Longest fibre (µm).
    pub fibre_length_max_um: f64,
    /// Centre spacing of fibre elements (µm): D_f/2 by default; D_f/4 … D_f.
    pub fibre_spacing_um: f64,
    /// Mass fraction of PA12 (0.7 for the paper's 7:3).
    pub pa12_mass_fraction: f64,
    /// Expected packing density of the bed, to size the powder (ρ_d).
    pub expected_packing_density: f64,
    /// Powder mass = margin × the bed's mass at the expected density.
    pub powder_margin: f64,
    /// Length in x of the box the powder is generated in, in front of the roller (mm).
    pub pile_length_mm: f64,
    /// Solid fraction of the generation box (sets its height).
    pub generation_solid_fraction: f64,
    /// The pile has settled when the kinetic energy per body falls below this (J).
    pub settle_kinetic_energy_per_body_j: f64,
    /// Settling stops at this simulated time at the latest (ms).
    pub settle_max_time_ms: f64,
}

/// Domain and bed region (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Length of the bed in x, from the pile's rear edge to the end of the substrate (mm).
    pub length_mm: f64,
    /// Periodic width in y (mm).
    pub width_mm: f64,
    /// Margin left out of the bed area at its start and end for the packing density (mm).
    pub bed_margin_mm: f64,
}

/// The roller (SPEC §1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollerSpec {
    /// `forward`, `counter` or `none`.
    pub pattern: Pattern,
    /// Translation speed v (mm/s).
    pub speed_mm_s: f64,
    /// |ω| (rad/s); the pattern gives the sense.
    pub omega_rad_s: f64,
    /// Radius (mm).
    pub radius_mm: f64,
    /// Height of the lowest line above the substrate: the layer thickness h (µm).
    pub gap_um: f64,
    /// Friction with particles = factor × the species' μ_s.
    pub friction_factor: f64,
    /// After the pass the roller stops where it ended (v = 0, ω = 0) and the bed runs on
    /// this long before it is measured (ms); 0 measures at the pass's end. The bed's front
    /// end is still moving when the roller reaches it (docs/study.md).
    #[serde(default)]
    pub rest_after_ms: f64,
}

/// The substrate (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Substrate {
    /// `plane` (flat plate) or `particles` (a frozen layer of PA12 spheres on the plane).
    pub kind: SubstrateKind,
    /// Friction with particles = factor × the species' μ_s.
    pub friction_factor: f64,
    /// Work of adhesion with particles, real (mJ/m²); 0 = none.
    pub work_of_adhesion_mj_m2: f64,
}

/// Freezing of bodies at rest far behind the roller (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActiveRegion {
    /// Freezing on.
    pub enabled: bool,
    /// Bodies further than this behind the roller's lowest line may freeze (mm).
    pub freeze_distance_mm: f64,
    /// ... when slower than this (mm/s).
    pub rest_speed_mm_s: f64,
}

/// Measurement settings (SPEC §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Time between timeseries rows (ms).
    pub interval_ms: f64,
    /// Height-map cell (µm).
    pub heightmap_cell_um: f64,
    /// Region of interest in the roller frame, x' from (mm).
    pub roi_x_min_mm: f64,
    /// Region of interest x' to (mm).
    pub roi_x_max_mm: f64,
    /// Bin of the u_x field in x' and z (µm).
    pub ux_bin_um: f64,
    /// A deposited body is at rest below this speed (mm/s).
    pub rest_speed_mm_s: f64,
    /// ... for this long (ms).
    pub rest_window_ms: f64,
    /// `run` writes a ParaView time series (`vtk/`, `*.pvd`) every this much simulated
    /// time during the pass (ms); 0 = off. `run --vtk-interval-ms` sets it too.
    #[serde(default)]
    pub vtk_interval_ms: f64,
}

/// Geometry derived from a scene (SI). x = 0 is the start of the bed (the pile's rear edge).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Generation box start in x (m): just clear of the roller's front surface.
    pub pile_x0_m: f64,
    /// Generation box end in x (m).
    pub pile_x1_m: f64,
    /// Generation box top (m).
    pub pile_top_m: f64,
    /// Bed region start (m).
    pub bed_x0_m: f64,
    /// Bed region end (m): the end of the substrate.
    pub bed_x1_m: f64,
    /// Margin left out at both ends of the bed for the packing density (m).
    pub bed_margin_m: f64,
    /// Powder mass to generate (kg).
    pub powder_mass_kg: f64,
    /// Domain length (m).
    pub length_m: f64,
    /// Periodic width (m).
    pub width_m: f64,
    /// Layer thickness h (m).
    pub gap_m: f64,
    /// Roller lowest-line x while the pile settles (m), clear of the generation box.
    pub roller_x0_m: f64,
}

/// How W follows the stiffness scale (SPEC §2). A scene file names it `E` or `E^2/5`;
/// anything else is refused by the parser with the allowed values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WorkRule {
    /// W / scale, as the paper.
    #[serde(rename = "E")]
    E,
    /// W · scale^{−2/5}: keeps the JKR separation energy.
    #[serde(rename = "E^2/5")]
    E25,
}

/// Which W a pair's surface energies give (SPEC §2): `table` or `2gamma`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WorkOfAdhesion {
    /// W = the table's value.
    #[serde(rename = "table")]
    Table,
    /// W = twice it (2γ).
    #[serde(rename = "2gamma")]
    TwoGamma,
}

/// The substrate (SPEC §6): `plane` or `particles`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SubstrateKind {
    /// A flat plate.
    Plane,
    /// A frozen layer of PA12 spheres on the plate.
    Particles,
}

/// The name a scene file uses, for output and messages.
macro_rules! scene_names {
    ($($t:ty { $($v:path => $n:literal),+ })+) => {$(
        impl $t {
            /// The name used in scene files.
            pub fn name(self) -> &'static str {
                match self { $($v => $n),+ }
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    )+};
}

scene_names! {
    WorkRule { WorkRule::E => "E", WorkRule::E25 => "E^2/5" }
    WorkOfAdhesion { WorkOfAdhesion::Table => "table", WorkOfAdhesion::TwoGamma => "2gamma" }
    SubstrateKind { SubstrateKind::Plane => "plane", SubstrateKind::Particles => "particles" }
    JamRule { JamRule::Remove => "remove", JamRule::Stop => "stop" }
    Pattern { Pattern::Forward => "forward", Pattern::Counter => "counter", Pattern::None => "none" }
}

/// Roller rotation pattern (SPEC §1): `forward`, `counter` or `none` in a scene file; the
/// one pattern type from the scene file to the explorer's controls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pattern {
    /// ω_y > 0: the bottom surface moves against the travel direction.
    #[default]
    Forward,
    /// ω_y < 0: the bottom surface moves with the travel direction.
    Counter,
    /// ω_y = 0.
    None,
}

impl Pattern {
    /// All patterns, in the order the explorer lists them.
    pub const ALL: [Pattern; 3] = [Pattern::Forward, Pattern::Counter, Pattern::None];

    /// The sign of ω_y this pattern gives a speed |ω| (+1, −1 or 0).
    pub fn sign(self) -> f64 {
        self.omega_y(1.0)
    }

    /// The pattern of a signed ω_y (0 is non-rotating).
    pub fn of_omega_y(omega_y_rad_s: f64) -> Pattern {
        if omega_y_rad_s > 0.0 {
            Pattern::Forward
        } else if omega_y_rad_s < 0.0 {
            Pattern::Counter
        } else {
            Pattern::None
        }
    }

    /// The pattern to compare this one with: forward ↔ counter, and forward for `none`.
    pub fn opposite(self) -> Pattern {
        match self {
            Pattern::Forward => Pattern::Counter,
            Pattern::Counter | Pattern::None => Pattern::Forward,
        }
    }

    /// Parses `forward` / `counter` / `none`.
    pub fn parse(s: &str) -> Result<Pattern, SimError> {
        match s {
            "forward" => Ok(Pattern::Forward),
            "counter" => Ok(Pattern::Counter),
            "none" => Ok(Pattern::None),
            other => Err(SimError::invalid(
                "roller.pattern",
                format!("`{other}` is not one of forward, counter, none"),
            )),
        }
    }

    /// Signed ω_y for |ω|.
    pub fn omega_y(self, magnitude: f64) -> f64 {
        match self {
            Pattern::Forward => magnitude,
            // 0 − |ω|: a counter roller at rest turns at +0, not −0, like the others.
            Pattern::Counter => 0.0 - magnitude,
            Pattern::None => 0.0,
        }
    }
}

/// SPEC §2's default material set (the table's PA12 and CF columns swapped back).
pub fn default_materials() -> Materials {
    let pa12 = Species {
        density_kg_m3: 1010.0,
        youngs_modulus_gpa: 2.3,
        poisson_ratio: 0.4,
        friction: 0.3,
        rolling_friction: 0.01,
        restitution: 0.8,
        surface_energy_mj_m2: 38.0,
    };
    let cf = Species {
        density_kg_m3: 1760.0,
        youngs_modulus_gpa: 230.0,
        poisson_ratio: 0.3,
        friction: 0.45,
        rolling_friction: 0.01,
        restitution: 0.5,
        surface_energy_mj_m2: 32.0,
    };
    Materials {
        pa12,
        cf,
        pair_friction: 0.4,
        wall_youngs_modulus_gpa: 210.0,
        wall_poisson_ratio: 0.3,
    }
}

/// The two material sets of SPEC §2.
pub fn material_set(name: &str) -> Result<Materials, SimError> {
    let d = default_materials();
    let (pa12, cf) = (d.pa12, d.cf);
    let walls = |pa12, cf| Materials { pa12, cf, ..d };
    match name {
        "default" => Ok(walls(pa12, cf)),
        // The table as printed: the density, modulus and Poisson columns of PA12 and CF swapped.
        "paper-as-printed" => Ok(walls(
            Species {
                density_kg_m3: cf.density_kg_m3,
                youngs_modulus_gpa: cf.youngs_modulus_gpa,
                poisson_ratio: cf.poisson_ratio,
                ..pa12
            },
            Species {
                density_kg_m3: pa12.density_kg_m3,
                youngs_modulus_gpa: pa12.youngs_modulus_gpa,
                poisson_ratio: pa12.poisson_ratio,
                ..cf
            },
        )),
        other => Err(SimError::invalid(
            "material_set",
            format!("`{other}` is not one of default, paper-as-printed"),
        )),
    }
}

impl Scene {
    /// The scene as TOML (every field).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# could not serialise the scene: {e}\n"))
    }

    /// Parses a scene file's text; unknown fields and bad values are refused with the field.
    pub fn from_toml(text: &str) -> Result<Scene, SimError> {
        Scene::from_toml_named(text, "scene")
    }

    /// [`Scene::from_toml`] for a file: a syntax or type error names the file, the line and
    /// column, and the field by its dotted path.
    pub fn from_toml_named(text: &str, source: &str) -> Result<Scene, SimError> {
        let scene: Scene = toml::from_str(text).map_err(|e| toml_error(&e, text, source))?;
        scene.validate()?;
        Ok(scene)
    }

    /// Checks every value, naming the field and the allowed range (section by section, in
    /// this order; the first value refused is reported).
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_materials()?;
        self.validate_physics()?;
        self.validate_powder()?;
        self.validate_domain()?;
        self.validate_roller()?;
        self.validate_substrate_region_output()?;
        self.layout()?;
        Ok(())
    }

    /// `material_set` and `[materials]`.
    fn validate_materials(&self) -> Result<(), SimError> {
        if self.material_set != "default" && self.material_set != "paper-as-printed" {
            material_set(&self.material_set)?;
        }
        for (name, s) in [("pa12", &self.materials.pa12), ("cf", &self.materials.cf)] {
            let f = |k: &str| format!("materials.{name}.{k}");
            check_positive(&f("density_kg_m3"), s.density_kg_m3, "kg/m³")?;
            check_positive(&f("youngs_modulus_gpa"), s.youngs_modulus_gpa, "GPa")?;
            check_range(&f("poisson_ratio"), s.poisson_ratio, 0.0, 0.499, "")?;
            check_range(&f("friction"), s.friction, 0.0, 10.0, "")?;
            check_range(&f("rolling_friction"), s.rolling_friction, 0.0, 1.0, "")?;
            check_range(&f("restitution"), s.restitution, 0.01, 1.0, "")?;
            check_range(&f("surface_energy_mj_m2"), s.surface_energy_mj_m2, 0.0, 1e4, "mJ/m²")?;
        }
        check_range("materials.pair_friction", self.materials.pair_friction, 0.0, 10.0, "")?;
        check_positive(
            "materials.wall_youngs_modulus_gpa",
            self.materials.wall_youngs_modulus_gpa,
            "GPa",
        )?;
        check_range(
            "materials.wall_poisson_ratio",
            self.materials.wall_poisson_ratio,
            0.0,
            0.499,
            "",
        )?;
        Ok(())
    }

    /// `[physics]`.
    fn validate_physics(&self) -> Result<(), SimError> {
        let p = &self.physics;
        check_range("physics.stiffness_scale", p.stiffness_scale, 1.0, 1e6, "")?;
        check_range("physics.steps_per_contact", p.steps_per_contact, 5.0, 1000.0, "")?;
        check_range("physics.impact_speed_m_s", p.impact_speed_m_s, 0.0, 100.0, "m/s")?;
        check_range("physics.modulus_cap_gpa", p.modulus_cap_gpa, 0.0, 1e4, "GPa")?;
        if !(p.dt_fraction > 0.0 && p.dt_fraction <= 1.0) {
            return Err(SimError::invalid(
                "physics.dt_fraction",
                format!(
                    "{} is outside (0, 1]: above 1 the Rayleigh criterion is violated",
                    p.dt_fraction
                ),
            ));
        }
        check_range("physics.skin_um", p.skin_um, 0.01, 1000.0, "µm")?;
        check_range("physics.gravity_m_s2", p.gravity_m_s2, 0.0, 1000.0, "m/s²")?;
        if !(p.max_overlap_fraction > 0.0 && p.max_overlap_fraction <= 2.0) {
            return Err(SimError::invalid(
                "physics.max_overlap_fraction",
                format!(
                    "{} is outside (0, 2]: the overlap limit is a fraction of the smaller radius",
                    p.max_overlap_fraction
                ),
            ));
        }
        Ok(())
    }

    /// `[powder]`.
    fn validate_powder(&self) -> Result<(), SimError> {
        let w = &self.powder;
        if w.pa12_distribution != "uniform" {
            return Err(SimError::invalid(
                "powder.pa12_distribution",
                format!("`{}` is not one of uniform", w.pa12_distribution),
            ));
        }
        check_positive("powder.pa12_diameter_min_um", w.pa12_diameter_min_um, "µm")?;
        check_range(
            "powder.pa12_diameter_max_um",
            w.pa12_diameter_max_um,
            w.pa12_diameter_min_um,
            1e4,
            "µm",
        )?;
        check_positive("powder.fibre_diameter_um", w.fibre_diameter_um, "µm")?;
        check_range(
            "powder.fibre_length_min_um",
            w.fibre_length_min_um,
            w.fibre_diameter_um,
            1e4,
            "µm",
        )?;
        check_range(
            "powder.fibre_length_max_um",
            w.fibre_length_max_um,
            w.fibre_length_min_um,
            1e4,
            "µm",
        )?;
        check_range(
            "powder.fibre_spacing_um",
            w.fibre_spacing_um,
            0.25 * w.fibre_diameter_um,
            w.fibre_diameter_um,
            "µm",
        )?;
        check_range("powder.pa12_mass_fraction", w.pa12_mass_fraction, 0.0, 1.0, "")?;
        if !w.fibres && w.pa12_mass_fraction < 1.0 {
            return Err(SimError::invalid(
                "powder.pa12_mass_fraction",
                "must be 1 when powder.fibres = false",
            ));
        }
        if w.fibres && w.pa12_mass_fraction == 1.0 {
            return Err(SimError::invalid(
                "powder.fibres",
                "must be false when powder.pa12_mass_fraction = 1",
            ));
        }
        check_range(
            "powder.expected_packing_density",
            w.expected_packing_density,
            0.01,
            1.0,
            "",
        )?;
        check_range("powder.powder_margin", w.powder_margin, 0.1, 100.0, "")?;
        check_positive("powder.pile_length_mm", w.pile_length_mm, "mm")?;
        check_range(
            "powder.generation_solid_fraction",
            w.generation_solid_fraction,
            0.01,
            0.3,
            "",
        )?;
        check_positive(
            "powder.settle_kinetic_energy_per_body_j",
            w.settle_kinetic_energy_per_body_j,
            "J",
        )?;
        check_positive("powder.settle_max_time_ms", w.settle_max_time_ms, "ms")?;
        Ok(())
    }

    /// `[domain]`: its width against the longest fibre and the largest sphere's range.
    fn validate_domain(&self) -> Result<(), SimError> {
        let (w, p) = (&self.powder, &self.physics);
        let d = &self.domain;
        check_positive("domain.length_mm", d.length_mm, "mm")?;
        check_positive("domain.width_mm", d.width_mm, "mm")?;
        check_range("domain.bed_margin_mm", d.bed_margin_mm, 0.0, d.length_mm, "mm")?;
        let need_um = if w.fibres {
            w.fibre_length_max_um + w.fibre_diameter_um + p.skin_um
        } else {
            0.0
        };
        let range_um = 2.0 * (w.pa12_diameter_max_um + p.skin_um);
        let need_um = need_um.max(range_um);
        if d.width_mm * 1000.0 <= need_um {
            return Err(SimError::invalid(
                "domain.width_mm",
                format!(
                    "{} mm is too narrow: the periodic width must exceed {:.3} mm (the longest fibre + D_f + skin, and twice the largest sphere's range) so that nothing meets its own image",
                    d.width_mm,
                    need_um / 1000.0
                ),
            ));
        }
        Ok(())
    }

    /// `[roller]`: speeds, the pattern against |ω|, the gap against the smallest body.
    fn validate_roller(&self) -> Result<(), SimError> {
        let r = &self.roller;
        let pattern = r.pattern;
        check_range("roller.speed_mm_s", r.speed_mm_s, 0.0, 1e5, "mm/s")?;
        check_range("roller.omega_rad_s", r.omega_rad_s, 0.0, 1e5, "rad/s")?;
        if pattern == Pattern::None && r.omega_rad_s > 0.0 {
            return Err(SimError::invalid(
                "roller.omega_rad_s",
                format!(
                    "{} rad/s with roller.pattern = none: a non-rotating roller needs omega_rad_s = 0",
                    r.omega_rad_s
                ),
            ));
        }
        check_positive("roller.radius_mm", r.radius_mm, "mm")?;
        // No body passes under a gap narrower than the smallest one: refuse it up front
        // rather than run a pass that lays nothing.
        let smallest_um = if self.powder.fibres {
            self.powder.fibre_diameter_um.min(self.powder.pa12_diameter_min_um)
        } else {
            self.powder.pa12_diameter_min_um
        };
        if r.gap_um.is_finite() && r.gap_um < smallest_um {
            return Err(SimError::invalid(
                "roller.gap_um",
                format!(
                    "{} µm is narrower than the smallest body ({smallest_um} µm across): nothing could pass under the roller; allowed [{smallest_um}, 100000] µm",
                    r.gap_um
                ),
            ));
        }
        check_range("roller.gap_um", r.gap_um, 0.0, 1e5, "µm")?;
        check_range("roller.friction_factor", r.friction_factor, 0.0, 100.0, "")?;
        check_range("roller.rest_after_ms", r.rest_after_ms, 0.0, 1000.0, "ms")?;
        Ok(())
    }

    /// `[substrate]`, `[active_region]`, `[output]`.
    fn validate_substrate_region_output(&self) -> Result<(), SimError> {
        let s = &self.substrate;
        check_range("substrate.friction_factor", s.friction_factor, 0.0, 100.0, "")?;
        check_range(
            "substrate.work_of_adhesion_mj_m2",
            s.work_of_adhesion_mj_m2,
            0.0,
            1e4,
            "mJ/m²",
        )?;
        let a = &self.active_region;
        check_positive("active_region.freeze_distance_mm", a.freeze_distance_mm, "mm")?;
        check_positive("active_region.rest_speed_mm_s", a.rest_speed_mm_s, "mm/s")?;
        let o = &self.output;
        check_positive("output.interval_ms", o.interval_ms, "ms")?;
        check_range("output.heightmap_cell_um", o.heightmap_cell_um, 0.5, 1000.0, "µm")?;
        check_range("output.roi_x_min_mm", o.roi_x_min_mm, -100.0, 100.0, "mm")?;
        check_range("output.roi_x_max_mm", o.roi_x_max_mm, o.roi_x_min_mm, 100.0, "mm")?;
        check_range("output.ux_bin_um", o.ux_bin_um, 1.0, 1000.0, "µm")?;
        check_positive("output.rest_speed_mm_s", o.rest_speed_mm_s, "mm/s")?;
        check_positive("output.rest_window_ms", o.rest_window_ms, "ms")?;
        if !(o.vtk_interval_ms.is_finite() && o.vtk_interval_ms >= 0.0) {
            return Err(SimError::invalid(
                "output.vtk_interval_ms",
                format!(
                    "{} must be a finite number of ms ≥ 0 (0 = no VTK output)",
                    o.vtk_interval_ms
                ),
            ));
        }
        Ok(())
    }

    /// Density of the paper's Eq. 8 denominator: 0.7 ρ_PA12 + 0.3 ρ_CF by the mass split.
    pub fn reference_density(&self) -> f64 {
        let f = self.powder.pa12_mass_fraction;
        f * self.materials.pa12.density_kg_m3 + (1.0 - f) * self.materials.cf.density_kg_m3
    }

    /// The true density of the mixture (mass / solid volume).
    pub fn true_density(&self) -> f64 {
        let f = self.powder.pa12_mass_fraction;
        1.0 / (f / self.materials.pa12.density_kg_m3 + (1.0 - f) / self.materials.cf.density_kg_m3)
    }

    /// x of the roller's front surface at height z, relative to its lowest line (m).
    pub fn roller_front_m(&self, z: f64) -> f64 {
        let r = self.roller.radius_mm * 1e-3;
        let dz = r + self.roller.gap_um * 1e-6 - z;
        if dz <= 0.0 {
            r
        } else {
            (r * r - dz * dz).max(0.0).sqrt()
        }
    }

    /// Derived geometry: pile box, bed region, powder mass (SI). x = 0 is the start of the
    /// bed (the pile's rear edge); the bed runs to the domain length; the roller starts
    /// behind the pile, clear of it.
    pub fn layout(&self) -> Result<Layout, SimError> {
        let h = self.roller.gap_um * 1e-6;
        let width = self.domain.width_mm * 1e-3;
        let length = self.domain.length_mm * 1e-3;
        let pile_len = self.powder.pile_length_mm * 1e-3;
        let margin = self.domain.bed_margin_mm * 1e-3;
        let mass = self.powder.powder_margin
            * self.powder.expected_packing_density
            * length
            * width
            * h
            * self.reference_density();
        let solid = mass / self.true_density();
        let height = solid / (self.powder.generation_solid_fraction * pile_len * width);
        let top = height + 2.0 * self.powder.pa12_diameter_max_um * 1e-6;
        let l = Layout {
            pile_x0_m: 0.0,
            pile_x1_m: pile_len,
            pile_top_m: top,
            bed_x0_m: 0.0,
            bed_x1_m: length,
            bed_margin_m: margin,
            powder_mass_kg: mass,
            length_m: length,
            width_m: width,
            gap_m: h,
            roller_x0_m: -(self.roller_front_m(top) + 20e-6),
        };
        if pile_len > length {
            return Err(SimError::invalid(
                "powder.pile_length_mm",
                format!(
                    "{} mm is longer than the bed (domain.length_mm = {})",
                    self.powder.pile_length_mm, self.domain.length_mm
                ),
            ));
        }
        if length <= 2.0 * margin {
            return Err(SimError::invalid(
                "domain.bed_margin_mm",
                format!(
                    "{} mm leaves no bed area: twice the margin must be below domain.length_mm = {}",
                    self.domain.bed_margin_mm, self.domain.length_mm
                ),
            ));
        }
        Ok(l)
    }

    /// Signed ω_y of the roller (rad/s).
    pub fn roller_omega_y(&self) -> f64 {
        self.roller.pattern.omega_y(self.roller.omega_rad_s)
    }

    /// The scene as the engine reads it: of the roller's pattern and |ω| the engine reads
    /// only the signed ω_y ([`Scene::roller_omega_y`]), so here they are the pattern of that
    /// ω_y and its size. Two scenes with equal `physics()` are one run to the bit; forward
    /// and counter at |ω| = 0 are both the non-rotating roller (a sweep runs them once).
    pub fn physics(&self) -> Scene {
        let mut s = self.clone();
        let w = self.roller_omega_y();
        s.roller.pattern = Pattern::of_omega_y(w);
        s.roller.omega_rad_s = w.abs();
        s
    }

    /// The roller's translation velocity (m/s, along +x): the one place the scene's mm/s
    /// becomes the engine's SI.
    pub fn roller_velocity_m_s(&self) -> glam::DVec3 {
        glam::DVec3::new(self.roller.speed_mm_s * 1e-3, 0.0, 0.0)
    }

    /// Simulated species materials (SI): E and W scaled by the stiffness rule, E capped.
    pub fn simulated_species(&self) -> [Material; 2] {
        let p = &self.physics;
        let conv = |s: &Species| {
            let mut e_real = s.youngs_modulus_gpa * 1e9;
            if p.modulus_cap_gpa > 0.0 {
                e_real = e_real.min(p.modulus_cap_gpa * 1e9);
            }
            let w_real = s.surface_energy_mj_m2
                * 1e-3
                * if p.work_of_adhesion == WorkOfAdhesion::TwoGamma {
                    2.0
                } else {
                    1.0
                };
            Material {
                density_kg_m3: s.density_kg_m3,
                youngs_modulus_pa: e_real / p.stiffness_scale,
                poisson_ratio: s.poisson_ratio,
                restitution: s.restitution,
                friction: s.friction,
                rolling_friction: s.rolling_friction,
                work_of_adhesion_j_m2: if p.cohesion { w_real * self.work_scale() } else { 0.0 },
            }
        };
        [conv(&self.materials.pa12), conv(&self.materials.cf)]
    }

    /// The factor applied to real W: 1/scale (rule E) or scale^{−2/5} (rule E^2/5).
    pub fn work_scale(&self) -> f64 {
        if self.physics.work_rule == WorkRule::E {
            1.0 / self.physics.stiffness_scale
        } else {
            self.physics.stiffness_scale.powf(-0.4)
        }
    }

    /// The impact speed the contact-time step is sized for (m/s): `impact_speed_m_s`, or
    /// when 0 the roller's fastest surface point |v| + R|ω|.
    pub fn impact_speed_m_s(&self) -> f64 {
        let p = &self.physics;
        if p.impact_speed_m_s > 0.0 {
            p.impact_speed_m_s
        } else {
            self.roller.speed_mm_s.abs() * 1e-3 + self.roller.radius_mm * 1e-3 * self.roller.omega_rad_s.abs()
        }
    }

    /// The shortest Hertz contact time (s) of any pair class at the impact speed: the
    /// smallest PA12 sphere and (with fibres) the shortest fibre — its whole mass, a
    /// spherocylinder of the fibre diameter, on each of its elements (SPEC §4's m*) —
    /// against each other and the wall, with the simulated (scaled, capped) moduli. None
    /// when the speed is 0.
    pub fn shortest_contact_time_s(&self) -> Option<f64> {
        use std::f64::consts::PI;
        let v = self.impact_speed_m_s();
        if !(v > 0.0 && v.is_finite()) {
            return None;
        }
        let [pa12, cf] = self.simulated_species();
        let wall = self.simulated_wall();
        let r_s = 0.5 * self.powder.pa12_diameter_min_um * 1e-6;
        let m_s = pa12.density_kg_m3 * 4.0 / 3.0 * PI * r_s.powi(3);
        let mut bodies = vec![(r_s, m_s, pa12)];
        if self.powder.fibres {
            let r_f = 0.5 * self.powder.fibre_diameter_um * 1e-6;
            let len = (self.powder.fibre_length_min_um * 1e-6).max(2.0 * r_f);
            let volume = PI * r_f * r_f * (len - 2.0 * r_f) + 4.0 / 3.0 * PI * r_f.powi(3);
            bodies.push((r_f, cf.density_kg_m3 * volume, cf));
        }
        let e_star = |a: &Material, b: &Material| crate::material::effective_youngs_modulus(a, b);
        let t_c = |m: f64, r: f64, e: f64| crate::contact::normal::hertz_contact_time(m, r, e, v);
        let mut shortest = f64::INFINITY;
        for (k, a) in bodies.iter().enumerate() {
            shortest = shortest.min(t_c(a.1, a.0, e_star(&a.2, &wall)));
            for b in &bodies[k..] {
                let (m, r) = (a.1 * b.1 / (a.1 + b.1), a.0 * b.0 / (a.0 + b.0));
                shortest = shortest.min(t_c(m, r, e_star(&a.2, &b.2)));
            }
        }
        Some(shortest)
    }

    /// Simulated wall material (steel, scaled like the particles).
    pub fn simulated_wall(&self) -> Material {
        Material {
            density_kg_m3: 7800.0,
            youngs_modulus_pa: self.materials.wall_youngs_modulus_gpa * 1e9 / self.physics.stiffness_scale,
            poisson_ratio: self.materials.wall_poisson_ratio,
            restitution: 1.0,
            friction: 0.0,
            rolling_friction: 0.0,
            work_of_adhesion_j_m2: 0.0,
        }
    }
}

/// Maps a TOML error to the field it names (unknown field, wrong type).
fn toml_error(e: &toml::de::Error, text: &str, source: &str) -> SimError {
    let msg = e.message().replace('\n', " ");
    let Some(span) = e.span() else {
        let field = msg
            .split('`')
            .nth(1)
            .map(str::to_string)
            .unwrap_or_else(|| "scene".into());
        return SimError::invalid(field, format!("{source}: {msg}"));
    };
    let start = span.start.min(text.len());
    let before = &text[..start];
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = before[line_start..].chars().count() + 1;
    let line = text[line_start..].lines().next().unwrap_or("");
    // The dotted path: the table header above the line, and the key on it.
    let section = before[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let key = line
        .split('=')
        .next()
        .map(str::trim)
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let field = match (section, key) {
        (Some(s), Some(k)) => format!("{s}.{k}"),
        (None, Some(k)) => k.to_string(),
        (Some(s), None) => s,
        (None, None) => "scene".to_string(),
    };
    SimError::invalid(field, format!("{source}:{line_no}:{col}: {msg}"))
}

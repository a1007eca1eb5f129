//! The built-in scenes of INTERFACE.md: `default`, `quick`, `paper`, `study`.

use super::*;

/// Names and one-line descriptions of the presets.
pub const PRESETS: [(&str, &str); 4] = [
    ("default", "the explorer's scene: a whole roller pass in about a minute on 2 cores (0.9 mm bed, shortcuts stated in the file)"),
    ("quick", "the smallest complete case for tests and CI (0.6 mm bed, ~4e8 element-steps, shortcuts stated in the file)"),
    ("paper", "the paper's parameters (E/100, fibres at D/2, Δt = 0.2 Δt_R, 0.5 mm wide) on a 2 mm bed; --set domain.length_mm=100 for the full domain"),
    ("study", "the sweeps' scene (sweep fig3|fig5): `default`'s shortcuts but the active region, at the paper's 0.5 mm width, 0.9 mm bed; ρ_d seed-to-seed SD and runtime in README"),
];

/// The paper's parameters (SPEC §1–§7) on a short domain.
pub fn paper() -> Scene {
    Scene {
        name: "paper".into(),
        description: PRESETS[2].1.into(),
        seed: 1,
        material_set: "default".into(),
        materials: default_materials(),
        physics: Physics {
            cohesion: true,
            rolling_resistance: true,
            clip_normal_force: false,
            stiffness_scale: 100.0,
            work_rule: WorkRule::E,
            work_of_adhesion: WorkOfAdhesion::Table,
            modulus_cap_gpa: 0.0,
            dt_fraction: 0.2,
            skin_um: 1.0,
            gravity_m_s2: 9.81,
            max_overlap_fraction: default_max_overlap_fraction(),
            min_work_per_thread: super::default_min_work_per_thread(),
            on_wall_jam: super::JamRule::Remove,
            time_step: super::TimeStepRule::Rayleigh,
            steps_per_contact: super::default_steps_per_contact(),
            impact_speed_m_s: 0.0,
        },
        powder: Powder {
            pa12_distribution: "uniform".into(),
            pa12_diameter_min_um: 30.0,
            pa12_diameter_max_um: 70.0,
            fibres: true,
            fibre_diameter_um: 10.0,
            fibre_length_min_um: 40.0,
            fibre_length_max_um: 180.0,
            fibre_spacing_um: 5.0,
            pa12_mass_fraction: 0.7,
            expected_packing_density: 0.4,
            powder_margin: 1.5,
            pile_length_mm: 0.8,
            generation_solid_fraction: 0.12,
            settle_kinetic_energy_per_body_j: 1e-16,
            settle_max_time_ms: 6.0,
        },
        domain: Domain {
            length_mm: 2.0,
            width_mm: 0.5,
            bed_margin_mm: 0.25,
        },
        roller: RollerSpec {
            pattern: Pattern::Forward,
            speed_mm_s: 100.0,
            omega_rad_s: 2.4 * std::f64::consts::PI,
            radius_mm: 5.0,
            gap_um: 100.0,
            friction_factor: 0.5,
            rest_after_ms: 0.0,
        },
        substrate: Substrate {
            kind: SubstrateKind::Plane,
            friction_factor: 2.0,
            work_of_adhesion_mj_m2: 0.0,
        },
        active_region: ActiveRegion {
            enabled: true,
            freeze_distance_mm: 0.6,
            rest_speed_mm_s: 1.0,
        },
        output: Output {
            interval_ms: 0.25,
            heightmap_cell_um: 10.0,
            roi_x_min_mm: -0.25,
            roi_x_max_mm: 1.0,
            ux_bin_um: 25.0,
            rest_speed_mm_s: 1.0,
            rest_window_ms: 0.5,
            vtk_interval_ms: 0.0,
        },
    }
}

/// The smallest complete case: SPEC §6's shortcuts, each stated.
pub fn quick() -> Scene {
    let mut s = paper();
    s.name = "quick".into();
    s.description = "shortcuts: E/1000 and W/1000 (pull-off/weight 10× below the paper's), CF modulus capped at PA12's (Δt ×10), fibre elements spaced D_f (half the elements), Δt = 0.25 Δt_R, 0.21 mm periodic width, 0.6 mm bed, active region: bodies slower than 5 mm/s frozen 0.3 mm behind the roller or out of its reach ahead; see the accuracy report for what each costs".into();
    s.physics.stiffness_scale = 1000.0;
    s.physics.modulus_cap_gpa = 2.3;
    s.physics.dt_fraction = 0.25;
    s.physics.skin_um = 2.0;
    s.powder.fibre_spacing_um = 10.0;
    s.powder.pile_length_mm = 0.45;
    s.powder.settle_max_time_ms = 15.0;
    s.powder.generation_solid_fraction = 0.15;
    s.powder.settle_kinetic_energy_per_body_j = 5e-15;
    s.domain.width_mm = 0.21;
    s.domain.length_mm = 0.6;
    s.domain.bed_margin_mm = 0.1;
    s.active_region.freeze_distance_mm = 0.3;
    s.active_region.rest_speed_mm_s = 5.0;
    s.output.interval_ms = 0.2;
    s
}

/// The explorer's scene: like `quick`, a little larger.
pub fn default_scene() -> Scene {
    let mut s = quick();
    s.name = "default".into();
    s.description = format!(
        "the explorer's scene; {}",
        s.description.replace(
            "0.21 mm periodic width, 0.6 mm bed",
            "0.21 mm periodic width, 0.9 mm bed"
        )
    );
    s.domain.length_mm = 0.9;
    s.powder.pile_length_mm = 0.6;
    s
}

/// The sweeps' scene: `default` at the paper's periodic width (0.5 mm) and without the active
/// region. The bed is 3.6× `quick`'s in area, which the seed-to-seed spread of ρ_d needs (it
/// falls about as 1/√area: the deposited mass is a few hundred bodies). Every body is
/// integrated throughout: freezing resting bodies biased forward − counter at 100 mm/s by
/// +0.030 ± 0.012 (8 seeds, paired; docs/study.md) for ~1.45× less work. Every other shortcut
/// is `quick`'s, priced in the accuracy report and stated in each sweep's `claims.md`.
pub fn study() -> Scene {
    let mut s = default_scene();
    s.name = "study".into();
    s.description = format!(
        "the sweeps' scene; {}",
        s.description
            .replace("the explorer's scene; ", "")
            .replace(
                "0.21 mm periodic width, 0.9 mm bed",
                "the paper's 0.5 mm periodic width, 0.9 mm bed"
            )
            .replace(
                ", active region: bodies slower than 5 mm/s frozen 0.3 mm behind the roller or out of its reach ahead",
                "; no active region (every body integrated throughout)"
            )
    );
    s.domain.width_mm = 0.5;
    s.active_region.enabled = false;
    s
}

/// A preset by name.
pub fn preset(name: &str) -> Result<Scene, SimError> {
    match name {
        "default" => Ok(default_scene()),
        "quick" => Ok(quick()),
        "paper" => Ok(paper()),
        "study" => Ok(study()),
        other => Err(SimError::invalid(
            "--preset",
            format!(
                "`{other}` is not a preset; one of: {}",
                PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
            ),
        )),
    }
}

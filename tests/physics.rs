//! Physics verification (issue #2): every case of `spreadscope validate`, asserted.
//!
//! Each case states its tolerances in `src/verify/validate/`; a failing check prints the table.
//! Element-step budgets (run optimised, `cargo test --release`): the impacts are two-body
//! (≤ 2e6 element-steps in all), the energy gas ~2e7, the determinism pour 5 × 2e6.

use spreadscope::verify::validate::{self, Check};

fn assert_all(name: &str, checks: Vec<Check>) {
    assert!(!checks.is_empty(), "{name}: no checks ran");
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.pass).collect();
    assert!(failed.is_empty(), "{name} failed:\n{}", validate::table(&checks));
}

fn case(name: &str) {
    let c = validate::all_cases()
        .into_iter()
        .find(|c| c.name == name)
        .expect("case exists");
    assert_all(name, (c.run)());
}

#[test]
fn hertz_closed_forms_and_second_order() {
    case("hertz");
}

#[test]
fn chung_ooi_tests_1_to_3_normal_impacts() {
    case("chung-ooi-1-3");
}

#[test]
fn chung_ooi_tests_4_to_6_oblique_impacts() {
    case("chung-ooi-4-6");
}

#[test]
fn chung_ooi_tests_7_and_8_spinning_pairs() {
    case("chung-ooi-7-8");
}

#[test]
fn restitution_unclipped_and_clipped() {
    case("restitution");
}

#[test]
fn tangential_dashpot_damps_the_slip_oscillation() {
    case("tangential-damping");
}

#[test]
fn jkr_pull_off_and_critical_overlap() {
    case("jkr");
}

#[test]
fn rolling_resistance_decelerates_at_five_sevenths_mu_r_g() {
    case("rolling");
}

#[test]
fn sliding_sphere_rolls_on_at_five_sevenths() {
    case("sliding");
}

#[test]
fn cohesive_sphere_slides_at_the_elastic_coulomb_limit() {
    case("sliding-cohesive");
}

#[test]
fn fibre_tipping_under_gravity_matches_converged_and_closed_form() {
    case("fibre-tipping");
}

#[test]
fn elastic_gas_conserves_energy() {
    case("energy");
}

#[test]
fn thread_count_determinism() {
    case("determinism");
}

#[test]
fn the_suite_lists_every_case_once() {
    let names: Vec<&str> = validate::all_cases().iter().map(|c| c.name).collect();
    let mut sorted = names.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len());
    assert_eq!(names.len(), 20);
}

#[test]
fn fibre_mass_properties_of_the_union() {
    case("fibre-mass");
}

#[test]
fn fibre_torque_free_tumbling() {
    case("fibre-tumbling");
}

#[test]
fn fibre_dropped_tilted_comes_to_rest_flat() {
    case("fibre-resting");
}

#[test]
fn fibre_sliding_along_and_across_its_axis() {
    case("fibre-sliding");
}

#[test]
fn fibre_struck_off_centre_matches_impact_theory() {
    case("fibre-struck");
}

#[test]
fn fibre_pairs_parallel_and_crossing() {
    case("fibre-pairs");
}

#[test]
fn fibre_determinism() {
    case("fibre-determinism");
}

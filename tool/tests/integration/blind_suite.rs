//! The blind suite's fast subset (issue 7): concealed cases generated from seeds the diagnosis was
//! never developed on, diagnosed without their answers, then scored. The full suite is
//! `cargo run --release -- suite --full` (its scoreboard is in the README).

use rotormix_tool::cli::score::run_suite;

#[test]
fn fast_subset_of_the_blind_suite_passes() {
    let dir = std::env::temp_dir().join(format!("rotormix-blind-{}", std::process::id()));
    let scores = run_suite(&dir, false).expect("suite runs");
    let _ = std::fs::remove_dir_all(&dir);
    let failed: Vec<String> = scores.iter().filter(|s| !s.pass).map(rotormix_tool::score::case_line).collect();
    assert!(failed.is_empty(), "blind cases failed:\n{}", failed.join("\n"));
}

/// An effect whose signature lies in one cross-validation fold (the excitation flight's one low
/// hover, for `ground_effect`) cannot be held out by blocked folds; its physical regressor fixes
/// its support, so it is tested in sample. The full suite's vibrating ground-effect case.
#[test]
fn ground_effect_confined_to_one_low_hover_is_found() {
    full_suite_case_passes("ground_effect-vibrating");
}

/// Axial inflow (outside the catalogue) shares `rotor_drag`'s dz signature at nearly constant
/// thrust: rotor drag entered the selection first, then the discovered c·v_z term took its share
/// and left it explaining nothing. Backward elimination drops what the later entries made
/// redundant. The full suite's vibrating axial-inflow case.
#[test]
fn an_entry_made_redundant_by_a_discovered_term_leaves() {
    full_suite_case_passes("outside-axial_inflow-vibrating");
}

/// A recording that keeps every 4th command of a faster controller makes the roll and pitch torque
/// response look a few per cent weaker (an apparent inertia: the torque-gain floor). Before the
/// final selection was checked against that floor, the thrust curve's scale took it and a mass
/// (2.5 % light) put acc_z back. The full suite's vibrating thrust-curve case, on its most agile
/// vehicle (ε = 3.2 % on roll).
#[test]
fn a_thrust_scale_does_not_take_the_torque_gain_floor() {
    full_suite_case_passes("thrust_curve-vibrating");
}

/// A force through the centre of mass moves only the accelerometer channels. On the clean
/// accelerometer-bias case a windowed force of 0.4 % of the weight fitted four 0.3 s windows on the
/// rate doublets' steps, where the torque channels depart too; such windows are now refused.
#[test]
fn a_windowed_force_is_not_fitted_to_the_manoeuvres_transients() {
    full_suite_case_passes("acc_bias-clean");
}

/// Generates the full suite's case `name`, diagnoses it blind and scores it.
fn full_suite_case_passes(name: &str) {
    use rotormix_tool::cli::score::suite_cases;
    use rotormix_tool::conceal::{generate, write_case};
    let case = suite_cases(true).into_iter().find(|c| c.name == name).expect("the case");
    let dir = std::env::temp_dir().join(format!("rotormix-{name}-{}", std::process::id()));
    write_case(&dir, &generate(&case.spec).expect("generates"), true).expect("writes");
    let score = rotormix_tool::score::score_case(&dir).expect("scores");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(score.pass, "{}", rotormix_tool::score::case_line(&score));
}

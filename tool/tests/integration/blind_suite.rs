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

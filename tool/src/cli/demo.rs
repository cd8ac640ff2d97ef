//! The main job (`rotormix` with no arguments): conceal an effect in a simulated flight, diagnose
//! the recording blind against the nominal model, print the report, then open the sealed answer
//! and compare; the HTML report is written next to the case.

use crate::cli::diagnose::{run_and_keep, DiagnoseArgs};
use crate::conceal::{generate, read_answer, write_case, ConcealSpec, Noise, Selection};
use crate::score::{case_line, compare};
use std::path::Path;
use std::time::Instant;

/// Seed of the demo case (any seed works: `rotormix conceal --seed N` makes others).
pub const DEMO_SEED: u64 = 20_261_213;

/// Runs the demo into `dir` (`dir/case/` holds the case, `dir/report/` the HTML report).
pub fn run(dir: &Path) -> Result<(), String> {
    let case_dir = dir.join("case");
    let spec = ConcealSpec::new(Selection::Random, DEMO_SEED, Noise::Vibrating);
    println!("rotormix demo: concealing one effect of the catalogue in a simulated flight (seed {DEMO_SEED}, vibrating airframe)...");
    let case = generate(&spec).map_err(|e| e.to_string())?;
    write_case(&case_dir, &case, true).map_err(|e| e.to_string())?;
    println!(
        "  {} s flight, {} rows; the answer is sealed in {}\n",
        case.recording.duration().round(),
        case.recording.len(),
        case_dir.join("answer.json").display()
    );
    let args = DiagnoseArgs {
        out: Some(dir.join("report")),
        ..DiagnoseArgs::new(case_dir.join("recording.csv"), Some(case_dir.join("nominal.toml")))
    };
    let start = Instant::now();
    let diagnosis = run_and_keep(&args)?;
    let seconds = start.elapsed().as_secs_f64();
    // Only now is the answer opened.
    let answer = read_answer(&case_dir.join("answer.json")).map_err(|e| e.to_string())?;
    println!("\nthe sealed answer:");
    for e in &answer.effects {
        let params: Vec<String> = e
            .parameters
            .iter()
            .map(|(k, v)| format!("{k} = {}", crate::diagnose::report::param_text(v, None)))
            .collect();
        println!("  {}: {}", e.effect, params.join(", "));
    }
    if answer.effects.is_empty() {
        println!("  nothing was concealed (a null case)");
    }
    let score = compare(&case_dir, &answer, diagnosis, seconds);
    println!("\n{}", case_line(&score));
    println!("\nopen {} in a browser for the plots.", dir.join("report").join("report.html").display());
    Ok(())
}

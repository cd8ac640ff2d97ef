//! The rotor-health failure flights of the multirotor issue and their healthy twins
//! (`rotormix_tool::sim::health`), one line each:
//!
//! `cargo run --release -p rotormix-tool --example health_flights [SEEDS]`
//!
//! Flies each flight with seeds 1..=SEEDS (default 5) and prints the detection delay, the fitness
//! estimated at the detection and at the end, the false alarms and the position errors.
use rotormix_tool::sim::health::{health_flight, Failure, DURATION, ONSET, RECOVERY};

fn main() {
    let seeds: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    println!(
        "hover at 1 m for {DURATION} s, event at {ONSET} s; errors: max over the 2 s before, the {RECOVERY} s after, then to the end"
    );
    println!("| flight | seed | delay ms | γ̂ at alarm | γ̂ at end | false alarms | error before mm | transient mm | recovered mm |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for failure in Failure::ALL {
        for failing in [true, false] {
            for seed in 1..=seeds {
                let f = match health_flight(failure, failing, seed) {
                    Ok(f) => f,
                    Err(e) => {
                        eprintln!("{}: {e}", failure.label());
                        std::process::exit(1);
                    }
                };
                let label =
                    if failing { failure.label().to_string() } else { format!("{} healthy twin", failure.label()) };
                let ms = |x: Option<f64>| x.map_or("–".to_string(), |d| format!("{:.0}", d * 1e3));
                let g = |x: Option<f64>| x.map_or("–".to_string(), |g| format!("{g:.3}"));
                println!(
                    "| {label}{} | {seed} | {} | {} | {:.3} | {} | {:.1} | {:.1} | {:.1} |",
                    if f.crashed { " CRASHED" } else { "" },
                    ms(f.delay),
                    g(f.gamma_at_detection),
                    f.gamma_at_end,
                    f.false_alarms,
                    f.error_before * 1e3,
                    f.error_transient * 1e3,
                    f.error_recovered * 1e3,
                );
            }
        }
    }
}

//! `rotormix fleet DIR_OR_FILE_OR_PATTERN... --out DIR [--jobs N]`: many recordings and ULogs
//! diagnosed in one batch ([`crate::fleet`]).

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

/// The arguments of `rotormix fleet` as plain data.
#[derive(Clone, Debug)]
pub struct FleetArgs {
    /// Folders (searched recursively), files, or patterns (`*`, `?` in the last component).
    pub inputs: Vec<PathBuf>,
    /// The output folder.
    pub out: PathBuf,
    /// Threads; `None`: every core.
    pub jobs: Option<usize>,
}

/// The summary files written into the output folder (beside one folder per flight).
pub const SUMMARY_FILES: [&str; 5] = ["flights.csv", "findings.csv", "errors.csv", "findings.parquet", "trends.csv"];

/// `rotormix fleet`.
pub fn run(args: &FleetArgs) -> Result<(), String> {
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err("--jobs: give at least 1".into());
    }
    let inputs: Vec<&Path> = args.inputs.iter().map(PathBuf::as_path).collect();
    let files: Vec<PathBuf> = SUMMARY_FILES.iter().map(|f| args.out.join(f)).collect();
    let file_refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    crate::io::check_outputs(&inputs, &file_refs, &[&args.out]).map_err(|e| e.to_string())?;
    let progress = std::io::stderr().is_terminal() && std::env::var_os("CI").is_none();
    let s = crate::fleet::fleet(&args.inputs, &args.out, jobs, progress)?;
    let r = s.run;
    println!(
        "{} flights: {} diagnosed, {} failed, {} already done ({:.1} s on {jobs} threads{})",
        s.flights,
        r.diagnosed,
        r.failed,
        r.skipped,
        r.seconds,
        if r.diagnosed + r.failed > 0 {
            format!(
                ", {:.1} flights/min, {:.2} MB/s",
                60.0 * (r.diagnosed + r.failed) as f64 / r.seconds.max(1e-9),
                r.bytes as f64 / 1e6 / r.seconds.max(1e-9)
            )
        } else {
            String::new()
        }
    );
    println!(
        "{} reports, {} findings, {} discovered, {} errors: {}/{{flights.csv, findings.csv, findings.parquet, \
         discovered.csv, errors.csv}}",
        s.tables.reports,
        s.tables.findings,
        s.tables.discovered,
        s.tables.errors,
        args.out.display()
    );
    for p in &s.trend_files {
        println!("wrote {}", p.display());
    }
    Ok(())
}

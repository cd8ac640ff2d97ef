//! A fleet of logs diagnosed in one batch (`rotormix fleet`): every PX4 ULog and recording CSV
//! under the inputs ([`discover`]), diagnosed in parallel into one folder per flight ([`run`]),
//! then the summary tables ([`tables`]) and per-vehicle trends ([`trends`]).
//!
//! A broken log never stops the batch: it becomes a row of `errors.csv`. A rerun diagnoses only
//! the flights whose recording is new or changed (path, size and modification time). Memory is
//! bounded by one diagnosis per thread and one Parquet row group.

pub mod discover;
pub mod run;
pub mod tables;
pub mod trends;

use std::path::{Path, PathBuf};

/// What a fleet run did.
#[derive(Clone, Debug, PartialEq)]
pub struct FleetSummary {
    /// Flights found.
    pub flights: usize,
    /// The diagnosis run.
    pub run: run::RunSummary,
    /// The tables.
    pub tables: tables::TableSummary,
    /// The trend files written.
    pub trend_files: Vec<PathBuf>,
}

/// Diagnoses the flights of `inputs` into `out` on `jobs` threads, then writes the tables and trends.
pub fn fleet(inputs: &[PathBuf], out: &Path, jobs: usize, progress: bool) -> Result<FleetSummary, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create the folder: {e}", out.display()))?;
    let flights = discover::discover(inputs, out)?;
    let run = run::run(&flights, out, jobs, progress)?;
    let tables = tables::write(&flights, out)?;
    let trend_files = trends::write(&tables.trends, out)?;
    Ok(FleetSummary { flights: flights.len(), run, tables, trend_files })
}

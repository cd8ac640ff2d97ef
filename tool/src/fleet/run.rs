//! Diagnosing the flights of a fleet in parallel, one folder per flight under `OUT/flights/ID/`:
//! `report.json` (spec section 3) or `error.txt`, and `source.txt`, the recording's path, size and
//! modification time, by which a rerun knows the flight is done.

use super::discover::FlightSource;
use crate::cli::diagnose::{report_of, DiagnoseArgs};
use crate::io;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// What became of one flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Diagnosed now.
    Diagnosed,
    /// Refused or failed now (its `error.txt` says why).
    Failed,
    /// Done by an earlier run, for the same recording.
    Skipped,
}

/// The counts and time of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Flights diagnosed now.
    pub diagnosed: usize,
    /// Flights that failed now.
    pub failed: usize,
    /// Flights an earlier run had done.
    pub skipped: usize,
    /// Bytes of the recordings diagnosed or failed now.
    pub bytes: u64,
    /// Wall time, s.
    pub seconds: f64,
}

/// The folder of one flight's results.
pub fn flight_dir(out: &Path, id: &str) -> PathBuf {
    out.join("flights").join(id)
}

/// The stamp of a recording: path, size and modification time.
fn stamp(recording: &Path) -> String {
    let meta = std::fs::metadata(recording).ok();
    let size = meta.as_ref().map_or(0, |m| m.len());
    let modified = meta
        .and_then(|m| m.modified().ok())
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos());
    format!("{}\n{size}\n{modified}\n", recording.display())
}

/// `true` when an earlier run finished this flight for the same recording.
fn done(dir: &Path, recording: &Path) -> bool {
    let finished = dir.join("report.json").is_file() || dir.join("error.txt").is_file();
    finished && std::fs::read_to_string(dir.join("source.txt")).is_ok_and(|s| s == stamp(recording))
}

/// Diagnoses one flight: the report, or the error as text. A panic inside the diagnosis is caught
/// and becomes an error, so that one flight never stops the batch.
fn diagnose_one(f: &FlightSource) -> Result<crate::report::Report, String> {
    let args = DiagnoseArgs::new(f.recording.clone(), f.model.clone());
    std::panic::catch_unwind(|| report_of(&args)).unwrap_or_else(|_| {
        Err(format!("{}: internal error while diagnosing (please report it)", f.recording.display()))
    })
}

/// Diagnoses one flight into its folder, unless an earlier run did.
fn process(out: &Path, f: &FlightSource) -> Result<Outcome, String> {
    let dir = flight_dir(out, &f.id);
    if done(&dir, &f.recording) {
        return Ok(Outcome::Skipped);
    }
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (report, error) = (dir.join("report.json"), dir.join("error.txt"));
    // The stamp goes last: an interrupted flight is redone.
    let _ = std::fs::remove_file(dir.join("source.txt"));
    let outcome = match diagnose_one(f) {
        Ok(r) => {
            r.write(&report).map_err(|e| e.to_string())?;
            let _ = std::fs::remove_file(&error);
            Outcome::Diagnosed
        }
        Err(e) => {
            io::write_atomic(&error, format!("{e}\n").as_bytes()).map_err(|e| e.to_string())?;
            let _ = std::fs::remove_file(&report);
            Outcome::Failed
        }
    };
    io::write_atomic(&dir.join("source.txt"), stamp(&f.recording).as_bytes()).map_err(|e| e.to_string())?;
    Ok(outcome)
}

/// Caps the C library's malloc arenas at `n` (glibc on Linux; elsewhere nothing). By default glibc
/// gives threads that allocate concurrently their own arenas, up to eight per core, and the memory
/// one flight's diagnosis frees stays reserved in them: over a batch the peak memory grows with the
/// arenas ever used, not with one diagnosis. Measured on 17 flights of one worker
/// (`rotormix fleet DIR --jobs 1`, GNU time's peak RSS): 237 MB with glibc's default, 170 MB with
/// one arena, the same CPU time.
fn limit_malloc_arenas(n: usize) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn mallopt(param: std::ffi::c_int, value: std::ffi::c_int) -> std::ffi::c_int;
        }
        /// glibc's `M_ARENA_MAX` (malloc.h).
        const M_ARENA_MAX: std::ffi::c_int = -8;
        let n = std::ffi::c_int::try_from(n.max(1)).unwrap_or(std::ffi::c_int::MAX);
        // SAFETY: mallopt only sets a tunable of glibc's allocator; it takes two integers, touches
        // no Rust memory and is safe to call at any time (it returns 0 when it refuses the value,
        // which changes nothing).
        unsafe {
            mallopt(M_ARENA_MAX, n);
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    let _ = n;
}

/// Diagnoses every flight on `jobs` threads (each takes the next flight when it is free), with a
/// progress bar on stderr when it is a terminal. Memory is one diagnosis per thread (the malloc
/// arenas capped at one per thread, [`limit_malloc_arenas`]).
pub fn run(flights: &[FlightSource], out: &Path, jobs: usize, progress: bool) -> Result<RunSummary, String> {
    let start = Instant::now();
    limit_malloc_arenas(jobs);
    let bar = if progress { ProgressBar::new(flights.len() as u64) } else { ProgressBar::hidden() };
    if progress {
        bar.set_draw_target(ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} flights, {elapsed} ({eta} left) {msg}") {
            bar.set_style(style);
        }
    }
    let next = AtomicUsize::new(0);
    let counts: [AtomicUsize; 3] = Default::default();
    let bytes = AtomicUsize::new(0);
    let first_error = std::sync::Mutex::new(None::<String>);
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(f) = flights.get(i) else { break };
                match process(out, f) {
                    Ok(outcome) => {
                        counts[outcome as usize].fetch_add(1, Ordering::Relaxed);
                        if outcome != Outcome::Skipped {
                            let len = std::fs::metadata(&f.recording).map_or(0, |m| m.len());
                            bytes.fetch_add(len as usize, Ordering::Relaxed);
                        }
                    }
                    // Only the fleet's own output can fail here (a full disk, a read-only folder).
                    Err(e) => {
                        first_error.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
                        break;
                    }
                }
                bar.set_message(f.id.clone());
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let c = |o: Outcome| counts[o as usize].load(Ordering::Relaxed);
    Ok(RunSummary {
        diagnosed: c(Outcome::Diagnosed),
        failed: c(Outcome::Failed),
        skipped: c(Outcome::Skipped),
        bytes: bytes.load(Ordering::Relaxed) as u64,
        seconds: start.elapsed().as_secs_f64(),
    })
}

//! `rotormix conceal --out DIR [--effect ID]... [--seed N] [--noise clean|vibrating] [--force]`:
//! generates a blind case (see [`crate::conceal`] and `docs/conceal.md`). It prints what was written
//! but never which effects were concealed: those are sealed in `DIR/answer.json`.

use crate::conceal::{self, ConcealSpec, Noise, Selection, ANSWER_FILE, NOMINAL_FILE, RECORDING_FILE};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The files of a case, written into its directory.
pub const CASE_FILES: [&str; 3] = [RECORDING_FILE, NOMINAL_FILE, ANSWER_FILE];

/// The arguments of `rotormix conceal` as plain data (the binary parses them from the command line).
#[derive(Clone, Debug)]
pub struct ConcealArgs {
    /// Directory for recording.csv, nominal.toml and the sealed answer.json (created if needed).
    pub out: PathBuf,
    /// Effect to conceal (repeatable, or comma separated); `none` for a null case. Default: one
    /// drawn at random.
    pub effects: Vec<String>,
    /// Seed fixing the whole case (default: drawn from the clock and printed).
    pub seed: Option<u64>,
    /// Sensor noise: clean (motion-capture grade) or vibrating.
    pub noise: String,
    /// Replace a case already in DIR (an existing answer.json).
    pub force: bool,
}

/// The spec these arguments ask for (a missing seed is drawn from the clock).
pub fn spec(args: &ConcealArgs) -> Result<ConcealSpec, String> {
    let (effects, unmodelled) = Selection::parse_with_unmodelled(&args.effects).map_err(|e| e.to_string())?;
    let noise: Noise = args.noise.parse().map_err(|e| format!("--noise: {e}"))?;
    let seed = args.seed.unwrap_or_else(|| {
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        (now.as_nanos() as u64) % 1_000_000_000
    });
    Ok(ConcealSpec { unmodelled, ..ConcealSpec::new(effects, seed, noise) })
}

/// `rotormix conceal`.
pub fn run(args: &ConcealArgs) -> Result<(), String> {
    let spec = spec(args)?;
    let answer_path = args.out.join(ANSWER_FILE);
    if answer_path.exists() && !args.force {
        return Err(conceal::ConcealError::Exists(args.out.clone()).to_string());
    }
    let files: Vec<PathBuf> = CASE_FILES.iter().map(|f| args.out.join(f)).collect();
    let file_refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    crate::io::check_outputs(&[], &file_refs, &[&args.out]).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let case = conceal::generate(&spec).map_err(|e| e.to_string())?;
    conceal::write_case(&args.out, &case, args.force).map_err(|e| e.to_string())?;
    let f = &case.answer.flight;
    println!(
        "rotormix conceal: seed {}, noise {}, {:.1} s flight, {} rows at {:.0} Hz, generated in {:.1} s",
        spec.seed,
        spec.noise.name(),
        f.duration,
        f.rows,
        f.record_hz,
        started.elapsed().as_secs_f64()
    );
    let concealed = match &spec.effects {
        Selection::Random => "one effect drawn at random".to_string(),
        Selection::Null => "no effect (a null case)".to_string(),
        Selection::Effects(v) => format!("{} effect(s)", v.len()),
    };
    let concealed = match spec.unmodelled.len() {
        0 => concealed,
        n => format!("{concealed} and {n} outside the catalogue"),
    };
    println!("  concealed: {concealed}; the answer is sealed in {}", answer_path.display());
    for file in CASE_FILES {
        println!("  wrote {}", args.out.join(file).display());
    }
    Ok(())
}

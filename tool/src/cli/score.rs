//! `rotormix score DIR...` (diagnose concealed cases blind, compare with their sealed answers) and
//! `rotormix suite --out DIR [--full]` (generate the blind suite, then score it).

use crate::conceal::{generate, producible, write_case, ConcealSpec, Noise, Selection};
use crate::physics::effects::EffectKind;
use crate::score::{case_line, score_case, scoreboard, CaseScore};
use crate::sim::unmodelled::UnmodelledKind;
use std::path::{Path, PathBuf};

/// The arguments of `rotormix score` as plain data (the binary parses them from the command line).
#[derive(Clone, Debug)]
pub struct ScoreArgs {
    /// Case directories written by `rotormix conceal` (recording.csv, nominal.toml, answer.json).
    pub dirs: Vec<PathBuf>,
}

/// The arguments of `rotormix suite` as plain data (the binary parses them from the command line).
#[derive(Clone, Debug)]
pub struct SuiteArgs {
    /// Directory for the generated cases (one sub-directory per case).
    pub out: PathBuf,
    /// The full suite (every effect at both noise levels, null and two-effect cases); without it,
    /// the fast subset CI runs.
    pub full: bool,
}

/// Seeds of the blind suite. They were drawn once (from the system clock, 2026-12-13) for the
/// suite and are not used anywhere in the diagnosis code or its development tests.
pub const SUITE_SEEDS: [u64; 8] = [
    0x9E6B_34F1_0C2D_7A15,
    0x51C7_A0D3_88E4_1B29,
    0x2F08_6DB9_E735_C441,
    0xC3A4_17E2_5B90_6D3F,
    0x7D1E_F402_9A6C_28B7,
    0xE85A_3C61_04D7_9F12,
    0x16F3_B8A7_C259_E064,
    0xA470_5E1D_63FB_0C98,
];

/// One case of the suite.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SuiteCase {
    /// Sub-directory name.
    pub name: String,
    /// What it conceals.
    pub spec: ConcealSpec,
}

fn effects(list: &[EffectKind]) -> Selection {
    Selection::Effects(list.to_vec())
}

/// The cases of the suite: every producible effect at both noise levels, three null and three
/// two-effect cases per noise level (`full`); or a fast subset of five cases.
pub fn suite_cases(full: bool) -> Vec<SuiteCase> {
    use EffectKind::{BatterySag, ComOffset, Mass, MotorDelay, RotorDrag, RotorFitness};
    let pairs = [[RotorDrag, MotorDelay], [Mass, ComOffset], [BatterySag, RotorFitness]];
    let mut cases = Vec::new();
    let mut push = |name: String, effects: Selection, seed: u64, noise: Noise| {
        cases.push(SuiteCase { name, spec: ConcealSpec::new(effects, seed, noise) });
    };
    if !full {
        push("rotor_drag-clean".into(), effects(&[RotorDrag]), SUITE_SEEDS[0], Noise::Clean);
        push("motor_delay-vibrating".into(), effects(&[MotorDelay]), SUITE_SEEDS[1], Noise::Vibrating);
        push("mass-clean".into(), effects(&[Mass]), SUITE_SEEDS[2], Noise::Clean);
        push("null-vibrating".into(), Selection::Null, SUITE_SEEDS[3], Noise::Vibrating);
        push("pair-rotor_drag+motor_delay-clean".into(), effects(&pairs[0]), SUITE_SEEDS[4], Noise::Clean);
        return cases;
    }
    for (k, &kind) in producible().iter().enumerate() {
        for (n, noise) in [Noise::Clean, Noise::Vibrating].into_iter().enumerate() {
            let seed = SUITE_SEEDS[(k + n) % SUITE_SEEDS.len()] ^ (k as u64 * 0x1000_0001);
            push(format!("{kind}-{}", noise.name()), effects(&[kind]), seed, noise);
        }
    }
    for (n, noise) in [Noise::Clean, Noise::Vibrating].into_iter().enumerate() {
        for i in 0..3 {
            push(format!("null{i}-{}", noise.name()), Selection::Null, SUITE_SEEDS[i + 3 * n] ^ 0xAB, noise);
            let p = pairs[i];
            push(format!("pair-{}+{}-{}", p[0], p[1], noise.name()), effects(&p), SUITE_SEEDS[7 - i - n] ^ 0xCD, noise);
        }
    }
    // Physics outside the catalogue, scored separately: the diagnosis has no hypothesis for it.
    for (k, kind) in UnmodelledKind::ALL.into_iter().enumerate() {
        for (n, noise) in [Noise::Clean, Noise::Vibrating].into_iter().enumerate() {
            let seed = SUITE_SEEDS[(k + n + 5) % SUITE_SEEDS.len()] ^ ((k as u64 + 1) * 0xEF00_0EF1);
            let spec = ConcealSpec { unmodelled: vec![kind], ..ConcealSpec::new(Selection::Null, seed, noise) };
            cases.push(SuiteCase { name: format!("outside-{kind}-{}", noise.name()), spec });
        }
    }
    cases
}

/// Scores the cases and prints one line each and the scoreboard.
fn score_all(dirs: &[PathBuf]) -> Result<Vec<CaseScore>, String> {
    let mut scores = Vec::new();
    for d in dirs {
        let s = score_case(d).map_err(|e| format!("{}: {e}", d.display()))?;
        println!("{}", case_line(&s));
        scores.push(s);
    }
    println!("\n{}", scoreboard(&scores));
    Ok(scores)
}

/// Runs `rotormix score`.
pub fn run(args: &ScoreArgs) -> Result<(), String> {
    score_all(&args.dirs).map(drop)
}

/// Generates the suite's cases under `out` and scores them; returns the scores.
pub fn run_suite(out: &Path, full: bool) -> Result<Vec<CaseScore>, String> {
    let cases = suite_cases(full);
    let case_dirs: Vec<PathBuf> = cases.iter().map(|c| out.join(&c.name)).collect();
    let files: Vec<PathBuf> =
        case_dirs.iter().flat_map(|d| super::conceal::CASE_FILES.iter().map(move |f| d.join(f))).collect();
    let file_refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let dir_refs: Vec<&Path> = std::iter::once(out).chain(case_dirs.iter().map(PathBuf::as_path)).collect();
    crate::io::check_outputs(&[], &file_refs, &dir_refs).map_err(|e| e.to_string())?;
    let mut dirs = Vec::new();
    for c in cases {
        let dir = out.join(&c.name);
        let case = generate(&c.spec).map_err(|e| format!("{}: {e}", c.name))?;
        write_case(&dir, &case, true).map_err(|e| format!("{}: {e}", c.name))?;
        dirs.push(dir);
    }
    println!("blind suite: {} cases in {}\n", dirs.len(), out.display());
    score_all(&dirs)
}

/// Runs `rotormix suite`.
pub fn run_suite_cmd(args: &SuiteArgs) -> Result<(), String> {
    run_suite(&args.out, args.full).map(drop)
}

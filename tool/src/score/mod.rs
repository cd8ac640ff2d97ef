//! The blind scoreboard of issue 7: run the diagnosis on concealed cases without looking at their
//! sealed answers, then compare.
//!
//! A case **passes** when
//! * for a null case, the verdict is `consistent` (no finding);
//! * otherwise every concealed effect is among the findings with its parameters within the
//!   per-parameter tolerance of the effect registry ([`crate::physics::registry::ParamSpec::score`],
//!   issue 7's list completed for every effect, below), time-limited effects have overlapping
//!   windows, and no finding names an effect that was not concealed (a *false alarm*).
//!
//! Physics outside the catalogue (`axial_inflow`, `rate_damping`: [`crate::sim::unmodelled`]) is
//! scored separately: such a case passes when no finding names a catalogue effect that was not
//! concealed and a `discovered` entry names, for every concealed piece, one of the channel and
//! feature pairs that express it ([`UnmodelledKind::signature`]). The scorer knows them; the
//! diagnosis does not.
//!
//! A concealed effect that comes out under `confounded` counts as not detected (the tool did not
//! commit to it), but is listed, since saying "these two cannot be told apart here" is honest.
//!
//! | effect | parameter | tolerance |
//! |---|---|---|
//! | `rotor_drag` | dx, dy, dz | 20 % or 0.05 1/s |
//! | `body_drag` | cd | 20 % or 0.001 kg/m |
//! | `motor_asymmetry` | alpha_up, alpha_down | 25 % or 3 ms |
//! | `motor_delay` | delay | 30 % or 3 ms |
//! | `rotor_fitness` | fitness | 0.03 |
//! | `rotor_fault` | rotor | exact; onset 1 s; gamma 0.03 |
//! | `battery_sag` | exponent | 20 % or 0.2; v_ref is the model's reference, not scored |
//! | `ground_effect` | rotor_radius | 25 % or 0.01 m |
//! | `com_offset` | x, y | 25 % or 2 mm |
//! | `external_force` | force | 20 % or 0.02 N |
//! | `mass` | mass | 3 % |
//! | `inertia` | inertia | 15 % |
//! | `gyro_bias` | bias | 25 % or 2 mrad/s |
//! | `acc_bias` | bias | 25 % or 0.03 m/s² |
//! | `rotor_inertia` | j_rotor | 30 % or 5·10⁻⁶ kg m² |
//! | `rotor_moment` | kx, ky | 25 % |
//! | `thrust_curve`, `drag_torque_curve` | coefficients | 10 % or 2 % of the largest coefficient |

use crate::conceal::{read_answer, Answer, AnswerEffect};
use crate::diagnose::{diagnose, Diagnosis, NoProgress, Options};
use crate::model::file as model_file;
use crate::physics::effects::{EffectKind, ParamValue, Window};
use crate::recording::csv as recording_csv;
use crate::report::Param;
use crate::sim::unmodelled::UnmodelledKind;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One parameter compared with the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamCheck {
    /// The effect.
    pub effect: EffectKind,
    /// Parameter name.
    pub name: String,
    /// True value(s).
    pub truth: Vec<f64>,
    /// Fitted value(s).
    pub fitted: Vec<f64>,
    /// Largest relative error over the values.
    pub relative_error: f64,
    /// Within tolerance.
    pub ok: bool,
}

/// The score of one case.
#[derive(Clone, Debug)]
pub struct CaseScore {
    /// The case directory.
    pub dir: PathBuf,
    /// The concealed effects (empty: null case).
    pub concealed: Vec<EffectKind>,
    /// Effects the diagnosis reported as findings.
    pub found: Vec<EffectKind>,
    /// Effects it reported under `confounded`.
    pub confounded: Vec<EffectKind>,
    /// Concealed effects among the findings.
    pub detected: Vec<EffectKind>,
    /// Findings of effects that were not concealed.
    pub false_alarms: Vec<EffectKind>,
    /// Parameter comparisons of the detected effects.
    pub params: Vec<ParamCheck>,
    /// Time-limited effects whose windows do not overlap the truth's.
    pub window_misses: Vec<EffectKind>,
    /// Concealed physics outside the catalogue.
    pub outside: Vec<UnmodelledKind>,
    /// Those of `outside` a discovered term names with the right channel and feature.
    pub outside_discovered: Vec<UnmodelledKind>,
    /// Wall time of the diagnosis, s.
    pub seconds: f64,
    /// The whole verdict.
    pub pass: bool,
    /// The diagnosis itself (for reports).
    pub diagnosis: Diagnosis,
}

/// Reads a case directory (`recording.csv`, `nominal.toml`; `answer.json` only after the
/// diagnosis has run) and scores it.
pub fn score_case(dir: &Path) -> Result<CaseScore, String> {
    let model = model_file::read(&dir.join("nominal.toml")).map_err(|e| e.to_string())?;
    let rec = recording_csv::read_for_model(&dir.join("recording.csv"), &model).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let diagnosis = diagnose(&rec, &model, &Options::default(), &mut NoProgress).map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    // Only now is the sealed answer opened.
    let answer = read_answer(&dir.join("answer.json")).map_err(|e| e.to_string())?;
    Ok(compare(dir, &answer, diagnosis, seconds))
}

/// Compares a diagnosis with the sealed answer.
pub fn compare(dir: &Path, answer: &Answer, diagnosis: Diagnosis, seconds: f64) -> CaseScore {
    let concealed = answer.kinds();
    let found: Vec<EffectKind> = diagnosis.findings.iter().map(|f| f.effect.kind()).collect();
    let confounded: Vec<EffectKind> = diagnosis.confounded.iter().flat_map(|c| c.effects.iter().copied()).collect();
    let detected: Vec<EffectKind> = concealed.iter().filter(|c| found.contains(c)).copied().collect();
    let false_alarms: Vec<EffectKind> = found.iter().filter(|f| !concealed.contains(f)).copied().collect();
    let mut params = Vec::new();
    let mut window_misses = Vec::new();
    for truth in &answer.effects {
        let Some(finding) = diagnosis.findings.iter().find(|f| f.effect.kind() == truth.effect) else { continue };
        params.extend(check_parameters(truth, &finding.parameters));
        if let (Some(tw), Some(fw)) = (&truth.windows, &finding.windows) {
            if !overlaps(tw, fw) {
                window_misses.push(truth.effect);
            }
        }
    }
    let outside = answer.unmodelled_kinds();
    let outside_discovered: Vec<UnmodelledKind> =
        outside.iter().filter(|k| discovered_as(&diagnosis, **k)).copied().collect();
    let pass = if concealed.is_empty() && outside.is_empty() {
        found.is_empty()
    } else {
        detected.len() == concealed.len()
            && false_alarms.is_empty()
            && params.iter().all(|p| p.ok)
            && window_misses.is_empty()
            && outside_discovered.len() == outside.len()
    };
    CaseScore {
        dir: dir.to_path_buf(),
        concealed,
        found,
        confounded,
        detected,
        false_alarms,
        params,
        window_misses,
        outside,
        outside_discovered,
        seconds,
        pass,
        diagnosis,
    }
}

/// `true` when a discovered term of the diagnosis is on a channel with a feature that expresses
/// `kind`.
fn discovered_as(d: &Diagnosis, kind: UnmodelledKind) -> bool {
    d.discovered.iter().flat_map(|x| &x.terms).any(|t| kind.signature().contains(&(t.channel, t.feature)))
}

fn values(p: &Param) -> Vec<f64> {
    match p {
        Param::Number(x) => vec![*x],
        Param::Array(a) => a.clone(),
    }
}

fn fitted_values(p: &ParamValue) -> Vec<f64> {
    match p {
        ParamValue::Number(x) => vec![*x],
        ParamValue::Array(a) => a.clone(),
        ParamValue::Windows(_) | ParamValue::Terms(_) => Vec::new(),
    }
}

/// Every scored parameter of a detected effect against its truth, within the tolerance the effect
/// registry gives it (the module's table).
fn check_parameters(truth: &AnswerEffect, fitted: &BTreeMap<&'static str, ParamValue>) -> Vec<ParamCheck> {
    truth
        .parameters
        .iter()
        .filter_map(|(name, t)| {
            let tol = truth.effect.param(name)?.score?;
            let tv = values(t);
            let fv = fitted.get(name.as_str()).map(fitted_values).unwrap_or_default();
            let scale = tv.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let mut worst = 0.0_f64;
            let mut ok = fv.len() == tv.len();
            for (a, b) in tv.iter().zip(&fv) {
                let err = (a - b).abs();
                worst = worst.max(err / a.abs().max(1e-12));
                ok &= err <= tol.allowed(*a, scale);
            }
            Some(ParamCheck {
                effect: truth.effect,
                name: name.clone(),
                truth: tv,
                fitted: fv,
                relative_error: worst,
                ok,
            })
        })
        .collect()
}

/// Whether any fitted window overlaps any true window.
fn overlaps(truth: &[Window], fitted: &[Window]) -> bool {
    truth.iter().any(|t| fitted.iter().any(|f| f[0] <= t[1] && t[0] <= f[1]))
}

/// Per-effect and overall counts of a scoreboard.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    /// Cases in which this effect was concealed (or null cases, for the `none` row).
    pub cases: usize,
    /// Of those, the cases where it was named (null: came out consistent).
    pub detected: usize,
    /// Of the detected, those with every parameter within tolerance.
    pub params_ok: usize,
    /// Findings of effects that were not concealed, over these cases.
    pub false_alarms: usize,
    /// Cases that passed.
    pub passed: usize,
    /// Total diagnosis time, s.
    pub seconds: f64,
    /// The longest diagnosis of these cases, s.
    pub max_seconds: f64,
}

/// The scoreboard as a Markdown table, per effect and overall.
pub fn scoreboard(scores: &[CaseScore]) -> String {
    let mut rows: BTreeMap<String, Tally> = BTreeMap::new();
    let mut total = Tally::default();
    for s in scores {
        // Rows are keyed by id (`None`: the null cases) and so listed alphabetically.
        if !s.outside.is_empty() {
            // Scored separately (below the table).
            continue;
        }
        let keys: Vec<Option<EffectKind>> =
            if s.concealed.is_empty() { vec![None] } else { s.concealed.iter().copied().map(Some).collect() };
        for k in keys {
            let t = rows.entry(k.map_or("none (null)".into(), |k| k.id().to_string())).or_default();
            t.cases += 1;
            let named = k.map_or(s.found.is_empty(), |k| s.detected.contains(&k));
            t.detected += named as usize;
            t.params_ok += (named && s.params.iter().filter(|p| Some(p.effect) == k).all(|p| p.ok)) as usize;
            t.false_alarms += s.false_alarms.len();
            t.passed += s.pass as usize;
            t.seconds += s.seconds;
            t.max_seconds = t.max_seconds.max(s.seconds);
        }
        total.cases += 1;
        total.passed += s.pass as usize;
        total.false_alarms += s.false_alarms.len();
        total.seconds += s.seconds;
        total.max_seconds = total.max_seconds.max(s.seconds);
    }
    let mut out = String::from(
        "| concealed | cases | named | params in tolerance | false alarms | passed | s per case | longest s |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (k, t) in &rows {
        out += &format!(
            "| {k} | {} | {} | {} | {} | {} | {:.1} | {:.1} |\n",
            t.cases,
            t.detected,
            t.params_ok,
            t.false_alarms,
            t.passed,
            t.seconds / t.cases.max(1) as f64,
            t.max_seconds
        );
    }
    out += &format!(
        "| **all** | {} | | | {} | **{} / {}** | {:.1} | {:.1} |\n",
        total.cases,
        total.false_alarms,
        total.passed,
        total.cases,
        total.seconds / total.cases.max(1) as f64,
        total.max_seconds
    );
    out += &outside_board(scores);
    let mut times: Vec<f64> = scores.iter().map(|s| s.seconds).collect();
    times.sort_by(f64::total_cmp);
    if let Some(&median) = times.get(times.len() / 2) {
        out += &format!(
            "\nDiagnosis time per case: median {median:.2} s, longest {:.2} s ({:.1} × the median).\n",
            total.max_seconds,
            total.max_seconds / median.max(1e-9)
        );
    }
    out
}

/// The cases with physics outside the catalogue: per kind, the cases, those without a wrong
/// finding, those discovered with the right channel and feature, those passed. Empty without
/// such cases.
fn outside_board(scores: &[CaseScore]) -> String {
    let inside: Vec<&CaseScore> = scores.iter().filter(|s| s.outside.is_empty()).collect();
    let spurious: usize = inside.iter().map(|s| s.diagnosis.discovered.len()).sum();
    let with: usize = inside.iter().filter(|s| !s.diagnosis.discovered.is_empty()).count();
    let mut out = format!(
        "\nDiscovered entries on the {} cases with nothing outside the catalogue concealed: {spurious} (in {with} cases).\n",
        inside.len()
    );
    let outside: Vec<&CaseScore> = scores.iter().filter(|s| !s.outside.is_empty()).collect();
    if outside.is_empty() {
        return out;
    }
    out += &String::from(
        "\nOutside the catalogue (scored separately):\n\n| concealed | cases | no wrong finding | discovered (channel and feature) | passed |\n|---|---:|---:|---:|---:|\n",
    );
    for kind in UnmodelledKind::ALL {
        let of: Vec<&&CaseScore> = outside.iter().filter(|s| s.outside.contains(&kind)).collect();
        if of.is_empty() {
            continue;
        }
        out += &format!(
            "| {kind} | {} | {} | {} | {} |\n",
            of.len(),
            of.iter().filter(|s| s.false_alarms.is_empty()).count(),
            of.iter().filter(|s| s.outside_discovered.contains(&kind)).count(),
            of.iter().filter(|s| s.pass).count()
        );
    }
    out
}

/// One line per case: what was concealed, what was found, parameter errors.
pub fn case_line(s: &CaseScore) -> String {
    let mut concealed: Vec<String> = s.concealed.iter().map(|k| k.id().to_string()).collect();
    concealed.extend(s.outside.iter().map(|k| format!("{k} (outside the catalogue)")));
    let concealed = if concealed.is_empty() { "none".to_string() } else { concealed.join("+") };
    let mut found: Vec<String> = s.found.iter().map(|k| k.id().to_string()).collect();
    found.extend(s.diagnosis.discovered.iter().map(|d| {
        let features: Vec<&str> = d.terms.iter().map(|t| t.feature.name()).collect();
        format!("discovered {} ~ {}", d.channel, features.join(" + "))
    }));
    let found = if found.is_empty() { "consistent".to_string() } else { found.join("+") };
    let errs: Vec<String> = s
        .params
        .iter()
        .map(|p| {
            format!("{}.{} {:.0}%{}", p.effect, p.name, 100.0 * p.relative_error, if p.ok { "" } else { " (out)" })
        })
        .collect();
    let extra =
        if s.confounded.is_empty() { String::new() } else { format!("; confounded: {}", ids(&s.confounded, ", ")) };
    format!(
        "{} {}: concealed {concealed} -> found {found}{extra}{}{} ({:.1} s)",
        if s.pass { "PASS" } else { "FAIL" },
        s.dir.display(),
        if errs.is_empty() { String::new() } else { format!("; {}", errs.join(", ")) },
        if s.window_misses.is_empty() {
            String::new()
        } else {
            format!("; window miss: {}", ids(&s.window_misses, ", "))
        },
        s.seconds
    )
}

fn ids(kinds: &[EffectKind], separator: &str) -> String {
    kinds.iter().map(|k| k.id()).collect::<Vec<_>>().join(separator)
}

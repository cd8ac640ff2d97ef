//! A [`Diagnosis`] as the JSON report of the spec (`../shared/spec/formats.md` section 3): the
//! mapping from the engine's types onto [`crate::report::Report`], which validates and writes it.

use super::{Diagnosis, Verdict};
use crate::physics::effects::ParamValue;
use crate::report::{self, ChannelStats, Param, Report, FORMAT};
use std::collections::BTreeMap;

/// The spec report of `d` for the recording and model file names given (as they should appear in
/// the report: usually the file names without directories) and the recording's ignored columns.
///
/// Parameters come from the fitted effect ([`report::Finding::parameters_of`], so the report's
/// finding turns back into the same effect), uncertainties from the engine. `explains` is clamped
/// into [0, 1]. The result is not validated here: [`Report::write`] validates before it writes.
pub fn to_report(d: &Diagnosis, recording: &str, model: &str, ignored_columns: &[String]) -> Report {
    let channels = d
        .channels
        .iter()
        .map(|c| {
            let stats = ChannelStats { noise: c.noise, rms_before: c.rms_before, rms_after: c.rms_after };
            (c.channel.name().to_string(), stats)
        })
        .collect();
    let findings = d
        .findings
        .iter()
        .map(|f| {
            let (parameters, effect_windows) = report::Finding::parameters_of(&f.effect);
            report::Finding {
                effect: f.effect.id().to_string(),
                parameters,
                uncertainty: uncertainty(&f.uncertainty),
                channels: f.channels.iter().map(|c| c.name().to_string()).collect(),
                // An effect that carries windows as a parameter (`external_force`) gives the
                // report's `windows`, so that the finding reads back as the same effect.
                windows: effect_windows.or_else(|| f.windows.clone()),
                explains: if f.explains.is_nan() { 0.0 } else { f.explains.clamp(0.0, 1.0) },
                summary: f.summary.clone(),
                tested: f.in_sample.then(|| "in_sample".to_string()),
            }
        })
        .collect();
    let unexplained = d
        .unexplained
        .iter()
        .map(|u| report::Unexplained {
            channels: u.channels.iter().map(|c| c.name().to_string()).collect(),
            windows: if u.windows.is_empty() { None } else { Some(u.windows.clone()) },
            summary: u.summary.clone(),
        })
        .collect();
    let confounded = d
        .confounded
        .iter()
        .map(|c| report::Confounded {
            effects: c.effects.iter().map(|k| k.id().to_string()).collect(),
            summary: c.summary.clone(),
        })
        .collect();
    let discovered = d
        .discovered
        .iter()
        .map(|x| report::Discovered {
            channel: x.channel.name().to_string(),
            terms: x
                .terms
                .iter()
                .zip(&x.uncertainty)
                .map(|(t, u)| report::DiscoveredTerm {
                    feature: t.feature.name().to_string(),
                    coefficient: t.coefficient,
                    uncertainty: *u,
                })
                .collect(),
            windows: None,
            explains: x.explains,
            rms_before: x.rms_before,
            rms_after: x.rms_after,
            interpretation: x.interpretation.clone(),
            summary: x.summary.clone(),
        })
        .collect();
    let mut r = Report {
        format: FORMAT.to_string(),
        recording: recording.to_string(),
        model: model.to_string(),
        verdict: match d.verdict {
            Verdict::Consistent => report::Verdict::Consistent,
            Verdict::Mismatch => report::Verdict::Mismatch,
        },
        channels,
        findings,
        unexplained,
        confounded,
        discovered,
        ignored_columns: ignored_columns.to_vec(),
    };
    r.sort_findings();
    r
}

/// The engine's uncertainties in report form (window lists are not parameters of the report).
fn uncertainty(u: &BTreeMap<&'static str, ParamValue>) -> BTreeMap<String, Param> {
    u.iter()
        .filter_map(|(k, v)| {
            let p = match v {
                ParamValue::Number(x) => Param::Number(*x),
                ParamValue::Array(a) => Param::Array(a.clone()),
                ParamValue::Windows(_) | ParamValue::Terms(_) => return None,
            };
            Some((k.to_string(), p))
        })
        .collect()
}

/// `x` with enough decimals for an uncertainty `u` (two significant digits of `u`), or four
/// significant digits when `u` is zero or not finite.
pub fn number_text(x: f64, u: Option<f64>) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let decimals = |scale: f64, digits: i32| -> usize {
        if scale > 0.0 && scale.is_finite() {
            (digits - 1 - scale.log10().floor() as i32).clamp(0, 12) as usize
        } else {
            3
        }
    };
    match u {
        Some(u) if u > 0.0 && u.is_finite() => {
            let d = decimals(u, 2);
            format!("{x:.d$} ± {u:.d$}")
        }
        _ => {
            let d = decimals(x.abs(), 4);
            format!("{x:.d$}")
        }
    }
}

/// A parameter with its uncertainty, e.g. `0.410 ± 0.010` or `[0.98 ± 0.01, 1.000 ± 0.004]`.
pub fn param_text(p: &Param, u: Option<&Param>) -> String {
    match p {
        Param::Number(x) => number_text(*x, u.and_then(|u| if let Param::Number(u) = u { Some(*u) } else { None })),
        Param::Array(a) => {
            let us: Vec<Option<f64>> = match u {
                Some(Param::Array(us)) if us.len() == a.len() => us.iter().map(|u| Some(*u)).collect(),
                _ => vec![None; a.len()],
            };
            let parts: Vec<String> = a.iter().zip(us).map(|(x, u)| number_text(*x, u)).collect();
            format!("[{}]", parts.join(", "))
        }
    }
}

/// Windows as text: `throughout` for `None`, else `12.5–31.0 s, 40.2–41.0 s` (at most `max`
/// listed, then `and N more`).
pub fn windows_text(windows: &Option<Vec<crate::physics::effects::Window>>, max: usize) -> String {
    let Some(w) = windows else { return "throughout".to_string() };
    if w.is_empty() {
        return "none".to_string();
    }
    let mut parts: Vec<String> = w.iter().take(max).map(|w| format!("{:.1}–{:.1} s", w[0], w[1])).collect();
    if w.len() > max {
        parts.push(format!("and {} more", w.len() - max));
    }
    parts.join(", ")
}

//! The diagnosis report as JSON (`../shared/spec/formats.md` section 3): serde types with exactly
//! the spec's fields, a checker of its names and invariants ([`Report::validate`]), and an atomic
//! writer that orders findings by `explains`, largest first.
//!
//! One additive, optional extension (documented in `docs/formats.md`): `ignored_columns`, the
//! recording's unknown columns, which spec section 1 says the report lists. It is left out of the
//! JSON when empty. Readers ignore fields they do not know, so later additive extensions stay
//! readable.

use crate::io::{self, FormatError};
use crate::physics::effects::{Effect, EffectError, EffectKind, ParamValue, Window};
use crate::physics::features::Feature;
use rotormix::rotor::ROTORS;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The value of the report's `format` field.
pub const FORMAT: &str = "rotormix-diagnosis/1";

/// The residual channels of the spec: specific force (m/s², body) and angular acceleration
/// (rad/s², body).
pub const CHANNELS: [&str; 6] = ["acc_x", "acc_y", "acc_z", "dw_x", "dw_y", "dw_z"];

/// The overall verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// No finding is significant.
    Consistent,
    /// At least one finding (or an unexplained or confounded departure).
    Mismatch,
}

/// Residual statistics of one channel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelStats {
    /// Estimated noise floor of the residual.
    pub noise: f64,
    /// Residual RMS with the nominal model, on held-out data.
    pub rms_before: f64,
    /// Residual RMS with the corrected model, on held-out data.
    pub rms_after: f64,
}

/// A parameter value (or its uncertainty) in a finding: a number or an array of numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Param {
    /// A number.
    Number(f64),
    /// An array of numbers.
    Array(Vec<f64>),
}

impl Param {
    fn values(&self) -> &[f64] {
        match self {
            Param::Number(x) => std::slice::from_ref(x),
            Param::Array(a) => a,
        }
    }

    fn same_shape(&self, other: &Param) -> bool {
        match (self, other) {
            (Param::Number(_), Param::Number(_)) => true,
            (Param::Array(a), Param::Array(b)) => a.len() == b.len(),
            _ => false,
        }
    }
}

/// A physical effect the model left out, fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// Effect id (spec section 4).
    pub effect: String,
    /// Fitted parameters, by their spec names.
    pub parameters: BTreeMap<String, Param>,
    /// One-sigma uncertainty of each parameter (same names and shapes).
    pub uncertainty: BTreeMap<String, Param>,
    /// The channels the effect shows in.
    pub channels: Vec<String>,
    /// Where the signature is significant, s; `None` (JSON `null`) when it acts throughout.
    pub windows: Option<Vec<Window>>,
    /// Fraction of the residual variance in its channels that the finding removes, held-out data
    /// (in sample when `tested` says so).
    pub explains: f64,
    /// One sentence a flight engineer understands.
    pub summary: String,
    /// Extension: `"in_sample"` when the finding's signature lies in one cross-validation fold, so
    /// that it was tested, and `explains` measured, in sample; absent for held-out findings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tested: Option<String>,
}

/// A departure from the model that no hypothesis explains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Unexplained {
    /// The channels it shows in.
    pub channels: Vec<String>,
    /// Where, s; `None` when throughout.
    pub windows: Option<Vec<Window>>,
    /// What it looks like.
    pub summary: String,
}

/// Hypotheses that explain the data equally well.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confounded {
    /// Effect ids.
    pub effects: Vec<String>,
    /// What data would tell them apart.
    pub summary: String,
}

/// One term of a discovered structure: `coefficient × feature` (spec section 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscoveredTerm {
    /// A feature of the vocabulary (spec section 5).
    pub feature: String,
    /// Channel unit per feature unit.
    pub coefficient: f64,
    /// One-sigma uncertainty of the coefficient.
    pub uncertainty: f64,
}

/// Structure in one residual channel that the catalogue does not name, fitted as a sparse sum of
/// vocabulary features (spec section 3, `discovered`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Discovered {
    /// The residual channel.
    pub channel: String,
    /// The terms.
    pub terms: Vec<DiscoveredTerm>,
    /// Where it acts, s; `None` when throughout.
    pub windows: Option<Vec<Window>>,
    /// Fraction of the channel's residual variance the terms remove, held-out data.
    pub explains: f64,
    /// The channel's residual RMS before the terms (after the findings), held-out data.
    pub rms_before: f64,
    /// The channel's residual RMS with the terms, held-out data.
    pub rms_after: f64,
    /// The physics it most resembles, or that it resembles nothing in the catalogue.
    pub interpretation: String,
    /// One sentence a flight engineer understands.
    pub summary: String,
}

/// A diagnosis report (spec section 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Always [`FORMAT`].
    pub format: String,
    /// The recording's file name.
    pub recording: String,
    /// The model's file name.
    pub model: String,
    /// `consistent` or `mismatch`.
    pub verdict: Verdict,
    /// Residual statistics per channel name ([`CHANNELS`]).
    pub channels: BTreeMap<String, ChannelStats>,
    /// Findings, `explains` descending (the writer sorts them).
    pub findings: Vec<Finding>,
    /// Unexplained departures.
    pub unexplained: Vec<Unexplained>,
    /// Confounded hypotheses.
    pub confounded: Vec<Confounded>,
    /// Structure outside the catalogue (optional, additive in version 1). Omitted when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub discovered: Vec<Discovered>,
    /// Extension: the recording's columns the spec does not know (ignored). Omitted when empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ignored_columns: Vec<String>,
}

/// The effect `id` from its parameters in report form and, for an effect that carries windows
/// (`external_force`), its `windows` (the inverse of [`Finding::parameters_of`]); `rotors` sizes
/// per-rotor parameters.
pub fn effect_from(
    id: &str,
    parameters: &BTreeMap<String, Param>,
    windows: Option<&[Window]>,
    rotors: usize,
) -> Result<Effect, EffectError> {
    let mut params: BTreeMap<String, ParamValue> = parameters
        .iter()
        .map(|(k, v)| {
            let v = match v {
                Param::Number(x) => ParamValue::Number(*x),
                Param::Array(a) => ParamValue::Array(a.clone()),
            };
            (k.clone(), v)
        })
        .collect();
    if let Some(w) = windows {
        params.insert("windows".into(), ParamValue::Windows(w.to_vec()));
    }
    Effect::from_parameters(id, &params, rotors)
}

impl Finding {
    /// How `explains` was measured, in words, and why when not held out: ("held-out", "") or
    /// ("in-sample", the reason) for a signature confined to one cross-validation fold (`tested`).
    pub fn share_measured(&self) -> (&'static str, &'static str) {
        match self.tested.as_deref() {
            Some("in_sample") => {
                ("in-sample", " (its signature lies in one cross-validation fold, which no fold holds out)")
            }
            _ => ("held-out", ""),
        }
    }

    /// The parameters of `effect` in report form, and its `windows` (for an effect that carries
    /// them as a parameter: `external_force`).
    pub fn parameters_of(effect: &Effect) -> (BTreeMap<String, Param>, Option<Vec<Window>>) {
        let mut windows = None;
        let mut params = BTreeMap::new();
        for (k, v) in effect.parameters() {
            let p = match v {
                ParamValue::Number(x) => Param::Number(x),
                ParamValue::Array(a) => Param::Array(a),
                ParamValue::Windows(w) => {
                    windows = Some(w);
                    continue;
                }
                // Discovered terms are never a finding: they have their own report section.
                ParamValue::Terms(_) => continue,
            };
            params.insert(k.to_string(), p);
        }
        (params, windows)
    }

    /// The effect this finding describes, for a vehicle with `rotors` rotors (its `windows` are
    /// passed on, which only `external_force` uses).
    pub fn to_effect(&self, rotors: usize) -> Result<Effect, EffectError> {
        effect_from(&self.effect, &self.parameters, self.windows.as_deref(), rotors)
    }

    /// The effect this finding names, if its id is of the catalogue.
    pub fn kind(&self) -> Option<EffectKind> {
        EffectKind::from_id(&self.effect)
    }

    /// The unit of parameter `name` (empty for dimensionless ones and unknown effects).
    pub fn unit(&self, name: &str) -> &'static str {
        self.kind().map_or("", |k| k.unit(name))
    }

    /// The rotor count implied by the parameters: the length of `fitness`, else at least the
    /// faulty `rotor`'s number, else 4 (a report does not carry N).
    fn rotors(&self) -> usize {
        match (self.parameters.get("fitness"), self.parameters.get("rotor")) {
            (Some(Param::Array(a)), _) => a.len(),
            (_, Some(&Param::Number(r))) if r.fract() == 0.0 && r > ROTORS as f64 && r <= u16::MAX as f64 => r as usize,
            _ => ROTORS,
        }
    }
}

impl Report {
    /// The findings ordered by `explains`, largest first (stable for ties).
    pub fn sort_findings(&mut self) {
        self.findings.sort_by(|a, b| b.explains.total_cmp(&a.explains));
    }

    /// Checks the report against the spec; the error names the offending key path, e.g.
    /// `findings[0].parameters.dq: not a parameter of rotor_drag (expected dx, dy, dz)`.
    ///
    /// Checked: `format`; channel names; finite, non-negative channel statistics; effect ids;
    /// parameter names and values (through [`Effect::from_parameters`]); uncertainty names and
    /// shapes equal to the parameters', finite and ≥ 0; `explains` in [0, 1]; windows finite with
    /// start ≤ end; at least two effects per confounded entry; and the verdict: `consistent`
    /// requires no findings, `mismatch` requires a finding, an unexplained or a confounded entry.
    pub fn validate(&self) -> Result<(), String> {
        let fail = |key: String, msg: String| Err(format!("{key}: {msg}"));
        if self.format != FORMAT {
            return fail("format".into(), format!("must be {FORMAT:?}, got {:?}", self.format));
        }
        for (name, c) in &self.channels {
            check_channel(&format!("channels.{name}"), name)?;
            if ![c.noise, c.rms_before, c.rms_after].iter().all(|x| x.is_finite() && *x >= 0.0) {
                return fail(format!("channels.{name}"), "noise and RMS values must be finite and >= 0".into());
            }
        }
        for (i, f) in self.findings.iter().enumerate() {
            validate_finding(&format!("findings[{i}]"), f)?;
        }
        for (i, u) in self.unexplained.iter().enumerate() {
            let key = format!("unexplained[{i}]");
            check_channels(&key, &u.channels)?;
            check_windows(&key, &u.windows)?;
        }
        for (i, d) in self.discovered.iter().enumerate() {
            validate_discovered(&format!("discovered[{i}]"), d)?;
        }
        for (i, c) in self.confounded.iter().enumerate() {
            let key = format!("confounded[{i}].effects");
            if c.effects.len() < 2 {
                return fail(key, "needs at least two effect ids".into());
            }
            for e in &c.effects {
                check_effect_id(&key, e)?;
            }
        }
        self.validate_verdict()
    }

    fn validate_verdict(&self) -> Result<(), String> {
        let anything = !(self.findings.is_empty()
            && self.unexplained.is_empty()
            && self.confounded.is_empty()
            && self.discovered.is_empty());
        match self.verdict {
            Verdict::Consistent if !self.findings.is_empty() => {
                Err("verdict: `consistent`, but there are findings (must be `mismatch`)".into())
            }
            Verdict::Mismatch if !anything => {
                Err("verdict: `mismatch`, but there are no findings, unexplained or confounded entries".into())
            }
            _ => Ok(()),
        }
    }

    /// The JSON text: validated, findings sorted by `explains`, pretty-printed.
    pub fn to_json_string(&self) -> Result<String, String> {
        let mut sorted = self.clone();
        sorted.sort_findings();
        sorted.validate()?;
        serde_json::to_string_pretty(&sorted).map(|s| s + "\n").map_err(|e| e.to_string())
    }

    /// Writes the report atomically (see [`Report::to_json_string`]); an invalid report is refused.
    pub fn write(&self, path: &Path) -> Result<(), FormatError> {
        let name = path.display().to_string();
        let text = self.to_json_string().map_err(|m| FormatError::file(&name, format!("invalid report: {m}")))?;
        io::write_atomic(path, text.as_bytes())
    }

    /// Parses report JSON; `name` is the file name used in error messages. Does not validate.
    pub fn parse(text: &str, name: &str) -> Result<Report, FormatError> {
        serde_json::from_str(text).map_err(|e| {
            let err = FormatError::file(name, format!("invalid report: {e}"));
            if e.line() > 0 {
                err.at_line(e.line()).at_column(e.column())
            } else {
                err
            }
        })
    }

    /// Reads a report from a JSON file (see [`Report::parse`]).
    pub fn read(path: &Path) -> Result<Report, FormatError> {
        Report::parse(&io::read_text(path)?, &path.display().to_string())
    }
}

fn check_channel(key: &str, name: &str) -> Result<(), String> {
    if CHANNELS.contains(&name) {
        Ok(())
    } else {
        Err(format!("{key}: unknown channel `{name}` (expected one of {})", CHANNELS.join(", ")))
    }
}

fn check_channels(key: &str, names: &[String]) -> Result<(), String> {
    if names.is_empty() {
        return Err(format!("{key}.channels: needs at least one channel"));
    }
    names.iter().try_for_each(|n| check_channel(&format!("{key}.channels"), n))
}

fn check_effect_id(key: &str, id: &str) -> Result<(), String> {
    match EffectKind::from_id(id) {
        Some(_) => Ok(()),
        None => Err(format!("{key}: unknown effect `{id}` (expected one of {})", EffectKind::id_list())),
    }
}

fn check_windows(key: &str, windows: &Option<Vec<Window>>) -> Result<(), String> {
    match windows.iter().flatten().find(|w| !(w[0].is_finite() && w[1].is_finite() && w[0] <= w[1])) {
        Some(w) => Err(format!("{key}.windows: [{}, {}] is not a finite interval with start <= end", w[0], w[1])),
        None => Ok(()),
    }
}

fn validate_discovered(key: &str, d: &Discovered) -> Result<(), String> {
    check_channel(&format!("{key}.channel"), &d.channel)?;
    if d.terms.is_empty() {
        return Err(format!("{key}.terms: needs at least one term"));
    }
    for (j, t) in d.terms.iter().enumerate() {
        let tk = format!("{key}.terms[{j}]");
        if Feature::from_name(&t.feature).is_none() {
            return Err(format!(
                "{tk}.feature: unknown feature `{}` (expected one of {})",
                t.feature,
                Feature::name_list()
            ));
        }
        if !(t.coefficient.is_finite() && t.uncertainty.is_finite() && t.uncertainty >= 0.0) {
            return Err(format!("{tk}: coefficient must be finite and uncertainty finite and >= 0"));
        }
    }
    check_windows(key, &d.windows)?;
    if !(0.0..=1.0).contains(&d.explains) {
        return Err(format!("{key}.explains: must lie in [0, 1], got {}", d.explains));
    }
    if ![d.rms_before, d.rms_after].iter().all(|x| x.is_finite() && *x >= 0.0) {
        return Err(format!("{key}: rms_before and rms_after must be finite and >= 0"));
    }
    Ok(())
}

fn validate_finding(key: &str, f: &Finding) -> Result<(), String> {
    if f.effect == EffectKind::Discovered.id() {
        return Err(format!(
            "{key}.effect: `discovered` is not a catalogue finding; it belongs in the report's `discovered` list"
        ));
    }
    check_effect_id(&format!("{key}.effect"), &f.effect)?;
    let effect = f.to_effect(f.rotors()).map_err(|e| match e {
        EffectError::UnknownEffect(_) => format!("{key}.effect: {e}"),
        EffectError::Missing { parameter, .. } => format!("{key}.parameters.{parameter}: missing"),
        EffectError::Invalid { parameter, reason, .. } => format!("{key}.parameters.{parameter}: {reason}"),
    })?;
    let (expected, _) = Finding::parameters_of(&effect);
    let names = |m: &BTreeMap<String, Param>| m.keys().cloned().collect::<BTreeSet<_>>();
    let expected_names = names(&expected);
    let list = || expected_names.iter().cloned().collect::<Vec<_>>().join(", ");
    if let Some(k) = names(&f.parameters).difference(&expected_names).next() {
        return Err(format!("{key}.parameters.{k}: not a parameter of {} (expected {})", f.effect, list()));
    }
    if names(&f.uncertainty) != expected_names {
        return Err(format!("{key}.uncertainty: must give exactly the parameters {}", list()));
    }
    for (k, u) in &f.uncertainty {
        let same = expected.get(k).is_some_and(|p| p.same_shape(u));
        if !same || !u.values().iter().all(|x| x.is_finite() && *x >= 0.0) {
            return Err(format!("{key}.uncertainty.{k}: must have the parameter's shape, finite and >= 0"));
        }
    }
    check_channels(key, &f.channels)?;
    check_windows(key, &f.windows)?;
    if !(0.0..=1.0).contains(&f.explains) {
        return Err(format!("{key}.explains: must lie in [0, 1], got {}", f.explains));
    }
    Ok(())
}

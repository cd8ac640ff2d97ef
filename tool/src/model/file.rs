//! Reading and writing vehicle model TOML files (`../shared/spec/formats.md` section 2).
//!
//! The reader walks the spanned TOML tree, so every error names the file, the line and column and
//! the key path, e.g. `nominal.toml:14:12: motor.alpha_up: must be a finite number`. After the
//! keys, the model is checked physically ([`VehicleModel::validate`], also with its `[effects.*]`
//! tables applied) and a refusal names the key responsible. Unknown keys are refused
//! (a typo must not silently fall back to a default).

use super::{DragSpec, Geometry, MotorSpec, RotorSpec, VehicleModel};
use crate::io::{self, FormatError};
use crate::physics::effects::{Effect, EffectError, EffectKind, ParamValue};
use crate::physics::features::{Channel, Feature, Term};
use rotormix::rotor::ROTORS;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

const TOP_KEYS: [&str; 6] = ["mass", "inertia", "motor", "arm_length", "rotor", "effects"];
const MOTOR_KEYS: [&str; 9] =
    ["thrust", "torque", "kappa", "alpha_up", "alpha_down", "u_min", "u_max", "fitness", "v_ref"];
const ROTOR_KEYS: [&str; 2] = ["position", "direction"];

/// Reads a vehicle model from a TOML file. See [`parse`].
pub fn read(path: &Path) -> Result<VehicleModel, FormatError> {
    let text = io::read_text(path)?;
    parse(&text, &path.display().to_string())
}

/// Parses the TOML text of a vehicle model; `name` is the file name used in error messages.
///
/// Checks: TOML syntax; no unknown keys; `mass`, `inertia` (3), `[motor]` `thrust` (3), exactly
/// one of `torque` (3) and `kappa`, `alpha_up`, `alpha_down`, `u_min`, `u_max`, optional
/// `fitness` (N) and `v_ref`; exactly one of `arm_length` and `[[rotor]]` (`position` [x, y],
/// `direction` ±1; N = the number of tables); `[effects.<id>]` tables through
/// [`Effect::from_parameters`] (per-rotor parameters against N); and the physical validation
/// ([`VehicleModel::validate`]: the core's for N = 4, the same checks with the N-rotor geometry
/// otherwise) of the nominal and the effect-corrected model.
pub fn parse(text: &str, name: &str) -> Result<VehicleModel, FormatError> {
    let doc = DeTable::parse(text).map_err(|e| {
        let err = FormatError::file(name, format!("invalid TOML: {}", e.message()));
        match e.span() {
            Some(s) => err.at_offset(text, s.start),
            None => err,
        }
    })?;
    let file = File { text, name };
    let root = Table { file: &file, table: doc.get_ref(), path: String::new(), span: doc.span() };
    let model = read_model(&root)?;
    check_physics(&root, &model)?;
    Ok(model)
}

/// The file being read: its text (for line and column numbers) and its name.
struct File<'a> {
    text: &'a str,
    name: &'a str,
}

impl File<'_> {
    fn error(&self, key: &str, span: &Range<usize>, message: impl Into<String>) -> FormatError {
        let e = FormatError::file(self.name, message).at_offset(self.text, span.start);
        if key.is_empty() {
            e
        } else {
            e.with_key(key)
        }
    }
}

/// One TOML table with its key path and span.
struct Table<'f, 't, 'i> {
    file: &'f File<'f>,
    table: &'t DeTable<'i>,
    path: String,
    span: Range<usize>,
}

fn number_of(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix()).ok().map(|i| i as f64),
        DeValue::Float(f) => f.as_str().parse().ok(),
        _ => None,
    }
}

fn numbers_of(v: &DeValue<'_>) -> Option<Vec<f64>> {
    match v {
        DeValue::Array(a) => a.iter().map(|x| number_of(x.get_ref())).collect(),
        _ => None,
    }
}

impl<'f, 't, 'i> Table<'f, 't, 'i> {
    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.path)
        }
    }

    fn error(&self, k: &str, message: impl Into<String>) -> FormatError {
        let span = self.table.get(k).map_or(self.span.clone(), Spanned::span);
        self.file.error(&self.key(k), &span, message)
    }

    fn get(&self, k: &str) -> Option<&'t Spanned<DeValue<'i>>> {
        self.table.get(k)
    }

    fn check_keys(&self, allowed: &[&str]) -> Result<(), FormatError> {
        match self.table.iter().find(|(k, _)| !allowed.contains(&k.get_ref().as_ref())) {
            Some((k, _)) => Err(self.file.error(
                &self.key(k.get_ref()),
                &k.span(),
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            )),
            None => Ok(()),
        }
    }

    fn finite(&self, k: &str, x: f64) -> Result<f64, FormatError> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.error(k, format!("must be a finite number, got {x}")))
        }
    }

    fn opt_number(&self, k: &str) -> Result<Option<f64>, FormatError> {
        let Some(v) = self.get(k) else { return Ok(None) };
        let x = number_of(v.get_ref())
            .ok_or_else(|| self.error(k, format!("must be a number, got {}", v.get_ref().type_str())))?;
        self.finite(k, x).map(Some)
    }

    fn number(&self, k: &str) -> Result<f64, FormatError> {
        self.opt_number(k)?.ok_or_else(|| self.error(k, "missing"))
    }

    fn opt_array(&self, k: &str, len: usize) -> Result<Option<Vec<f64>>, FormatError> {
        let Some(v) = self.get(k) else { return Ok(None) };
        let a = numbers_of(v.get_ref()).ok_or_else(|| self.error(k, format!("must be an array of {len} numbers")))?;
        if a.len() != len {
            return Err(self.error(k, format!("needs {len} values, got {}", a.len())));
        }
        for x in &a {
            self.finite(k, *x)?;
        }
        Ok(Some(a))
    }

    fn array<const N: usize>(&self, k: &str) -> Result<[f64; N], FormatError> {
        let a = self.opt_array(k, N)?.ok_or_else(|| self.error(k, "missing"))?;
        Ok(a.try_into().unwrap_or([0.0; N]))
    }

    fn sub(&self, k: &str, v: &'t Spanned<DeValue<'i>>) -> Result<Table<'f, 't, 'i>, FormatError> {
        match v.get_ref() {
            DeValue::Table(t) => Ok(Table { file: self.file, table: t, path: self.key(k), span: v.span() }),
            other => Err(self.error(k, format!("must be a table, got {}", other.type_str()))),
        }
    }

    fn table(&self, k: &str) -> Result<Table<'f, 't, 'i>, FormatError> {
        let v = self.get(k).ok_or_else(|| self.error(k, "missing table"))?;
        self.sub(k, v)
    }
}

fn read_model(root: &Table<'_, '_, '_>) -> Result<VehicleModel, FormatError> {
    root.check_keys(&TOP_KEYS)?;
    let (mass, inertia) = (root.number("mass")?, root.array("inertia")?);
    let geometry = read_geometry(root)?;
    let rotors = match &geometry {
        Geometry::ArmLength(_) => ROTORS,
        Geometry::Rotors(r) => r.len(),
    };
    let motor = read_motor(&root.table("motor")?, rotors)?;
    let effects = match root.get("effects") {
        Some(v) => read_effects(&root.sub("effects", v)?, rotors)?,
        None => Vec::new(),
    };
    Ok(VehicleModel { mass, inertia, motor, geometry, effects })
}

fn read_motor(m: &Table<'_, '_, '_>, rotors: usize) -> Result<MotorSpec, FormatError> {
    m.check_keys(&MOTOR_KEYS)?;
    let drag = match (m.opt_array("torque", 3)?, m.opt_number("kappa")?) {
        (Some(t), None) => DragSpec::Torque(t.try_into().unwrap_or_default()),
        (None, Some(k)) => DragSpec::Kappa(k),
        (Some(_), Some(_)) => return Err(m.error("kappa", "give exactly one of `torque` and `kappa`, not both")),
        (None, None) => return Err(m.error("torque", "missing (give `torque` = [k2, k1, k0] or `kappa`)")),
    };
    Ok(MotorSpec {
        thrust: m.array("thrust")?,
        drag,
        alpha_up: m.number("alpha_up")?,
        alpha_down: m.number("alpha_down")?,
        u_min: m.number("u_min")?,
        u_max: m.number("u_max")?,
        fitness: m.opt_array("fitness", rotors)?,
        v_ref: m.opt_number("v_ref")?,
    })
}

fn read_geometry(root: &Table<'_, '_, '_>) -> Result<Geometry, FormatError> {
    match (root.opt_number("arm_length")?, root.get("rotor")) {
        (Some(l), None) => Ok(Geometry::ArmLength(l)),
        (None, Some(v)) => read_rotors(root, v).map(Geometry::Rotors),
        (Some(_), Some(_)) => {
            Err(root.error("arm_length", "give exactly one of `arm_length` and [[rotor]] tables, not both"))
        }
        (None, None) => Err(root.error("arm_length", "missing (give `arm_length` or one [[rotor]] table per rotor)")),
    }
}

fn read_rotors(root: &Table<'_, '_, '_>, v: &Spanned<DeValue<'_>>) -> Result<Vec<RotorSpec>, FormatError> {
    let DeValue::Array(tables) = v.get_ref() else {
        return Err(root.error("rotor", "must be an array of [[rotor]] tables"));
    };
    let mut rotors = Vec::new();
    for (i, t) in tables.iter().enumerate() {
        let t = root.sub(&format!("rotor[{}]", i + 1), t)?;
        t.check_keys(&ROTOR_KEYS)?;
        let direction = t.number("direction")?;
        if direction != 1.0 && direction != -1.0 {
            return Err(t.error("direction", format!("must be 1 or -1, got {direction}")));
        }
        rotors.push(RotorSpec { position: t.array("position")?, direction });
    }
    Ok(rotors)
}

/// One effect parameter as a [`ParamValue`]: a number, an array of numbers, (`windows`) a list
/// of [start, end] pairs, or (`terms`) a list of `{ channel, feature, coefficient }` tables.
fn param_value(t: &Table<'_, '_, '_>, k: &str, v: &Spanned<DeValue<'_>>) -> Result<ParamValue, FormatError> {
    if k == "terms" {
        return terms(t, v).map(ParamValue::Terms);
    }
    let v = v.get_ref();
    let windows = |a: &toml::de::DeArray<'_>| -> Option<Vec<[f64; 2]>> {
        a.iter().map(|w| numbers_of(w.get_ref()).and_then(|p| <[f64; 2]>::try_from(p).ok())).collect()
    };
    let value = match v {
        DeValue::Array(a) if k == "windows" => windows(a).map(ParamValue::Windows),
        DeValue::Array(_) => numbers_of(v).map(ParamValue::Array),
        _ => number_of(v).map(ParamValue::Number),
    };
    value.ok_or_else(|| t.error(k, "must be a number or an array of numbers (`windows`: a list of [start, end])"))
}

const TERM_KEYS: [&str; 3] = ["channel", "feature", "coefficient"];

/// The `terms` of `[effects.discovered]` (spec section 5): each a table naming a residual channel,
/// a feature of the vocabulary and a finite coefficient; an error names the term (`terms[2]`).
fn terms<'t, 'i>(t: &Table<'_, 't, 'i>, v: &'t Spanned<DeValue<'i>>) -> Result<Vec<Term>, FormatError> {
    let DeValue::Array(items) = v.get_ref() else {
        return Err(t.error("terms", "must be an array of { channel, feature, coefficient } tables"));
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let term = t.sub(&format!("terms[{}]", i + 1), item)?;
        term.check_keys(&TERM_KEYS)?;
        let name = |k: &str| match term.get(k).map(Spanned::get_ref) {
            Some(DeValue::String(s)) => Ok(s.to_string()),
            Some(other) => Err(term.error(k, format!("must be a string, got {}", other.type_str()))),
            None => Err(term.error(k, "missing")),
        };
        let (channel, feature) = (name("channel")?, name("feature")?);
        let channel = Channel::from_name(&channel).ok_or_else(|| {
            term.error(
                "channel",
                format!("unknown channel `{channel}` (expected one of: acc_x, acc_y, acc_z, dw_x, dw_y, dw_z)"),
            )
        })?;
        let feature = Feature::from_name(&feature).ok_or_else(|| {
            term.error("feature", format!("unknown feature `{feature}` (expected one of: {})", Feature::name_list()))
        })?;
        out.push(Term { channel, feature, coefficient: term.number("coefficient")? });
    }
    Ok(out)
}

fn read_effects(effects: &Table<'_, '_, '_>, rotors: usize) -> Result<Vec<Effect>, FormatError> {
    let mut found: Vec<(usize, Effect)> = Vec::new();
    for (id, v) in effects.table.iter() {
        let t = effects.sub(id.get_ref(), v)?;
        let params = t
            .table
            .iter()
            .map(|(k, v)| Ok((k.get_ref().to_string(), param_value(&t, k.get_ref(), v)?)))
            .collect::<Result<BTreeMap<_, _>, FormatError>>()?;
        let effect =
            Effect::from_parameters(id.get_ref(), &params, rotors).map_err(|e| effect_error(effects, &t, e))?;
        if let Effect::BatterySag { v_ref, .. } = effect {
            if !(super::plausible::V_REF_RANGE.0..=super::plausible::V_REF_RANGE.1).contains(&v_ref) {
                return Err(t.error("v_ref", format!("must be a battery voltage in [0.1, 1000] V, got {v_ref:?} V")));
            }
        }
        found.push((id.span().start, effect));
    }
    // The TOML map is ordered by key; keep the file's order.
    found.sort_by_key(|(start, _)| *start);
    Ok(found.into_iter().map(|(_, e)| e).collect())
}

fn effect_error(effects: &Table<'_, '_, '_>, t: &Table<'_, '_, '_>, e: EffectError) -> FormatError {
    match e {
        EffectError::UnknownEffect(_) => {
            let id = t.path.rsplit('.').next().unwrap_or_default();
            effects.error(id, e.to_string().replace(&format!("`{id}` "), ""))
        }
        EffectError::Missing { parameter, .. } => t.error(parameter, "missing"),
        EffectError::Invalid { parameter, reason, .. } => t.error(&parameter, reason),
    }
}

/// The key a core validation error is about.
fn key_of(e: rotormix::Error, m: &VehicleModel) -> &'static str {
    use rotormix::Error as E;
    match e {
        E::InvalidMass => "mass",
        E::InvalidInertia => "inertia",
        E::InvalidTimeConstant if m.motor.alpha_up > 0.0 => "motor.alpha_down",
        E::InvalidTimeConstant => "motor.alpha_up",
        E::InvalidCommandRange => "motor.u_max",
        E::ThrustNotMonotonic | E::InvalidThrustRange => "motor.thrust",
        E::InvalidDragTorque => match m.motor.drag {
            DragSpec::Torque(_) => "motor.torque",
            DragSpec::Kappa(_) => "motor.kappa",
        },
        E::InvalidFitness => "motor.fitness",
        E::InvalidGeometry => match m.geometry {
            Geometry::ArmLength(_) => "arm_length",
            Geometry::Rotors(_) => "rotor",
        },
        _ => "",
    }
}

/// The effect that replaces the model value at `key`, if any (see [`VehicleModel::effective`]).
fn effect_replacing(key: &str) -> Option<EffectKind> {
    Some(match key {
        "mass" => EffectKind::Mass,
        "inertia" => EffectKind::Inertia,
        "motor.thrust" => EffectKind::ThrustCurve,
        "motor.torque" => EffectKind::DragTorqueCurve,
        "motor.alpha_up" | "motor.alpha_down" => EffectKind::MotorAsymmetry,
        "motor.fitness" => EffectKind::RotorFitness,
        _ => return None,
    })
}

/// The physical validation ([`VehicleModel::validate`]; a thrust fit that dips below its vertex
/// near idle is used on its increasing part, see `docs/formats.md`).
fn physically_valid(model: &VehicleModel) -> Result<(), rotormix::Error> {
    model.validate()
}

fn check_physics(root: &Table<'_, '_, '_>, model: &VehicleModel) -> Result<(), FormatError> {
    let at = |key: &str, message: String| {
        let mut parts = key.split('.');
        let (first, rest) = (parts.next().unwrap_or_default(), parts.next());
        let span = root.get(first).map_or(root.span.clone(), |v| match (v.get_ref(), rest) {
            (DeValue::Table(t), Some(r)) => t.get(r).map_or(v.span(), Spanned::span),
            _ => v.span(),
        });
        root.file.error(key, &span, message)
    };
    if let Err(e) = physically_valid(model) {
        return Err(at(key_of(e, model), format!("physically impossible: {}", e.describe())));
    }
    let dvbat = model.effects.iter().any(|e| match e {
        Effect::Discovered { terms } => terms.iter().any(|t| t.feature == Feature::Dvbat),
        _ => false,
    });
    if dvbat && model.reference_voltage().is_none() {
        return Err(at(
            "effects.discovered",
            "a `dvbat` term needs the voltage it is measured from: give `[motor]` `v_ref` (V)".into(),
        ));
    }
    if let Err(e) = super::check_ranges(model) {
        return Err(at(e.key, e.message));
    }
    let effective = model.effective();
    if let Err(e) = physically_valid(&effective) {
        let key = key_of(e, &effective);
        let key = effect_replacing(key).map_or("effects".to_string(), |kind| format!("effects.{kind}"));
        return Err(at(&key, format!("physically impossible with the effects applied: {}", e.describe())));
    }
    if let Err(e) = super::check_ranges(&effective) {
        let key = effect_replacing(e.key).map_or("effects".to_string(), |kind| format!("effects.{kind}"));
        return Err(at(&key, format!("with the effects applied: {}", e.message)));
    }
    Ok(())
}

/// TOML text of a number: Rust's shortest round-trip form (`0.503`, `1e-5`, `2.0`).
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn arr(xs: &[f64]) -> String {
    format!("[{}]", xs.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", "))
}

fn param_text(v: &ParamValue) -> String {
    match v {
        ParamValue::Number(x) => num(*x),
        ParamValue::Array(a) => arr(a),
        ParamValue::Windows(w) => format!("[{}]", w.iter().map(|w| arr(w)).collect::<Vec<_>>().join(", ")),
        ParamValue::Terms(terms) => {
            let lines: Vec<String> = terms
                .iter()
                .map(|t| {
                    format!(
                        "  {{ channel = \"{}\", feature = \"{}\", coefficient = {} }},   # {} per {}\n",
                        t.channel,
                        t.feature,
                        num(t.coefficient),
                        t.channel.unit(),
                        if t.feature.unit().is_empty() { "1" } else { t.feature.unit() }
                    )
                })
                .collect();
            format!("[\n{}]", lines.concat())
        }
    }
}

/// The TOML text of a model, with a header comment; see [`to_toml_string_with_comments`].
pub fn to_toml_string(model: &VehicleModel) -> String {
    to_toml_string_with_comments(model, &[])
}

/// The TOML text of a model: a header comment, then `comments` as `# ` lines, the nominal model and
/// one `[effects.<id>]` table per effect in the spec's parameter names. [`parse`] reads it back to
/// an equal [`VehicleModel`].
pub fn to_toml_string_with_comments(model: &VehicleModel, comments: &[&str]) -> String {
    let mut s = format!("# rotormix vehicle model (formats v1), written by rotormix {}\n", env!("CARGO_PKG_VERSION"));
    for c in comments {
        let _ = writeln!(s, "# {c}");
    }
    let _ = writeln!(s, "mass = {}                 # kg", num(model.mass));
    let _ = writeln!(s, "inertia = {}   # kg m^2, diagonal, body axes", arr(&model.inertia));
    if let Geometry::ArmLength(l) = model.geometry {
        let _ = writeln!(s, "arm_length = {}           # m, quad X as in eq. (1)", num(l));
    }
    write_motor(&mut s, &model.motor);
    if let Geometry::Rotors(rotors) = &model.geometry {
        for r in rotors {
            let _ = write!(s, "\n[[rotor]]\nposition = {}\ndirection = {}\n", arr(&r.position), r.direction as i64);
        }
    }
    for e in &model.effects {
        s.push('\n');
        s.push_str(&effect_table(e));
    }
    s
}

/// One `[effects.<id>]` table as a model file has it, in the spec's parameter names.
pub fn effect_table(e: &Effect) -> String {
    let mut s = format!("[effects.{}]\n", e.id());
    for (k, v) in e.parameters() {
        let _ = writeln!(s, "{k} = {}", param_text(&v));
    }
    s
}

fn write_motor(s: &mut String, m: &MotorSpec) {
    s.push('\n');
    s.push_str(&motor_table(m, &[]));
}

/// The `[motor]` table as a model file has it. The keys in `unknown`, each with its reason, are
/// written as comments `# key = ?   # unit: reason` for the user to fill in (e.g. the time
/// constants, which a static thrust stand cannot measure); their values in `m` are not written.
pub fn motor_table(m: &MotorSpec, unknown: &[(&str, &str)]) -> String {
    let mut s = String::from("[motor]\n");
    let mut line = |key: &str, value: String, comment: &str| {
        let _ = match unknown.iter().find(|(k, _)| *k == key) {
            Some((_, why)) => writeln!(s, "# {key} = ?   # {comment}: {why}"),
            None if comment.is_empty() => writeln!(s, "{key} = {value}"),
            None => writeln!(s, "{key} = {value}   # {comment}"),
        };
    };
    line("thrust", arr(&m.thrust), "N, f(u) = k2 u^2 + k1 u + k0");
    match m.drag {
        DragSpec::Torque(t) => line("torque", arr(&t), "N m, tau(u)"),
        DragSpec::Kappa(k) => line("kappa", num(k), "m, tau = kappa f"),
    }
    line("alpha_up", num(m.alpha_up), "s");
    line("alpha_down", num(m.alpha_down), "s");
    line("u_min", num(m.u_min), "");
    line("u_max", num(m.u_max), "");
    if let Some(f) = &m.fitness {
        line("fitness", arr(f), "");
    }
    if let Some(v) = m.v_ref {
        line("v_ref", num(v), "V");
    }
    s
}

/// Writes a model to a TOML file atomically (see [`to_toml_string`]).
pub fn write(path: &Path, model: &VehicleModel) -> Result<(), FormatError> {
    write_with_comments(path, model, &[])
}

/// Writes a model to a TOML file atomically, with extra `#` comment lines after the header comment.
pub fn write_with_comments(path: &Path, model: &VehicleModel, comments: &[&str]) -> Result<(), FormatError> {
    io::write_atomic(path, to_toml_string_with_comments(model, comments).as_bytes())
}

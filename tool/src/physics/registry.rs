//! The typed effect registry: every effect of the catalogue (`../shared/spec/formats.md` section 4)
//! as an [`EffectKind`], and one table, [`EffectKind::spec`], with what is fixed per effect: its
//! spec id, its parameters (name, unit, shape, physical bound, scoreboard tolerance) and the hook
//! through which it acts on the plant. Reading a parameter table ([`Reader`]) follows that table,
//! so a shape or a bound is written down once.
//!
//! The id strings live here and nowhere else: everything inside the tool works with
//! [`EffectKind`], and the ids appear only where text is read or written (model files, reports,
//! answers, the command line). Every `match` on a kind or on an [`super::effects::Effect`] is
//! exhaustive, so a new variant makes the compiler list each place that has to learn it
//! (`docs/adding-an-effect.md` lists them in order).
//!
//! Layering: `physics` depends on no other module of the tool; `model`, `sim`, `diagnose`,
//! `conceal`, `score` and `report` build on it, never the other way round.

use super::features::Term;
use serde::{de, Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;

/// One effect of the catalogue, without its parameters (see [`super::effects::Effect`] for the
/// parameterized effect). Ordered as the spec lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EffectKind {
    /// `rotor_drag`
    RotorDrag,
    /// `body_drag`
    BodyDrag,
    /// `drag_torque_curve`
    DragTorqueCurve,
    /// `thrust_curve`
    ThrustCurve,
    /// `motor_asymmetry`
    MotorAsymmetry,
    /// `motor_delay`
    MotorDelay,
    /// `rotor_fitness`
    RotorFitness,
    /// `rotor_fault`
    RotorFault,
    /// `battery_sag`
    BatterySag,
    /// `ground_effect`
    GroundEffect,
    /// `com_offset`
    ComOffset,
    /// `external_force`
    ExternalForce,
    /// `mass`
    Mass,
    /// `inertia`
    Inertia,
    /// `gyro_bias`
    GyroBias,
    /// `acc_bias`
    AccBias,
    /// `rotor_inertia`
    RotorInertia,
    /// `rotor_moment`
    RotorMoment,
    /// `discovered`: terms outside the catalogue (spec section 5), never a catalogue finding
    Discovered,
}

/// A time interval [start, end] in s.
pub type Window = [f64; 2];

/// A parameter value as it appears in a model's `[effects.<id>]` table or a report's `parameters`.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// A number.
    Number(f64),
    /// An array of numbers.
    Array(Vec<f64>),
    /// A list of [start, end] windows.
    Windows(Vec<Window>),
    /// A list of discovered terms (`discovered.terms`).
    Terms(Vec<Term>),
}

/// The shape of a parameter's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// One finite number.
    Number,
    /// A rotor number, 1-based, at most the model's rotor count.
    Rotor,
    /// Three finite numbers.
    Three,
    /// One finite number per rotor.
    PerRotor,
    /// An optional list of [start, end] windows, s, start ≤ end (absent: throughout).
    Windows,
    /// A list of discovered terms, each a channel, a feature of the vocabulary and a finite
    /// coefficient.
    Terms,
}

/// The physically possible values of a parameter (of every entry, for arrays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// Any finite value.
    Finite,
    /// x > 0.
    Positive,
    /// x ≥ 0.
    NonNegative,
    /// lo ≤ x ≤ hi.
    Closed(f64, f64),
    /// lo < x ≤ hi.
    LeftOpen(f64, f64),
}

impl Bound {
    /// Whether `x` lies within the bound.
    pub fn holds(self, x: f64) -> bool {
        match self {
            Bound::Finite => true,
            Bound::Positive => x > 0.0,
            Bound::NonNegative => x >= 0.0,
            Bound::Closed(lo, hi) => (lo..=hi).contains(&x),
            Bound::LeftOpen(lo, hi) => x > lo && x <= hi,
        }
    }
}

impl fmt::Display for Bound {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Bound::Finite => write!(f, "finite"),
            Bound::Positive => write!(f, "> 0"),
            Bound::NonNegative => write!(f, ">= 0"),
            Bound::Closed(lo, hi) => write!(f, "in [{lo}, {hi}]"),
            Bound::LeftOpen(lo, hi) => write!(f, "in ({lo}, {hi}]"),
        }
    }
}

/// The absolute part of a scoreboard tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Absolute {
    /// In the parameter's unit.
    Fixed(f64),
    /// This share of the largest true value of the parameter (for polynomial coefficients).
    OfLargest(f64),
}

/// How close the blind scoreboard wants a fitted parameter to the truth: a value passes if within
/// either the relative or the absolute tolerance (their sum, in fact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Allowed relative error.
    pub relative: f64,
    /// Allowed absolute error.
    pub absolute: Absolute,
}

impl Tolerance {
    /// The error allowed for a true value `truth` of a parameter whose largest true value (over
    /// its entries) is `largest` in magnitude.
    pub fn allowed(&self, truth: f64, largest: f64) -> f64 {
        let absolute = match self.absolute {
            Absolute::Fixed(a) => a,
            Absolute::OfLargest(share) => share * largest,
        };
        absolute + self.relative * truth.abs()
    }
}

/// One parameter of an effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamSpec {
    /// Spec name (a model's `[effects.<id>]` key, a report's `parameters` key).
    pub name: &'static str,
    /// SI unit as reports print it; empty when dimensionless.
    pub unit: &'static str,
    /// Shape of the value.
    pub shape: Shape,
    /// Physically possible values (checked when a table is read).
    pub bound: Bound,
    /// The scoreboard's tolerance; `None` when the parameter is not scored.
    pub score: Option<Tolerance>,
}

/// The hook through which an effect acts on the plant (simulator and diagnosis alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acts {
    /// A force on the vehicle, world frame: [`super::effects::Effect::force_world`].
    Force,
    /// A torque about the centre of mass, body frame: [`super::effects::Effect::torque_body`].
    Torque,
    /// Per-rotor thrust and drag-torque multipliers: [`super::effects::Effect::rotor_scale`].
    RotorScale,
    /// Replaces a value of the vehicle model (`model::VehicleModel::effective`).
    Model,
    /// Delays the motor commands: [`super::effects::Effect::motor_delay`].
    MotorDelay,
    /// Offsets a sensor: [`super::effects::Effect::gyro_offset`], [`super::effects::Effect::acc_offset`].
    Sensor,
}

/// What is fixed per effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectSpec {
    /// Spec id.
    pub id: &'static str,
    /// Parameters, in the spec's order.
    pub params: &'static [ParamSpec],
    /// How it acts on the plant: [`Acts::Model`] alone, or the hooks it acts through (an effect
    /// may act through several, e.g. a force and a torque).
    pub acts: &'static [Acts],
}

use Bound::{Closed, Finite, LeftOpen, NonNegative, Positive};
use Shape::{Number, PerRotor, Rotor, Three, Windows};

/// A scored parameter: within `relative` or `absolute` (in its unit) of the truth.
const fn param(
    name: &'static str,
    unit: &'static str,
    shape: Shape,
    bound: Bound,
    relative: f64,
    absolute: f64,
) -> ParamSpec {
    ParamSpec { name, unit, shape, bound, score: Some(Tolerance { relative, absolute: Absolute::Fixed(absolute) }) }
}

/// A polynomial map [k2, k1, k0]: 10 % or 2 % of the largest coefficient.
const fn coefficients(name: &'static str, unit: &'static str) -> ParamSpec {
    let score = Some(Tolerance { relative: 0.1, absolute: Absolute::OfLargest(0.02) });
    ParamSpec { name, unit, shape: Shape::Three, bound: Bound::Finite, score }
}

impl EffectKind {
    /// The named physics of the catalogue: every effect but `discovered` (what the simulator can
    /// conceal and the diagnosis can name).
    pub const CATALOGUE: [EffectKind; 18] = [
        EffectKind::RotorDrag,
        EffectKind::BodyDrag,
        EffectKind::DragTorqueCurve,
        EffectKind::ThrustCurve,
        EffectKind::MotorAsymmetry,
        EffectKind::MotorDelay,
        EffectKind::RotorFitness,
        EffectKind::RotorFault,
        EffectKind::BatterySag,
        EffectKind::GroundEffect,
        EffectKind::ComOffset,
        EffectKind::ExternalForce,
        EffectKind::Mass,
        EffectKind::Inertia,
        EffectKind::GyroBias,
        EffectKind::AccBias,
        EffectKind::RotorInertia,
        EffectKind::RotorMoment,
    ];

    /// Every effect, in the spec's order: the catalogue, then `discovered`.
    pub const ALL: [EffectKind; 19] = {
        let mut all = [EffectKind::Discovered; 19];
        let mut i = 0;
        while i < Self::CATALOGUE.len() {
            all[i] = Self::CATALOGUE[i];
            i += 1;
        }
        all
    };

    /// The registry's entry of this effect (the `const`s below this `impl`).
    pub const fn spec(self) -> &'static EffectSpec {
        match self {
            EffectKind::RotorDrag => &ROTOR_DRAG,
            EffectKind::BodyDrag => &BODY_DRAG,
            EffectKind::DragTorqueCurve => &DRAG_TORQUE_CURVE,
            EffectKind::ThrustCurve => &THRUST_CURVE,
            EffectKind::MotorAsymmetry => &MOTOR_ASYMMETRY,
            EffectKind::MotorDelay => &MOTOR_DELAY,
            EffectKind::RotorFitness => &ROTOR_FITNESS,
            EffectKind::RotorFault => &ROTOR_FAULT,
            EffectKind::BatterySag => &BATTERY_SAG,
            EffectKind::GroundEffect => &GROUND_EFFECT,
            EffectKind::ComOffset => &COM_OFFSET,
            EffectKind::ExternalForce => &EXTERNAL_FORCE,
            EffectKind::Mass => &MASS,
            EffectKind::Inertia => &INERTIA,
            EffectKind::GyroBias => &GYRO_BIAS,
            EffectKind::AccBias => &ACC_BIAS,
            EffectKind::RotorInertia => &ROTOR_INERTIA,
            EffectKind::RotorMoment => &ROTOR_MOMENT,
            EffectKind::Discovered => &DISCOVERED,
        }
    }

    /// The spec id.
    pub const fn id(self) -> &'static str {
        self.spec().id
    }

    /// The effect with this spec id.
    pub fn from_id(id: &str) -> Option<EffectKind> {
        EffectKind::ALL.into_iter().find(|k| k.id() == id)
    }

    /// Every spec id, comma-separated in the spec's order (for error messages).
    pub fn id_list() -> String {
        EffectKind::ALL.map(EffectKind::id).join(", ")
    }

    /// The parameters, in the spec's order.
    pub fn params(self) -> &'static [ParamSpec] {
        self.spec().params
    }

    /// The parameter called `name`.
    pub fn param(self, name: &str) -> Option<&'static ParamSpec> {
        self.params().iter().find(|p| p.name == name)
    }

    /// The unit of parameter `name` (empty for dimensionless or unknown ones).
    pub fn unit(self, name: &str) -> &'static str {
        self.param(name).map_or("", |p| p.unit)
    }

    /// Whether the effect carries time windows as a parameter (it acts only within them).
    pub fn has_windows(self) -> bool {
        self.params().iter().any(|p| p.shape == Shape::Windows)
    }
}

// The table: one entry per effect, in the spec's order. Tolerances are issue 7's list, completed
// for every effect (`battery_sag.v_ref` is the model's reference voltage, not scored).

const ROTOR_DRAG: EffectSpec = EffectSpec {
    id: "rotor_drag",
    params: &[
        param("dx", "1/s", Number, NonNegative, 0.2, 0.05),
        param("dy", "1/s", Number, NonNegative, 0.2, 0.05),
        param("dz", "1/s", Number, NonNegative, 0.2, 0.05),
    ],
    acts: &[Acts::Force],
};
const BODY_DRAG: EffectSpec = EffectSpec {
    id: "body_drag",
    params: &[param("cd", "kg/m", Number, NonNegative, 0.2, 0.001)],
    acts: &[Acts::Force],
};
const DRAG_TORQUE_CURVE: EffectSpec =
    EffectSpec { id: "drag_torque_curve", params: &[coefficients("torque", "N m")], acts: &[Acts::Model] };
const THRUST_CURVE: EffectSpec =
    EffectSpec { id: "thrust_curve", params: &[coefficients("thrust", "N")], acts: &[Acts::Model] };
const MOTOR_ASYMMETRY: EffectSpec = EffectSpec {
    id: "motor_asymmetry",
    params: &[
        param("alpha_up", "s", Number, Positive, 0.25, 0.003),
        param("alpha_down", "s", Number, Positive, 0.25, 0.003),
    ],
    acts: &[Acts::Model],
};
const MOTOR_DELAY: EffectSpec = EffectSpec {
    id: "motor_delay",
    params: &[param("delay", "s", Number, NonNegative, 0.3, 0.003)],
    acts: &[Acts::MotorDelay],
};
const ROTOR_FITNESS: EffectSpec = EffectSpec {
    id: "rotor_fitness",
    params: &[param("fitness", "", PerRotor, LeftOpen(0.0, 2.0), 0.0, 0.03)],
    acts: &[Acts::Model],
};
const ROTOR_FAULT: EffectSpec = EffectSpec {
    id: "rotor_fault",
    params: &[
        param("rotor", "", Rotor, Finite, 0.0, 0.0),
        param("onset", "s", Number, Finite, 0.0, 1.0),
        param("gamma", "", Number, Closed(0.0, 2.0), 0.0, 0.03),
    ],
    acts: &[Acts::RotorScale],
};
const BATTERY_SAG: EffectSpec = EffectSpec {
    id: "battery_sag",
    params: &[
        ParamSpec { name: "v_ref", unit: "V", shape: Number, bound: Positive, score: None },
        param("exponent", "", Number, Finite, 0.2, 0.2),
    ],
    acts: &[Acts::RotorScale],
};
const GROUND_EFFECT: EffectSpec = EffectSpec {
    id: "ground_effect",
    params: &[param("rotor_radius", "m", Number, Positive, 0.25, 0.01)],
    acts: &[Acts::RotorScale],
};
const COM_OFFSET: EffectSpec = EffectSpec {
    id: "com_offset",
    params: &[param("x", "m", Number, Finite, 0.25, 0.002), param("y", "m", Number, Finite, 0.25, 0.002)],
    acts: &[Acts::Torque],
};
const EXTERNAL_FORCE: EffectSpec = EffectSpec {
    id: "external_force",
    params: &[
        param("force", "N", Three, Finite, 0.2, 0.02),
        ParamSpec { name: "windows", unit: "s", shape: Windows, bound: Finite, score: None },
    ],
    acts: &[Acts::Force],
};
const MASS: EffectSpec =
    EffectSpec { id: "mass", params: &[param("mass", "kg", Number, Positive, 0.03, 0.0)], acts: &[Acts::Model] };
const INERTIA: EffectSpec = EffectSpec {
    id: "inertia",
    params: &[param("inertia", "kg m²", Three, Positive, 0.15, 0.0)],
    acts: &[Acts::Model],
};
const GYRO_BIAS: EffectSpec = EffectSpec {
    id: "gyro_bias",
    params: &[param("bias", "rad/s", Three, Finite, 0.25, 0.002)],
    acts: &[Acts::Sensor],
};
const ACC_BIAS: EffectSpec =
    EffectSpec { id: "acc_bias", params: &[param("bias", "m/s²", Three, Finite, 0.25, 0.03)], acts: &[Acts::Sensor] };
const ROTOR_INERTIA: EffectSpec = EffectSpec {
    id: "rotor_inertia",
    params: &[param("j_rotor", "kg m²", Number, NonNegative, 0.3, 5e-6)],
    acts: &[Acts::Torque],
};
const ROTOR_MOMENT: EffectSpec = EffectSpec {
    id: "rotor_moment",
    params: &[param("kx", "N m s/m", Number, Finite, 0.25, 0.0), param("ky", "N m s/m", Number, Finite, 0.25, 0.0)],
    acts: &[Acts::Torque],
};

const DISCOVERED: EffectSpec = EffectSpec {
    id: "discovered",
    params: &[ParamSpec { name: "terms", unit: "", shape: Shape::Terms, bound: Finite, score: None }],
    acts: &[Acts::Force, Acts::Torque],
};

impl fmt::Display for EffectKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

/// As its spec id.
impl Serialize for EffectKind {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.id())
    }
}

/// From its spec id; another string is refused with the list of known ids.
impl<'de> Deserialize<'de> for EffectKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let id = String::deserialize(d)?;
        EffectKind::from_id(&id).ok_or_else(|| de::Error::custom(EffectError::UnknownEffect(id)))
    }
}

/// Why an effect table could not be read.
#[derive(Clone, Debug, PartialEq)]
pub enum EffectError {
    /// Not an id of the catalogue.
    UnknownEffect(String),
    /// A required parameter is missing.
    Missing {
        /// The effect.
        effect: EffectKind,
        /// Parameter name.
        parameter: &'static str,
    },
    /// A parameter has the wrong shape or an impossible value.
    Invalid {
        /// The effect.
        effect: EffectKind,
        /// Parameter name.
        parameter: String,
        /// Why.
        reason: String,
    },
}

impl fmt::Display for EffectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EffectError::UnknownEffect(id) => write!(f, "unknown effect `{id}` (known: {})", EffectKind::id_list()),
            EffectError::Missing { effect, parameter } => {
                write!(f, "effects.{effect}: missing parameter `{parameter}`")
            }
            EffectError::Invalid { effect, parameter, reason } => write!(f, "effects.{effect}.{parameter}: {reason}"),
        }
    }
}

impl std::error::Error for EffectError {}

/// Reads the parameters of one effect table by the registry's specs: each getter checks the
/// value's shape and bound as [`EffectKind::spec`] gives them.
pub struct Reader<'a> {
    kind: EffectKind,
    params: &'a BTreeMap<String, ParamValue>,
    rotors: usize,
}

impl<'a> Reader<'a> {
    /// A reader of `params` for effect `kind` on a vehicle with `rotors` rotors.
    pub fn new(kind: EffectKind, params: &'a BTreeMap<String, ParamValue>, rotors: usize) -> Reader<'a> {
        Reader { kind, params, rotors }
    }

    fn invalid(&self, parameter: &str, reason: String) -> EffectError {
        EffectError::Invalid { effect: self.kind, parameter: parameter.to_string(), reason }
    }

    /// The spec of parameter `name`, which must have shape `shape`.
    fn spec(&self, name: &str, shape: Shape) -> Result<&'static ParamSpec, EffectError> {
        match self.kind.param(name) {
            Some(p) if p.shape == shape => Ok(p),
            _ => Err(self.invalid(name, format!("is not a parameter of shape {shape:?} of {}", self.kind))),
        }
    }

    fn get(&self, p: &'static ParamSpec) -> Result<&ParamValue, EffectError> {
        self.params.get(p.name).ok_or(EffectError::Missing { effect: self.kind, parameter: p.name })
    }

    fn finite_number(&self, p: &'static ParamSpec) -> Result<f64, EffectError> {
        match self.get(p)? {
            ParamValue::Number(x) if x.is_finite() => Ok(*x),
            _ => Err(self.invalid(p.name, "must be a finite number".into())),
        }
    }

    fn finite_array(&self, p: &'static ParamSpec) -> Result<Vec<f64>, EffectError> {
        match self.get(p)? {
            ParamValue::Array(v) if v.iter().all(|x| x.is_finite()) => Ok(v.clone()),
            _ => Err(self.invalid(p.name, "must be an array of finite numbers".into())),
        }
    }

    /// A number within its bound.
    pub fn number(&self, name: &str) -> Result<f64, EffectError> {
        let p = self.spec(name, Shape::Number)?;
        let x = self.finite_number(p)?;
        match p.bound {
            b if b.holds(x) => Ok(x),
            b @ (Bound::Closed(..) | Bound::LeftOpen(..)) => Err(self.invalid(name, format!("must lie {b}"))),
            b => Err(self.invalid(name, format!("must be {b}, got {x}"))),
        }
    }

    /// A rotor number 1..=N.
    pub fn rotor(&self, name: &str) -> Result<usize, EffectError> {
        let p = self.spec(name, Shape::Rotor)?;
        let x = self.finite_number(p)?;
        if x.fract() != 0.0 || x < 1.0 || x > self.rotors as f64 {
            return Err(self.invalid(name, format!("must be a rotor number 1..{}", self.rotors)));
        }
        Ok(x as usize)
    }

    /// Three numbers within their bound.
    pub fn three(&self, name: &str) -> Result<[f64; 3], EffectError> {
        let p = self.spec(name, Shape::Three)?;
        let v = self.finite_array(p)?;
        let v = <[f64; 3]>::try_from(v.as_slice())
            .map_err(|_| self.invalid(name, format!("needs 3 values, got {}", v.len())))?;
        if !v.iter().all(|&x| p.bound.holds(x)) {
            return Err(self.invalid(name, format!("every entry must be {}", p.bound)));
        }
        Ok(v)
    }

    /// One number per rotor, each within the bound.
    pub fn per_rotor(&self, name: &str) -> Result<Vec<f64>, EffectError> {
        let p = self.spec(name, Shape::PerRotor)?;
        let v = self.finite_array(p)?;
        if v.len() != self.rotors || !v.iter().all(|&x| p.bound.holds(x)) {
            return Err(self.invalid(name, format!("needs {} values {}", self.rotors, p.bound)));
        }
        Ok(v)
    }

    /// Optional windows (`None`: the parameter is absent).
    pub fn windows(&self, name: &str) -> Result<Option<Vec<Window>>, EffectError> {
        let p = self.spec(name, Shape::Windows)?;
        match self.params.get(p.name) {
            None => Ok(None),
            Some(ParamValue::Windows(w)) if w.iter().all(|w| w[0].is_finite() && w[1].is_finite() && w[0] <= w[1]) => {
                Ok(Some(w.clone()))
            }
            Some(_) => Err(self.invalid(name, "must be a list of [start, end] pairs with start <= end".into())),
        }
    }

    /// A list of discovered terms, each coefficient finite (an empty list is refused: it would
    /// say nothing).
    pub fn terms(&self, name: &str) -> Result<Vec<Term>, EffectError> {
        let p = self.spec(name, Shape::Terms)?;
        match self.get(p)? {
            ParamValue::Terms(t) if !t.is_empty() && t.iter().all(|t| t.coefficient.is_finite()) => Ok(t.clone()),
            _ => Err(self.invalid(
                name,
                "must be a non-empty list of { channel, feature, coefficient } with finite coefficients".into(),
            )),
        }
    }

    /// Refuses a parameter the effect does not have, so that a typo is not silently ignored.
    /// `windows` is accepted (and ignored) by every effect: a report's finding carries windows
    /// whatever its effect.
    pub fn refuse_unknown(&self) -> Result<(), EffectError> {
        match self.params.keys().find(|k| self.kind.param(k).is_none() && k.as_str() != "windows") {
            Some(extra) => Err(self.invalid(extra, "unknown parameter".into())),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_read_back() {
        for (i, k) in EffectKind::ALL.into_iter().enumerate() {
            assert_eq!(EffectKind::from_id(k.id()), Some(k));
            assert_eq!(k as usize, i, "ALL is in declaration order");
            let names: Vec<&str> = k.params().iter().map(|p| p.name).collect();
            assert!(names.iter().enumerate().all(|(j, n)| !names[..j].contains(n)), "{k}: duplicate parameter");
        }
        assert_eq!(EffectKind::from_id("wind"), None);
        assert!(EffectKind::ALL.windows(2).all(|w| w[0] < w[1]), "Ord follows the spec's order");
    }

    #[test]
    fn only_external_force_carries_windows() {
        let with: Vec<EffectKind> = EffectKind::ALL.into_iter().filter(|k| k.has_windows()).collect();
        assert_eq!(with, vec![EffectKind::ExternalForce]);
    }

    #[test]
    fn bounds_and_tolerances() {
        assert!(Bound::LeftOpen(0.0, 2.0).holds(2.0) && !Bound::LeftOpen(0.0, 2.0).holds(0.0));
        assert!(Bound::Closed(0.0, 2.0).holds(0.0) && !Bound::Closed(0.0, 2.0).holds(2.5));
        assert_eq!(Bound::LeftOpen(0.0, 2.0).to_string(), "in (0, 2]");
        let t = Tolerance { relative: 0.1, absolute: Absolute::OfLargest(0.02) };
        assert!((t.allowed(-2.0, 4.0) - (0.08 + 0.2)).abs() < 1e-15);
        let drag = EffectKind::RotorDrag.param("dx").and_then(|p| p.score).unwrap();
        assert!((drag.allowed(0.5, 0.5) - 0.15).abs() < 1e-15);
        assert_eq!(EffectKind::BatterySag.param("v_ref").unwrap().score, None);
        assert_eq!(EffectKind::Inertia.unit("inertia"), "kg m²");
        assert_eq!(EffectKind::RotorFault.unit("gamma"), "");
    }

    #[test]
    fn kinds_serialize_as_their_ids() {
        let json = serde_json::to_string(&EffectKind::GroundEffect).unwrap();
        assert_eq!(json, "\"ground_effect\"");
        assert_eq!(serde_json::from_str::<EffectKind>(&json).unwrap(), EffectKind::GroundEffect);
        let err = serde_json::from_str::<EffectKind>("\"wind\"").unwrap_err().to_string();
        assert!(err.contains("unknown effect `wind`") && err.contains("rotor_inertia"), "{err}");
    }
}

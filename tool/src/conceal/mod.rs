//! The blind case generator (`rotormix conceal`): flies the simulator closed loop with rotormix's
//! own controllers through an excitation flight, on a vehicle drawn at random from realistic
//! ranges, with effects of the catalogue concealed in the truth at realistic magnitudes, and returns
//! (or writes) the recording, the nominal model (the truth without the concealed effects) and a
//! sealed answer that the diagnosis never reads.
//!
//! * [`generate`] with a [`ConcealSpec`] gives a [`Case`] in memory;
//! * [`write_case`] writes `recording.csv`, `nominal.toml` and `answer.json` atomically;
//! * [`read_answer`] reads an `answer.json` back (for the scorer).
//!
//! Everything is fixed by the seed: the same [`ConcealSpec`] gives the same case, bit for bit.
//! The excitation flight is described in [`excitation`], the vehicle ranges in [`vehicle`], the
//! effect magnitudes in [`magnitudes`], and all of it, with the answer format, in `docs/conceal.md`.

pub mod excitation;
pub mod magnitudes;
pub mod vehicle;

use crate::io::{self, FormatError};
use crate::model::VehicleModel;
use crate::physics::effects::{Effect, EffectError, EffectKind, Window};
use crate::recording::Recording;
use crate::report::{effect_from, Finding, Param};
use crate::sim::experiments::lqr_weights_for;
use crate::sim::noise::Rng;
use crate::sim::sensors::SensorNoise;
use crate::sim::unmodelled::UnmodelledKind;
use crate::sim::{fly, ControllerConfig, FlightConfig, LogRow, PlantOptions, RateControl, SimError, Trajectory};
use excitation::{PlanOptions, Segment, CRUISE_HEIGHT};
use nalgebra::Vector3;
use rotormix::GRAVITY;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use vehicle::VehicleDraw;

/// The value of an answer's `format` field.
pub const ANSWER_FORMAT: &str = "rotormix-conceal-answer/1";
/// File names of a case directory.
pub const RECORDING_FILE: &str = "recording.csv";
/// The nominal model of a case.
pub const NOMINAL_FILE: &str = "nominal.toml";
/// The sealed answer of a case.
pub const ANSWER_FILE: &str = "answer.json";
/// The recording is written every this many 1 kHz controller ticks (250 Hz).
pub const RECORD_EVERY: usize = 4;
/// Duration of a flight that concealed `battery_sag` (a whole pack), at least, s.
pub const LONG_FLIGHT_SECONDS: f64 = 240.0;
/// Speed of the fast dashes (flown when `body_drag` is concealed, and in half the other cases so
/// that their presence does not give the effect away), m/s.
pub const FAST_DASH_SPEED: f64 = 11.0;
/// Rate-controller proportional gains the LQR weights are built for (the paper's), 1/s.
pub const RATE_GAINS: [f64; 3] = [20.0, 20.0, 10.0];
/// A vehicle that crashes or cannot track the flight is redrawn, at most this many times.
pub const MAX_ATTEMPTS: u64 = 8;

/// The sensor noise of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Noise {
    /// Motion-capture-grade IMU: accelerometer 0.02 m/s², gyro 0.002 rad/s (white, per sample).
    Clean,
    /// A vibrating airframe: accelerometer 0.4 m/s², gyro 0.02 rad/s.
    Vibrating,
}

impl Noise {
    /// The simulator's sensor noise for this level (motion capture is the same for both: 0.5 mm,
    /// 5 mm/s, 0.001 rad).
    pub fn sensor_noise(self) -> SensorNoise {
        let (acc, gyro) = match self {
            Noise::Clean => (0.02, 0.002),
            Noise::Vibrating => (0.4, 0.02),
        };
        SensorNoise { gyro, acc, position: 0.0005, velocity: 0.005, attitude: 0.001 }
    }

    /// `clean` or `vibrating`.
    pub fn name(self) -> &'static str {
        match self {
            Noise::Clean => "clean",
            Noise::Vibrating => "vibrating",
        }
    }
}

impl std::str::FromStr for Noise {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "clean" => Ok(Noise::Clean),
            "vibrating" => Ok(Noise::Vibrating),
            other => Err(format!("unknown noise level `{other}` (known: clean, vibrating)")),
        }
    }
}

/// Which effects to conceal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Selection {
    /// One effect drawn at random (seeded) from [`producible`].
    Random,
    /// None: a null case, where the nominal model is the truth.
    Null,
    /// Exactly these (no repeats).
    Effects(Vec<EffectKind>),
}

impl Selection {
    /// The selection the command line's `--effect ID...` asks for: none given → [`Selection::Random`],
    /// `none` alone → [`Selection::Null`], else those ids. Unknown ids, repeats and `none` mixed
    /// with ids are refused.
    pub fn parse(ids: &[String]) -> Result<Selection, ConcealError> {
        if ids.is_empty() {
            return Ok(Selection::Random);
        }
        if ids.iter().any(|i| i == "none") {
            return if ids.len() == 1 { Ok(Selection::Null) } else { Err(ConcealError::NoneWithEffects) };
        }
        let mut out: Vec<EffectKind> = Vec::new();
        for id in ids {
            let Some(known) = EffectKind::from_id(id).filter(|k| producible().contains(k)) else {
                return Err(ConcealError::UnknownEffect(id.clone()));
            };
            if out.contains(&known) {
                return Err(ConcealError::DuplicateEffect(known));
            }
            out.push(known);
        }
        Ok(Selection::Effects(out))
    }

    /// The command line's `--effect ID...` with un-catalogued ids too ([`UnmodelledKind`]): those
    /// are split off; when only they are given, no catalogue effect is concealed besides them.
    pub fn parse_with_unmodelled(ids: &[String]) -> Result<(Selection, Vec<UnmodelledKind>), ConcealError> {
        let mut unmodelled = Vec::new();
        let mut rest = Vec::new();
        for id in ids {
            match UnmodelledKind::from_id(id) {
                Some(k) if unmodelled.contains(&k) => return Err(ConcealError::DuplicateUnmodelled(k)),
                Some(k) => unmodelled.push(k),
                None => rest.push(id.clone()),
            }
        }
        let selection =
            if rest.is_empty() && !unmodelled.is_empty() { Selection::Null } else { Selection::parse(&rest)? };
        Ok((selection, unmodelled))
    }
}

/// The effects the simulator can produce and so the generator can conceal: all 18 of the
/// catalogue, in the spec's order.
pub fn producible() -> &'static [EffectKind] {
    &EffectKind::CATALOGUE
}

/// What case to generate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConcealSpec {
    /// The concealed effects.
    pub effects: Selection,
    /// Fixes everything: vehicle, effects and their magnitudes, flight options, sensor noise.
    pub seed: u64,
    /// Sensor noise level.
    pub noise: Noise,
    /// Physics outside the catalogue flown besides the effects (the diagnosis has no hypothesis
    /// for them; see [`crate::sim::unmodelled`]).
    pub unmodelled: Vec<UnmodelledKind>,
    /// Controller ticks per motor command ([`crate::sim::flight::FlightConfig::command_every`]):
    /// 1 for every case `conceal` writes (a 1 kHz controller, every [`RECORD_EVERY`]-th command
    /// recorded); [`RECORD_EVERY`] makes the recording hold every command the motors saw, the
    /// reference for what the commands between rows do to a diagnosis.
    pub command_every: usize,
    /// Controller ticks per recorded row: [`RECORD_EVERY`] for every case `conceal` writes; 1
    /// records every command the motors saw (a 1 kHz recording, from which the rows of a
    /// [`RECORD_EVERY`] recording and the mean commands between them can be taken).
    pub record_every: usize,
}

impl ConcealSpec {
    /// The case `conceal` writes for these effects, seed and noise: nothing outside the catalogue,
    /// a 1 kHz controller, every [`RECORD_EVERY`]-th command recorded.
    pub fn new(effects: Selection, seed: u64, noise: Noise) -> ConcealSpec {
        ConcealSpec { effects, seed, noise, unmodelled: Vec::new(), command_every: 1, record_every: RECORD_EVERY }
    }
}

/// Why a case could not be generated or written.
#[derive(Debug)]
pub enum ConcealError {
    /// Not an effect id of the catalogue.
    UnknownEffect(String),
    /// The same effect asked for twice.
    DuplicateEffect(EffectKind),
    /// The same un-catalogued physics asked for twice.
    DuplicateUnmodelled(UnmodelledKind),
    /// `none` together with effect ids.
    NoneWithEffects,
    /// The simulator refused the vehicle or controller.
    Sim(SimError),
    /// No drawn vehicle flew the excitation flight (after [`MAX_ATTEMPTS`] draws).
    Unflyable(String),
    /// The directory already holds a case and overwriting was not asked for.
    Exists(PathBuf),
    /// Writing or reading a file failed.
    Format(FormatError),
}

impl fmt::Display for ConcealError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConcealError::UnknownEffect(id) => {
                let known: Vec<&str> = producible().iter().map(|k| k.id()).collect();
                let outside: Vec<&str> = UnmodelledKind::ALL.iter().map(|k| k.id()).collect();
                write!(
                    f,
                    "unknown effect `{id}` (known: {}, or `none` for a null case; outside the catalogue: {})",
                    known.join(", "),
                    outside.join(", ")
                )
            }
            ConcealError::DuplicateEffect(id) => write!(f, "effect `{id}` given more than once"),
            ConcealError::DuplicateUnmodelled(id) => write!(f, "`{id}` given more than once"),
            ConcealError::NoneWithEffects => write!(f, "`--effect none` (a null case) cannot be combined with effects"),
            ConcealError::Sim(e) => write!(f, "simulator: {e}"),
            ConcealError::Unflyable(why) => write!(f, "no drawn vehicle flew the excitation flight: {why}"),
            ConcealError::Exists(p) => write!(
                f,
                "{} already holds a case ({ANSWER_FILE} exists); refusing to overwrite it (pass --force to replace it)",
                p.display()
            ),
            ConcealError::Format(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ConcealError {}

impl From<SimError> for ConcealError {
    fn from(e: SimError) -> Self {
        ConcealError::Sim(e)
    }
}

impl From<FormatError> for ConcealError {
    fn from(e: FormatError) -> Self {
        ConcealError::Format(e)
    }
}

/// One concealed effect in an answer: its spec id, its true parameters by spec name, and the
/// windows where it acts (`null`: throughout).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnswerEffect {
    /// The effect (its spec id in the JSON).
    pub effect: EffectKind,
    /// Parameters with their spec names (as in a report's finding; `windows` of `external_force`
    /// is under [`AnswerEffect::windows`] instead).
    pub parameters: BTreeMap<String, Param>,
    /// Time intervals [start, end] s where the effect acts: `external_force` with windows, and
    /// `rotor_fault` from its onset to the end of the flight; `null` otherwise.
    pub windows: Option<Vec<Window>>,
}

impl AnswerEffect {
    /// The answer entry of `e` on a flight of `duration` s.
    pub fn of(e: &Effect, duration: f64) -> Self {
        let (parameters, mut windows) = Finding::parameters_of(e);
        if let Effect::RotorFault { onset, .. } = e {
            windows = Some(vec![[*onset, duration]]);
        }
        Self { effect: e.kind(), parameters, windows }
    }

    /// The effect back (with its windows for an effect that carries them, `external_force`; a
    /// rotor fault's window is its onset, which is a parameter already).
    pub fn to_effect(&self) -> Result<Effect, EffectError> {
        let windows = self.windows.as_deref().filter(|_| self.effect.has_windows());
        effect_from(self.effect.id(), &self.parameters, windows, 4)
    }
}

/// What the flight did (from the ground truth), for the scorer and for plots.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightSummary {
    /// s
    pub duration: f64,
    /// Recorded rows.
    pub rows: usize,
    /// Recording rate, Hz.
    pub record_hz: f64,
    /// The excitation flight's blocks.
    pub segments: Vec<Segment>,
    /// Whether fast dashes (above 8 m/s) were flown.
    pub fast_dashes: bool,
    /// Largest speed, m/s.
    pub max_speed: f64,
    /// Largest |body-frame velocity| along x and y, m/s.
    pub max_body_speed: [f64; 2],
    /// Lowest height of the centre of mass, m.
    pub min_height: f64,
    /// Largest horizontal acceleration asked of the references, m/s².
    pub horizontal_accel: f64,
    /// Steady hover height error measured by the pre-flight and added to the low-hover heights, m.
    pub low_hover_offset: f64,
    /// Battery voltage at the start and the end, V.
    pub vbat: [f64; 2],
    /// Largest position tracking error, m.
    pub max_tracking_error: f64,
    /// Vehicle draws needed (a vehicle that crashed or could not track is redrawn).
    pub attempts: u64,
    /// Why the earlier draws were rejected.
    #[serde(default)]
    pub rejected: Vec<String>,
}

/// One concealed piece of un-catalogued physics in an answer: its id and true parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnswerUnmodelled {
    /// The physics (its id in the JSON).
    pub effect: UnmodelledKind,
    /// Its parameters by name.
    pub parameters: BTreeMap<String, Vec<f64>>,
}

/// The sealed answer of a case (`answer.json`, format in `docs/conceal.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Answer {
    /// [`ANSWER_FORMAT`].
    pub format: String,
    /// The generator and its version.
    pub generator: String,
    /// The seed that regenerates the case.
    pub seed: u64,
    /// The noise level.
    pub noise: Noise,
    /// The concealed effects (empty for a null case), in the spec's order.
    pub effects: Vec<AnswerEffect>,
    /// Concealed physics outside the catalogue (absent: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unmodelled: Vec<AnswerUnmodelled>,
    /// The drawn vehicle (the nominal model plus rotor size, k_F and battery).
    pub vehicle: VehicleDraw,
    /// What the flight did.
    pub flight: FlightSummary,
}

impl Answer {
    /// The concealed effects.
    pub fn kinds(&self) -> Vec<EffectKind> {
        self.effects.iter().map(|e| e.effect).collect()
    }

    /// `true` for a null case (nothing concealed, catalogued or not).
    pub fn is_null(&self) -> bool {
        self.effects.is_empty() && self.unmodelled.is_empty()
    }

    /// The concealed un-catalogued physics.
    pub fn unmodelled_kinds(&self) -> Vec<UnmodelledKind> {
        self.unmodelled.iter().map(|u| u.effect).collect()
    }

    /// The concealed effects as the catalogue's [`Effect`]s.
    pub fn to_effects(&self) -> Result<Vec<Effect>, EffectError> {
        self.effects.iter().map(AnswerEffect::to_effect).collect()
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).map(|s| s + "\n").unwrap_or_default()
    }
}

/// A generated case, in memory.
#[derive(Clone, Debug)]
pub struct Case {
    /// What the vehicle logged (spec columns incl. pos, vel, vbat, w1..w4), at 250 Hz.
    pub recording: Recording,
    /// The nominal model: the truth without the concealed effects.
    pub nominal: VehicleModel,
    /// The truth: the nominal model with the concealed effects as `[effects.*]` tables.
    pub truth: VehicleModel,
    /// The sealed answer.
    pub answer: Answer,
    /// Ground truth at the recorded rows.
    pub log: Vec<LogRow>,
    /// The plant options flown (rotor speed constant, battery).
    pub plant: PlantOptions,
}

/// Generates a case. Deterministic in `spec`.
pub fn generate(spec: &ConcealSpec) -> Result<Case, ConcealError> {
    let mut pick = Rng::new(spec.seed ^ 0x5EED_0FC0_9CEA_0001_u64);
    let mut kinds: Vec<EffectKind> = match &spec.effects {
        Selection::Random => {
            let all = producible();
            vec![all[((pick.uniform() * all.len() as f64) as usize).min(all.len() - 1)]]
        }
        Selection::Null => Vec::new(),
        Selection::Effects(v) => v.clone(),
    };
    kinds.sort();
    let mut rejected = Vec::new();
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = Rng::new(spec.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(attempt + 1));
        match attempt_case(spec, &kinds, attempt, &mut rng)? {
            Ok(mut case) => {
                case.answer.flight.rejected = rejected;
                return Ok(case);
            }
            Err(reason) => rejected.push(format!("draw {}: {reason}", attempt + 1)),
        }
    }
    Err(ConcealError::Unflyable(rejected.join("; ")))
}

/// Horizontal acceleration the references ask of a vehicle whose thrust-to-weight is `tw` at worst
/// (effects and battery included), m/s²: 80 % of what 75 % of its thrust can give, within [2.5, 8].
pub fn horizontal_accel(tw: f64) -> f64 {
    (0.8 * GRAVITY * ((0.75 * tw).powi(2) - 1.0).max(0.0).sqrt()).clamp(2.5, 8.0)
}

/// Vertical acceleration the references ask of the vehicle (up and down: smooth moves are
/// symmetric), m/s²: up to what 75 % of the worst-case thrust gives (at most 0.6 g), and down to
/// half of what idle thrust allows (a reference that asks for free fall leaves the thrust
/// direction undefined), at least 1.
pub fn vertical_accel(tw: f64, v: &VehicleDraw) -> f64 {
    let up = (GRAVITY * (0.75 * tw - 1.0)).min(0.6 * GRAVITY);
    let down = 0.5 * (GRAVITY - 4.0 * v.idle_thrust() / v.mass);
    up.min(down).max(1.0)
}

/// The share of the drawn thrust-to-weight the plan counts on: effects may cost up to 15 % (mass,
/// thrust curve, rotor fault), a drained pack about 30 %.
fn thrust_share(long: bool) -> f64 {
    if long {
        0.7
    } else {
        0.85
    }
}

/// One attempt: `Ok(Err(reason))` when the drawn vehicle did not fly the case well.
fn attempt_case(
    spec: &ConcealSpec,
    kinds: &[EffectKind],
    attempt: u64,
    rng: &mut Rng,
) -> Result<Result<Case, String>, ConcealError> {
    let long = kinds.contains(&EffectKind::BatterySag);
    let fast = kinds.contains(&EffectKind::BodyDrag) || rng.uniform() < 0.5;
    let mut v = vehicle::draw(rng);
    let tw = v.thrust_to_weight * thrust_share(long);
    let ah = horizontal_accel(tw);
    let mut opts = PlanOptions {
        horizontal_accel: ah,
        vertical_accel: vertical_accel(tw, &v),
        top_speed: (1.3 * ah).clamp(6.0, 8.0),
        fast_dash_speed: fast.then_some(FAST_DASH_SPEED),
        rotor_radius: v.rotor_radius,
        low_hover_offset: 0.0,
        min_duration: if long { LONG_FLIGHT_SECONDS } else { 0.0 },
    };
    let duration = excitation::plan(&opts).duration();
    if long {
        // The pack ends at about 0.8 of v_ref under load (a 4S pack from 16.8 V to about 13.5 V).
        v.capacity_as = v.hover_current * duration * vehicle::uniform(rng, 1.7, 2.0);
    }
    let nominal = v.model();
    let effects: Vec<Effect> = kinds.iter().map(|&k| magnitudes::draw(k, &v, duration, rng)).collect();
    let truth = VehicleModel { effects, ..nominal.clone() };
    truth.effective().vehicle().map_err(SimError::from)?;
    let unmodelled = magnitudes::draw_unmodelled(&spec.unmodelled, rng);
    let plant = PlantOptions { k_f: v.k_f, battery: v.battery(), unmodelled, ..PlantOptions::default() };
    let mut cfg = FlightConfig::new(truth.clone());
    cfg.controller = ControllerConfig {
        rate_control: RateControl::Lqr(lqr_weights_for(&nominal, RATE_GAINS)),
        model: Some(nominal.clone()),
        ..ControllerConfig::default()
    };
    cfg.noise = spec.noise.sensor_noise();
    cfg.plant = plant;
    cfg.seed = rng.next_u64();
    // Pre-flight: the steady height error in hover (the high-level controller has no integrator),
    // so that the low hover is flown at the planned heights.
    cfg.record_every = 10;
    let home = Vector3::new(0.0, 0.0, CRUISE_HEIGHT);
    let pre = fly(&cfg, &Trajectory::hover(home, 0.0, 4.0))?;
    let settled: Vec<f64> = pre.log.iter().filter(|r| r.t >= 2.5).map(|r| r.position.z).collect();
    let mean_z = settled.iter().sum::<f64>() / settled.len().max(1) as f64;
    opts.low_hover_offset = (CRUISE_HEIGHT - mean_z).clamp(-0.5, 0.5);
    let reference = excitation::plan(&opts);
    cfg.record_every = spec.record_every.max(1);
    cfg.command_every = spec.command_every;
    let flight = fly(&cfg, &reference)?;
    let record_hz = cfg.timing.low_level_hz / cfg.record_every as f64;
    let summary = summarize(&flight.log, &reference, &opts, attempt, record_hz, flight.recording.vbat.as_deref());
    if let Some(c) = flight.crash {
        return Ok(Err(format!("crashed at t = {:.2} s (vertical speed {:.2} m/s)", c.t, c.vertical_speed)));
    }
    if flight.faults > 0 {
        return Ok(Err(format!("{} controller faults", flight.faults)));
    }
    if summary.max_tracking_error.is_nan() || summary.max_tracking_error >= 5.0 {
        return Ok(Err(format!("position tracking error {:.2} m", summary.max_tracking_error)));
    }
    if summary.min_height.is_nan() || summary.min_height <= 1e-6 {
        return Ok(Err("touched the ground".to_string()));
    }
    let answer = Answer {
        format: ANSWER_FORMAT.to_string(),
        generator: format!("rotormix conceal {}", env!("CARGO_PKG_VERSION")),
        seed: spec.seed,
        noise: spec.noise,
        effects: truth.effects.iter().map(|e| AnswerEffect::of(e, summary.duration)).collect(),
        unmodelled: unmodelled
            .kinds()
            .into_iter()
            .map(|k| AnswerUnmodelled { effect: k, parameters: unmodelled.parameters(k) })
            .collect(),
        vehicle: v,
        flight: summary,
    };
    Ok(Ok(Case { recording: flight.recording, nominal, truth, answer, log: flight.log, plant }))
}

fn summarize(
    log: &[LogRow],
    reference: &excitation::Excitation,
    opts: &PlanOptions,
    attempt: u64,
    record_hz: f64,
    vbat: Option<&[f64]>,
) -> FlightSummary {
    let mut s = FlightSummary {
        duration: log.last().map_or(0.0, |r| r.t),
        rows: log.len(),
        record_hz,
        segments: reference.segments().to_vec(),
        fast_dashes: opts.fast_dash_speed.is_some(),
        max_speed: 0.0,
        max_body_speed: [0.0; 2],
        min_height: f64::INFINITY,
        horizontal_accel: opts.horizontal_accel,
        low_hover_offset: opts.low_hover_offset,
        vbat: vbat
            .map_or([f64::NAN; 2], |b| [b.first().copied().unwrap_or(f64::NAN), b.last().copied().unwrap_or(f64::NAN)]),
        max_tracking_error: 0.0,
        attempts: attempt + 1,
        rejected: Vec::new(),
    };
    for r in log {
        let vb = r.attitude.inverse_transform_vector(&r.velocity);
        s.max_speed = s.max_speed.max(r.velocity.norm());
        s.max_body_speed = [s.max_body_speed[0].max(vb.x.abs()), s.max_body_speed[1].max(vb.y.abs())];
        s.min_height = s.min_height.min(r.position.z);
        let e = (r.reference.position - r.position).norm();
        s.max_tracking_error = if e.is_finite() { s.max_tracking_error.max(e) } else { f64::INFINITY };
    }
    s
}

/// Writes a case into `dir` (created if needed): `recording.csv`, `nominal.toml`, `answer.json`,
/// each atomically. Refuses a directory that already holds an `answer.json` unless `overwrite`.
pub fn write_case(dir: &Path, case: &Case, overwrite: bool) -> Result<(), ConcealError> {
    let answer = dir.join(ANSWER_FILE);
    if answer.exists() && !overwrite {
        return Err(ConcealError::Exists(dir.to_path_buf()));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| FormatError::file(&dir.display().to_string(), format!("cannot create the directory: {e}")))?;
    let header = ["a rotormix conceal case: simulated flight of a drawn vehicle (see docs/conceal.md)"];
    crate::recording::csv::write_with_comments(&dir.join(RECORDING_FILE), &case.recording, &header)?;
    let model_header = ["nominal model of a rotormix conceal case (what the user believes about the vehicle)"];
    crate::model::file::write_with_comments(&dir.join(NOMINAL_FILE), &case.nominal, &model_header)?;
    io::write_atomic(&answer, case.answer.to_json().as_bytes())?;
    Ok(())
}

/// Reads an `answer.json`.
pub fn read_answer(path: &Path) -> Result<Answer, FormatError> {
    let name = path.display().to_string();
    let text = io::read_text(path)?;
    let answer: Answer = serde_json::from_str(&text).map_err(|e| {
        FormatError::file(&name, format!("not a conceal answer: {e}")).at_line(e.line()).at_column(e.column())
    })?;
    if answer.format != ANSWER_FORMAT {
        return Err(FormatError::file(&name, format!("format `{}`, expected `{ANSWER_FORMAT}`", answer.format))
            .with_key("format"));
    }
    if let Err(e) = answer.to_effects() {
        return Err(FormatError::file(&name, e.to_string()).with_key("effects"));
    }
    Ok(answer)
}

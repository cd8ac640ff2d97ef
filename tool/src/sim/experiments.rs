//! The paper's experiments (section VI) in simulation, on the AR.Drone-based reference vehicle
//! ([`VehicleModel::paper_reference`]: 503 g, α_up 11 ms, α_down 27 ms, κ rising 10 % over the
//! command range).
//!
//! * [`table_one`]: body-rate controllers (a) low-gain proportional, (b) high-gain proportional,
//!   (c) LQR with the proportional gain of (b): tracking errors over the back-and-forth motion
//!   (max 12 m/s², 5.7 m/s) and settling time after arm hits in hover.
//! * [`table_two`]: a hover with the iterative versus the one-shot mixer (yaw error).
//! * [`figure_nine`]: simultaneous 1 m height and 90° yaw step with thrust limits 0.8/1.6 N,
//!   prioritizing saturation versus thrust clipping.
//!
//! Every choice the paper leaves open is a named constant here and listed in docs/experiments.md.

use super::flight::{
    fly, ControllerConfig, Flight, FlightConfig, Hit, LogRow, Mixing, RateControl, SaturationMode, Turbulence,
};
use super::trajectory::{Reference, Trajectory};
use super::SimError;
use crate::model::{DragSpec, Geometry, RotorSpec, VehicleModel};
use crate::physics::effects::Effect;
use nalgebra::Vector3;
use rotormix::lqr::LqrWeights;
use rotormix::multirotor::{Multirotor, Preset};

/// Proportional body-rate gains K_p (1/s) of controller (a): roll/pitch 1/(4α) with α = 19 ms, the
/// largest gain without overshoot of the rate loop with the mean motor lag (ζ = 1); yaw half.
pub const GAINS_LOW: [f64; 3] = [13.0, 13.0, 6.5];
/// Proportional body-rate gains K_p (1/s) of controller (b): three times (a) (rate-loop ζ ≈ 0.57).
pub const GAINS_HIGH: [f64; 3] = [40.0, 40.0, 20.0];
/// LQR torque-state weight (1/(N m)²) of controller (c) (small, as in the reference weights).
pub const LQR_TORQUE_WEIGHT: f64 = 1e-6;

/// Back-and-forth motion: peak velocity, m/s.
pub const TRACK_V_MAX: f64 = 5.7;
/// Back-and-forth motion: peak acceleration, m/s².
pub const TRACK_A_MAX: f64 = 12.0;
/// Back-and-forth motion: time at peak velocity in each direction, s.
pub const TRACK_CRUISE: f64 = 0.2;
/// Hover height of all experiments but Fig. 9, m.
pub const HOVER_HEIGHT: f64 = 1.0;
/// Settling: an arm hit of this force (N, along body z at the rotor) ...
pub const HIT_FORCE: f64 = 8.0;
/// ... for this long (s): 0.08 N s, ≈ 3.8 rad/s roll and pitch rate kick.
pub const HIT_DURATION: f64 = 0.01;
/// Settled: tilt below this (rad, 2°) ...
pub const SETTLE_TILT: f64 = 0.0349;
/// ... and roll/pitch rate magnitude below this (rad/s, ≈ 14°/s), for the rest of the window.
pub const SETTLE_RATE: f64 = 0.25;
/// Observation window after a hit, s.
pub const SETTLE_WINDOW: f64 = 3.0;

/// Table II vehicle: true rotor fitness (unknown to the controller).
pub const HOVER_FITNESS: [f64; 4] = [1.0, 0.94, 1.03, 0.96];
/// Table II vehicle: centre-of-mass offset (x, y), m.
pub const HOVER_COM_OFFSET: [f64; 2] = [0.008, -0.005];
/// Table II turbulence: correlation time, s; force σ (N, world); torque σ (N m, body).
pub const HOVER_TURBULENCE: (f64, [f64; 3], [f64; 3]) = (0.5, [0.1, 0.1, 0.05], [2e-3, 2e-3, 5e-4]);

/// Fig. 9: thrust limits per rotor (N) and the assured yaw torque (N m).
pub const STEP_THRUST_LIMITS: (f64, f64) = (0.8, 1.6);
/// Fig. 9 assured yaw torque η_z,assured, N m.
pub const STEP_ASSURED_YAW: f64 = 0.01;
/// Fig. 9: yaw settled when within this of the target for the rest of the run (rad, 5°).
pub const STEP_YAW_BAND: f64 = 0.0873;
/// Fig. 9: hover before the step and observation after it, s.
pub const STEP_TIMES: (f64, f64) = (1.0, 6.0);

/// How much of each experiment to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// Back-and-forth motions per controller (paper: 12).
    pub back_and_forth: usize,
    /// Arm hits per controller (paper: 10).
    pub hits: usize,
    /// Hover duration of Table II, s (paper: 180).
    pub hover_seconds: f64,
    /// Runs per saturation scheme in Fig. 9 (paper: 10).
    pub step_runs: usize,
}

impl Scale {
    /// The paper's sizes.
    pub fn full() -> Self {
        Self { back_and_forth: 12, hits: 10, hover_seconds: 180.0, step_runs: 10 }
    }

    /// A CI-sized run.
    pub fn quick() -> Self {
        Self { back_and_forth: 2, hits: 4, hover_seconds: 30.0, step_runs: 3 }
    }

    /// Number of simulated flights (progress units) on a vehicle of `rotors` rotors: Table II's
    /// two flights only on a quadrotor (the one-shot mixer it compares with is the quadrotor's).
    pub fn flights(&self, rotors: usize) -> u64 {
        let table_two = if rotors == 4 { 2 } else { 0 };
        (3 * (3 + 3 * self.hits) + table_two + 4 * self.step_runs) as u64
    }
}

/// Mean and standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
}

impl Stat {
    /// Of `xs` (zeros when empty).
    pub fn of(xs: &[f64]) -> Self {
        if xs.is_empty() {
            return Self::default();
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        Self { mean, std: var.sqrt() }
    }

    fn scaled(self, k: f64) -> Self {
        Self { mean: self.mean * k, std: self.std * k }
    }
}

/// The three body-rate controllers of Table I.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RateCase {
    /// (a) low-gain proportional.
    LowGain,
    /// (b) high-gain proportional.
    HighGain,
    /// (c) LQR with the proportional gain of (b).
    Lqr,
}

impl RateCase {
    /// All three, in the paper's order.
    pub const ALL: [RateCase; 3] = [RateCase::LowGain, RateCase::HighGain, RateCase::Lqr];

    /// The paper's label.
    pub fn label(self) -> &'static str {
        match self {
            RateCase::LowGain => "(a) low-gain P",
            RateCase::HighGain => "(b) high-gain P",
            RateCase::Lqr => "(c) LQR",
        }
    }

    /// The controller.
    pub fn rate_control(self) -> RateControl {
        match self {
            RateCase::LowGain => RateControl::Proportional(Vector3::from(GAINS_LOW)),
            RateCase::HighGain => RateControl::Proportional(Vector3::from(GAINS_HIGH)),
            RateCase::Lqr => RateControl::Lqr(lqr_weights_for(&experiment_vehicle(), GAINS_HIGH)),
        }
    }
}

/// LQR weights whose rate gain k_ω equals J K_p (q_rate = (J K_p)², R = I), so that the LQR
/// controller has "the proportional gain" K_p; torque weight [`LQR_TORQUE_WEIGHT`].
pub fn lqr_weights_for(model: &VehicleModel, kp: [f64; 3]) -> LqrWeights<f64> {
    let q = Vector3::from(model.inertia).component_mul(&Vector3::from(kp)).map(|x| x * x);
    LqrWeights::new(q, Vector3::repeat(LQR_TORQUE_WEIGHT))
}

/// The vehicle of all experiments: the paper's reference vehicle.
pub fn experiment_vehicle() -> VehicleModel {
    VehicleModel::paper_reference()
}

/// The experiment vehicle on another airframe: the reference vehicle's mass, inertia, arm length
/// and motor time constants on the preset's rotor positions and spin directions, each
/// rotor's thrust and drag-torque polynomials (eqs. 3–4) scaled by 4/N so that the N rotors have
/// the quadrotor's total thrust range and the same κ(f) at the same share of it. The quad X is the
/// reference vehicle itself.
pub fn experiment_vehicle_on(airframe: Preset) -> Result<VehicleModel, SimError> {
    let mut m = experiment_vehicle();
    if airframe == Preset::QuadX {
        return Ok(m);
    }
    let rotor = m.rotor_model()?;
    let frame = Multirotor::preset(airframe, m.arm_length(), rotor)?;
    let share = 4.0 / frame.len() as f64;
    m.geometry = Geometry::Rotors(
        (0..frame.len())
            .map(|i| RotorSpec { position: frame.position(i).unwrap_or([0.0; 2]), direction: frame.directions()[i] })
            .collect(),
    );
    m.motor.thrust = m.motor.thrust.map(|k| k * share);
    if let DragSpec::Torque(t) = &mut m.motor.drag {
        *t = t.map(|k| k * share);
    }
    Ok(m)
}

fn base_config(model: VehicleModel, seed: u64) -> FlightConfig {
    let mut cfg = FlightConfig::new(model);
    cfg.seed = seed;
    cfg.record_every = 10;
    cfg
}

fn with_controller(mut cfg: FlightConfig, controller: ControllerConfig) -> FlightConfig {
    cfg.controller = controller;
    cfg
}

fn controller(rate: RateControl, mixing: Mixing, saturation: SaturationMode) -> ControllerConfig {
    ControllerConfig { rate_control: rate, mixing, saturation, ..ControllerConfig::default() }
}

fn table_one_controller(case: RateCase) -> ControllerConfig {
    // As in the paper, all three use the iterative mixer and prioritizing saturation.
    controller(case.rate_control(), Mixing::Iterative(3), SaturationMode::Prioritizing(STEP_ASSURED_YAW))
}

/// One row of Table I.
#[derive(Clone, Debug, PartialEq)]
pub struct TableOneRow {
    /// Which controller.
    pub case: RateCase,
    /// |e_x|, cm.
    pub e_x: Stat,
    /// Thrust-direction error θ, degrees.
    pub theta: Stat,
    /// |e_ωy|, degrees/s.
    pub e_wy: Stat,
    /// Settling time after an arm hit, s (unsettled hits count as the window length).
    pub settle: Stat,
    /// Hits that had not settled at the end of the window.
    pub unsettled: usize,
    /// The tracking flight's log (100 Hz), for the Fig. 6/7 analogues.
    pub tracking: Vec<LogRow>,
    /// Start and end of the back-and-forth motions, s.
    pub motion: (f64, f64),
}

/// Table I.
#[derive(Clone, Debug, PartialEq)]
pub struct TableOne {
    /// (a), (b), (c).
    pub rows: Vec<TableOneRow>,
}

/// The back-and-forth reference of Table I with `repetitions` motions after 1 s of hover.
pub fn back_and_forth_reference(repetitions: usize) -> (Trajectory, (f64, f64)) {
    let start = Trajectory::hover(Vector3::new(0.0, 0.0, HOVER_HEIGHT), 0.0, 1.0);
    let t0 = start.duration();
    let tr = start.back_and_forth(TRACK_V_MAX, TRACK_A_MAX, TRACK_CRUISE, repetitions);
    let t1 = tr.duration();
    (tr.hold(1.0), (t0, t1))
}

fn tracking_errors(log: &[LogRow], window: (f64, f64)) -> (Stat, Stat, Stat) {
    let rows: Vec<&LogRow> = log.iter().filter(|r| r.t >= window.0 && r.t <= window.1).collect();
    let e_x: Vec<f64> = rows.iter().map(|r| (r.reference.position.x - r.position.x).abs()).collect();
    let theta: Vec<f64> = rows.iter().map(|r| r.thrust_direction_error()).collect();
    let e_wy: Vec<f64> = rows.iter().map(|r| (r.command.rate.y - r.rate.y).abs()).collect();
    (Stat::of(&e_x).scaled(100.0), Stat::of(&theta).scaled(57.29578), Stat::of(&e_wy).scaled(57.29578))
}

/// Settling time after a hit at `start`: the last time in the window at which the tilt or the
/// roll/pitch rate is outside its band, minus `start` (`None` if still outside at the end).
pub fn settling_time(log: &[LogRow], start: f64, end: f64) -> Option<f64> {
    let outside = |r: &LogRow| r.tilt() > SETTLE_TILT || r.rate.xy().norm() > SETTLE_RATE;
    let rows: Vec<&LogRow> = log.iter().filter(|r| r.t >= start && r.t <= end).collect();
    match rows.iter().rposition(|r| outside(r)) {
        Some(i) if i + 1 == rows.len() => None,
        Some(i) => Some(rows[i + 1].t - start),
        None => Some(0.0),
    }
}

fn hit_flight(vehicle: &VehicleModel, case: RateCase, k: usize) -> Result<Flight, SimError> {
    let hit_at = 1.0;
    let mut cfg = with_controller(base_config(vehicle.clone(), 100 + k as u64), table_one_controller(case));
    cfg.record_every = 1;
    cfg.hits =
        vec![Hit { start: hit_at, duration: HIT_DURATION, force: HIT_FORCE, rotor: k % vehicle.rotor_count() + 1 }];
    let tr = Trajectory::hover(Vector3::new(0.0, 0.0, HOVER_HEIGHT), 0.0, hit_at + SETTLE_WINDOW);
    fly(&cfg, &tr)
}

fn table_one_row(
    vehicle: &VehicleModel,
    case: RateCase,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<TableOneRow, SimError> {
    let (tr, motion) = back_and_forth_reference(scale.back_and_forth);
    let flight = fly(&with_controller(base_config(vehicle.clone(), 1), table_one_controller(case)), &tr)?;
    progress(case.label());
    let (e_x, theta, e_wy) = tracking_errors(&flight.log, motion);
    let mut settle = Vec::new();
    let mut unsettled = 0;
    for k in 0..scale.hits {
        let f = hit_flight(vehicle, case, k)?;
        match settling_time(&f.log, 1.0, 1.0 + SETTLE_WINDOW) {
            Some(t) => settle.push(t),
            None => {
                unsettled += 1;
                settle.push(SETTLE_WINDOW);
            }
        }
        progress(case.label());
    }
    Ok(TableOneRow { case, e_x, theta, e_wy, settle: Stat::of(&settle), unsettled, tracking: flight.log, motion })
}

/// Table I on [`experiment_vehicle`].
pub fn table_one(scale: &Scale, progress: &mut dyn FnMut(&str)) -> Result<TableOne, SimError> {
    table_one_with(&experiment_vehicle(), scale, progress)
}

/// Table I flown with another vehicle (e.g. with effects added, for sensitivity studies); the
/// controllers still believe the nominal model.
pub fn table_one_with(
    vehicle: &VehicleModel,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<TableOne, SimError> {
    let rows = RateCase::ALL.iter().map(|&c| table_one_row(vehicle, c, scale, progress)).collect::<Result<_, _>>()?;
    Ok(TableOne { rows })
}

/// Yaw-error statistics, degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct YawStats {
    /// Maximum |yaw error|, °.
    pub max: f64,
    /// Mean |yaw error|, °.
    pub mean: f64,
    /// Standard deviation of |yaw error|, °.
    pub std: f64,
}

/// Table II: one column per mixer, and the yaw traces (t, yaw error in °) for the Fig. 8 analogue.
#[derive(Clone, Debug, PartialEq)]
pub struct TableTwo {
    /// One-shot mixer.
    pub one_shot: YawStats,
    /// Iterative mixer.
    pub iterative: YawStats,
    /// (t, yaw error °) of the one-shot flight.
    pub one_shot_trace: Vec<(f64, f64)>,
    /// (t, yaw error °) of the iterative flight.
    pub iterative_trace: Vec<(f64, f64)>,
}

/// The Table II vehicle: the reference vehicle with unequal rotor fitness and a centre-of-mass
/// offset (both unknown to the controller).
pub fn hover_vehicle() -> VehicleModel {
    with_hover_effects(experiment_vehicle())
}

/// `m` with the Table II vehicle's unknown effects: [`HOVER_FITNESS`] repeated over its rotors and
/// [`HOVER_COM_OFFSET`].
fn with_hover_effects(mut m: VehicleModel) -> VehicleModel {
    let fitness = (0..m.rotor_count()).map(|i| HOVER_FITNESS[i % HOVER_FITNESS.len()]).collect();
    m.effects =
        vec![Effect::RotorFitness { fitness }, Effect::ComOffset { x: HOVER_COM_OFFSET[0], y: HOVER_COM_OFFSET[1] }];
    m
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + core::f64::consts::PI).rem_euclid(core::f64::consts::TAU) - core::f64::consts::PI;
    if w <= -core::f64::consts::PI {
        w + core::f64::consts::TAU
    } else {
        w
    }
}

fn hover_flight(vehicle: &VehicleModel, mixing: Mixing, scale: &Scale) -> Result<Vec<(f64, f64)>, SimError> {
    let (tau, f, q) = HOVER_TURBULENCE;
    let mut cfg = base_config(vehicle.clone(), 7);
    cfg.controller = controller(RateCase::Lqr.rate_control(), mixing, SaturationMode::Prioritizing(STEP_ASSURED_YAW));
    cfg.turbulence = Some(Turbulence { tau, force_sigma: Vector3::from(f), torque_sigma: Vector3::from(q) });
    let settle = 2.0;
    let tr = Trajectory::hover(Vector3::new(0.0, 0.0, HOVER_HEIGHT), 0.0, settle + scale.hover_seconds);
    let flight = fly(&cfg, &tr)?;
    Ok(flight
        .log
        .iter()
        .filter(|r| r.t >= settle)
        .map(|r| (r.t - settle, wrap_angle(r.yaw() - r.reference.yaw).to_degrees()))
        .collect())
}

fn yaw_stats(trace: &[(f64, f64)]) -> YawStats {
    let abs: Vec<f64> = trace.iter().map(|(_, e)| e.abs()).collect();
    let s = Stat::of(&abs);
    YawStats { max: abs.iter().copied().fold(0.0, f64::max), mean: s.mean, std: s.std }
}

/// Table II.
pub fn table_two(scale: &Scale, progress: &mut dyn FnMut(&str)) -> Result<TableTwo, SimError> {
    table_two_with(&hover_vehicle(), scale, progress)
}

/// Table II flown with another hover vehicle (four rotors: the one-shot mixer is the quadrotor's).
pub fn table_two_with(
    vehicle: &VehicleModel,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<TableTwo, SimError> {
    let one_shot_trace = hover_flight(vehicle, Mixing::OneShot, scale)?;
    progress("Table II one-shot");
    let iterative_trace = hover_flight(vehicle, Mixing::Iterative(3), scale)?;
    progress("Table II iterative");
    Ok(TableTwo {
        one_shot: yaw_stats(&one_shot_trace),
        iterative: yaw_stats(&iterative_trace),
        one_shot_trace,
        iterative_trace,
    })
}

/// One run of the Fig. 9 step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRun {
    /// Largest |x − x_ref| after the step, m.
    pub max_dev_x: f64,
    /// Largest |y − y_ref| after the step, m.
    pub max_dev_y: f64,
    /// Yaw settling time after the step, s (`None`: not settled within the run).
    pub yaw_settle: Option<f64>,
    /// Whether the vehicle crashed.
    pub crashed: bool,
    /// (t − t_step, x, y, z, yaw) at 100 Hz.
    pub trace: Vec<[f64; 5]>,
}

/// Fig. 9: ten runs per saturation scheme.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureNine {
    /// Prioritizing saturation (Algorithm 1).
    pub prioritizing: Vec<StepRun>,
    /// Thrust clipping.
    pub clipping: Vec<StepRun>,
}

/// Summary of a set of Fig. 9 runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSummary {
    /// Mean over runs of the largest x deviation, m.
    pub max_dev_x: f64,
    /// Mean over runs of the largest y deviation, m.
    pub max_dev_y: f64,
    /// Mean yaw settling time of the runs that settled, s (NaN when none settled).
    pub yaw_settle: f64,
    /// Runs whose yaw never settled.
    pub yaw_unsettled: usize,
    /// Crashes.
    pub crashes: usize,
}

impl FigureNine {
    /// The summary of one scheme's runs.
    pub fn summary(runs: &[StepRun]) -> StepSummary {
        let n = runs.len().max(1) as f64;
        let settled: Vec<f64> = runs.iter().filter_map(|r| r.yaw_settle).collect();
        StepSummary {
            max_dev_x: runs.iter().map(|r| r.max_dev_x).sum::<f64>() / n,
            max_dev_y: runs.iter().map(|r| r.max_dev_y).sum::<f64>() / n,
            yaw_settle: if settled.is_empty() { f64::NAN } else { Stat::of(&settled).mean },
            yaw_unsettled: runs.len() - settled.len(),
            crashes: runs.iter().filter(|r| r.crashed).count(),
        }
    }
}

/// The Fig. 9 reference: hover at (3, 0, 0.8) m, yaw 0, then a raw step to (3, 0, 1.8) m and
/// yaw π/2 at `STEP_TIMES.0`.
pub fn step_reference() -> Trajectory {
    let (before, after) = STEP_TIMES;
    Trajectory::hover(Vector3::new(3.0, 0.0, 0.8), 0.0, before)
        .jump(Vector3::new(3.0, 0.0, 1.8), core::f64::consts::FRAC_PI_2)
        .hold(after)
}

fn step_run(vehicle: &VehicleModel, saturation: SaturationMode, seed: u64) -> Result<StepRun, SimError> {
    let mut c = controller(RateCase::Lqr.rate_control(), Mixing::Iterative(3), saturation);
    // Per-rotor limits scaled by 4/N: the quadrotor's total thrust range on N rotors.
    let share = 4.0 / vehicle.rotor_count() as f64;
    c.thrust_limits = Some((STEP_THRUST_LIMITS.0 * share, STEP_THRUST_LIMITS.1 * share));
    let cfg = with_controller(base_config(vehicle.clone(), 1000 + seed), c);
    let tr = step_reference();
    let flight = fly(&cfg, &tr)?;
    let t_step = STEP_TIMES.0;
    let after: Vec<&LogRow> = flight.log.iter().filter(|r| r.t >= t_step).collect();
    let yaw_err = |r: &LogRow| wrap_angle(r.yaw() - tr.sample(r.t).yaw).abs();
    let yaw_settle = match after.iter().rposition(|r| yaw_err(r) > STEP_YAW_BAND) {
        Some(i) if i + 1 == after.len() => None,
        Some(i) => Some(after[i + 1].t - t_step),
        None => Some(0.0),
    };
    Ok(StepRun {
        max_dev_x: after.iter().map(|r| (r.position.x - 3.0).abs()).fold(0.0, f64::max),
        max_dev_y: after.iter().map(|r| r.position.y.abs()).fold(0.0, f64::max),
        yaw_settle,
        crashed: flight.crash.is_some(),
        trace: flight.log.iter().map(|r| [r.t - t_step, r.position.x, r.position.y, r.position.z, r.yaw()]).collect(),
    })
}

/// Fig. 9 on [`experiment_vehicle`].
pub fn figure_nine(scale: &Scale, progress: &mut dyn FnMut(&str)) -> Result<FigureNine, SimError> {
    figure_nine_with(&experiment_vehicle(), scale, progress)
}

/// Fig. 9 flown with another vehicle (the controller believes the nominal model).
pub fn figure_nine_with(
    vehicle: &VehicleModel,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<FigureNine, SimError> {
    let mut runs = |mode: SaturationMode, label: &str| -> Result<Vec<StepRun>, SimError> {
        (0..scale.step_runs as u64)
            .map(|k| {
                let r = step_run(vehicle, mode, k);
                progress(label);
                r
            })
            .collect()
    };
    let prioritizing = runs(SaturationMode::Prioritizing(STEP_ASSURED_YAW), "Fig. 9 prioritizing")?;
    let clipping = runs(SaturationMode::Clipping, "Fig. 9 clipping")?;
    Ok(FigureNine { prioritizing, clipping })
}

/// Sensitivity variants of Table I (not the paper's setup): the vehicle with one effect the
/// paper's controller does not model. Chosen to explain where the simulated Table I departs from
/// the paper (docs/experiments.md).
pub fn sensitivity_vehicles() -> Vec<(String, VehicleModel)> {
    sensitivity_vehicles_on(&experiment_vehicle())
}

/// [`sensitivity_vehicles`] built on `base`.
fn sensitivity_vehicles_on(base: &VehicleModel) -> Vec<(String, VehicleModel)> {
    let with = |e: Effect| {
        let mut v = base.clone();
        v.effects = vec![e];
        v
    };
    vec![
        ("a 20 ms motor transport delay (motor_delay)".into(), with(Effect::MotorDelay { delay: 0.02 })),
        ("rotor drag dx = dy = 0.4 1/s (rotor_drag)".into(), with(Effect::RotorDrag { dx: 0.4, dy: 0.4, dz: 0.0 })),
    ]
}

/// The small-signal yaw torque the one-shot mixer (κ fixed at hover) achieves per unit of demanded
/// yaw torque at hover on [`experiment_vehicle`]: (dτ/df)/κ at the hover thrust, with
/// dτ/df = τ'(u)/f'(u) from the polynomials (3)–(4). The iterative mixer achieves 1.
pub fn one_shot_yaw_torque_gain() -> f64 {
    let m = experiment_vehicle();
    let rotor = m.rotor_model().expect("reference rotor");
    let f = m.mass * rotormix::GRAVITY / 4.0;
    let u = rotor.command(f);
    let dtau = match rotor.drag_torque_map() {
        rotormix::rotor::DragTorqueMap::Polynomial(p) => p.slope(u),
        rotormix::rotor::DragTorqueMap::ConstantKappa(k) => k * rotor.thrust_map().slope(u),
    };
    dtau / rotor.thrust_map().slope(u) / rotor.kappa(f)
}

/// All experiments.
#[derive(Clone, Debug, PartialEq)]
pub struct Results {
    /// The airframe flown ([`experiment_vehicle_on`]).
    pub airframe: Preset,
    /// Table I.
    pub table_one: TableOne,
    /// Table I on the [`sensitivity_vehicles`].
    pub sensitivity: Vec<(String, TableOne)>,
    /// Table II; `None` on more than four rotors, whose mixer always iterates κ(f) (no one-shot
    /// mixer to compare).
    pub table_two: Option<TableTwo>,
    /// Fig. 9.
    pub figure_nine: FigureNine,
    /// Fig. 9 on [`hover_vehicle`] (unequal rotor fitness and a centre-of-mass offset).
    pub figure_nine_asymmetric: FigureNine,
}

/// Every experiment at `scale` on `vehicle`, the experiment vehicle on `airframe`
/// ([`experiment_vehicle_on`]); `progress` is called once per simulated flight.
pub fn run_all(
    scale: &Scale,
    airframe: Preset,
    vehicle: VehicleModel,
    progress: &mut dyn FnMut(&str),
) -> Result<Results, SimError> {
    let sensitivity = sensitivity_vehicles_on(&vehicle)
        .into_iter()
        .map(|(name, v)| table_one_with(&v, scale, progress).map(|t| (name, t)))
        .collect::<Result<_, _>>()?;
    let hover = with_hover_effects(vehicle.clone());
    Ok(Results {
        airframe,
        table_one: table_one_with(&vehicle, scale, progress)?,
        sensitivity,
        table_two: if vehicle.rotor_count() == 4 { Some(table_two_with(&hover, scale, progress)?) } else { None },
        figure_nine: figure_nine_with(&vehicle, scale, progress)?,
        figure_nine_asymmetric: figure_nine_with(&hover, scale, progress)?,
    })
}

/// The paper's real-flight values of Table I, columns (a), (b), (c): μ/σ of e_x (cm), θ (°),
/// e_ωy (°/s), t_settle (s).
pub const PAPER_TABLE_ONE: [[f64; 8]; 3] = [
    [14.50, 23.05, 5.55, 7.33, 42.28, 72.38, 0.42, 0.05],
    [9.39, 15.60, 3.84, 5.00, 14.88, 23.65, 0.79, 0.09],
    [10.35, 17.19, 4.14, 5.22, 21.52, 32.41, 0.41, 0.08],
];

/// The paper's Table II: (one-shot, iterative) max, mean, std of the yaw error, °.
pub const PAPER_TABLE_TWO: [(f64, f64); 3] = [(8.371, 5.209), (2.667, 1.462), (2.549, 1.593)];

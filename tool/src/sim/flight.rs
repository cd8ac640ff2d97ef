//! The closed loop: plant, sensors, high-level controller at its rate, and the low-level controller
//! at a fixed rate, flying a [`Reference`]. Returns the spec's [`Recording`] (what the vehicle's
//! logger would write) and a ground-truth log. The low-level controller ([`LowLevel`]) is the
//! rotormix [`Pipeline`] for a quadrotor and the simulator's N-rotor controller
//! ([`MultirotorController`]) for any other rotor count.
//!
//! Per low-level tick at time t: the IMU and motion capture sample the true state (noise, the
//! model's sensor biases); the controllers see them after their latencies; every
//! `ticks_per_high_level` ticks the high-level controller updates ω_des, ω̇_des and c_des, which
//! are held in between; the low-level controller turns them and the gyro into motor commands; the commands
//! go to the plant (through `motor_delay`), and the plant is integrated to the next tick.

use super::high_level::{HighLevelController, HighLevelGains, HighLevelOutput, StateEstimate};
use super::multirotor::{MultirotorConfig, MultirotorController};
use super::noise::{GaussMarkov, Rng};
use super::plant::{Crash, PlantOptions, SimState, Simulator};
use super::sensors::{DelayLine, ImuSample, MocapSample, SensorNoise, Sensors, Timing};
use super::trajectory::{RefPoint, Reference};
use super::SimError;
use crate::model::VehicleModel;
use crate::physics::plant::Disturbance;
use crate::recording::Recording;
use nalgebra::{UnitQuaternion, Vector3};
use rotormix::health::{Detection, HealthConfig};
use rotormix::lqr::LqrWeights;
use rotormix::mixer::{IterativeMixer, MixerKind, OneShotMixer};
use rotormix::pipeline::{Pipeline, PipelineConfig, PipelineInput};
use rotormix::rate_control::{
    GainSynthesis, LqrRateController, MotorTimeConstants, ProportionalRateController, RateController, RateSetpoint,
};
use rotormix::rotor::{RotorSet, ROTORS};
use rotormix::saturation::Saturation;
use rotormix::GRAVITY;

/// The body-rate controller of the low level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RateControl {
    /// The LQR controller of eq. (12) with these weights (continuous synthesis, as in the paper).
    Lqr(LqrWeights<f64>),
    /// The proportional controller with gains K_p (1/s) on (x, y, z).
    Proportional(Vector3<f64>),
}

/// The thrust mixer (quadrotors; the N-rotor controller uses a constant κ, see
/// [`MultirotorController`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mixing {
    /// The iterative mixer of section IV with this many iterations.
    Iterative(u8),
    /// The one-shot mixer with κ fixed at its value at hover thrust (m g / 4 per rotor).
    OneShot,
}

/// The saturation scheme (for N ≠ 4: [`MultirotorController`]'s rule, without an assured yaw torque,
/// or clipping).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SaturationMode {
    /// Algorithm 1 with this assured yaw torque, N m.
    Prioritizing(f64),
    /// Plain thrust clipping.
    Clipping,
}

/// What the low-level controller is and what it believes about the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Body-rate controller.
    pub rate_control: RateControl,
    /// Mixer.
    pub mixing: Mixing,
    /// Saturation.
    pub saturation: SaturationMode,
    /// Per-rotor thrust limits (f_min, f_max) in N imposed on the controller
    /// ([`rotormix::rotor::RotorModel::with_thrust_limits`]); `None`: the full command range.
    pub thrust_limits: Option<(f64, f64)>,
    /// High-level gains.
    pub high_level: HighLevelGains,
    /// The vehicle model the controller is built from; `None`: the flown model without its
    /// effects ([`VehicleModel::nominal`]), i.e. the effects are unknown to the controller.
    pub model: Option<VehicleModel>,
    /// Rotor health estimated in flight and handed to the allocator; `None`: none. With it, every
    /// rotor count (four included) flies the N-rotor controller ([`MultirotorController`]).
    pub rotor_health: Option<RotorHealth>,
}

/// The sensor noise the rotor-health estimator assumes ([`rotormix::health::HealthConfig::new`]
/// with the believed mass, inertia and motors and the low-level period).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorHealth {
    /// Gyro white noise per sample, rad/s.
    pub gyro_noise: f64,
    /// Accelerometer white noise per sample, m/s².
    pub acc_noise: f64,
}

impl Default for ControllerConfig {
    /// The paper's pipeline: LQR ([`rotormix::reference::paper_lqr_weights`]), iterative mixer (3
    /// iterations), Algorithm 1 with η_z,assured = 0.01 N m, default high-level gains.
    fn default() -> Self {
        Self {
            rate_control: RateControl::Lqr(rotormix::reference::paper_lqr_weights()),
            mixing: Mixing::Iterative(rotormix::mixer::DEFAULT_ITERATIONS),
            saturation: SaturationMode::Prioritizing(0.01),
            thrust_limits: None,
            high_level: HighLevelGains::default(),
            model: None,
            rotor_health: None,
        }
    }
}

impl ControllerConfig {
    /// The vehicle model the controller believes in for flying `flown`.
    fn belief(&self, flown: &VehicleModel) -> VehicleModel {
        self.model.clone().unwrap_or_else(|| flown.nominal())
    }

    /// The body-rate controller for inertia J (kg m²) and motor time constants (eq. 7).
    fn rate_controller(
        &self,
        inertia: Vector3<f64>,
        motor: &MotorTimeConstants<f64>,
    ) -> Result<RateController<f64>, rotormix::Error> {
        Ok(match self.rate_control {
            RateControl::Lqr(w) => {
                RateController::Lqr(LqrRateController::new(inertia, motor, &w, GainSynthesis::Continuous)?)
            }
            RateControl::Proportional(k) => RateController::Proportional(ProportionalRateController::new(inertia, k)?),
        })
    }

    /// The low-level controller for flying `flown` at period `sample_time` s: the core's
    /// [`Pipeline`] for four rotors, the simulator's [`MultirotorController`] otherwise. The
    /// believed model must have as many rotors as the flown one.
    pub fn low_level(&self, flown: &VehicleModel, sample_time: f64) -> Result<LowLevel, SimError> {
        let belief = self.belief(flown);
        if belief.rotor_count() != flown.rotor_count() {
            return Err(SimError::Model(rotormix::Error::InvalidGeometry));
        }
        if belief.rotor_count() == ROTORS && self.rotor_health.is_none() {
            return self.pipeline(flown, sample_time).map(|p| LowLevel::Quadrotor(Box::new(p)));
        }
        belief.validate()?;
        let motor = MotorTimeConstants::new(belief.motor.alpha_up, belief.motor.alpha_down)?;
        let inertia = Vector3::from(belief.inertia);
        let health = self
            .rotor_health
            .map(|h| HealthConfig::new(belief.mass, inertia, motor, sample_time, h.gyro_noise, h.acc_noise));
        let mut rotor = belief.rotor_model()?;
        if let Some((lo, hi)) = self.thrust_limits {
            rotor = rotor.with_thrust_limits(lo, hi)?;
        }
        let config = MultirotorConfig {
            mass: belief.mass,
            geometry: belief.multirotor_geometry()?,
            rotor,
            fitness: belief.fitness(),
            motor,
            sample_time,
            controller: self.rate_controller(inertia, &motor)?,
            saturation: self.saturation,
            health,
        };
        Ok(LowLevel::Multirotor(Box::new(MultirotorController::new(config)?)))
    }

    /// The pipeline for flying the quadrotor `flown` at low-level period `sample_time` s.
    pub fn pipeline(&self, flown: &VehicleModel, sample_time: f64) -> Result<Pipeline<f64>, SimError> {
        let v = self.belief(flown).vehicle()?;
        let mut map = *v.rotors.model();
        if let Some((lo, hi)) = self.thrust_limits {
            map = map.with_thrust_limits(lo, hi)?;
        }
        let rotors = RotorSet::new(map, v.rotors.fitness())?;
        let controller = self.rate_controller(v.inertia, &v.motor)?;
        let mixer = match self.mixing {
            Mixing::Iterative(n) => MixerKind::Iterative(IterativeMixer::new(n)?),
            Mixing::OneShot => {
                MixerKind::OneShot(OneShotMixer::new(&v.airframe, map.kappa(v.hover_thrust_per_rotor()))?)
            }
        };
        let saturation = match self.saturation {
            SaturationMode::Prioritizing(a) => Saturation::prioritizing(a)?,
            SaturationMode::Clipping => Saturation::Clipping,
        };
        let config = PipelineConfig {
            mass: v.mass,
            airframe: v.airframe,
            rotors,
            motor: v.motor,
            sample_time,
            controller,
            mixer,
            saturation,
        };
        Ok(Pipeline::new(config)?)
    }
}

/// The low-level controller of a flight.
#[derive(Clone, Debug)]
pub enum LowLevel {
    /// The rotormix pipeline (quadrotors without rotor-health estimation).
    Quadrotor(Box<Pipeline<f64>>),
    /// The simulator's N-rotor controller (N ≠ 4, or any N with rotor-health estimation).
    Multirotor(Box<MultirotorController>),
}

impl LowLevel {
    /// One tick with the accelerometer's specific force along body z (m/s², read by the
    /// rotor-health estimator only): the motor commands and the saturation stages that acted
    /// ([`rotormix::saturation::Stages`] bits), or, for a refused tick, the safe commands that were
    /// sent instead.
    pub fn step(&mut self, input: &PipelineInput<f64>, specific_force_z: f64) -> Result<(Vec<f64>, u8), Vec<f64>> {
        match self {
            LowLevel::Quadrotor(p) => match p.step(input) {
                Ok(o) => Ok((o.commands.to_vec(), o.stages.0)),
                Err(f) => Err(f.commands.to_vec()),
            },
            LowLevel::Multirotor(c) => c.step(input, Some(specific_force_z)).map(|o| (o.commands, o.stages.0)),
        }
    }

    /// The rotor-health estimator's detections so far (empty without one).
    pub fn detections(&self) -> &[Detection<f64>] {
        match self {
            LowLevel::Quadrotor(_) => &[],
            LowLevel::Multirotor(c) => c.detections(),
        }
    }

    /// The rotor-health estimates γ̂_i, one per rotor (empty without an estimator).
    pub fn health_gamma(&self) -> Vec<f64> {
        match self {
            LowLevel::Multirotor(c) => c.health().map_or(Vec::new(), |h| h.gamma()[..h.len()].to_vec()),
            LowLevel::Quadrotor(_) => Vec::new(),
        }
    }
}

/// A hit: a force along body +z at one rotor (an arm hit upwards), for a short time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Start, s.
    pub start: f64,
    /// Duration, s.
    pub duration: f64,
    /// Force along body +z, N.
    pub force: f64,
    /// The rotor (1-based) whose arm is hit.
    pub rotor: usize,
}

/// Turbulence: a Gauss–Markov force (world) and torque (body) acting on the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turbulence {
    /// Correlation time, s.
    pub tau: f64,
    /// Stationary standard deviation of the force per world axis, N.
    pub force_sigma: Vector3<f64>,
    /// Stationary standard deviation of the torque per body axis, N m.
    pub torque_sigma: Vector3<f64>,
}

/// Everything a simulated flight needs.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightConfig {
    /// The flown vehicle, with its `[effects.*]`.
    pub model: VehicleModel,
    /// The controller.
    pub controller: ControllerConfig,
    /// Rates, step and latencies.
    pub timing: Timing,
    /// Sensor noise.
    pub noise: SensorNoise,
    /// Plant options (rotor speed coefficient, battery, crash thresholds).
    pub plant: PlantOptions,
    /// Seed of every random stream of the flight.
    pub seed: u64,
    /// Record (and log) every this many low-level ticks; 0: neither.
    pub record_every: usize,
    /// The low-level controller computes a new command every this many ticks and the motors hold
    /// it in between (1, the default: every tick). With `record_every` equal to it, the recording
    /// holds every command the motors saw. The controller keeps the tick as its own period (it
    /// is slowed, not retuned).
    pub command_every: usize,
    /// Arm hits.
    pub hits: Vec<Hit>,
    /// Turbulence, if any.
    pub turbulence: Option<Turbulence>,
    /// Flight duration, s; `None`: the reference's end.
    pub duration: Option<f64>,
}

impl FlightConfig {
    /// Flying `model` with the paper's pipeline, default timing, noise and plant, recording every
    /// low-level tick.
    pub fn new(model: VehicleModel) -> Self {
        Self {
            model,
            controller: ControllerConfig::default(),
            timing: Timing::default(),
            noise: SensorNoise::default(),
            plant: PlantOptions::default(),
            seed: 0,
            record_every: 1,
            command_every: 1,
            hits: Vec::new(),
            turbulence: None,
            duration: None,
        }
    }
}

/// One ground-truth log row.
#[derive(Clone, Debug, PartialEq)]
pub struct LogRow {
    /// s
    pub t: f64,
    /// True position, m, world.
    pub position: Vector3<f64>,
    /// True velocity, m/s, world.
    pub velocity: Vector3<f64>,
    /// True attitude, body → world.
    pub attitude: UnitQuaternion<f64>,
    /// True body rates, rad/s.
    pub rate: Vector3<f64>,
    /// True rotor thrusts, N.
    pub rotor_thrusts: Vec<f64>,
    /// The reference at t.
    pub reference: RefPoint,
    /// The high-level output in effect.
    pub command: HighLevelOutput,
    /// Stages of Algorithm 1 that acted this tick (bit flags of [`rotormix::saturation::Stages`]).
    pub stages: u8,
}

impl LogRow {
    /// Yaw of the true attitude, rad.
    pub fn yaw(&self) -> f64 {
        self.attitude.euler_angles().2
    }

    /// Angle between the true and the desired thrust direction θ, rad.
    pub fn thrust_direction_error(&self) -> f64 {
        let z = self.attitude.transform_vector(&Vector3::z());
        z.dot(&self.command.thrust_direction).clamp(-1.0, 1.0).acos()
    }

    /// Tilt of body z from world z, rad.
    pub fn tilt(&self) -> f64 {
        self.attitude.transform_vector(&Vector3::z()).z.clamp(-1.0, 1.0).acos()
    }
}

/// A simulated flight.
#[derive(Clone, Debug, PartialEq)]
pub struct Flight {
    /// What the vehicle logged, in the spec's columns (gyro and accelerometer with noise and
    /// biases, attitude/position/velocity from motion capture with noise, true vbat and rotor
    /// speeds).
    pub recording: Recording,
    /// Ground truth, reference and controller outputs at the same rows.
    pub log: Vec<LogRow>,
    /// The first crash, if any.
    pub crash: Option<Crash>,
    /// Low-level ticks on which any stage of Algorithm 1 acted.
    pub saturated_ticks: usize,
    /// Low-level ticks the low-level controller refused (non-finite inputs; safe commands were sent).
    pub faults: usize,
    /// The rotor-health estimator's detections (times from the start of the flight; empty without
    /// [`ControllerConfig::rotor_health`]).
    pub detections: Vec<Detection<f64>>,
    /// The rotor-health estimates γ̂_i at the end, one per rotor (empty without
    /// [`ControllerConfig::rotor_health`]).
    pub health_gamma: Vec<f64>,
}

struct Recorder {
    rec: Recording,
}

impl Recorder {
    fn new(rotors: usize) -> Self {
        let mut rec = Recording { u: vec![Vec::new(); rotors], ..Recording::default() };
        rec.pos = Some(Default::default());
        rec.vel = Some(Default::default());
        rec.vbat = Some(Vec::new());
        rec.w = Some(vec![Vec::new(); rotors]);
        Self { rec }
    }

    fn push(&mut self, t: f64, u: &[f64], imu: &ImuSample, m: &MocapSample, vbat: f64, speeds: &[f64]) {
        let r = &mut self.rec;
        r.t.push(t);
        for (c, &x) in r.u.iter_mut().zip(u) {
            c.push(x);
        }
        for k in 0..3 {
            r.gyro[k].push(imu.gyro[k]);
            r.acc[k].push(imu.acc[k]);
        }
        let q = m.attitude.quaternion();
        for (c, x) in r.q.iter_mut().zip([q.w, q.i, q.j, q.k]) {
            c.push(x);
        }
        if let (Some(p), Some(v)) = (&mut r.pos, &mut r.vel) {
            for k in 0..3 {
                p[k].push(m.position[k]);
                v[k].push(m.velocity[k]);
            }
        }
        if let Some(b) = &mut r.vbat {
            b.push(vbat);
        }
        if let Some(w) = &mut r.w {
            for (c, &x) in w.iter_mut().zip(speeds) {
                c.push(x);
            }
        }
    }
}

/// The disturbances of the flight besides the model's effects.
struct Disturbances {
    hits: Vec<Hit>,
    layout: Vec<[f64; 2]>,
    turbulence: Option<GaussMarkov>,
    torque: Option<GaussMarkov>,
    rng: Rng,
}

impl Disturbances {
    fn new(cfg: &FlightConfig, layout: &[[f64; 2]]) -> Self {
        let mut rng = Rng::new(cfg.seed.wrapping_mul(0x2545_F491_4F6C_DD1D).wrapping_add(1));
        let (turbulence, torque) = match cfg.turbulence {
            Some(t) => (
                Some(GaussMarkov::new(t.tau, t.force_sigma, &mut rng)),
                Some(GaussMarkov::new(t.tau, t.torque_sigma, &mut rng)),
            ),
            None => (None, None),
        };
        Self { hits: cfg.hits.clone(), layout: layout.to_vec(), turbulence, torque, rng }
    }

    fn at(&mut self, t: f64, dt: f64, attitude: &UnitQuaternion<f64>) -> Disturbance {
        let mut d = Disturbance::default();
        if let (Some(f), Some(q)) = (&mut self.turbulence, &mut self.torque) {
            d.force_world = f.step(dt, &mut self.rng);
            d.torque_body = q.step(dt, &mut self.rng);
        }
        for h in self.hits.iter().filter(|h| t >= h.start && t < h.start + h.duration) {
            let p = self.layout.get(h.rotor.wrapping_sub(1)).copied().unwrap_or([0.0, 0.0]);
            d.force_world += attitude.transform_vector(&(Vector3::z() * h.force));
            d.torque_body += Vector3::new(p[1] * h.force, -p[0] * h.force, 0.0);
        }
        d
    }
}

/// Flies `reference` with `cfg`.
pub fn fly(cfg: &FlightConfig, reference: &dyn Reference) -> Result<Flight, SimError> {
    let timing = cfg.timing;
    let period = timing.low_level_period();
    let r0 = reference.sample(0.0);
    let effective = cfg.model.effective();
    let n = cfg.model.rotor_count();
    let hover = effective.mass * GRAVITY / n as f64;
    let mut plant = Simulator::new(&cfg.model, cfg.plant, SimState::at_rest(r0.position, r0.yaw, vec![hover; n]))?;
    let mut low_level = cfg.controller.low_level(&cfg.model, period)?;
    let (gyro_offset, acc_offset) = (plant.plant().gyro_offset(), plant.plant().acc_offset());
    let mut sensors = Sensors::new(cfg.noise, gyro_offset, acc_offset, cfg.seed);
    let mut disturbances = Disturbances::new(cfg, plant.plant().vehicle().positions());
    let (mut imu_line, mut mocap_line) = (DelayLine::new(timing.imu_latency), DelayLine::new(timing.mocap_latency));
    let high_level = HighLevelController { gains: cfg.controller.high_level };
    let per_high = timing.ticks_per_high_level();
    let ticks = (cfg.duration.unwrap_or_else(|| reference.end()) / period).round() as usize;
    let mut recorder = Recorder::new(n);
    let mut log = Vec::new();
    let initial = StateEstimate { position: r0.position, velocity: r0.velocity, attitude: plant.state().attitude };
    let (mut command, mut reference_now) = (high_level.update(&r0, &initial), r0);
    let (mut saturated_ticks, mut faults) = (0, 0);
    // The motor command and the allocation stages that acted on it, held between controller ticks.
    let (mut u, mut stages) = (Vec::new(), 0);
    for k in 0..=ticks {
        let t = k as f64 * period;
        let out = plant.outputs();
        let s = plant.state().clone();
        let imu = sensors.imu(&s.rate, &out.specific_force);
        let imu_seen = imu_line.push(t, imu);
        let mocap = sensors.mocap(&s.position, &s.velocity, &s.attitude);
        let mocap_seen = mocap_line.push(t, mocap);
        if k % per_high == 0 {
            reference_now = reference.sample(t);
            let est = StateEstimate {
                position: mocap_seen.position,
                velocity: mocap_seen.velocity,
                attitude: mocap_seen.attitude,
            };
            command = high_level.update(&reference_now, &est);
        }
        let hl = command;
        let input = PipelineInput {
            setpoint: RateSetpoint { rate: hl.rate, rate_derivative: hl.rate_derivative },
            collective_thrust: hl.collective_thrust,
            rate: imu_seen.gyro,
        };
        if k % cfg.command_every.max(1) == 0 {
            (u, stages) = match low_level.step(&input, imu_seen.acc.z) {
                Ok(o) => o,
                Err(safe) => {
                    faults += 1;
                    (safe, 0)
                }
            };
            saturated_ticks += usize::from(stages != 0);
        }
        plant.command(&u);
        if cfg.record_every > 0 && k % cfg.record_every == 0 {
            recorder.push(t, &u, &imu, &mocap, out.vbat, &out.rotor_speeds);
            log.push(LogRow {
                t,
                position: s.position,
                velocity: s.velocity,
                attitude: s.attitude,
                rate: s.rate,
                rotor_thrusts: out.rotor_thrusts,
                reference: reference_now,
                command: hl,
                stages,
            });
        }
        if k == ticks {
            break;
        }
        let d = disturbances.at(t, period, &s.attitude);
        plant.set_disturbance(d);
        for _ in 0..timing.substeps.max(1) {
            plant.step(timing.plant_step());
        }
    }
    let (detections, health_gamma) = (low_level.detections().to_vec(), low_level.health_gamma());
    recorder.rec.shrink_to_fit();
    Ok(Flight { recording: recorder.rec, log, crash: plant.crash(), saturated_ticks, faults, detections, health_gamma })
}

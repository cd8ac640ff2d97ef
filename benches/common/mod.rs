//! Shared, deterministic benchmark inputs for the criterion suite (`benches/core.rs`), the
//! instruction-count driver (`examples/icount.rs`), the allocation test (`tests/alloc.rs`) and the
//! Cortex-M4 firmware (`m4/`).
//!
//! `core`-only (no `std`, no heap), so that the same inputs run on the emulated Cortex-M4.
//!
//! Three flight scenarios, each a table of [`TABLE`] pipeline inputs, fixed by [`SEED`]:
//! * **hover**: c = g plus noise, small rate setpoints and gyro noise;
//! * **aggressive**: the paper's back-and-forth in x (section VI-B, Fig. 6): x(t) = A sin(w t) with
//!   peak acceleration A w² = 12 m/s² and peak speed A w = 5.7 m/s, flown with the thrust vector
//!   tilted along the acceleration (pitch θ = atan(ẍ/g), ω_y = θ̇, c = √(g² + ẍ²));
//! * **fig9**: the Fig. 9 saturation experiment: rotor thrust limited to 0.8–1.6 N, a 1 m height step
//!   and a 90° yaw step at t = 0, both followed as critically damped second-order responses.
//!
//! Derived tables (desired wrenches, mixes, per-stage inputs) come from running the pipeline on
//! those inputs, so every kernel sees what it would see in flight.
#![allow(dead_code)]

pub mod multirotor;

use nalgebra::{ComplexField, Vector3};
use rotormix::airframe::{Airframe, Wrench};
use rotormix::lqr::LqrWeights;
use rotormix::mixer::{IterativeMixer, Mix, MixerKind, OneShotMixer};
use rotormix::pipeline::{Pipeline, PipelineConfig, PipelineInput};
use rotormix::rate_control::{LqrRateController, MotorTimeConstants, RateController, RateSetpoint, TorqueEstimator};
use rotormix::reference::{paper_lqr_weights, paper_pipeline_config, paper_rotor_model};
use rotormix::rotor::{RotorModel, RotorSet, ROTORS};
use rotormix::saturation::{collective_thrust_saturation, thrust_clipping, yaw_torque_saturation, Saturation};
use rotormix::{Real, GRAVITY};

/// Entries per input table (a power of two: the cycling index is masked, never bounds-checked).
pub const TABLE: usize = 256;
/// The seed every table is generated from.
pub const SEED: u64 = 0x5EED_2017_0F0A_E551;
/// Controller sample time, s (the paper's low-level loop runs on the PX4FMU at 1 kHz class rates).
pub const SAMPLE_TIME: f64 = 0.001;

/// SplitMix64: a tiny deterministic PRNG (no `rand` dependency).
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// Approximately normal with standard deviation `sigma` (Irwin–Hall, 4 uniforms).
    pub fn normal(&mut self, sigma: f64) -> f64 {
        let s = self.uniform() + self.uniform() + self.uniform() + self.uniform();
        // Each uniform has variance 1/3, the sum of four 4/3.
        s * sigma * ComplexField::sqrt(0.75_f64)
    }
}

/// The flight scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Hover with sensor noise.
    Hover,
    /// The paper's back-and-forth in x, 12 m/s², 5.7 m/s.
    Aggressive,
    /// Fig. 9: 0.8–1.6 N thrust limits, 1 m height step and 90° yaw step.
    Fig9,
}

impl Scenario {
    /// All scenarios.
    pub const ALL: [Scenario; 3] = [Scenario::Hover, Scenario::Aggressive, Scenario::Fig9];

    /// A short name for benchmark ids.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Hover => "hover",
            Scenario::Aggressive => "aggressive",
            Scenario::Fig9 => "fig9",
        }
    }
}

/// The reference pipeline configuration for a scenario (Fig. 9: thrust limits 0.8 N and 1.6 N).
pub fn config<T: Real>(s: Scenario) -> PipelineConfig<T> {
    let mut c = paper_pipeline_config::<T>(SAMPLE_TIME).expect("reference configuration");
    if s == Scenario::Fig9 {
        let limited = paper_rotor_model::<T>()
            .and_then(|m| m.with_thrust_limits(T::lit(0.8), T::lit(1.6)))
            .expect("Fig. 9 thrust limits");
        c.rotors = RotorSet::uniform(limited);
    }
    c
}

fn v3<T: Real>(x: f64, y: f64, z: f64) -> Vector3<T> {
    Vector3::new(T::lit(x), T::lit(y), T::lit(z))
}

fn input<T: Real>(rate: [f64; 3], rate_derivative: [f64; 3], c: f64, measured: [f64; 3]) -> PipelineInput<T> {
    PipelineInput {
        setpoint: RateSetpoint {
            rate: v3(rate[0], rate[1], rate[2]),
            rate_derivative: v3(rate_derivative[0], rate_derivative[1], rate_derivative[2]),
        },
        collective_thrust: T::lit(c),
        rate: v3(measured[0], measured[1], measured[2]),
    }
}

/// One scenario's pipeline inputs, in flight order.
pub fn inputs<T: Real>(s: Scenario) -> [PipelineInput<T>; TABLE] {
    let mut rng = Rng::new(SEED ^ (s as u64).wrapping_mul(0x1000_0001));
    core::array::from_fn(|k| {
        let t = k as f64 / TABLE as f64;
        match s {
            Scenario::Hover => hover(&mut rng),
            Scenario::Aggressive => aggressive(&mut rng, t),
            Scenario::Fig9 => fig9(&mut rng, t),
        }
    })
}

fn hover<T: Real>(rng: &mut Rng) -> PipelineInput<T> {
    let sp = [rng.normal(0.05), rng.normal(0.05), rng.normal(0.02)];
    let m = [sp[0] + rng.normal(0.05), sp[1] + rng.normal(0.05), sp[2] + rng.normal(0.03)];
    input(sp, [rng.normal(0.2), rng.normal(0.2), rng.normal(0.1)], GRAVITY + rng.normal(0.3), m)
}

/// Pitch θ(t) = atan(ẍ/g) along x(t) = A sin(w t); `phase` = w t.
fn pitch(phase: f64, a_max: f64) -> f64 {
    ComplexField::atan(-a_max * ComplexField::sin(phase) / GRAVITY)
}

fn aggressive<T: Real>(rng: &mut Rng, t: f64) -> PipelineInput<T> {
    let (a_max, v_max) = (12.0, 5.7);
    let w = a_max / v_max;
    // One full period over the table.
    let phase = 2.0 * core::f64::consts::PI * t + 0.01 * rng.uniform();
    let h = 1e-3;
    let th = |p: f64| pitch(p, a_max);
    let rate_y = (th(phase + w * h) - th(phase - w * h)) / (2.0 * h);
    let accel_y = (th(phase + w * h) - 2.0 * th(phase) + th(phase - w * h)) / (h * h);
    let ax = -a_max * ComplexField::sin(phase);
    let c = ComplexField::sqrt(GRAVITY * GRAVITY + ax * ax);
    let sp = [rng.normal(0.05), rate_y, rng.normal(0.03)];
    let m = [sp[0] + rng.normal(0.1), rate_y + rng.normal(0.15), sp[2] + rng.normal(0.05)];
    input(sp, [rng.normal(0.3), accel_y, rng.normal(0.2)], c + rng.normal(0.2), m)
}

fn fig9<T: Real>(rng: &mut Rng, t: f64) -> PipelineInput<T> {
    // t over [0, 1.5) s after the step; critically damped responses z̈ = w² e^{-wt} (1 - wt) for a
    // unit step, and a yaw-rate command proportional to the remaining yaw error.
    let t = 1.5 * t;
    let (wz, wy) = (3.0, 2.0);
    let ez = ComplexField::exp(-wz * t);
    let z_acc = wz * wz * ez * (1.0 - wz * t);
    let ey = ComplexField::exp(-wy * t);
    let yaw_err = core::f64::consts::FRAC_PI_2 * (1.0 + wy * t) * ey;
    let yaw_rate = 3.0 * yaw_err;
    let yaw_acc = -3.0 * core::f64::consts::FRAC_PI_2 * wy * wy * t * ey;
    // The vehicle lags its yaw-rate command by ~60 ms.
    let lag = 0.06;
    let yaw_meas = 3.0 * core::f64::consts::FRAC_PI_2 * (1.0 + wy * (t - lag)) * ComplexField::exp(-wy * (t - lag));
    let yaw_meas = if t < lag { yaw_rate * t / lag } else { yaw_meas };
    let sp = [rng.normal(0.3), rng.normal(0.3), yaw_rate];
    let m = [sp[0] + rng.normal(0.2), sp[1] + rng.normal(0.2), yaw_meas + rng.normal(0.1)];
    input(sp, [rng.normal(1.0), rng.normal(1.0), yaw_acc], GRAVITY + z_acc + rng.normal(0.2), m)
}

/// Runs the pipeline over the inputs (twice, so the torque estimator is in its steady cycle) and
/// returns the desired wrenches (the mixer inputs) of the second pass.
pub fn desired_wrenches<T: Real>(s: Scenario, inputs: &[PipelineInput<T>; TABLE]) -> [Wrench<T>; TABLE] {
    let mut p = Pipeline::new(config::<T>(s)).expect("pipeline");
    for i in inputs.iter() {
        let _ = p.step(i);
    }
    let zero = Wrench::new(Vector3::zeros(), T::zero());
    let mut out = [zero; TABLE];
    for (o, i) in out.iter_mut().zip(inputs.iter()) {
        *o = p.step(i).map(|r| r.desired).unwrap_or(zero);
    }
    out
}

/// Fills a table by cycling through the first `n` entries of `found` (`n` ≥ 1).
fn fill_cycle<X: Copy>(found: &[X; TABLE], n: usize) -> [X; TABLE] {
    core::array::from_fn(|k| found[k % n])
}

/// Disturbance rejection with the Fig. 9 limits: the paper's arm hit (section VI-B, Fig. 5) leaves
/// the vehicle rolling at several rad/s, and the large roll torque asked to stop it violates upper
/// and lower thrust limits at once, which is what reaches the clipping stage.
pub fn arm_hit_wrenches<T: Real>() -> [Wrench<T>; TABLE] {
    let mut rng = Rng::new(SEED ^ 0xA4A4);
    let hits: [PipelineInput<T>; TABLE] = core::array::from_fn(|_| {
        let m = [rng.normal(6.0), rng.normal(2.0), rng.normal(1.0)];
        input([0.0; 3], [0.0; 3], GRAVITY + rng.normal(0.5), m)
    });
    desired_wrenches(Scenario::Fig9, &hits)
}

/// The inputs of each Algorithm 1 stage that make it act, collected from the Fig. 9 scenario
/// and from [`arm_hit_wrenches`] (with the Fig. 9 limits).
pub struct StageInputs<T: Real> {
    /// (mix, desired yaw torque) pairs for which yaw-torque saturation acts.
    pub yaw: [(Mix<T>, T); TABLE],
    /// How many distinct entries `yaw` holds.
    pub yaw_distinct: usize,
    /// Thrusts (after stage 1) for which collective-thrust saturation acts.
    pub collective: [[T; ROTORS]; TABLE],
    /// How many distinct entries `collective` holds.
    pub collective_distinct: usize,
    /// Thrusts (after stages 1–2) that need clipping.
    pub clipping: [[T; ROTORS]; TABLE],
    /// How many distinct entries `clipping` holds.
    pub clipping_distinct: usize,
}

/// Collects the per-stage inputs (see [`StageInputs`]).
pub fn stage_inputs<T: Real>(fig9: &[Wrench<T>; TABLE], arm_hit: &[Wrench<T>; TABLE]) -> StageInputs<T> {
    let c = config::<T>(Scenario::Fig9);
    let assured = match c.saturation {
        Saturation::Prioritizing { assured_yaw_torque } => assured_yaw_torque,
        Saturation::Clipping => T::zero(),
    };
    let mixer = IterativeMixer::default();
    let empty_mix = mixer.solve(&c.airframe, &c.rotors, &fig9[0]);
    let mut yaw = [(empty_mix, T::zero()); TABLE];
    let mut collective = [[T::zero(); ROTORS]; TABLE];
    let mut clipping = [[T::zero(); ROTORS]; TABLE];
    let (mut ny, mut nc, mut nk) = (0, 0, 0);
    for w in fig9.iter().chain(arm_hit.iter()) {
        let mix = mixer.solve(&c.airframe, &c.rotors, w);
        let mut f = mix.thrusts;
        if let Some((g, _)) = yaw_torque_saturation(&c.airframe, &c.rotors, w.torque.z, assured, &mix) {
            if ny < TABLE {
                yaw[ny] = (mix, w.torque.z);
                ny += 1;
            }
            f = g;
        }
        if let Some(g) = collective_thrust_saturation(&c.airframe, &c.rotors, &f) {
            if nc < TABLE {
                collective[nc] = f;
                nc += 1;
            }
            f = g;
        }
        if thrust_clipping(&c.rotors, &f).1 && nk < TABLE {
            clipping[nk] = f;
            nk += 1;
        }
    }
    assert!(ny > 0 && nc > 0 && nk > 0, "every stage must be activated: {ny} {nc} {nk}");
    StageInputs {
        yaw: fill_cycle(&yaw, ny),
        yaw_distinct: ny,
        collective: fill_cycle(&collective, nc),
        collective_distinct: nc,
        clipping: fill_cycle(&clipping, nk),
        clipping_distinct: nk,
    }
}

/// Everything the kernels need, built once.
pub struct Fixture<T: Real> {
    /// Pipeline inputs per scenario (indexed like [`Scenario::ALL`]).
    pub inputs: [[PipelineInput<T>; TABLE]; 3],
    /// Desired wrenches (mixer inputs) per scenario.
    pub wrenches: [[Wrench<T>; TABLE]; 3],
    /// Configurations per scenario.
    pub configs: [PipelineConfig<T>; 3],
    /// Per-stage inputs of Algorithm 1.
    pub stages: StageInputs<T>,
    /// Unsaturated wrenches (hover and aggressive interleaved), for the mixers.
    pub unsaturated: [Wrench<T>; TABLE],
    /// Rotor commands u over the range, for f(u).
    pub commands: [T; TABLE],
    /// Rotor thrusts over the range, for u(f) and κ(f).
    pub thrusts: [T; TABLE],
    /// The one-shot mixer with κ at hover thrust.
    pub one_shot: OneShotMixer<T>,
    /// Torque-estimator thrust states (the estimator's f̂_i), from the aggressive scenario.
    pub estimator_states: [[T; ROTORS]; TABLE],
}

impl<T: Real> Fixture<T> {
    /// Builds all tables.
    pub fn new() -> Self {
        let inputs = Scenario::ALL.map(inputs::<T>);
        let wrenches = [
            desired_wrenches(Scenario::Hover, &inputs[0]),
            desired_wrenches(Scenario::Aggressive, &inputs[1]),
            desired_wrenches(Scenario::Fig9, &inputs[2]),
        ];
        let configs = Scenario::ALL.map(config::<T>);
        let stages = stage_inputs(&wrenches[2], &arm_hit_wrenches());
        let unsaturated = core::array::from_fn(|k| wrenches[k % 2][k]);
        let mut rng = Rng::new(SEED ^ 0xF00D);
        let model = *configs[0].rotors.model();
        let (lo, hi) = (model.thrust_min().to_f64(), model.thrust_max().to_f64());
        let commands = core::array::from_fn(|_| T::lit(rng.uniform()));
        let thrusts = core::array::from_fn(|_| T::lit(lo + (hi - lo) * 0.5 * (1.0 + rng.uniform())));
        let hover = T::lit(0.503 * GRAVITY / 4.0);
        let one_shot = OneShotMixer::new(&configs[0].airframe, model.kappa(hover)).expect("one-shot mixer");
        let estimator_states = estimator_states(&configs[1], &inputs[1]);
        Self { inputs, wrenches, configs, stages, unsaturated, commands, thrusts, one_shot, estimator_states }
    }

    /// The rotor model of the reference vehicle.
    pub fn model(&self) -> &RotorModel<T> {
        self.configs[0].rotors.model()
    }

    /// The reference airframe.
    pub fn airframe(&self) -> &Airframe<T> {
        &self.configs[0].airframe
    }

    /// A fresh pipeline for a scenario.
    pub fn pipeline(&self, s: Scenario) -> Pipeline<T> {
        Pipeline::new(self.configs[s as usize]).expect("pipeline")
    }

    /// The LQR rate controller of the reference configuration.
    pub fn lqr(&self) -> LqrRateController<T> {
        match self.configs[0].controller {
            RateController::Lqr(c) => c,
            RateController::Proportional(_) => panic!("reference uses LQR"),
        }
    }

    /// A torque estimator of the reference configuration.
    pub fn estimator(&self) -> TorqueEstimator<T> {
        let c = &self.configs[0];
        TorqueEstimator::new(&c.motor, c.sample_time, [T::one(); ROTORS]).expect("estimator")
    }
}

impl<T: Real> Default for Fixture<T> {
    fn default() -> Self {
        Self::new()
    }
}

fn estimator_states<T: Real>(c: &PipelineConfig<T>, inputs: &[PipelineInput<T>; TABLE]) -> [[T; ROTORS]; TABLE] {
    let mut p = Pipeline::new(*c).expect("pipeline");
    core::array::from_fn(|k| {
        let _ = p.step(&inputs[k]);
        *p.estimator().thrusts()
    })
}

/// The LQR design inputs of the reference vehicle: inertia, mean motor time constant, weights.
pub fn lqr_problem<T: Real>() -> (Vector3<T>, T, LqrWeights<T>) {
    let motor = MotorTimeConstants::new(T::lit(0.011), T::lit(0.027)).expect("motor");
    (v3(2.5e-3, 2.5e-3, 4.0e-3), motor.mean(), paper_lqr_weights())
}

/// The mixer a pipeline of the reference configuration uses.
pub fn reference_mixer<T: Real>() -> MixerKind<T> {
    MixerKind::Iterative(IterativeMixer::default())
}

/// The reference configurations built through the C ABI (feature `ffi`), for the "pipeline through
/// the C ABI" kernels.
#[cfg(feature = "ffi")]
pub mod c_abi {
    use super::{Scenario, SAMPLE_TIME};
    use rotormix::ffi::*;

    pub fn ok(s: Status) {
        assert_eq!(s, Status::Ok, "C ABI call failed");
    }

    /// The reference configuration of `common::config`, through the C ABI.
    pub unsafe fn config(s: Scenario) -> PipelineConfig {
        // SAFETY (whole function): every object is plain old data the ABI initializes in place; all
        // pointers are to live locals.
        unsafe {
            let params = RotorParams {
                thrust: Quadratic { k2: 0.5, k1: 1.1, k0: 1.2 },
                torque_model: TorqueModel::Polynomial as u32,
                torque: Quadratic { k2: 0.00903, k1: 0.01929, k0: 0.01956 },
                kappa: 0.0,
                u_min: -1.0,
                u_max: 1.0,
            };
            let mut model: RotorModel = core::mem::MaybeUninit::zeroed().assume_init();
            ok(rotormix_rotor_model_init(&mut model, &params));
            if s == Scenario::Fig9 {
                ok(rotormix_rotor_model_set_thrust_limits(&mut model, 0.8, 1.6));
            }
            let mut c: PipelineConfig = core::mem::MaybeUninit::zeroed().assume_init();
            c.mass = 0.503;
            ok(rotormix_airframe_init_quad_x(&mut c.airframe, 0.17));
            ok(rotormix_rotor_set_init_uniform(&mut c.rotors, &model));
            c.motor = MotorTimeConstants { alpha_up: 0.011, alpha_down: 0.027 };
            c.sample_time = SAMPLE_TIME as f32;
            let w: rotormix::lqr::LqrWeights<f32> = rotormix::reference::paper_lqr_weights();
            let a = |v: &nalgebra::Vector3<f32>| [v.x, v.y, v.z];
            let weights = LqrWeights { q_rate: a(&w.q_rate), q_torque: a(&w.q_torque), r: a(&w.r) };
            let inertia = [2.5e-3_f32, 2.5e-3, 4.0e-3];
            ok(rotormix_rate_controller_init_lqr(&mut c.controller, inertia.as_ptr(), &c.motor, &weights, 0, 0.0));
            ok(rotormix_mixer_init_iterative(&mut c.mixer, 3, false));
            c.saturation = SaturationConfig { scheme: SaturationScheme::Prioritizing as u32, assured_yaw_torque: 0.01 };
            c
        }
    }

    /// `rotormix_allocate`'s type, to call it through a pointer as a C caller does.
    pub type AllocateFn = unsafe extern "C" fn(*const Allocator, *const Wrench, *mut Allocation) -> Status;

    /// The hot-path comparison's allocator (`super::hotpath::allocator`), through the C ABI.
    pub unsafe fn allocator(kappa: super::hotpath::Kappa) -> Allocator {
        // SAFETY (whole function): as in `config`.
        unsafe {
            let (torque_model, torque, k) = match kappa.map() {
                rotormix::rotor::DragTorqueMap::ConstantKappa(k) => {
                    (TorqueModel::ConstantKappa, Quadratic::default(), k)
                }
                rotormix::rotor::DragTorqueMap::Polynomial(p) => {
                    (TorqueModel::Polynomial, Quadratic { k2: p.k2, k1: p.k1, k0: p.k0 }, 0.0)
                }
            };
            let params = RotorParams {
                thrust: Quadratic { k2: 0.0, k1: 1.0, k0: 0.0 },
                torque_model: torque_model as u32,
                torque,
                kappa: k,
                u_min: 0.0,
                u_max: 1.0,
            };
            let mut model: RotorModel = core::mem::MaybeUninit::zeroed().assume_init();
            ok(rotormix_rotor_model_init(&mut model, &params));
            let mut set: RotorSet = core::mem::MaybeUninit::zeroed().assume_init();
            ok(rotormix_rotor_set_init_uniform(&mut set, &model));
            let mut frame: Airframe = core::mem::MaybeUninit::zeroed().assume_init();
            let (x, y) = ([1.0_f32, 1.0, -1.0, -1.0], [1.0_f32, -1.0, -1.0, 1.0]);
            let dirs = [1.0_f32, -1.0, 1.0, -1.0];
            ok(rotormix_airframe_init_rotors(&mut frame, x.as_ptr(), y.as_ptr(), dirs.as_ptr()));
            let mut mixer: Mixer = core::mem::MaybeUninit::zeroed().assume_init();
            ok(rotormix_mixer_init_iterative(&mut mixer, 3, false));
            let sat = SaturationConfig { scheme: SaturationScheme::Prioritizing as u32, assured_yaw_torque: 0.0 };
            let mut a: Allocator = core::mem::MaybeUninit::zeroed().assume_init();
            ok(rotormix_allocator_init(&mut a, &frame, &set, &mixer, &sat));
            a
        }
    }

    /// A core wrench as the C ABI's.
    pub fn wrench(w: &rotormix::airframe::Wrench<f32>) -> Wrench {
        Wrench { torque: [w.torque.x, w.torque.y, w.torque.z], collective_thrust: w.collective_thrust }
    }

    pub fn input(i: &rotormix::pipeline::PipelineInput<f32>) -> PipelineInput {
        let a = |v: &nalgebra::Vector3<f32>| [v.x, v.y, v.z];
        PipelineInput {
            setpoint: RateSetpoint { rate: a(&i.setpoint.rate), rate_derivative: a(&i.setpoint.rate_derivative) },
            collective_thrust: i.collective_thrust,
            rate: a(&i.rate),
        }
    }
}

/// The hot-path comparison with PX4's control allocator (`scripts/px4-compare.sh` builds the same
/// setup in C++): a quad X with rotors at (±1, ±1) m, drag-torque signs as in eq. (1), 1 N full
/// thrust per rotor with the linear thrust map f(u) = u on [0, 1]; a constant κ of 0.05 m, or
/// τ(u) = 0.05 (0.9 u + 0.2 u²) N m, which gives κ(f) = 0.045 + 0.01 f (0.05 at hover, ±10 % at the
/// ends); the iterative mixer with 3 iterations and Algorithm 1 with η_z,assured = 0 (yaw gives way
/// first, as in PX4's airmode 1). Inputs: [`HOTPATH`] desired wrenches drawn from one seed, either
/// all unsaturated or all saturating under both κ models.
pub mod hotpath {
    use super::Rng;
    use nalgebra::Vector3;
    use rotormix::airframe::{Airframe, Wrench};
    use rotormix::mixer::{IterativeMixer, MixerKind};
    use rotormix::pipeline::Allocator;
    use rotormix::rotor::{DragTorqueMap, Quadratic, RotorModel, RotorSet};
    use rotormix::saturation::Saturation;

    /// Desired wrenches per input set (a power of two: the cycling index is masked).
    pub const HOTPATH: usize = 1024;
    /// The seed of both input sets.
    pub const HOTPATH_SEED: u64 = 0x0005_EED0_F0B1_A5ED;

    /// The two κ models.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Kappa {
        /// κ = 0.05 m.
        Constant,
        /// τ(u) = 0.05 (0.9 u + 0.2 u²) N m (eq. 4), κ(f) by eq. (5).
        Polynomial,
    }

    impl Kappa {
        /// Both, in benchmark order.
        pub const ALL: [Kappa; 2] = [Kappa::Constant, Kappa::Polynomial];

        /// The benchmark name part.
        pub fn name(self) -> &'static str {
            match self {
                Kappa::Constant => "const",
                Kappa::Polynomial => "kappa",
            }
        }

        /// The drag-torque map.
        pub fn map(self) -> DragTorqueMap<f32> {
            match self {
                Kappa::Constant => DragTorqueMap::ConstantKappa(0.05),
                Kappa::Polynomial => DragTorqueMap::Polynomial(Quadratic::new(0.01, 0.045, 0.0)),
            }
        }
    }

    /// The allocator of the comparison for a κ model.
    pub fn allocator(kappa: Kappa) -> Allocator<f32> {
        let frame = Airframe::from_rotors([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]], [1.0, -1.0, 1.0, -1.0])
            .expect("quad X");
        let model = RotorModel::new(Quadratic::new(0.0, 1.0, 0.0), kappa.map(), 0.0, 1.0).expect("rotor model");
        let saturation = Saturation::prioritizing(0.0).expect("Algorithm 1");
        Allocator::new(frame, RotorSet::uniform(model), MixerKind::Iterative(IterativeMixer::default()), saturation)
    }

    /// The two input sets (unsaturated, saturating), drawn from [`HOTPATH_SEED`]: torques and
    /// collective thrust uniform in a box (narrow for the first set, wide for the second), kept
    /// when Algorithm 1 does not act (first set) or acts (second set) under both κ models.
    pub fn demands() -> [[Wrench<f32>; HOTPATH]; 2] {
        first_demands()
    }

    /// The first `N` demands of each set of [`demands`].
    pub fn first_demands<const N: usize>() -> [[Wrench<f32>; N]; 2] {
        let allocators = Kappa::ALL.map(allocator);
        let mut rng = Rng::new(HOTPATH_SEED);
        let zero = Wrench::new(Vector3::zeros(), 0.0);
        let mut sets = [[zero; N]; 2];
        for (set, saturating) in sets.iter_mut().zip([false, true]) {
            // Box half-widths (η_x, η_y, η_z in N m) and collective-thrust range (N).
            let (t, tz, lo, hi) = if saturating { (1.2, 0.2, 0.4, 3.8) } else { (0.3, 0.02, 1.2, 2.8) };
            let mut n = 0;
            while n < N {
                let draw = [rng.uniform() * t, rng.uniform() * t, rng.uniform() * tz, rng.uniform()];
                let f = lo + (hi - lo) * 0.5 * (1.0 + draw[3]);
                let w = Wrench::new(Vector3::new(draw[0] as f32, draw[1] as f32, draw[2] as f32), f as f32);
                let acts = allocators.map(|a| a.allocate(&w).map(|r| !r.stages.none()));
                if acts == [Ok(saturating); 2] {
                    set[n] = w;
                    n += 1;
                }
            }
        }
        sets
    }
}

//! The C ABI (feature `ffi`): a thin `extern "C"` layer over the core, in `f32` (what the
//! Cortex-M4F computes). The generated header is `include/rotormix.h`; see `docs/c-api.md`.
//!
//! This layer only converts and checks; every computation is the core's.
//!
//! # Contract of every function
//! * Every function returns a [`Status`] (`uint32_t`), `ROTORMIX_STATUS_OK` (0) on success, except
//!   the two status-naming functions, which return static strings.
//! * Every pointer is checked: a NULL pointer gives `ROTORMIX_STATUS_NULL_POINTER`. Array
//!   parameters (`const float *thrusts`, ...) must point to the number of elements their
//!   documentation gives (4 for per-rotor values, 3 for body-axis vectors).
//! * On any status other than OK, nothing is written to the outputs, with one exception:
//!   `rotormix_pipeline_step` writes the safe motor commands on `ROTORMIX_STATUS_NON_FINITE_INPUT`
//!   (and on `ROTORMIX_STATUS_NULL_POINTER` for the input, when the output pointer is valid).
//! * Configuration is validated by the `_init` functions, with the reason in the status. An object
//!   whose `_init` failed is marked uninitialized (`ROTORMIX_STATUS_NOT_INITIALIZED` on use).
//! * Objects (`rotormix_rotor_model`, `rotormix_rotor_set`, `rotormix_airframe`, `rotormix_mixer`,
//!   `rotormix_rate_controller`, `rotormix_torque_estimator`, `rotormix_pipeline`) are opaque
//!   caller-owned storage of published size and 8-byte alignment: allocate them anywhere (static,
//!   stack, inside your own structs), initialize them with their `_init` function, copy them by
//!   assignment or `memcpy`, and never write their bytes otherwise. They hold no pointers and need
//!   no cleanup. Functions are reentrant; one object must not be used from two threads at once
//!   when one of them modifies it.
//! * Nothing panics across the boundary (the firmware build proves the absence of panic paths at
//!   link time, see the `firmware/` crate).
#![allow(clippy::missing_safety_doc)] // The safety contract is the module-level one above.

mod status;
#[cfg(test)]
mod tests;

pub use status::{rotormix_status_describe, rotormix_status_name, Status};

use crate::airframe as af;
use crate::error::check_finite;
use crate::lqr as lq;
use crate::mixer as mx;
use crate::pipeline as pl;
use crate::rate_control as rc;
use crate::rotor::{self as ro, ROTORS};
use crate::saturation as sa;
use crate::scalar::all_finite;
use crate::Error;
use core::mem::{align_of, size_of};
use nalgebra::{SMatrix, Vector3};

// ---------------------------------------------------------------------------------------------
// Plain data types (`#[repr(C)]`, public fields).
// ---------------------------------------------------------------------------------------------

/// A quadratic polynomial p(u) = k2 u^2 + k1 u + k0: the thrust map f(u) of eq. (3) in N, or the
/// drag-torque map tau(u) of eq. (4) in N m.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Quadratic {
    /// Coefficient of u^2.
    pub k2: f32,
    /// Coefficient of u.
    pub k1: f32,
    /// Constant term.
    pub k0: f32,
}

/// How a rotor's drag torque depends on its command (the `torque_model` field of
/// `rotormix_rotor_params`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueModel {
    /// tau(u) = k2 u^2 + k1 u + k0 in N m (eq. 4); kappa varies with thrust (eq. 5, Fig. 4).
    Polynomial = 0,
    /// tau = kappa f(u) with a constant kappa in m (the earlier literature).
    ConstantKappa = 1,
}

/// The parameters of one motor with propeller as identified on a load cell (eqs. 3-5).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RotorParams {
    /// Thrust map f(u) of eq. (3), N; must be strictly increasing on [u_min, u_max].
    pub thrust: Quadratic,
    /// A `rotormix_torque_model` value.
    pub torque_model: u32,
    /// Drag-torque map tau(u) of eq. (4), N m (used when torque_model is POLYNOMIAL).
    pub torque: Quadratic,
    /// Constant kappa, m (used when torque_model is CONSTANT_KAPPA).
    pub kappa: f32,
    /// Lowest motor command (dimensionless; the paper's normalized ESC input is [-1, 1]).
    pub u_min: f32,
    /// Highest motor command.
    pub u_max: f32,
}

/// The command range and thrust limits of a rotor model.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RotorLimits {
    /// Lowest motor command.
    pub u_min: f32,
    /// Highest motor command.
    pub u_max: f32,
    /// Lower thrust limit f_min, N (max(f(u_min), 0) unless narrowed).
    pub f_min: f32,
    /// Upper thrust limit f_max, N (f(u_max) unless narrowed).
    pub f_max: f32,
}

/// One thrust-stand measurement (the paper's Figs. 3-4).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StandSample {
    /// Motor command u.
    pub command: f32,
    /// Measured thrust, N.
    pub thrust: f32,
    /// Measured drag-torque magnitude, N m.
    pub torque: f32,
}

/// A least-squares polynomial fit and its residuals (measured minus fitted).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PolynomialFit {
    /// The fitted polynomial.
    pub poly: Quadratic,
    /// Root-mean-square residual, in the measured quantity's unit.
    pub rms: f32,
    /// Largest absolute residual.
    pub max_abs: f32,
    /// Number of samples used.
    pub samples: u32,
}

/// The fit of both rotor polynomials, eqs. (3) and (4).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RotorFit {
    /// f(u) of eq. (3), N.
    pub thrust: PolynomialFit,
    /// tau(u) of eq. (4), N m.
    pub torque: PolynomialFit,
}

/// Body torque eta (N m, body frame x forward, y left, z up) and collective thrust F = m c (N) of
/// eqs. (1)-(2).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench {
    /// eta = (eta_x, eta_y, eta_z), N m.
    pub torque: [f32; 3],
    /// Collective thrust F, N.
    pub collective_thrust: f32,
}

/// Rotor thrusts that solve eqs. (1)-(2), in the form Algorithm 1 continues from.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Mix {
    /// Rotor thrusts f_i, N (may lie outside the rotor limits: saturation comes next).
    pub thrusts: [f32; 4],
    /// The kappa_i (m) used in the last solve (eq. 5).
    pub kappa: [f32; 4],
    /// Particular solution f_p of the roll, pitch and thrust rows, N.
    pub particular: [f32; 4],
    /// Mixer iterations run (1 for the one-shot mixer).
    pub iterations: u8,
}

/// A mix and the wrench its thrusts actually achieve with kappa evaluated at them (eq. 5).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MixerOutput {
    /// The mix.
    pub mix: Mix,
    /// The wrench of eqs. (1)-(2) at the mixed thrusts with kappa_i = kappa(f_i).
    pub achieved: Wrench,
}

/// The saturation scheme (the `scheme` field of `rotormix_saturation_config`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SaturationScheme {
    /// Algorithm 1 (section V): yaw torque gives way first (down to the assured yaw torque), then
    /// collective thrust, and thrusts are clipped only as the last resort.
    Prioritizing = 0,
    /// Plain thrust clipping (the paper's comparison in Fig. 9).
    Clipping = 1,
}

/// How rotor thrusts are brought inside their limits.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SaturationConfig {
    /// A `rotormix_saturation_scheme` value.
    pub scheme: u32,
    /// eta_z,assured, N m, >= 0 (PRIORITIZING only; 0 lets yaw give way entirely).
    pub assured_yaw_torque: f32,
}

/// Algorithm 1 acted with stage 1, yaw-torque saturation (section V-A).
pub const STAGE_YAW: u8 = 1;
/// Within stage 1, the yaw torque was raised to the assured yaw torque.
pub const STAGE_ASSURED_YAW: u8 = 2;
/// Algorithm 1 acted with stage 2, collective-thrust saturation (section V-B).
pub const STAGE_COLLECTIVE_THRUST: u8 = 4;
/// Thrusts were clipped (stage 3, section V-C): roll and pitch are not met exactly.
pub const STAGE_CLIPPING: u8 = 8;
const _: () = assert!(
    STAGE_YAW == sa::Stages::YAW
        && STAGE_ASSURED_YAW == sa::Stages::ASSURED_YAW
        && STAGE_COLLECTIVE_THRUST == sa::Stages::COLLECTIVE_THRUST
        && STAGE_CLIPPING == sa::Stages::CLIPPING
);

/// Largest iteration count of the iterative mixer.
pub const MAX_ITERATIONS: u8 = 16;
const _: () = assert!(MAX_ITERATIONS == mx::MAX_ITERATIONS);

/// The thrusts after Algorithm 1, which stages acted, and the wrench the thrusts achieve.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SaturationOutput {
    /// Rotor thrusts, N, each inside its rotor's [gamma_i f_min, gamma_i f_max].
    pub thrusts: [f32; 4],
    /// The wrench of eqs. (1)-(2) at `thrusts` with the kappa_i of the mix (N m, N).
    pub achieved: Wrench,
    /// `ROTORMIX_STAGE_*` bits of the stages that acted (0: the mix was feasible).
    pub stages: u8,
}

/// The weights of the LQR cost (10), diagonal: Q = diag(q_rate, q_torque), R = diag(r).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LqrWeights {
    /// Weights on the body-rate error (x, y, z), >= 0.
    pub q_rate: [f32; 3],
    /// Weights on the torque error (x, y, z), >= 0.
    pub q_torque: [f32; 3],
    /// Input weights (x, y, z), > 0.
    pub r: [f32; 3],
}

/// The LQR gain K_lqr of eq. (11), row-major: row i is the torque axis (x, y, z); columns 0-2
/// multiply the rate error (rad/s), columns 3-5 the torque error (N m).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LqrGain {
    /// K_lqr, 3 rows by 6 columns.
    pub k: [[f32; 6]; 3],
}

/// How the LQR gain is synthesized (the `synthesis` argument of
/// `rotormix_rate_controller_init_lqr`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSynthesis {
    /// Continuous-time algebraic Riccati equation, as in the paper.
    Continuous = 0,
    /// Discrete-time Riccati equation of system (9) sampled with zero-order hold at the given
    /// sample time.
    Discrete = 1,
}

/// The first-order rotor-thrust time constants of eq. (7), s (the paper's motors: 11 ms, 27 ms).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MotorTimeConstants {
    /// alpha_up (thrust rising), s, > 0.
    pub alpha_up: f32,
    /// alpha_down (thrust falling), s, > 0.
    pub alpha_down: f32,
}

/// The desired body rates and their derivative from the high-level controller (body frame).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RateSetpoint {
    /// omega_des, rad/s.
    pub rate: [f32; 3],
    /// d(omega_des)/dt, rad/s^2 (feed-forward; zero when the high level gives none).
    pub rate_derivative: [f32; 3],
}

// ---------------------------------------------------------------------------------------------
// Opaque caller-owned objects.
// ---------------------------------------------------------------------------------------------

/// A validated rotor model (eqs. 3-5). Opaque storage: initialize with
/// `rotormix_rotor_model_init`.
#[repr(C)]
pub struct RotorModel {
    _tag: u64,
    _data: [u64; 8],
}

/// Four rotors of one model with fitness factors gamma_i (section II). Opaque storage: initialize
/// with `rotormix_rotor_set_init` or `rotormix_rotor_set_init_uniform`.
#[repr(C)]
pub struct RotorSet {
    _tag: u64,
    _data: [u64; 18],
}

/// Rotor geometry and drag-torque directions (eqs. 1-2). Opaque storage: initialize with
/// `rotormix_airframe_init_quad_x` or `rotormix_airframe_init_rotors`.
#[repr(C)]
pub struct Airframe {
    _tag: u64,
    _data: [u64; 20],
}

/// A thrust mixer: one-shot (constant kappa) or iterative (section IV, eq. 13). Opaque storage:
/// initialize with `rotormix_mixer_init_one_shot` or `rotormix_mixer_init_iterative`.
#[repr(C)]
pub struct Mixer {
    _tag: u64,
    _data: [u64; 12],
}

/// A body-rate controller: LQR (eq. 12) or proportional. Opaque storage: initialize with
/// `rotormix_rate_controller_init_lqr`, `_init_lqr_gain` or `_init_proportional`.
#[repr(C)]
pub struct RateController {
    _tag: u64,
    _data: [u64; 14],
}

/// The rotor-thrust and torque estimator of eq. (7) (section III). Opaque storage: initialize with
/// `rotormix_torque_estimator_init`.
#[repr(C)]
pub struct TorqueEstimator {
    _tag: u64,
    _data: [u64; 5],
}

/// The whole low-level controller of sections II-V: rate controller, mixer, Algorithm 1, motor
/// commands, with its torque-estimator state. Opaque storage: initialize with
/// `rotormix_pipeline_init`.
#[repr(C)]
pub struct Pipeline {
    _tag: u64,
    _data: [u64; 80],
}

/// Everything a pipeline needs; `rotormix_pipeline_init` validates it.
#[repr(C)]
pub struct PipelineConfig {
    /// Vehicle mass m, kg.
    pub mass: f32,
    /// Diagonal inertia J (x, y, z), kg m^2.
    pub inertia: [f32; 3],
    /// Geometry (initialized object, copied).
    pub airframe: Airframe,
    /// Rotors (initialized object, copied).
    pub rotors: RotorSet,
    /// Motor time constants for the torque estimator (eq. 7).
    pub motor: MotorTimeConstants,
    /// Control period, s.
    pub sample_time: f32,
    /// Body-rate controller (initialized object, copied).
    pub controller: RateController,
    /// Thrust mixer (initialized object, copied).
    pub mixer: Mixer,
    /// Saturation scheme.
    pub saturation: SaturationConfig,
}

/// One control tick's inputs.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PipelineInput {
    /// omega_des and its derivative from the high-level controller, body frame.
    pub setpoint: RateSetpoint,
    /// Desired mass-normalized collective thrust c_des, m/s^2.
    pub collective_thrust: f32,
    /// Measured body rates (gyro), rad/s.
    pub rate: [f32; 3],
}

/// One control tick's outputs.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PipelineOutput {
    /// Motor commands u_i in [u_min, u_max], always finite. On NON_FINITE_INPUT: the safe
    /// commands (the last valid ones; u_min before the first valid tick).
    pub commands: [f32; 4],
    /// The rotor thrusts the commands are meant to produce, N (0 on a fault).
    pub thrusts: [f32; 4],
    /// The mixer inputs: eta_des (N m) from the rate controller and m c_des (N) (0 on a fault).
    pub desired: Wrench,
    /// The wrench the thrusts achieve (kappa of the mix), N m and N (0 on a fault).
    pub achieved: Wrench,
    /// `ROTORMIX_STAGE_*` bits of the stages of Algorithm 1 that acted (0 on a fault).
    pub stages: u8,
    /// Mixer iterations run (0 on a fault).
    pub iterations: u8,
}

/// Ties an opaque storage struct to the core type it holds.
trait Opaque: Sized {
    type Inner: Copy;
    const MAGIC: u64;
}

macro_rules! opaque {
    ($outer:ty, $inner:ty, $magic:expr) => {
        impl Opaque for $outer {
            type Inner = $inner;
            const MAGIC: u64 = $magic;
        }
        const _: () = assert!(
            size_of::<$inner>() <= size_of::<$outer>() - 8 && align_of::<$inner>() <= 8 && align_of::<$outer>() == 8,
            "opaque storage too small for the core type: enlarge it (this changes the C ABI)"
        );
    };
}

opaque!(RotorModel, ro::RotorModel<f32>, 0x524d_524f_544f_5201);
opaque!(RotorSet, ro::RotorSet<f32>, 0x524d_5345_5452_5302);
opaque!(Airframe, af::Airframe<f32>, 0x524d_4149_5246_5203);
opaque!(Mixer, mx::MixerKind<f32>, 0x524d_4d49_5845_5204);
opaque!(RateController, rc::RateController<f32>, 0x524d_5241_5445_4305);
opaque!(TorqueEstimator, rc::TorqueEstimator<f32>, 0x524d_4553_5449_4d06);
opaque!(Pipeline, pl::Pipeline<f32>, 0x524d_5049_5045_4c07);

/// The initialized core value in `p`.
unsafe fn get<'a, O: Opaque>(p: *const O) -> Result<&'a O::Inner, Status> {
    let p = nonnull(p)?;
    if p.cast::<u64>().read() != O::MAGIC {
        return Err(Status::NotInitialized);
    }
    Ok(&*p.cast::<u64>().add(1).cast::<O::Inner>())
}

/// The initialized core value in `p`, mutably.
unsafe fn get_mut<'a, O: Opaque>(p: *mut O) -> Result<&'a mut O::Inner, Status> {
    get::<O>(p)?;
    Ok(&mut *p.cast::<u64>().add(1).cast::<O::Inner>())
}

/// Stores `value` in `p` (non-null, checked by the caller) and marks it initialized.
unsafe fn put<O: Opaque>(p: *mut O, value: O::Inner) {
    p.cast::<u64>().add(1).cast::<O::Inner>().write(value);
    p.cast::<u64>().write(O::MAGIC);
}

/// Marks `p` (non-null) uninitialized.
unsafe fn clear<O: Opaque>(p: *mut O) {
    p.cast::<u64>().write(0);
}

/// Runs an `_init`: on error the object is marked uninitialized.
unsafe fn init<O: Opaque>(p: *mut O, make: impl FnOnce() -> Result<O::Inner, Status>) -> Status {
    if p.is_null() {
        return Status::NullPointer;
    }
    match make() {
        Ok(v) => {
            put(p, v);
            Status::Ok
        }
        Err(s) => {
            clear(p);
            s
        }
    }
}

fn nonnull<T>(p: *const T) -> Result<*const T, Status> {
    if p.is_null() {
        Err(Status::NullPointer)
    } else {
        Ok(p)
    }
}

unsafe fn read<'a, T>(p: *const T) -> Result<&'a T, Status> {
    p.as_ref().ok_or(Status::NullPointer)
}

unsafe fn read_array<const N: usize>(p: *const f32) -> Result<[f32; N], Status> {
    Ok(nonnull(p)?.cast::<[f32; N]>().read())
}

fn out<T>(p: *mut T) -> Result<*mut T, Status> {
    if p.is_null() {
        Err(Status::NullPointer)
    } else {
        Ok(p)
    }
}

fn run(f: impl FnOnce() -> Result<(), Status>) -> Status {
    match f() {
        Ok(()) => Status::Ok,
        Err(s) => s,
    }
}

fn input_finite(values: &[f32]) -> Result<(), Status> {
    if all_finite(values) {
        Ok(())
    } else {
        Err(Status::NonFiniteInput)
    }
}

fn core_err(e: Error) -> Status {
    e.into()
}

fn vec3(a: [f32; 3]) -> Vector3<f32> {
    Vector3::new(a[0], a[1], a[2])
}

fn arr3(v: &Vector3<f32>) -> [f32; 3] {
    [v.x, v.y, v.z]
}

fn to_core_wrench(w: &Wrench) -> af::Wrench<f32> {
    af::Wrench::new(vec3(w.torque), w.collective_thrust)
}

fn from_core_wrench(w: &af::Wrench<f32>) -> Wrench {
    Wrench { torque: arr3(&w.torque), collective_thrust: w.collective_thrust }
}

fn wrench_finite(w: &Wrench) -> Result<(), Status> {
    input_finite(&[w.torque[0], w.torque[1], w.torque[2], w.collective_thrust])
}

fn to_core_mix(m: &Mix) -> mx::Mix<f32> {
    mx::Mix { thrusts: m.thrusts, kappa: m.kappa, particular: m.particular, iterations: m.iterations }
}

fn from_core_mix(m: &mx::Mix<f32>) -> Mix {
    Mix { thrusts: m.thrusts, kappa: m.kappa, particular: m.particular, iterations: m.iterations }
}

fn to_core_setpoint(sp: &RateSetpoint) -> rc::RateSetpoint<f32> {
    rc::RateSetpoint { rate: vec3(sp.rate), rate_derivative: vec3(sp.rate_derivative) }
}

fn setpoint_values(sp: &RateSetpoint) -> [f32; 6] {
    [sp.rate[0], sp.rate[1], sp.rate[2], sp.rate_derivative[0], sp.rate_derivative[1], sp.rate_derivative[2]]
}

fn to_core_weights(w: &LqrWeights) -> Result<lq::LqrWeights<f32>, Status> {
    check_finite(&w.q_rate).and(check_finite(&w.q_torque)).and(check_finite(&w.r)).map_err(core_err)?;
    Ok(lq::LqrWeights { q_rate: vec3(w.q_rate), q_torque: vec3(w.q_torque), r: vec3(w.r) })
}

fn to_core_motor(m: &MotorTimeConstants) -> Result<rc::MotorTimeConstants<f32>, Status> {
    rc::MotorTimeConstants::new(m.alpha_up, m.alpha_down).map_err(core_err)
}

fn to_core_saturation(c: &SaturationConfig) -> Result<sa::Saturation<f32>, Status> {
    match c.scheme {
        0 => sa::Saturation::prioritizing(c.assured_yaw_torque).map_err(core_err),
        1 => Ok(sa::Saturation::Clipping),
        _ => Err(Status::InvalidArgument),
    }
}

fn from_core_gain(k: &SMatrix<f32, 3, 6>) -> LqrGain {
    LqrGain { k: core::array::from_fn(|r| core::array::from_fn(|c| k[(r, c)])) }
}

fn to_core_gain(g: &LqrGain) -> SMatrix<f32, 3, 6> {
    SMatrix::<f32, 3, 6>::from_fn(|r, c| g.k[r][c])
}

fn from_core_quadratic(q: ro::Quadratic<f32>) -> Quadratic {
    Quadratic { k2: q.k2, k1: q.k1, k0: q.k0 }
}

// ---------------------------------------------------------------------------------------------
// Rotor model (eqs. 3-5).
// ---------------------------------------------------------------------------------------------

/// Builds and validates a rotor model from `params` into `model`.
///
/// Errors: NULL_POINTER; INVALID_ARGUMENT (unknown torque_model); NON_FINITE_PARAMETER;
/// INVALID_COMMAND_RANGE (u_min >= u_max); THRUST_NOT_MONOTONIC (f(u) not strictly increasing on
/// [u_min, u_max], eq. 3); INVALID_THRUST_RANGE (f(u_max) <= 0, or f_min >= f_max after
/// rounding); INVALID_DRAG_TORQUE (tau or kappa
/// not positive where the thrust is, eqs. 4-5).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_init(model: *mut RotorModel, params: *const RotorParams) -> Status {
    let Ok(p) = read(params) else {
        return Status::NullPointer;
    };
    init(model, || {
        let q = |q: &Quadratic| ro::Quadratic::new(q.k2, q.k1, q.k0);
        let torque = match p.torque_model {
            0 => ro::DragTorqueMap::Polynomial(q(&p.torque)),
            1 => ro::DragTorqueMap::ConstantKappa(p.kappa),
            _ => return Err(Status::InvalidArgument),
        };
        let model = ro::RotorModel::new(q(&p.thrust), torque, p.u_min, p.u_max).map_err(core_err)?;
        // Guard against an empty thrust range that f32 rounding of huge coefficients can produce
        // (f(u_min) >= f(u_max) although f is increasing): found by the fuzz target; the core's
        // `RotorModel::new` does not refuse it yet (reported), `with_thrust_limits` does.
        if model.thrust_min() >= model.thrust_max() {
            return Err(Status::InvalidThrustRange);
        }
        Ok(model)
    })
}

/// Narrows the usable thrust of an initialized model to [f_min, f_max] N (e.g. the paper's Fig. 9:
/// 0.8 N and 1.6 N). On error the model is left unchanged.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_PARAMETER; INVALID_THRUST_RANGE (limits
/// outside what the rotor produces, or f_min >= f_max).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_set_thrust_limits(
    model: *mut RotorModel,
    f_min: f32,
    f_max: f32,
) -> Status {
    run(|| {
        let m = get_mut(model)?;
        *m = m.with_thrust_limits(f_min, f_max).map_err(core_err)?;
        Ok(())
    })
}

/// The command range and thrust limits of the model.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_limits(model: *const RotorModel, limits: *mut RotorLimits) -> Status {
    run(|| {
        let m = get(model)?;
        let (u_min, u_max) = m.command_range();
        out(limits)?.write(RotorLimits { u_min, u_max, f_min: m.thrust_min(), f_max: m.thrust_max() });
        Ok(())
    })
}

/// The thrust and drag-torque polynomials of the model (eqs. 3-4; for the constant-kappa model,
/// `torque` is kappa times the thrust polynomial).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_params(model: *const RotorModel, params: *mut RotorParams) -> Status {
    run(|| {
        let m = get(model)?;
        let thrust = from_core_quadratic(m.thrust_map());
        let (u_min, u_max) = m.command_range();
        let (torque_model, torque, kappa) = match m.drag_torque_map() {
            ro::DragTorqueMap::Polynomial(p) => (TorqueModel::Polynomial as u32, from_core_quadratic(p), 0.0),
            ro::DragTorqueMap::ConstantKappa(k) => (
                TorqueModel::ConstantKappa as u32,
                Quadratic { k2: k * thrust.k2, k1: k * thrust.k1, k0: k * thrust.k0 },
                k,
            ),
        };
        out(params)?.write(RotorParams { thrust, torque_model, torque, kappa, u_min, u_max });
        Ok(())
    })
}

/// Evaluates one scalar function of the rotor model (f(u), τ(u), u(f), κ(f)) behind the checks all
/// four share: pointers, initialization, a finite input.
unsafe fn rotor_scalar(
    model: *const RotorModel,
    x: f32,
    result: *mut f32,
    f: fn(&ro::RotorModel<f32>, f32) -> f32,
) -> Status {
    run(|| {
        let m = get(model)?;
        let o = out(result)?;
        input_finite(&[x])?;
        o.write(f(m, x));
        Ok(())
    })
}

/// Thrust f(u) of eq. (3), N, for the command `u` (not clamped).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT (u is NaN or infinite).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_thrust(model: *const RotorModel, u: f32, thrust: *mut f32) -> Status {
    rotor_scalar(model, u, thrust, ro::RotorModel::thrust)
}

/// Drag torque tau(u) of eq. (4), N m, for the command `u` (not clamped).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_drag_torque(model: *const RotorModel, u: f32, torque: *mut f32) -> Status {
    rotor_scalar(model, u, torque, ro::RotorModel::drag_torque)
}

/// The command u(f) producing thrust `f` N: eq. (3) inverted, clamped to [u_min, u_max].
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_command(model: *const RotorModel, f: f32, u: *mut f32) -> Status {
    rotor_scalar(model, f, u, ro::RotorModel::command)
}

/// The drag-torque coefficient kappa(f) of eq. (5), m (held constant below max(f_min, 2 % f_max)).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_kappa(model: *const RotorModel, f: f32, kappa: *mut f32) -> Status {
    rotor_scalar(model, f, kappa, ro::RotorModel::kappa)
}

/// Fits f(u) (eq. 3) and tau(u) (eq. 4) to `count` thrust-stand samples by least squares (the
/// paper's Figs. 3-4). Build a model from the result with `rotormix_rotor_model_init`.
///
/// Errors: NULL_POINTER; NOT_ENOUGH_SAMPLES (fewer than three distinct commands, or count = 0);
/// NON_FINITE_PARAMETER (a sample is NaN or infinite).
#[no_mangle]
pub unsafe extern "C" fn rotormix_fit_rotor(samples: *const StandSample, count: u32, fit: *mut RotorFit) -> Status {
    run(|| {
        let s = nonnull(samples)?;
        let o = out(fit)?;
        if count == 0 {
            return Err(Status::NotEnoughSamples);
        }
        let samples = core::slice::from_raw_parts(s, count as usize);
        let core_samples =
            samples.iter().map(|s| ro::StandSample { command: s.command, thrust: s.thrust, torque: s.torque });
        let thrust = ro::fit_quadratic(core_samples.clone().map(|s| (s.command, s.thrust))).map_err(core_err)?;
        let torque = ro::fit_quadratic(core_samples.map(|s| (s.command, s.torque))).map_err(core_err)?;
        let conv = |p: ro::PolynomialFit<f32>| PolynomialFit {
            poly: from_core_quadratic(p.poly),
            rms: p.rms,
            max_abs: p.max_abs,
            samples: p.samples as u32,
        };
        o.write(RotorFit { thrust: conv(thrust), torque: conv(torque) });
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Rotor set (fitness factors, section II).
// ---------------------------------------------------------------------------------------------

/// Four rotors of `model` with fitness factors gamma_i (4 values, each in (0, 2]): f_i = gamma_i
/// f(u_i), limits [gamma_i f_min, gamma_i f_max].
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (model); NON_FINITE_PARAMETER; INVALID_FITNESS.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_init(
    set: *mut RotorSet,
    model: *const RotorModel,
    fitness: *const f32,
) -> Status {
    if fitness.is_null() {
        return Status::NullPointer;
    }
    init(set, || ro::RotorSet::new(*get(model)?, read_array(fitness)?).map_err(core_err))
}

/// Four identical rotors of `model` (gamma_i = 1).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (model).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_init_uniform(set: *mut RotorSet, model: *const RotorModel) -> Status {
    init(set, || Ok(ro::RotorSet::uniform(*get(model)?)))
}

/// The per-rotor thrust limits gamma_i f_min and gamma_i f_max (4 values each), N.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_limits(set: *const RotorSet, lower: *mut f32, upper: *mut f32) -> Status {
    run(|| {
        let s = get(set)?;
        let (lo, hi) = (out(lower)?, out(upper)?);
        lo.cast::<[f32; 4]>().write(*s.lower());
        hi.cast::<[f32; 4]>().write(*s.upper());
        Ok(())
    })
}

/// Motor commands u_i = u(f_i / gamma_i) (eq. 3 inverted, clamped) for 4 thrusts (N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_commands(
    set: *const RotorSet,
    thrusts: *const f32,
    commands: *mut f32,
) -> Status {
    run(|| {
        let s = get(set)?;
        let f = read_array::<4>(thrusts)?;
        let o = out(commands)?;
        input_finite(&f)?;
        o.cast::<[f32; 4]>().write(s.commands(&f));
        Ok(())
    })
}

/// True thrusts f_i = gamma_i f(u_i), N, for 4 motor commands.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_thrusts(
    set: *const RotorSet,
    commands: *const f32,
    thrusts: *mut f32,
) -> Status {
    run(|| {
        let s = get(set)?;
        let u = read_array::<4>(commands)?;
        let o = out(thrusts)?;
        input_finite(&u)?;
        o.cast::<[f32; 4]>().write(s.thrusts(&u));
        Ok(())
    })
}

/// kappa_i(f_i) = kappa(f_i / gamma_i) (eq. 5), m, for 4 thrusts (N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_kappa(
    set: *const RotorSet,
    thrusts: *const f32,
    kappa: *mut f32,
) -> Status {
    run(|| {
        let s = get(set)?;
        let f = read_array::<4>(thrusts)?;
        let o = out(kappa)?;
        input_finite(&f)?;
        o.cast::<[f32; 4]>().write(s.kappa(&f));
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Airframe (eqs. 1-2).
// ---------------------------------------------------------------------------------------------

/// The paper's quad X with arm length `arm_length` m, numbered and signed as in eq. (1): rotor 1
/// front left (+x, +y), 2 front right, 3 rear right, 4 rear left; drag-torque signs (+1, -1, +1, -1).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_GEOMETRY (arm_length <= 0).
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_init_quad_x(airframe: *mut Airframe, arm_length: f32) -> Status {
    init(airframe, || af::Airframe::quad_x(arm_length).map_err(core_err))
}

/// Any quadrotor: rotor positions x_i, y_i (4 values each, m, body frame relative to the centre of
/// mass) and drag-torque directions s_i (4 values, +1 or -1) about body z.
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_GEOMETRY (roll, pitch, yaw and collective
/// thrust not independent, or a direction other than +1/-1).
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_init_rotors(
    airframe: *mut Airframe,
    x: *const f32,
    y: *const f32,
    directions: *const f32,
) -> Status {
    if x.is_null() || y.is_null() || directions.is_null() {
        return Status::NullPointer;
    }
    init(airframe, || {
        let (x, y) = (read_array::<4>(x)?, read_array::<4>(y)?);
        let positions: [[f32; 2]; ROTORS] = core::array::from_fn(|i| [x[i], y[i]]);
        af::Airframe::from_rotors(positions, read_array(directions)?).map_err(core_err)
    })
}

/// The wrench of eqs. (1)-(2) that 4 thrusts (N) produce with coefficients kappa_i (4 values, m).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_wrench(
    airframe: *const Airframe,
    thrusts: *const f32,
    kappa: *const f32,
    wrench: *mut Wrench,
) -> Status {
    run(|| {
        let a = get(airframe)?;
        let (f, k) = (read_array::<4>(thrusts)?, read_array::<4>(kappa)?);
        let o = out(wrench)?;
        input_finite(&f)?;
        input_finite(&k)?;
        o.write(from_core_wrench(&a.wrench(&f, &k)));
        Ok(())
    })
}

/// The allocation matrix A(kappa) of eqs. (1)-(2), 16 values row-major (rows eta_x, eta_y, eta_z,
/// F; columns rotors 1-4), so that [eta; F] = A f.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_airframe_allocation(
    airframe: *const Airframe,
    kappa: *const f32,
    matrix: *mut f32,
) -> Status {
    run(|| {
        let a = get(airframe)?;
        let k = read_array::<4>(kappa)?;
        let o = out(matrix)?;
        input_finite(&k)?;
        let m = a.allocation(&k);
        o.cast::<[f32; 16]>().write(core::array::from_fn(|i| m[(i / 4, i % 4)]));
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Mixers (eq. 13, section IV).
// ---------------------------------------------------------------------------------------------

/// The one-shot mixer: constant kappa (m, e.g. kappa at hover thrust), A(kappa)^-1 precomputed.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (airframe); NON_FINITE_PARAMETER; INVALID_DRAG_TORQUE
/// (kappa <= 0); SINGULAR.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_init_one_shot(
    mixer: *mut Mixer,
    airframe: *const Airframe,
    kappa: f32,
) -> Status {
    init(mixer, || Ok(mx::MixerKind::OneShot(mx::OneShotMixer::new(get(airframe)?, kappa).map_err(core_err)?)))
}

/// The iterative mixer of section IV: `iterations` (1 to ROTORMIX_MAX_ITERATIONS; the paper uses 3)
/// kappa/solve steps starting from equal thrusts (eq. 13). It stops early when a solution
/// saturates (section V-A) unless `always_iterate` is true.
///
/// Errors: NULL_POINTER; INVALID_ITERATIONS.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_init_iterative(
    mixer: *mut Mixer,
    iterations: u8,
    always_iterate: bool,
) -> Status {
    init(mixer, || {
        let m = mx::IterativeMixer::new(iterations).map_err(core_err)?;
        Ok(mx::MixerKind::Iterative(if always_iterate { m.always_iterate() } else { m }))
    })
}

/// Solves eqs. (1)-(2) for the desired wrench (torque N m, collective thrust N) with this mixer.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_solve(
    mixer: *const Mixer,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    desired: *const Wrench,
    mix: *mut Mix,
) -> Status {
    run(|| {
        let (m, a, s, w) = (get(mixer)?, get(airframe)?, get(rotors)?, read(desired)?);
        let o = out(mix)?;
        wrench_finite(w)?;
        o.write(from_core_mix(&m.solve(a, s, &to_core_wrench(w))));
        Ok(())
    })
}

/// Like `rotormix_mixer_solve`, and also the wrench the mixed thrusts actually achieve with
/// kappa_i = kappa(f_i) (eq. 5), which shows the one-shot mixer's yaw-torque error.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_mixer_mix(
    mixer: *const Mixer,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    desired: *const Wrench,
    output: *mut MixerOutput,
) -> Status {
    run(|| {
        let (m, a, s, w) = (get(mixer)?, get(airframe)?, get(rotors)?, read(desired)?);
        let o = out(output)?;
        wrench_finite(w)?;
        let w = to_core_wrench(w);
        let r = match m {
            mx::MixerKind::OneShot(m) => m.mix(a, s, &w),
            mx::MixerKind::Iterative(m) => m.mix(a, s, &w),
        };
        o.write(MixerOutput { mix: from_core_mix(&r.mix), achieved: from_core_wrench(&r.achieved) });
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Algorithm 1 (section V).
// ---------------------------------------------------------------------------------------------

/// Brings a mix inside the rotor limits with Algorithm 1 (or plain clipping); `desired` is the
/// wrench the mix was solved for. The output's `stages` holds ROTORMIX_STAGE_* bits.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ARGUMENT (unknown scheme);
/// NON_FINITE_PARAMETER / INVALID_ASSURED_YAW_TORQUE (assured yaw torque NaN or < 0);
/// NON_FINITE_INPUT (desired wrench or mix).
#[no_mangle]
pub unsafe extern "C" fn rotormix_saturate(
    config: *const SaturationConfig,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    desired: *const Wrench,
    mix: *const Mix,
    output: *mut SaturationOutput,
) -> Status {
    run(|| {
        let c = read(config)?;
        let (a, s, w, m) = (get(airframe)?, get(rotors)?, read(desired)?, read(mix)?);
        let o = out(output)?;
        let sat = to_core_saturation(c)?;
        wrench_finite(w)?;
        input_finite(&m.thrusts)?;
        input_finite(&m.kappa)?;
        input_finite(&m.particular)?;
        let r = sat.apply(a, s, &to_core_wrench(w), &to_core_mix(m));
        o.write(SaturationOutput { thrusts: r.thrusts, achieved: from_core_wrench(&r.achieved), stages: r.stages.0 });
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// LQR gain synthesis (eqs. 9-11).
// ---------------------------------------------------------------------------------------------

/// K_lqr of eq. (11) from the continuous-time Riccati equation for the body-rate system (9) with
/// diagonal inertia J (3 values, kg m^2), motor time constant alpha (s, eq. 8) and weights (10).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_INERTIA; and the core's INVALID_WEIGHTS,
/// INVALID_TIME_CONSTANT, SINGULAR, RICCATI_NO_CONVERGENCE.
#[no_mangle]
pub unsafe extern "C" fn rotormix_lqr_gain_continuous(
    inertia: *const f32,
    alpha: f32,
    weights: *const LqrWeights,
    gain: *mut LqrGain,
) -> Status {
    run(|| {
        let j = vec3(read_array(inertia)?);
        let w = read(weights)?;
        let o = out(gain)?;
        rc::validate_inertia(&j).map_err(core_err)?;
        check_finite(&[alpha]).map_err(core_err)?;
        let k = lq::body_rate_gain_continuous(&j, alpha, &to_core_weights(w)?).map_err(core_err)?;
        o.write(from_core_gain(&k));
        Ok(())
    })
}

/// As `rotormix_lqr_gain_continuous`, from the discrete-time Riccati equation of system (9)
/// sampled with zero-order hold at `sample_time` s.
///
/// Errors: as `rotormix_lqr_gain_continuous`, and the core's INVALID_SAMPLE_TIME.
#[no_mangle]
pub unsafe extern "C" fn rotormix_lqr_gain_discrete(
    inertia: *const f32,
    alpha: f32,
    weights: *const LqrWeights,
    sample_time: f32,
    gain: *mut LqrGain,
) -> Status {
    run(|| {
        let j = vec3(read_array(inertia)?);
        let w = read(weights)?;
        let o = out(gain)?;
        rc::validate_inertia(&j).map_err(core_err)?;
        check_finite(&[alpha, sample_time]).map_err(core_err)?;
        let k = lq::body_rate_gain_discrete(&j, alpha, &to_core_weights(w)?, sample_time).map_err(core_err)?;
        o.write(from_core_gain(&k));
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Body-rate controllers (section III, eq. 12).
// ---------------------------------------------------------------------------------------------

/// The LQR body-rate controller of eq. (12), with K_lqr synthesized from J (3 values, kg m^2), the
/// mean of the motor time constants (eq. 8) and the weights (10). `synthesis` is a
/// `rotormix_gain_synthesis` value; `sample_time` (s) is used by DISCRETE only.
///
/// Errors: NULL_POINTER; INVALID_ARGUMENT (unknown synthesis); NON_FINITE_PARAMETER;
/// INVALID_INERTIA; INVALID_TIME_CONSTANT; and the core's synthesis errors (see
/// `rotormix_lqr_gain_continuous`).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rate_controller_init_lqr(
    controller: *mut RateController,
    inertia: *const f32,
    motor: *const MotorTimeConstants,
    weights: *const LqrWeights,
    synthesis: u32,
    sample_time: f32,
) -> Status {
    if inertia.is_null() || motor.is_null() || weights.is_null() {
        return Status::NullPointer;
    }
    init(controller, || {
        let j = vec3(read_array(inertia)?);
        let m = to_core_motor(read(motor)?)?;
        let w = to_core_weights(read(weights)?)?;
        let synthesis = match synthesis {
            0 => rc::GainSynthesis::Continuous,
            1 => rc::GainSynthesis::Discrete(sample_time),
            _ => return Err(Status::InvalidArgument),
        };
        Ok(rc::RateController::Lqr(rc::LqrRateController::new(j, &m, &w, synthesis).map_err(core_err)?))
    })
}

/// The LQR body-rate controller of eq. (12) with a given gain K_lqr and inertia J (3 values).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_INERTIA.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rate_controller_init_lqr_gain(
    controller: *mut RateController,
    inertia: *const f32,
    gain: *const LqrGain,
) -> Status {
    if inertia.is_null() || gain.is_null() {
        return Status::NullPointer;
    }
    init(controller, || {
        let c = rc::LqrRateController::from_gain(vec3(read_array(inertia)?), to_core_gain(read(gain)?));
        Ok(rc::RateController::Lqr(c.map_err(core_err)?))
    })
}

/// The proportional body-rate controller (the paper's cases (a), (b)): eta = J K_p (omega_des -
/// omega) + omega x J omega + J d(omega_des)/dt, with gains K_p (3 values, 1/s, > 0) and J (3
/// values, kg m^2).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_INERTIA; INVALID_GAIN.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rate_controller_init_proportional(
    controller: *mut RateController,
    inertia: *const f32,
    gains: *const f32,
) -> Status {
    if inertia.is_null() || gains.is_null() {
        return Status::NullPointer;
    }
    init(controller, || {
        let c = rc::ProportionalRateController::new(vec3(read_array(inertia)?), vec3(read_array(gains)?));
        Ok(rc::RateController::Proportional(c.map_err(core_err)?))
    })
}

/// The gain K_lqr of an LQR controller.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ARGUMENT (a proportional controller).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rate_controller_gain(
    controller: *const RateController,
    gain: *mut LqrGain,
) -> Status {
    run(|| {
        let c = get(controller)?;
        let o = out(gain)?;
        match c {
            rc::RateController::Lqr(c) => o.write(from_core_gain(c.gain())),
            rc::RateController::Proportional(_) => return Err(Status::InvalidArgument),
        }
        Ok(())
    })
}

/// The desired body torque (3 values, N m) of eq. (12) for the setpoint, the measured rates
/// (3 values, rad/s) and the estimated torque (3 values, N m; ignored by the proportional
/// controller but still required non-NULL).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rate_controller_torque(
    controller: *const RateController,
    setpoint: *const RateSetpoint,
    rate: *const f32,
    torque_estimate: *const f32,
    torque: *mut f32,
) -> Status {
    run(|| {
        let c = get(controller)?;
        let sp = read(setpoint)?;
        let (w, t) = (read_array::<3>(rate)?, read_array::<3>(torque_estimate)?);
        let o = out(torque)?;
        input_finite(&setpoint_values(sp))?;
        input_finite(&w)?;
        input_finite(&t)?;
        o.cast::<[f32; 3]>().write(arr3(&c.torque(&to_core_setpoint(sp), &vec3(w), &vec3(t))));
        Ok(())
    })
}

/// The rotor-thrust estimator of eq. (7) for sample time `sample_time` s, starting from `initial`
/// thrusts (4 values, N).
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_TIME_CONSTANT; INVALID_SAMPLE_TIME.
#[no_mangle]
pub unsafe extern "C" fn rotormix_torque_estimator_init(
    estimator: *mut TorqueEstimator,
    motor: *const MotorTimeConstants,
    sample_time: f32,
    initial: *const f32,
) -> Status {
    if motor.is_null() || initial.is_null() {
        return Status::NullPointer;
    }
    init(estimator, || {
        let m = to_core_motor(read(motor)?)?;
        rc::TorqueEstimator::new(&m, sample_time, read_array(initial)?).map_err(core_err)
    })
}

/// Restarts the estimate from 4 thrusts (N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_torque_estimator_reset(
    estimator: *mut TorqueEstimator,
    thrusts: *const f32,
) -> Status {
    run(|| {
        let e = get_mut(estimator)?;
        let f = read_array::<4>(thrusts)?;
        input_finite(&f)?;
        e.reset(f);
        Ok(())
    })
}

/// Advances the estimate by one sample time with the 4 thrusts (N) commanded for it (eq. 7).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT (the estimate is left unchanged).
#[no_mangle]
pub unsafe extern "C" fn rotormix_torque_estimator_step(
    estimator: *mut TorqueEstimator,
    commanded: *const f32,
) -> Status {
    run(|| {
        let e = get_mut(estimator)?;
        let f = read_array::<4>(commanded)?;
        input_finite(&f)?;
        e.step(&f);
        Ok(())
    })
}

/// The estimated thrusts (4 values, N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_torque_estimator_thrusts(
    estimator: *const TorqueEstimator,
    thrusts: *mut f32,
) -> Status {
    run(|| {
        let e = get(estimator)?;
        out(thrusts)?.cast::<[f32; 4]>().write(*e.thrusts());
        Ok(())
    })
}

/// The estimated body torque (3 values, N m) by eq. (1) from the estimated thrusts, with
/// kappa_i = kappa(f_i).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_torque_estimator_torque(
    estimator: *const TorqueEstimator,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    torque: *mut f32,
) -> Status {
    run(|| {
        let (e, a, s) = (get(estimator)?, get(airframe)?, get(rotors)?);
        out(torque)?.cast::<[f32; 3]>().write(arr3(&e.torque(a, s)));
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// The pipeline (sections II-V).
// ---------------------------------------------------------------------------------------------

/// Validates `config` and initializes `pipeline` with the torque estimate at hover thrust
/// (m g / 4 per rotor) and the safe commands at u_min. The objects inside `config` are copied.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (an object inside config); INVALID_ARGUMENT (unknown
/// saturation scheme); NON_FINITE_PARAMETER; INVALID_MASS; INVALID_INERTIA;
/// INVALID_TIME_CONSTANT; INVALID_SAMPLE_TIME; INVALID_ASSURED_YAW_TORQUE.
#[no_mangle]
pub unsafe extern "C" fn rotormix_pipeline_init(pipeline: *mut Pipeline, config: *const PipelineConfig) -> Status {
    let Ok(c) = read(config) else {
        return Status::NullPointer;
    };
    init(pipeline, || {
        let config = pl::PipelineConfig {
            mass: c.mass,
            inertia: vec3(c.inertia),
            airframe: *get(&c.airframe)?,
            rotors: *get(&c.rotors)?,
            motor: to_core_motor(&c.motor)?,
            sample_time: c.sample_time,
            controller: *get(&c.controller)?,
            mixer: *get(&c.mixer)?,
            saturation: to_core_saturation(&c.saturation)?,
        };
        pl::Pipeline::new(config).map_err(core_err)
    })
}

/// One control tick: rate controller (eq. 12) -> mixer (eq. 13) -> Algorithm 1 -> motor commands
/// u_i = u(f_i / gamma_i). Advances the torque estimator.
///
/// Fault behaviour: on non-finite inputs (or a non-finite result) it returns NON_FINITE_INPUT and
/// writes the safe commands (the last valid commands; u_min before the first valid tick) to
/// `output->commands`, zeroes the other output fields and leaves the estimator untouched. Motor
/// commands are always finite and inside [u_min, u_max].
///
/// Errors: NULL_POINTER (pipeline or output NULL: nothing written; input NULL: the safe commands
/// are written as for a fault); NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_pipeline_step(
    pipeline: *mut Pipeline,
    input: *const PipelineInput,
    output: *mut PipelineOutput,
) -> Status {
    run(|| {
        let p = get_mut(pipeline)?;
        let o = out(output)?;
        let (i, null_input) = match read(input) {
            Ok(i) => (*i, false),
            // A NaN input takes the core's fault path: the safe commands, the state untouched.
            Err(_) => (PipelineInput { collective_thrust: f32::NAN, ..PipelineInput::default() }, true),
        };
        let core_input = pl::PipelineInput {
            setpoint: to_core_setpoint(&i.setpoint),
            collective_thrust: i.collective_thrust,
            rate: vec3(i.rate),
        };
        match p.step(&core_input) {
            Ok(r) => {
                o.write(PipelineOutput {
                    commands: r.commands,
                    thrusts: r.thrusts,
                    desired: from_core_wrench(&r.desired),
                    achieved: from_core_wrench(&r.achieved),
                    stages: r.stages.0,
                    iterations: r.iterations,
                });
                Ok(())
            }
            Err(fault) => {
                o.write(PipelineOutput { commands: fault.commands, ..PipelineOutput::default() });
                Err(if null_input { Status::NullPointer } else { fault.error.into() })
            }
        }
    })
}

/// Restarts the torque estimate from 4 rotor thrusts (N), e.g. after the motors were off.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_pipeline_reset(pipeline: *mut Pipeline, thrusts: *const f32) -> Status {
    run(|| {
        let p = get_mut(pipeline)?;
        let f = read_array::<4>(thrusts)?;
        input_finite(&f)?;
        p.reset(f);
        Ok(())
    })
}

/// The torque estimator's current thrust estimates (4 values, N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_pipeline_estimated_thrusts(pipeline: *const Pipeline, thrusts: *mut f32) -> Status {
    run(|| {
        let p = get(pipeline)?;
        out(thrusts)?.cast::<[f32; 4]>().write(*p.estimator().thrusts());
        Ok(())
    })
}

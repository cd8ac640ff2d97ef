//! Body-rate controllers (eq. 12) and the torque estimator (eq. 7).

use super::lqr::{from_core_gain, to_core_gain, to_core_weights, LqrGain, LqrWeights};
use super::*;
use crate::rate_control as rc;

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

opaque!(RateController, rc::RateController<f32>, 0x524d_5241_5445_4305);
opaque!(TorqueEstimator, rc::TorqueEstimator<f32>, 0x524d_4553_5449_4d06);

pub(super) fn to_core_setpoint(sp: &RateSetpoint) -> rc::RateSetpoint<f32> {
    rc::RateSetpoint { rate: vec3(sp.rate), rate_derivative: vec3(sp.rate_derivative) }
}

pub(super) fn setpoint_values(sp: &RateSetpoint) -> [f32; 6] {
    [sp.rate[0], sp.rate[1], sp.rate[2], sp.rate_derivative[0], sp.rate_derivative[1], sp.rate_derivative[2]]
}

pub(super) fn to_core_motor(m: &MotorTimeConstants) -> Result<rc::MotorTimeConstants<f32>, Status> {
    rc::MotorTimeConstants::new(m.alpha_up, m.alpha_down).map_err(core_err)
}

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

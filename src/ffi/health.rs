//! Rotor health in flight: the recursive fitness estimator and sudden-loss detector
//! (`rotormix::health`, docs/multirotor.md "Rotor health in flight").

use super::multirotor::Multirotor;
use super::rate_control::{to_core_motor, MotorTimeConstants};
use super::*;
use crate::health as h;

/// The estimator's parameters (SI units). Fill with `rotormix_health_config_default`, then change
/// any field.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HealthConfig {
    /// Mass m, kg.
    pub mass: f32,
    /// Diagonal inertia J, kg m^2.
    pub inertia: [f32; 3],
    /// Motor time constants of eq. (7).
    pub motor: MotorTimeConstants,
    /// Sample time Ts, s (one step per sample).
    pub sample_time: f32,
    /// Time constant of the low-pass on both sides of the model, s.
    pub filter_time: f32,
    /// Gyro white-noise standard deviation per sample, rad/s.
    pub gyro_noise: f32,
    /// Accelerometer white-noise standard deviation per sample, m/s^2.
    pub acc_noise: f32,
    /// Model error of the torque rows as white noise per sample, N m.
    pub torque_floor: f32,
    /// Model error of the thrust row as white noise per sample, N.
    pub thrust_floor: f32,
    /// Random-walk intensity of gamma, 1/sqrt(s).
    pub random_walk: f32,
    /// The smallest sudden loss of fitness tested for (> 0).
    pub smallest_loss: f32,
    /// CUSUM alarm threshold, nats (> 0).
    pub alarm_threshold: f32,
    /// Below this estimated fitness a rotor should be treated as failed.
    pub failed_below: f32,
}

/// One sample for the estimator.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HealthInput {
    /// Gyro body rates at this tick, rad/s.
    pub rate: [f32; 3],
    /// Accelerometer specific force along body z, m/s^2 (used when `has_specific_force`).
    pub specific_force_z: f32,
    /// False: no accelerometer row (a uniform loss of all rotors is then not observable).
    pub has_specific_force: bool,
    /// Motor commands sent at this tick (held until the next one); entries >= N are ignored.
    pub commands: [f32; 12],
}

/// A detected sudden loss (`detected` false: none).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HealthDetection {
    /// True when a loss was detected.
    pub detected: bool,
    /// The rotor index (0 to N-1).
    pub rotor: u32,
    /// The tick of the alarm, counted from the last init or reset (tick 0).
    pub tick: u64,
    /// The alarm time, tick * Ts, s.
    pub time: f32,
    /// The fitness estimated at the alarm.
    pub gamma: f32,
}

/// The rotor-health estimator: per rotor a Kalman-filtered fitness gamma_i and a CUSUM loss
/// detector. Opaque storage: initialize with `rotormix_health_init`.
#[repr(C)]
pub struct HealthEstimator {
    _tag: u64,
    _data: [u64; 300],
}

opaque!(HealthEstimator, h::RotorHealthEstimator<f32>, 0x524d_4845_414c_5409);

pub(super) fn to_core_config(c: &HealthConfig) -> Result<h::HealthConfig<f32>, Status> {
    Ok(h::HealthConfig {
        mass: c.mass,
        inertia: vec3(c.inertia),
        motor: to_core_motor(&c.motor)?,
        sample_time: c.sample_time,
        filter_time: c.filter_time,
        gyro_noise: c.gyro_noise,
        acc_noise: c.acc_noise,
        torque_floor: c.torque_floor,
        thrust_floor: c.thrust_floor,
        random_walk: c.random_walk,
        smallest_loss: c.smallest_loss,
        alarm_threshold: c.alarm_threshold,
        failed_below: c.failed_below,
    })
}

fn from_core_config(c: &h::HealthConfig<f32>) -> HealthConfig {
    HealthConfig {
        mass: c.mass,
        inertia: arr3(&c.inertia),
        motor: MotorTimeConstants { alpha_up: c.motor.alpha_up, alpha_down: c.motor.alpha_down },
        sample_time: c.sample_time,
        filter_time: c.filter_time,
        gyro_noise: c.gyro_noise,
        acc_noise: c.acc_noise,
        torque_floor: c.torque_floor,
        thrust_floor: c.thrust_floor,
        random_walk: c.random_walk,
        smallest_loss: c.smallest_loss,
        alarm_threshold: c.alarm_threshold,
        failed_below: c.failed_below,
    }
}

pub(super) fn from_core_detection(d: Option<h::Detection<f32>>) -> HealthDetection {
    d.map_or(HealthDetection::default(), |d| HealthDetection {
        detected: true,
        rotor: d.rotor as u32,
        tick: d.tick,
        time: d.time,
        gamma: d.gamma,
    })
}

/// The default parameters for a vehicle of mass `mass` kg, inertia `inertia` (3 values, kg m^2),
/// motors `motor`, sampled every `sample_time` s with gyro and accelerometer noise `gyro_noise`
/// rad/s and `acc_noise` m/s^2 per sample (see `rotormix::health::HealthConfig::new`). Only
/// fills `config`; `rotormix_health_init` validates it.
///
/// Errors: NULL_POINTER; NON_FINITE_PARAMETER; INVALID_TIME_CONSTANT (motor).
#[no_mangle]
pub unsafe extern "C" fn rotormix_health_config_default(
    config: *mut HealthConfig,
    mass: f32,
    inertia: *const f32,
    motor: *const MotorTimeConstants,
    sample_time: f32,
    gyro_noise: f32,
    acc_noise: f32,
) -> Status {
    run(|| {
        let j = read_array::<3>(inertia)?;
        let m = to_core_motor(read(motor)?)?;
        let out_ptr = out(config)?;
        check_finite(&[mass, sample_time, gyro_noise, acc_noise, j[0], j[1], j[2]]).map_err(core_err)?;
        let c = h::HealthConfig::new(mass, vec3(j), m, sample_time, gyro_noise, acc_noise);
        out_ptr.write(from_core_config(&c));
        Ok(())
    })
}

/// An estimator for the rotors of `frame` (positions, signs, motor model; its fitness is the
/// starting estimate, its failed rotors start at 0).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (frame); NON_FINITE_PARAMETER; INVALID_MASS;
/// INVALID_INERTIA; INVALID_TIME_CONSTANT; INVALID_SAMPLE_TIME; INVALID_GAIN (a negative noise, a
/// non-positive smallest loss or threshold, failed_below outside [0, 1]).
#[no_mangle]
pub unsafe extern "C" fn rotormix_health_init(
    estimator: *mut HealthEstimator,
    frame: *const Multirotor,
    config: *const HealthConfig,
) -> Status {
    init(estimator, || {
        let c = to_core_config(read(config)?)?;
        h::RotorHealthEstimator::new(get(frame)?, c).map_err(core_err)
    })
}

/// Restarts from the estimates `gamma` (N values, clamped to [0, 1.1], a non-finite one becomes 1):
/// prior covariance, no history, no detection, tick 0.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_health_reset(estimator: *mut HealthEstimator, gamma: *const f32) -> Status {
    run(|| {
        let e = get_mut(estimator)?;
        let g = read_values::<12>(gamma, e.len())?;
        e.reset(&g);
        Ok(())
    })
}

/// One sample. `detection` receives the loss detected at this tick (`detected` false: none).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT (a non-finite rate, specific force or
/// command of rotors 0..N-1: the sample is skipped, the estimates are unchanged and nothing is
/// written).
#[no_mangle]
pub unsafe extern "C" fn rotormix_health_step(
    estimator: *mut HealthEstimator,
    input: *const HealthInput,
    detection: *mut HealthDetection,
) -> Status {
    run(|| {
        let e = get_mut(estimator)?;
        let i = read(input)?;
        let out_ptr = out(detection)?;
        let core = h::HealthInput {
            rate: vec3(i.rate),
            specific_force_z: i.has_specific_force.then_some(i.specific_force_z),
            commands: i.commands,
        };
        let d = e.step(&core).map_err(core_err)?;
        out_ptr.write(from_core_detection(d));
        Ok(())
    })
}

/// The fitness estimates gamma_i in [0, 1.1] into `gamma` (12 values; entries >= N are 0), their
/// variances into `variance` (12 values, may be NULL), and whether each rotor is below
/// failed_below into `failed` (12 values, may be NULL).
///
/// Errors: NULL_POINTER (estimator or gamma); NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_health_gamma(
    estimator: *const HealthEstimator,
    gamma: *mut f32,
    variance: *mut f32,
    failed: *mut bool,
) -> Status {
    run(|| {
        let e = get(estimator)?;
        out(gamma)?.cast::<[f32; 12]>().write(*e.gamma());
        if !variance.is_null() {
            variance.cast::<[f32; 12]>().write(e.variance());
        }
        if !failed.is_null() {
            failed.cast::<[bool; 12]>().write(core::array::from_fn(|i| e.failed(i)));
        }
        Ok(())
    })
}

/// The last detection since the init or reset (`detected` false: none).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_health_last_detection(
    estimator: *const HealthEstimator,
    detection: *mut HealthDetection,
) -> Status {
    run(|| {
        let e = get(estimator)?;
        out(detection)?.write(from_core_detection(e.detection()));
        Ok(())
    })
}

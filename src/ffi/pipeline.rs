//! The whole low-level controller (sections II-V) in one call per tick, and its allocation half
//! (desired wrench to motor commands) in one call per tick.

use super::airframe::{from_core_wrench, to_core_wrench};
use super::rate_control::to_core_setpoint;
use super::saturation::to_core_saturation;
use super::*;
use crate::pipeline as pl;

/// The whole low-level controller of sections II-V: rate controller, mixer, Algorithm 1, motor
/// commands, with its torque-estimator state. Opaque storage: initialize with
/// `rotormix_pipeline_init`.
#[repr(C)]
pub struct Pipeline {
    _tag: u64,
    _data: [u64; 207],
}

/// Control allocation in one call per tick: desired wrench -> thrust mixer (eq. 13) -> Algorithm 1
/// -> motor commands, for a flight stack with its own rate controller. Opaque storage: initialize
/// with `rotormix_allocator_init`.
#[repr(C)]
pub struct Allocator {
    _tag: u64,
    _data: [u64; 191],
}

/// What one allocation produced (`rotormix_allocate`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Allocation {
    /// Motor commands u_i in [u_min, u_max], finite.
    pub commands: [f32; 4],
    /// The rotor thrusts the commands are meant to produce, N.
    pub thrusts: [f32; 4],
    /// The wrench the thrusts achieve (kappa of the mix), N m and N.
    pub achieved: Wrench,
    /// What the saturation gave up: desired minus achieved wrench, N m and N.
    pub unallocated: Wrench,
    /// `ROTORMIX_STAGE_*` bits of the stages of Algorithm 1 that acted (0: the mix was feasible).
    pub stages: u8,
    /// Mixer iterations run.
    pub iterations: u8,
}

/// Everything a pipeline needs; `rotormix_pipeline_init` validates it.
#[repr(C)]
pub struct PipelineConfig {
    /// Vehicle mass m, kg.
    pub mass: f32,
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

opaque!(Pipeline, pl::Pipeline<f32>, 0x524d_5049_5045_4c07);
opaque!(Allocator, pl::Allocator<f32>, 0x524d_414c_4c4f_4308);

/// The core's tick input from the C fields: ω_des and ω̇_des, c_des (m/s²), the gyro rates (rad/s).
pub(super) fn to_core_input(setpoint: &RateSetpoint, collective_thrust: f32, rate: [f32; 3]) -> pl::PipelineInput<f32> {
    pl::PipelineInput { setpoint: to_core_setpoint(setpoint), collective_thrust, rate: vec3(rate) }
}

/// Validates `config` and initializes `pipeline` with the torque estimate at hover thrust
/// (m g / 4 per rotor) and the safe commands at u_min. The objects inside `config` are copied.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (an object inside config); INVALID_ARGUMENT (unknown
/// saturation scheme); NON_FINITE_PARAMETER; INVALID_MASS; INVALID_TIME_CONSTANT;
/// INVALID_SAMPLE_TIME; INVALID_ASSURED_YAW_TORQUE.
#[no_mangle]
pub unsafe extern "C" fn rotormix_pipeline_init(pipeline: *mut Pipeline, config: *const PipelineConfig) -> Status {
    let Ok(c) = read(config) else {
        return Status::NullPointer;
    };
    init(pipeline, || {
        let config = pl::PipelineConfig {
            mass: c.mass,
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
        let refused = PipelineInput { collective_thrust: f32::NAN, ..PipelineInput::default() };
        let (i, null_input) = read_or_refused(input, refused);
        match p.step(&to_core_input(&i.setpoint, i.collective_thrust, i.rate)) {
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

/// Initializes `allocator` from initialized objects (copied) and a saturation scheme.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (airframe, rotors or mixer); INVALID_ARGUMENT (unknown
/// saturation scheme); NON_FINITE_PARAMETER / INVALID_ASSURED_YAW_TORQUE (assured yaw torque NaN or
/// < 0).
#[no_mangle]
pub unsafe extern "C" fn rotormix_allocator_init(
    allocator: *mut Allocator,
    airframe: *const Airframe,
    rotors: *const RotorSet,
    mixer: *const Mixer,
    saturation: *const SaturationConfig,
) -> Status {
    if saturation.is_null() {
        return Status::NullPointer;
    }
    init(allocator, || {
        let s = to_core_saturation(read(saturation)?)?;
        Ok(pl::Allocator::new(*get(airframe)?, *get(rotors)?, *get(mixer)?, s))
    })
}

/// Allocates the desired wrench (body torque N m, collective thrust N) in one call: thrust mixer
/// (eq. 13), Algorithm 1 (section V), motor commands u_i = u(f_i / gamma_i). `allocation` gets the
/// commands, the thrusts, the achieved and the unallocated wrench and the stages that acted.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT (the desired wrench; nothing is written).
#[no_mangle]
pub unsafe extern "C" fn rotormix_allocate(
    allocator: *const Allocator,
    desired: *const Wrench,
    allocation: *mut Allocation,
) -> Status {
    run(|| {
        let (a, w) = (get(allocator)?, read(desired)?);
        let o = out(allocation)?;
        let r = a.allocate(&to_core_wrench(w)).map_err(core_err)?;
        o.write(Allocation {
            commands: r.commands,
            thrusts: r.thrusts,
            achieved: from_core_wrench(&r.achieved),
            unallocated: from_core_wrench(&r.unallocated),
            stages: r.stages.0,
            iterations: r.iterations,
        });
        Ok(())
    })
}

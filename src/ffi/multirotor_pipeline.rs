//! The low-level controller for N rotors in one call per tick: rate controller, torque estimate,
//! N-rotor allocation and, optionally, the rotor-health estimator in the loop
//! (`rotormix::pipeline::multirotor`, docs/multirotor.md).

use super::airframe::from_core_wrench;
use super::health::{from_core_detection, to_core_config, HealthConfig, HealthDetection};
use super::multirotor::{from_core_allocation, to_core_allocator, Multirotor, MultirotorAllocation};
use super::pipeline::to_core_input;
use super::*;
use crate::pipeline::multirotor as mp;

/// Everything an N-rotor pipeline needs; `rotormix_multirotor_pipeline_init` validates it.
#[repr(C)]
pub struct MultirotorPipelineConfig {
    /// Vehicle mass m, kg.
    pub mass: f32,
    /// The airframe (initialized object, copied): positions, signs, motor model, fitness, limits,
    /// failed rotors.
    pub frame: Multirotor,
    /// Mixer iterations (1 to ROTORMIX_MAX_ITERATIONS).
    pub iterations: u8,
    /// Active-set iteration budget of the prioritized saturation (1 to 255).
    pub budget: u8,
    /// True: the mix is clipped to the limits instead of the prioritized saturation.
    pub clipping: bool,
    /// Motor time constants for the torque estimate (eq. 7).
    pub motor: MotorTimeConstants,
    /// Control period, s.
    pub sample_time: f32,
    /// Body-rate controller (initialized object, copied).
    pub controller: RateController,
    /// True: run the rotor-health estimator with `health` and hand its estimates to the allocation.
    pub use_health: bool,
    /// The rotor-health estimator's parameters (read when `use_health`).
    pub health: HealthConfig,
}

/// One control tick's inputs.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MultirotorPipelineInput {
    /// omega_des and its derivative from the high-level controller, body frame.
    pub setpoint: RateSetpoint,
    /// Desired mass-normalized collective thrust c_des, m/s^2.
    pub collective_thrust: f32,
    /// Measured body rates (gyro), rad/s.
    pub rate: [f32; 3],
    /// Accelerometer specific force along body z, m/s^2 (read by the health estimator when
    /// `has_specific_force`).
    pub specific_force_z: f32,
    /// False: no accelerometer row for the health estimator.
    pub has_specific_force: bool,
}

/// One control tick's outputs.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MultirotorPipelineOutput {
    /// The allocation. On NON_FINITE_INPUT only `allocation.commands` (the safe commands: the last
    /// valid ones, u_min before the first valid tick) and `allocation.rotor_count` are set.
    pub allocation: MultirotorAllocation,
    /// The allocation's input: eta_des (N m) from the rate controller and m c_des (N) (0 on a
    /// fault).
    pub desired: Wrench,
    /// A sudden rotor loss the health estimator detected at this tick (`detected` false: none).
    pub detection: HealthDetection,
}

/// The low-level controller for 4 to 12 rotors. Opaque storage: initialize with
/// `rotormix_multirotor_pipeline_init`.
#[repr(C)]
pub struct MultirotorPipeline {
    _tag: u64,
    _data: [u64; 600],
}

opaque!(MultirotorPipeline, mp::MultirotorPipeline<f32>, 0x524d_4d50_4950_450a);

/// Validates `config` and initializes `pipeline`: the thrust estimate at the allocation of a hover,
/// the safe commands at u_min. The objects inside `config` are copied.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (an object inside config); NON_FINITE_PARAMETER;
/// INVALID_MASS; INVALID_TIME_CONSTANT; INVALID_SAMPLE_TIME; INVALID_ITERATIONS; and the health
/// estimator's errors (see `rotormix_health_init`) when `use_health`.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_pipeline_init(
    pipeline: *mut MultirotorPipeline,
    config: *const MultirotorPipelineConfig,
) -> Status {
    let Ok(c) = read(config) else {
        return Status::NullPointer;
    };
    init(pipeline, || {
        let allocator = to_core_allocator(c.iterations, c.budget)?;
        let config = mp::MultirotorPipelineConfig {
            mass: c.mass,
            frame: *get(&c.frame)?,
            allocator: if c.clipping { allocator.clipping() } else { allocator },
            motor: to_core_motor(&c.motor)?,
            sample_time: c.sample_time,
            controller: *get(&c.controller)?,
            health: if c.use_health { Some(to_core_config(&c.health)?) } else { None },
        };
        mp::MultirotorPipeline::new(config).map_err(core_err)
    })
}

/// One control tick: rate controller (eq. 12) -> N-rotor allocation -> motor commands, then the
/// health estimator (when configured), whose estimates of detected rotors go to the airframe.
///
/// Fault behaviour: on non-finite inputs (or a non-finite result) it returns NON_FINITE_INPUT, writes
/// the safe commands to `output->allocation.commands` and zeroes the other fields (but
/// `rotor_count` and `detection`); the thrust estimate is untouched. Motor commands are always
/// finite and inside [u_min, u_max].
///
/// Errors: NULL_POINTER (pipeline or output NULL: nothing written; input NULL: the safe commands
/// are written as for a fault); NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_pipeline_step(
    pipeline: *mut MultirotorPipeline,
    input: *const MultirotorPipelineInput,
    output: *mut MultirotorPipelineOutput,
) -> Status {
    run(|| {
        let p = get_mut(pipeline)?;
        let o = out(output)?;
        let refused = MultirotorPipelineInput { collective_thrust: f32::NAN, ..Default::default() };
        let (i, null_input) = read_or_refused(input, refused);
        let core_input = to_core_input(&i.setpoint, i.collective_thrust, i.rate);
        let n = p.frame().len();
        match p.step(&core_input, i.has_specific_force.then_some(i.specific_force_z)) {
            Ok(r) => {
                o.write(MultirotorPipelineOutput {
                    allocation: from_core_allocation(&r.allocation, n),
                    desired: from_core_wrench(&r.desired),
                    detection: from_core_detection(r.detection),
                });
                Ok(())
            }
            Err(fault) => {
                let allocation =
                    MultirotorAllocation { commands: fault.commands, rotor_count: n as u8, ..Default::default() };
                let detection = from_core_detection(fault.detection);
                o.write(MultirotorPipelineOutput { allocation, detection, ..Default::default() });
                Err(if null_input { Status::NullPointer } else { fault.error.into() })
            }
        }
    })
}

/// The fitness the allocation uses now, gamma_i (12 values; entries >= N are 0), and whether each
/// rotor is working (12 values, may be NULL; false for a failed rotor and entries >= N).
///
/// Errors: NULL_POINTER (pipeline or fitness); NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_pipeline_fitness(
    pipeline: *const MultirotorPipeline,
    fitness: *mut f32,
    working: *mut bool,
) -> Status {
    run(|| {
        let frame = get(pipeline)?.frame();
        out(fitness)?.cast::<[f32; 12]>().write(*frame.fitness());
        if !working.is_null() {
            working.cast::<[bool; 12]>().write(core::array::from_fn(|i| i < frame.len() && frame.working(i)));
        }
        Ok(())
    })
}

/// Marks rotor `rotor` (0 to N-1) failed or working again, by hand.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ROTOR.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_pipeline_set_failed(
    pipeline: *mut MultirotorPipeline,
    rotor: u32,
    failed: bool,
) -> Status {
    run(|| get_mut(pipeline)?.set_failed(rotor as usize, failed).map_err(core_err))
}

/// Sets rotor `rotor`'s fitness gamma in [0, 2] by hand.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ROTOR; NON_FINITE_PARAMETER; INVALID_FITNESS.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_pipeline_set_fitness(
    pipeline: *mut MultirotorPipeline,
    rotor: u32,
    fitness: f32,
) -> Status {
    run(|| get_mut(pipeline)?.set_fitness(rotor as usize, fitness).map_err(core_err))
}

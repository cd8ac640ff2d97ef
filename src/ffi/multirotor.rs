//! Multirotors of 4 to 12 rotors: the airframe with per-rotor limits, fitness and failure, and the
//! prioritized N-rotor allocation (`rotormix::multirotor`, docs/multirotor.md).

use super::airframe::{from_core_wrench, to_core_wrench, wrench_finite, Wrench};
use super::rotor::RotorModel;
use super::*;
use crate::multirotor as mr;

/// The most rotors of a multirotor airframe (per-rotor arrays hold this many values).
pub const MAX_ROTORS: u32 = 12;
const _: () = assert!(MAX_ROTORS as usize == mr::MAX_ROTORS);

/// The standard airframes (the `preset` argument of `rotormix_multirotor_init_preset`). Rotors are
/// numbered clockwise seen from above, starting with the first rotor clockwise from straight ahead;
/// drag-torque signs alternate +1, -1, ... from rotor 1 unless stated (docs/multirotor.md).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MultirotorPreset {
    /// The paper's quad X (eq. 1): rotors at 45, -45, -135, 135 degrees.
    QuadX = 0,
    /// Quad +: rotors at 0, -90, 180, 90 degrees.
    QuadPlus = 1,
    /// Hexa X: rotors at 30, -30, -90, -150, 150, 90 degrees.
    HexaX = 2,
    /// Hexa +: rotors at 0, -60, -120, 180, 120, 60 degrees.
    HexaPlus = 3,
    /// The hexa X positions with signs + + - - + - (PPNNPN).
    HexaPpnnpn = 4,
    /// Octo X: rotors at 22.5 - 45 k degrees.
    OctoX = 5,
    /// Coaxial X8: rotors 1-4 the quad X (upper), 5-8 under them with opposite signs.
    CoaxialX8 = 6,
}

/// Axis flags of `rotormix_multirotor_allocation` (`gave_way`, `unreachable`): roll torque.
pub const AXIS_ROLL: u8 = 1;
/// Pitch torque.
pub const AXIS_PITCH: u8 = 2;
/// Collective thrust.
pub const AXIS_COLLECTIVE_THRUST: u8 = 4;
/// Yaw torque.
pub const AXIS_YAW: u8 = 8;
const _: () = assert!(
    AXIS_ROLL == mr::Axes::ROLL
        && AXIS_PITCH == mr::Axes::PITCH
        && AXIS_COLLECTIVE_THRUST == mr::Axes::COLLECTIVE_THRUST
        && AXIS_YAW == mr::Axes::YAW
);

/// A multirotor airframe of 4 to 12 rotors of one motor model: per rotor its position, drag-torque
/// sign, thrust limits, fitness and failure flag. Opaque storage: initialize with
/// `rotormix_multirotor_init_preset` or `rotormix_multirotor_init`.
#[repr(C)]
pub struct Multirotor {
    _tag: u64,
    _data: [u64; 200],
}

opaque!(Multirotor, mr::Multirotor<f32>, 0x524d_4d55_4c54_4908);

/// What one N-rotor allocation produced. Per-rotor arrays hold `rotor_count` values; the rest are 0
/// (thrusts, kappa) or u_min (commands).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MultirotorAllocation {
    /// Rotor thrusts, N, each within its limits (0 for failed rotors).
    pub thrusts: [f32; 12],
    /// Motor commands in [u_min, u_max] (u_min for failed rotors), finite.
    pub commands: [f32; 12],
    /// The kappa_i used for the yaw row, m (eq. 5).
    pub kappa: [f32; 12],
    /// The allocated wrench (eqs. 1-2 for N rotors).
    pub allocated: Wrench,
    /// Desired minus allocated (for anti-windup).
    pub unallocated: Wrench,
    /// Axes (ROTORMIX_AXIS_* flags) whose desired value was not met.
    pub gave_way: u8,
    /// Axes the working rotors cannot reach independently of the higher-priority ones.
    pub unreachable: u8,
    /// Mixer iterations run.
    pub mixer_iterations: u8,
    /// Active-set iterations of the prioritized saturation (0 when the mix was within limits).
    pub saturation_iterations: u8,
    /// False when the active-set budget ran out (the thrusts are still within their limits).
    pub converged: bool,
    /// N, the number of rotors.
    pub rotor_count: u8,
}

/// One of the standard airframes with arm length `arm` m, every rotor of `model` with its thrust
/// limits, fitness 1, healthy.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (model); INVALID_ARGUMENT (unknown preset);
/// NON_FINITE_PARAMETER; INVALID_GEOMETRY (arm <= 0).
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_init_preset(
    frame: *mut Multirotor,
    preset: u32,
    arm: f32,
    model: *const RotorModel,
) -> Status {
    init(frame, || {
        let p = *mr::Preset::ALL.get(preset as usize).ok_or(Status::InvalidArgument)?;
        mr::Multirotor::preset(p, arm, *get(model)?).map_err(core_err)
    })
}

/// Any airframe of `rotor_count` (4 to 12) rotors: positions x_i, y_i (m, body frame relative to
/// the centre of mass) and drag-torque signs s_i (+1 or -1), `rotor_count` values each.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (model); INVALID_ROTOR (rotor_count); NON_FINITE_PARAMETER;
/// INVALID_GEOMETRY (a sign other than +1/-1, the four axes not independent, or hovering needs a
/// rotor at zero thrust).
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_init(
    frame: *mut Multirotor,
    rotor_count: u32,
    x: *const f32,
    y: *const f32,
    directions: *const f32,
    model: *const RotorModel,
) -> Status {
    init(frame, || {
        let n = rotor_count as usize;
        if !(mr::MIN_ROTORS..=mr::MAX_ROTORS).contains(&n) {
            return Err(Status::InvalidRotor);
        }
        let (x, y, s) = (read_values::<12>(x, n)?, read_values::<12>(y, n)?, read_values::<12>(directions, n)?);
        let positions: [[f32; 2]; 12] = core::array::from_fn(|i| [x[i], y[i]]);
        let (positions, s) = (positions.get(..n), s.get(..n));
        let (Some(positions), Some(s)) = (positions, s) else { return Err(Status::InvalidRotor) };
        mr::Multirotor::new(positions, s, *get(model)?).map_err(core_err)
    })
}

/// Marks rotor `rotor` (index 0 to N-1) failed (removed from the allocation, commanded u_min) or
/// working again.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ROTOR.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_set_failed(frame: *mut Multirotor, rotor: u32, failed: bool) -> Status {
    run(|| get_mut(frame)?.set_failed(rotor as usize, failed).map_err(core_err))
}

/// Sets rotor `rotor`'s fitness gamma in [0, 2] (0 removes it as a failure does).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ROTOR; NON_FINITE_PARAMETER; INVALID_FITNESS.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_set_fitness(frame: *mut Multirotor, rotor: u32, fitness: f32) -> Status {
    run(|| get_mut(frame)?.set_fitness(rotor as usize, fitness).map_err(core_err))
}

/// Narrows rotor `rotor`'s load-cell thrust limits to [f_min, f_max] N (within the model's).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ROTOR; NON_FINITE_PARAMETER; INVALID_THRUST_RANGE.
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_set_thrust_limits(
    frame: *mut Multirotor,
    rotor: u32,
    f_min: f32,
    f_max: f32,
) -> Status {
    run(|| get_mut(frame)?.set_thrust_limits(rotor as usize, f_min, f_max).map_err(core_err))
}

/// Allocates the desired wrench: the iterative mixer (`iterations`, 1 to ROTORMIX_MAX_ITERATIONS)
/// and the prioritized saturation (roll/pitch, then collective thrust, then yaw, then least thrust
/// spread) with at most `budget` (1 to 255) active-set iterations.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; INVALID_ITERATIONS; NON_FINITE_INPUT (nothing written).
#[no_mangle]
pub unsafe extern "C" fn rotormix_multirotor_allocate(
    frame: *const Multirotor,
    iterations: u8,
    budget: u8,
    desired: *const Wrench,
    allocation: *mut MultirotorAllocation,
) -> Status {
    run(|| {
        let f = get(frame)?;
        let w = read(desired)?;
        let out_ptr = out(allocation)?;
        let allocator = to_core_allocator(iterations, budget)?;
        wrench_finite(w)?;
        let a = allocator.allocate(f, &to_core_wrench(w)).map_err(core_err)?;
        out_ptr.write(from_core_allocation(&a, f.len()));
        Ok(())
    })
}

/// The allocator of `iterations` mixer iterations and an active-set `budget`.
pub(super) fn to_core_allocator(iterations: u8, budget: u8) -> Result<mr::MultirotorAllocator, Status> {
    mr::MultirotorAllocator::new(iterations).and_then(|a| a.with_budget(budget)).map_err(core_err)
}

/// The C form of an allocation on `n` rotors.
pub(super) fn from_core_allocation(a: &mr::MultirotorAllocation<f32>, n: usize) -> MultirotorAllocation {
    MultirotorAllocation {
        thrusts: a.thrusts,
        commands: a.commands,
        kappa: a.kappa,
        allocated: from_core_wrench(&a.allocated),
        unallocated: from_core_wrench(&a.unallocated),
        gave_way: a.gave_way.0,
        unreachable: a.unreachable.0,
        mixer_iterations: a.mixer_iterations,
        saturation_iterations: a.saturation_iterations,
        converged: a.converged,
        rotor_count: n as u8,
    }
}

//! The status code every C function returns, and its names.

use crate::Error;
use core::ffi::c_char;

/// The result of every `rotormix_` function (a fixed-width `uint32_t`). The values are stable: new
/// codes are only ever appended. `ROTORMIX_STATUS_OK` (0) is success; 1 to 20 map one-to-one onto
/// the core's `rotormix::Error`; 100 and above are raised by the C layer itself.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Success.
    Ok = 0,
    /// A configuration value is NaN or infinite.
    NonFiniteParameter = 1,
    /// The mass is not strictly positive (kg).
    InvalidMass = 2,
    /// An inertia is not strictly positive (kg m^2) or violates the triangle inequality.
    InvalidInertia = 3,
    /// A motor time constant alpha_up / alpha_down (eq. 7) is not strictly positive (s).
    InvalidTimeConstant = 4,
    /// The sample time is not strictly positive (s).
    InvalidSampleTime = 5,
    /// The motor command range is empty (u_min >= u_max).
    InvalidCommandRange = 6,
    /// The thrust polynomial f(u) (eq. 3) is not strictly increasing over [u_min, u_max].
    ThrustNotMonotonic = 7,
    /// The thrust range is empty or the thrust limits lie outside what the rotor produces.
    InvalidThrustRange = 8,
    /// The drag torque tau(u) (eq. 4) or kappa(f) (eq. 5) is not positive over the thrust range.
    InvalidDragTorque = 9,
    /// A rotor fitness factor gamma_i is not in (0, 2].
    InvalidFitness = 10,
    /// The rotor geometry cannot produce independent roll, pitch, yaw torque and collective thrust.
    InvalidGeometry = 11,
    /// An LQR weight is negative (Q) or not strictly positive (R) (eq. 10).
    InvalidWeights = 12,
    /// The mixer iteration count is 0 or above 16.
    InvalidIterations = 13,
    /// The assured yaw torque is negative (N m).
    InvalidAssuredYawTorque = 14,
    /// A proportional body-rate gain is not strictly positive (1/s).
    InvalidGain = 15,
    /// Too few (or degenerate) samples for a least-squares fit.
    NotEnoughSamples = 16,
    /// A matrix that must be invertible is singular.
    Singular = 17,
    /// The Riccati iteration did not converge to a stabilizing solution (eqs. 9-11).
    RiccatiNoConvergence = 18,
    /// A per-call input (rates, their derivatives, thrusts, commands, collective thrust) is NaN or
    /// infinite. `rotormix_pipeline_step` still writes the safe motor commands.
    NonFiniteInput = 19,
    /// A rotor count outside 4 to 12, or a rotor index not below the airframe's rotor count.
    InvalidRotor = 20,
    /// A pointer argument is NULL (C layer).
    NullPointer = 100,
    /// An enumeration or kind value is out of range, or the object is of the wrong kind (C layer).
    InvalidArgument = 101,
    /// An object was not initialized by its `_init` function, or its last `_init` failed (C layer).
    NotInitialized = 102,
}

impl From<Error> for Status {
    fn from(e: Error) -> Self {
        // Exhaustive on purpose: a new core error must be given a code here.
        match e {
            Error::NonFiniteParameter => Status::NonFiniteParameter,
            Error::InvalidMass => Status::InvalidMass,
            Error::InvalidInertia => Status::InvalidInertia,
            Error::InvalidTimeConstant => Status::InvalidTimeConstant,
            Error::InvalidSampleTime => Status::InvalidSampleTime,
            Error::InvalidCommandRange => Status::InvalidCommandRange,
            Error::ThrustNotMonotonic => Status::ThrustNotMonotonic,
            Error::InvalidThrustRange => Status::InvalidThrustRange,
            Error::InvalidDragTorque => Status::InvalidDragTorque,
            Error::InvalidFitness => Status::InvalidFitness,
            Error::InvalidGeometry => Status::InvalidGeometry,
            Error::InvalidWeights => Status::InvalidWeights,
            Error::InvalidIterations => Status::InvalidIterations,
            Error::InvalidAssuredYawTorque => Status::InvalidAssuredYawTorque,
            Error::InvalidGain => Status::InvalidGain,
            Error::NotEnoughSamples => Status::NotEnoughSamples,
            Error::Singular => Status::Singular,
            Error::RiccatiNoConvergence => Status::RiccatiNoConvergence,
            Error::NonFiniteInput => Status::NonFiniteInput,
            Error::InvalidRotor => Status::InvalidRotor,
        }
    }
}

/// All core errors, in code order (used by the tests).
#[cfg(test)]
pub(crate) const CORE_ERRORS: [Error; 20] = [
    Error::NonFiniteParameter,
    Error::InvalidMass,
    Error::InvalidInertia,
    Error::InvalidTimeConstant,
    Error::InvalidSampleTime,
    Error::InvalidCommandRange,
    Error::ThrustNotMonotonic,
    Error::InvalidThrustRange,
    Error::InvalidDragTorque,
    Error::InvalidFitness,
    Error::InvalidGeometry,
    Error::InvalidWeights,
    Error::InvalidIterations,
    Error::InvalidAssuredYawTorque,
    Error::InvalidGain,
    Error::NotEnoughSamples,
    Error::Singular,
    Error::RiccatiNoConvergence,
    Error::NonFiniteInput,
    Error::InvalidRotor,
];

/// Copies `s` and appends a NUL, at compile time (`N` must be `s.len() + 1`; `s` has no NUL).
const fn nul_terminated<const N: usize>(s: &str) -> [u8; N] {
    let bytes = s.as_bytes();
    assert!(bytes.len() + 1 == N);
    let mut out = [0u8; N];
    let mut i = 0;
    while i < bytes.len() {
        assert!(bytes[i] != 0);
        out[i] = bytes[i];
        i += 1;
    }
    out
}

/// The core's `Error::describe` text of `$e`, NUL-terminated, as a `*const c_char` (static).
macro_rules! describe_c {
    ($e:expr) => {{
        const S: &str = $e.describe();
        const B: [u8; S.len() + 1] = nul_terminated(S);
        B.as_ptr().cast::<c_char>()
    }};
}

/// The C name (`"ROTORMIX_STATUS_..."`) of a status code, as a static NUL-terminated string.
/// Never NULL: unknown codes give `"ROTORMIX_STATUS_UNKNOWN"`. Takes the code as `uint32_t` so that
/// any value read from a log can be named.
#[no_mangle]
pub extern "C" fn rotormix_status_name(status: u32) -> *const c_char {
    let s: &'static core::ffi::CStr = match status {
        0 => c"ROTORMIX_STATUS_OK",
        1 => c"ROTORMIX_STATUS_NON_FINITE_PARAMETER",
        2 => c"ROTORMIX_STATUS_INVALID_MASS",
        3 => c"ROTORMIX_STATUS_INVALID_INERTIA",
        4 => c"ROTORMIX_STATUS_INVALID_TIME_CONSTANT",
        5 => c"ROTORMIX_STATUS_INVALID_SAMPLE_TIME",
        6 => c"ROTORMIX_STATUS_INVALID_COMMAND_RANGE",
        7 => c"ROTORMIX_STATUS_THRUST_NOT_MONOTONIC",
        8 => c"ROTORMIX_STATUS_INVALID_THRUST_RANGE",
        9 => c"ROTORMIX_STATUS_INVALID_DRAG_TORQUE",
        10 => c"ROTORMIX_STATUS_INVALID_FITNESS",
        11 => c"ROTORMIX_STATUS_INVALID_GEOMETRY",
        12 => c"ROTORMIX_STATUS_INVALID_WEIGHTS",
        13 => c"ROTORMIX_STATUS_INVALID_ITERATIONS",
        14 => c"ROTORMIX_STATUS_INVALID_ASSURED_YAW_TORQUE",
        15 => c"ROTORMIX_STATUS_INVALID_GAIN",
        16 => c"ROTORMIX_STATUS_NOT_ENOUGH_SAMPLES",
        17 => c"ROTORMIX_STATUS_SINGULAR",
        18 => c"ROTORMIX_STATUS_RICCATI_NO_CONVERGENCE",
        19 => c"ROTORMIX_STATUS_NON_FINITE_INPUT",
        20 => c"ROTORMIX_STATUS_INVALID_ROTOR",
        100 => c"ROTORMIX_STATUS_NULL_POINTER",
        101 => c"ROTORMIX_STATUS_INVALID_ARGUMENT",
        102 => c"ROTORMIX_STATUS_NOT_INITIALIZED",
        _ => c"ROTORMIX_STATUS_UNKNOWN",
    };
    s.as_ptr()
}

/// A one-line explanation of a status code, for a flight log, as a static NUL-terminated string
/// (codes 1 to 20 use the core's `Error::describe` text). Never NULL: unknown codes give
/// `"unknown status code"`.
#[no_mangle]
pub extern "C" fn rotormix_status_describe(status: u32) -> *const c_char {
    match status {
        0 => c"success".as_ptr(),
        1 => describe_c!(Error::NonFiniteParameter),
        2 => describe_c!(Error::InvalidMass),
        3 => describe_c!(Error::InvalidInertia),
        4 => describe_c!(Error::InvalidTimeConstant),
        5 => describe_c!(Error::InvalidSampleTime),
        6 => describe_c!(Error::InvalidCommandRange),
        7 => describe_c!(Error::ThrustNotMonotonic),
        8 => describe_c!(Error::InvalidThrustRange),
        9 => describe_c!(Error::InvalidDragTorque),
        10 => describe_c!(Error::InvalidFitness),
        11 => describe_c!(Error::InvalidGeometry),
        12 => describe_c!(Error::InvalidWeights),
        13 => describe_c!(Error::InvalidIterations),
        14 => describe_c!(Error::InvalidAssuredYawTorque),
        15 => describe_c!(Error::InvalidGain),
        16 => describe_c!(Error::NotEnoughSamples),
        17 => describe_c!(Error::Singular),
        18 => describe_c!(Error::RiccatiNoConvergence),
        19 => describe_c!(Error::NonFiniteInput),
        20 => describe_c!(Error::InvalidRotor),
        100 => c"a pointer argument is NULL".as_ptr(),
        101 => c"an enumeration or kind value is out of range, or the object is of the wrong kind".as_ptr(),
        102 => c"the object was not initialized by its _init function (or its last _init failed)".as_ptr(),
        _ => c"unknown status code".as_ptr(),
    }
}

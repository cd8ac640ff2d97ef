//! The one error type of the core. Every constructor validates its parameters and returns one of
//! these; every per-tick call that meets a non-finite input returns [`Error::NonFiniteInput`].
//! Each variant maps one-to-one onto a stable status code of the C ABI.

use core::fmt;

/// Why a model, a configuration or a computation was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is NaN or ±∞.
    NonFiniteParameter,
    /// The mass is not strictly positive.
    InvalidMass,
    /// An inertia is not strictly positive (kg m²), or violates the triangle inequality of a rigid body.
    InvalidInertia,
    /// A motor time constant α_up or α_down (eq. 7) is not strictly positive (s).
    InvalidTimeConstant,
    /// The controller sample time is not strictly positive (s).
    InvalidSampleTime,
    /// The motor command range is empty (`u_min >= u_max`).
    InvalidCommandRange,
    /// The thrust polynomial (eq. 3) is not strictly increasing over `[u_min, u_max]`.
    ThrustNotMonotonic,
    /// The thrust polynomial gives no positive thrust range, or requested thrust limits lie outside
    /// what the rotor can produce, or `f_min >= f_max`.
    InvalidThrustRange,
    /// The drag torque (eq. 4) or κ (eq. 5) is not positive and finite over the thrust range.
    InvalidDragTorque,
    /// A rotor fitness factor γ_i is not in (0, 2].
    InvalidFitness,
    /// The rotor geometry cannot produce independent roll, pitch, yaw and collective thrust.
    InvalidGeometry,
    /// An LQR weight is negative (Q) or not strictly positive (R).
    InvalidWeights,
    /// The mixer iteration count is 0 or above [`crate::mixer::MAX_ITERATIONS`].
    InvalidIterations,
    /// The assured yaw torque η_z,assured is negative (N m).
    InvalidAssuredYawTorque,
    /// A proportional body-rate gain is not strictly positive (1/s).
    InvalidGain,
    /// Too few (or degenerate) samples for a least-squares fit.
    NotEnoughSamples,
    /// A matrix that must be invertible is singular.
    Singular,
    /// The Riccati iteration did not converge to a stabilizing solution.
    RiccatiNoConvergence,
    /// A per-tick input (rates, their derivatives, collective thrust) is NaN or ±∞.
    NonFiniteInput,
    /// A rotor count outside 4 to [`crate::multirotor::MAX_ROTORS`], or a rotor index not below
    /// the airframe's rotor count.
    InvalidRotor,
}

impl Error {
    /// A one-line explanation, in words a flight-control engineer reads in a log.
    pub const fn describe(self) -> &'static str {
        match self {
            Error::NonFiniteParameter => "a configuration value is NaN or infinite",
            Error::InvalidMass => "mass must be strictly positive (kg)",
            Error::InvalidInertia => "inertia must be strictly positive (kg m^2) and satisfy the triangle inequality",
            Error::InvalidTimeConstant => "motor time constants alpha_up and alpha_down must be strictly positive (s)",
            Error::InvalidSampleTime => "sample time must be strictly positive (s)",
            Error::InvalidCommandRange => "motor command range is empty (u_min >= u_max)",
            Error::ThrustNotMonotonic => {
                "thrust polynomial f(u) (eq. 3) is not strictly increasing over [u_min, u_max]"
            }
            Error::InvalidThrustRange => {
                "thrust range is empty, or the thrust limits lie outside what the rotor produces"
            }
            Error::InvalidDragTorque => {
                "drag torque tau(u) (eq. 4) / kappa(f) (eq. 5) is not positive over the thrust range"
            }
            Error::InvalidFitness => "rotor fitness factors gamma_i must lie in (0, 2]",
            Error::InvalidGeometry => {
                "rotor geometry cannot produce independent roll, pitch, yaw torque and collective thrust"
            }
            Error::InvalidWeights => "LQR weights: Q must be >= 0 and R > 0",
            Error::InvalidIterations => "mixer iteration count must be between 1 and 16",
            Error::InvalidAssuredYawTorque => "assured yaw torque must be >= 0 (N m)",
            Error::InvalidGain => "proportional body-rate gains must be strictly positive (1/s)",
            Error::NotEnoughSamples => "too few distinct samples for the least-squares fit",
            Error::Singular => "a matrix that must be invertible is singular",
            Error::RiccatiNoConvergence => "the Riccati iteration did not converge to a stabilizing solution",
            Error::NonFiniteInput => "an input is NaN or infinite",
            Error::InvalidRotor => "rotor count must be 4 to 12 and a rotor index below the rotor count",
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}

/// Returns `Err(Error::NonFiniteParameter)` unless every value is finite.
pub(crate) fn check_finite<T: crate::Real>(values: &[T]) -> Result<(), Error> {
    if crate::scalar::all_finite(values) {
        Ok(())
    } else {
        Err(Error::NonFiniteParameter)
    }
}

//! The reference vehicle of the paper's section VI-A, as far as the paper gives it, completed with
//! documented choices, so that examples, tests, benchmarks and the simulator share one vehicle.
//!
//! From the paper: mass 503 g, AR.Drone 2.0 motors with α_up = 11 ms and α_down = 27 ms, a κ(f) that
//! varies about 10 % over the command range `[-1, 1]` (Fig. 4), hover thrust ≈ 1.25 N per rotor,
//! and the Fig. 9 thrust limits 0.8 N and 1.6 N with η_z,assured = 0.01 N m.
//!
//! Our choices (the paper does not list them): arm length 0.17 m; inertia diag(2.5, 2.5, 4.0)·10⁻³
//! kg m²; thrust map f(u) = 0.5 u² + 1.1 u + 1.2 N (0.6 N at u = −1, 2.8 N at u = +1: thrust to
//! weight 2.3, hover at u ≈ 0.03); drag torque τ(u) = 0.00903 u² + 0.01929 u + 0.01956 N m, so that
//! κ rises from 0.0155 m to 0.0171 m (10 %) over the range.

use crate::airframe::Airframe;
use crate::error::Error;
use crate::lqr::LqrWeights;
use crate::mixer::{IterativeMixer, MixerKind};
use crate::pipeline::PipelineConfig;
use crate::rate_control::{GainSynthesis, LqrRateController, MotorTimeConstants, RateController};
use crate::rotor::{DragTorqueMap, Quadratic, RotorModel, RotorSet};
use crate::saturation::Saturation;
use crate::Real;
use nalgebra::Vector3;

/// A quadrotor's physical parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle<T: Real> {
    /// Mass, kg.
    pub mass: T,
    /// Diagonal inertia, kg m².
    pub inertia: Vector3<T>,
    /// Geometry.
    pub airframe: Airframe<T>,
    /// Rotors.
    pub rotors: RotorSet<T>,
    /// Motor time constants.
    pub motor: MotorTimeConstants<T>,
}

impl<T: Real> Vehicle<T> {
    /// Thrust per rotor in hover, m g / 4, N.
    pub fn hover_thrust_per_rotor(&self) -> T {
        self.mass * T::lit(crate::GRAVITY / 4.0)
    }
}

/// The motor model of the reference vehicle (see the module documentation).
pub fn paper_rotor_model<T: Real>() -> Result<RotorModel<T>, Error> {
    RotorModel::new(
        Quadratic::new(T::lit(0.5), T::lit(1.1), T::lit(1.2)),
        DragTorqueMap::Polynomial(Quadratic::new(T::lit(0.00903), T::lit(0.01929), T::lit(0.01956))),
        T::lit(-1.0),
        T::lit(1.0),
    )
}

/// The reference vehicle with identical rotors (γ_i = 1) and the full thrust range.
pub fn paper_quadrotor<T: Real>() -> Result<Vehicle<T>, Error> {
    Ok(Vehicle {
        mass: T::lit(0.503),
        inertia: Vector3::new(T::lit(2.5e-3), T::lit(2.5e-3), T::lit(4.0e-3)),
        airframe: Airframe::quad_x(T::lit(0.17))?,
        rotors: RotorSet::uniform(paper_rotor_model()?),
        motor: MotorTimeConstants::new(T::lit(0.011), T::lit(0.027))?,
    })
}

/// LQR weights for the reference vehicle: a rate weight giving a proportional-equivalent gain
/// k_ω/J of about 20 1/s on roll and pitch and 10 1/s on yaw (the paper's "high gain" (b) class),
/// a small torque weight, and R = I as in the paper.
pub fn paper_lqr_weights<T: Real>() -> LqrWeights<T> {
    let j = [2.5e-3, 2.5e-3, 4.0e-3];
    let kp = [20.0, 20.0, 10.0];
    let q = |i: usize| T::lit((j[i] * kp[i]) * (j[i] * kp[i]));
    LqrWeights {
        q_rate: Vector3::new(q(0), q(1), q(2)),
        q_torque: Vector3::new(T::lit(1e-6), T::lit(1e-6), T::lit(1e-6)),
        r: Vector3::new(T::one(), T::one(), T::one()),
    }
}

/// A full pipeline configuration for the reference vehicle: LQR rate controller (continuous
/// synthesis), iterative mixer with 3 iterations, Algorithm 1 with η_z,assured = 0.01 N m.
pub fn paper_pipeline_config<T: Real>(sample_time: f64) -> Result<PipelineConfig<T>, Error> {
    let v = paper_quadrotor::<T>()?;
    let controller = LqrRateController::new(v.inertia, &v.motor, &paper_lqr_weights(), GainSynthesis::Continuous)?;
    Ok(PipelineConfig {
        mass: v.mass,
        airframe: v.airframe,
        rotors: v.rotors,
        motor: v.motor,
        sample_time: T::lit(sample_time),
        controller: RateController::Lqr(controller),
        mixer: MixerKind::Iterative(IterativeMixer::default()),
        saturation: Saturation::prioritizing(T::lit(0.01))?,
    })
}

//! Body-rate control (section III): the LQR body-rate controller of eq. (12) with its torque
//! estimator, and the proportional controller the paper compares it with (its cases (a) and (b)).
//!
//! Units: body rates ω in rad/s, angular accelerations in rad/s², torques η in N m, inertia J in
//! kg m² (diagonal, body axes), time constants in s. Body frame x forward, y left, z up.

use crate::airframe::Airframe;
use crate::error::{check_finite, Error};
use crate::lqr::{body_rate_gain_continuous, body_rate_gain_discrete, LqrWeights};
use crate::rotor::{RotorSet, ROTORS};
use crate::Real;
use nalgebra::{SMatrix, Vector3, Vector6};

/// The first-order rotor-thrust time constants of eq. (7): α_up when the thrust rises, α_down when
/// it falls (s). The paper's AR.Drone motors: 11 ms and 27 ms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorTimeConstants<T> {
    /// α_up, s.
    pub alpha_up: T,
    /// α_down, s.
    pub alpha_down: T,
}

impl<T: Real> MotorTimeConstants<T> {
    /// Validated time constants ([`Error::InvalidTimeConstant`] unless both are > 0).
    pub fn new(alpha_up: T, alpha_down: T) -> Result<Self, Error> {
        check_finite(&[alpha_up, alpha_down])?;
        if alpha_up <= T::zero() || alpha_down <= T::zero() {
            return Err(Error::InvalidTimeConstant);
        }
        Ok(Self { alpha_up, alpha_down })
    }

    /// The symmetric approximation α = (α_up + α_down)/2 used for the controller design (eq. 8).
    pub fn mean(&self) -> T {
        (self.alpha_up + self.alpha_down) * T::lit(0.5)
    }

    /// The time constant of eq. (7) for a thrust `f` moving towards `f_des` (N): α_up while it
    /// rises (f_des ≥ f), else α_down, s.
    #[inline(always)]
    pub fn alpha(&self, f: T, f_des: T) -> T {
        if f_des >= f {
            self.alpha_up
        } else {
            self.alpha_down
        }
    }

    /// The thrust rate ḟ = (f_des − f) / α of eq. (7), N/s.
    #[inline(always)]
    pub fn thrust_rate(&self, f: T, f_des: T) -> T {
        (f_des - f) / self.alpha(f, f_des)
    }

    /// Eq. (7) solved over a command held for `dt` s ([`LagDecay::relax`]).
    #[inline(always)]
    pub fn decay(&self, dt: T) -> LagDecay<T> {
        LagDecay { up: (-dt / self.alpha_up).exp(), down: (-dt / self.alpha_down).exp() }
    }
}

/// The exact solution of eq. (7) over one interval of `dt` s with the desired thrust held: the decay
/// factors e^{−dt/α_up} and e^{−dt/α_down} ([`MotorTimeConstants::decay`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LagDecay<T> {
    up: T,
    down: T,
}

impl<T: Real> LagDecay<T> {
    /// The thrust after the interval, N: f_des + (f − f_des) e^{−dt/α}, with α = α_up if
    /// f_des ≥ f else α_down (exact: within the interval f approaches f_des monotonically, so α
    /// does not switch).
    #[inline(always)]
    pub fn relax(&self, f: T, f_des: T) -> T {
        let decay = if f_des >= f { self.up } else { self.down };
        f_des + (f - f_des) * decay
    }
}

/// Checks a diagonal inertia: every entry > 0 and the rigid-body triangle inequality
/// (J_a ≤ J_b + J_c for every axis).
pub fn validate_inertia<T: Real>(inertia: &Vector3<T>) -> Result<(), Error> {
    check_finite(inertia.as_slice())?;
    let (a, b, c) = (inertia.x, inertia.y, inertia.z);
    if a <= T::zero() || b <= T::zero() || c <= T::zero() {
        return Err(Error::InvalidInertia);
    }
    let slack = T::lit(1.0 + 1e-6);
    if a > (b + c) * slack || b > (a + c) * slack || c > (a + b) * slack {
        return Err(Error::InvalidInertia);
    }
    Ok(())
}

/// Estimates the rotor thrusts with the asymmetric first-order model of eq. (7), discretized exactly
/// for commands held over one sample time, and from them the body torque η̂ by eq. (1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueEstimator<T> {
    thrusts: [T; ROTORS],
    decay: LagDecay<T>,
}

impl<T: Real> TorqueEstimator<T> {
    /// An estimator for sample time `ts` s, starting from `initial` thrusts (N).
    pub fn new(motor: &MotorTimeConstants<T>, ts: T, initial: [T; ROTORS]) -> Result<Self, Error> {
        check_finite(&[ts])?;
        check_finite(&initial)?;
        if ts <= T::zero() {
            return Err(Error::InvalidSampleTime);
        }
        Ok(Self { thrusts: initial, decay: motor.decay(ts) })
    }

    /// Restarts the estimate from the given thrusts (N).
    pub fn reset(&mut self, thrusts: [T; ROTORS]) {
        self.thrusts = thrusts;
    }

    /// The estimated thrusts f̂_i, N.
    pub fn thrusts(&self) -> &[T; ROTORS] {
        &self.thrusts
    }

    /// Advances the estimate by one sample time with the thrusts commanded for it (N), by the
    /// exact step of eq. (7) ([`LagDecay::relax`]).
    #[inline(always)]
    pub fn step(&mut self, commanded: &[T; ROTORS]) {
        for (f, &c) in self.thrusts.iter_mut().zip(commanded.iter()) {
            *f = self.decay.relax(*f, c);
        }
    }

    /// η̂ from the estimated thrusts by eq. (1), with κ_i = κ(f̂_i) (N m).
    #[inline(always)]
    pub fn torque(&self, frame: &Airframe<T>, rotors: &RotorSet<T>) -> Vector3<T> {
        frame.wrench(&self.thrusts, &rotors.kappa(&self.thrusts)).torque
    }
}

/// The desired body rates and their derivative, from the high-level controller (body frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateSetpoint<T: Real> {
    /// ω_des, rad/s.
    pub rate: Vector3<T>,
    /// ω̇_des, rad/s² (feed-forward; zero when the high level gives none).
    pub rate_derivative: Vector3<T>,
}

/// ω × Jω for a diagonal inertia J (N m).
#[inline(always)]
fn gyroscopic<T: Real>(inertia: &Vector3<T>, w: &Vector3<T>) -> Vector3<T> {
    w.cross(&inertia.component_mul(w))
}

/// How the LQR gain of eqs. (9)–(11) is synthesized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GainSynthesis<T> {
    /// Continuous-time algebraic Riccati equation, as in the paper.
    Continuous,
    /// Discrete-time Riccati equation of the system (9) sampled with zero-order hold at this
    /// sample time (s), for a controller running at a fixed rate.
    Discrete(T),
}

/// The LQR body-rate controller of eq. (12):
/// η_des = K_lqr [ω_des − ω̂; η_ref − η̂] + ω̂ × Jω̂ + J ω̇_des, η_ref = ω_des × Jω_des + J ω̇_des.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrRateController<T: Real> {
    gain: SMatrix<T, 3, 6>,
    inertia: Vector3<T>,
}

impl<T: Real> LqrRateController<T> {
    /// Synthesizes K_lqr from J (diagonal, kg m²), the motor time constants (α = their mean, eq. 8)
    /// and the weights of the cost (10).
    pub fn new(
        inertia: Vector3<T>,
        motor: &MotorTimeConstants<T>,
        weights: &LqrWeights<T>,
        synthesis: GainSynthesis<T>,
    ) -> Result<Self, Error> {
        validate_inertia(&inertia)?;
        let gain = match synthesis {
            GainSynthesis::Continuous => body_rate_gain_continuous(&inertia, motor.mean(), weights)?,
            GainSynthesis::Discrete(ts) => body_rate_gain_discrete(&inertia, motor.mean(), weights, ts)?,
        };
        Self::from_gain(inertia, gain)
    }

    /// A controller with a given gain matrix K_lqr (3×6, columns ω then η).
    pub fn from_gain(inertia: Vector3<T>, gain: SMatrix<T, 3, 6>) -> Result<Self, Error> {
        validate_inertia(&inertia)?;
        check_finite(gain.as_slice())?;
        Ok(Self { gain, inertia })
    }

    /// K_lqr (eq. 11).
    pub fn gain(&self) -> &SMatrix<T, 3, 6> {
        &self.gain
    }

    /// The desired body torque η_des of eq. (12), N m, given the rate estimate ω̂ (rad/s) and the
    /// torque estimate η̂ (N m).
    #[inline(always)]
    pub fn torque(&self, sp: &RateSetpoint<T>, rate: &Vector3<T>, torque: &Vector3<T>) -> Vector3<T> {
        let feed_forward = self.inertia.component_mul(&sp.rate_derivative);
        let torque_ref = gyroscopic(&self.inertia, &sp.rate) + feed_forward;
        let e_w = sp.rate - rate;
        let e_t = torque_ref - torque;
        let err = Vector6::new(e_w.x, e_w.y, e_w.z, e_t.x, e_t.y, e_t.z);
        self.gain * err + gyroscopic(&self.inertia, rate) + feed_forward
    }
}

/// The proportional body-rate controller of the paper's refs. \[3\], \[4\] (its cases (a) and (b)):
/// η_des = J (K_p (ω_des − ω̂)) + ω̂ × Jω̂ + J ω̇_des, with diagonal K_p in 1/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProportionalRateController<T: Real> {
    gains: Vector3<T>,
    inertia: Vector3<T>,
}

impl<T: Real> ProportionalRateController<T> {
    /// Gains K_p (1/s, each > 0, [`Error::InvalidGain`]) and J (kg m²).
    pub fn new(inertia: Vector3<T>, gains: Vector3<T>) -> Result<Self, Error> {
        validate_inertia(&inertia)?;
        check_finite(gains.as_slice())?;
        if gains.iter().any(|&k| k <= T::zero()) {
            return Err(Error::InvalidGain);
        }
        Ok(Self { gains, inertia })
    }

    /// K_p, 1/s.
    pub fn gains(&self) -> &Vector3<T> {
        &self.gains
    }

    /// The desired body torque, N m.
    #[inline(always)]
    pub fn torque(&self, sp: &RateSetpoint<T>, rate: &Vector3<T>) -> Vector3<T> {
        let err = (sp.rate - rate).component_mul(&self.gains);
        self.inertia.component_mul(&(err + sp.rate_derivative)) + gyroscopic(&self.inertia, rate)
    }
}

/// Either body-rate controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RateController<T: Real> {
    /// The LQR controller of eq. (12).
    Lqr(LqrRateController<T>),
    /// The proportional controller.
    Proportional(ProportionalRateController<T>),
}

impl<T: Real> RateController<T> {
    /// The desired body torque (N m) for the setpoint, the measured rates ω̂ (rad/s) and the
    /// estimated torque η̂ (N m; the proportional controller ignores it).
    #[inline(always)]
    pub fn torque(&self, sp: &RateSetpoint<T>, rate: &Vector3<T>, torque: &Vector3<T>) -> Vector3<T> {
        match self {
            RateController::Lqr(c) => c.torque(sp, rate, torque),
            RateController::Proportional(c) => c.torque(sp, rate),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn motor() -> MotorTimeConstants<f64> {
        MotorTimeConstants::new(0.011, 0.027).unwrap()
    }

    #[test]
    fn estimator_step_responses_match_first_order_analytics() {
        let ts = 0.001;
        let mut up = TorqueEstimator::new(&motor(), ts, [1.0; 4]).unwrap();
        let mut down = up;
        for k in 1..=60 {
            up.step(&[2.0; 4]);
            down.step(&[0.0; 4]);
            let t = k as f64 * ts;
            assert_relative_eq!(up.thrusts()[0], 2.0 - (-t / 0.011).exp(), epsilon = 1e-12);
            assert_relative_eq!(down.thrusts()[2], (-t / 0.027).exp(), epsilon = 1e-12);
        }
        // Time constant read off the response: 63.2 % after alpha.
        let mut e = TorqueEstimator::new(&motor(), 1e-4, [0.0; 4]).unwrap();
        for _ in 0..110 {
            e.step(&[1.0; 4]);
        }
        assert_relative_eq!(e.thrusts()[1], 1.0 - (-1.0_f64).exp(), epsilon = 1e-9);
    }

    #[test]
    fn exact_lag_step_solves_the_thrust_rate_of_eq_7() {
        let m = motor();
        for (f0, f_des) in [(1.0, 2.0), (2.0, 0.5)] {
            let mut f = f0;
            for _ in 0..20_000 {
                f += 1e-6 * m.thrust_rate(f, f_des);
            }
            assert_relative_eq!(f, m.decay(0.02).relax(f0, f_des), epsilon = 1e-4);
        }
        assert_eq!(m.alpha(1.0, 1.0), 0.011);
        assert_eq!(m.alpha(1.0, 0.9), 0.027);
    }

    #[test]
    fn proportional_controller_is_j_kp_error_plus_coupling() {
        let j = Vector3::new(2.5e-3, 2.5e-3, 4.0e-3);
        let c = ProportionalRateController::new(j, Vector3::new(20.0, 20.0, 10.0)).unwrap();
        let sp = RateSetpoint { rate: Vector3::new(1.0, 0.0, 0.0), rate_derivative: Vector3::zeros() };
        let t = c.torque(&sp, &Vector3::zeros());
        assert_relative_eq!(t.x, 2.5e-3 * 20.0);
        // Feedback linearization: with no error the torque cancels ω × Jω.
        let w = Vector3::new(1.0, 2.0, 3.0);
        let sp = RateSetpoint { rate: w, rate_derivative: Vector3::zeros() };
        let t = c.torque(&sp, &w);
        assert_relative_eq!(t, w.cross(&j.component_mul(&w)), epsilon = 1e-15);
    }

    #[test]
    fn lqr_controller_feeds_forward_and_linearizes() {
        let j = Vector3::new(2.5e-3, 2.5e-3, 4.0e-3);
        let weights = LqrWeights {
            q_rate: Vector3::new(4e-3, 4e-3, 1e-3),
            q_torque: Vector3::new(1e-6, 1e-6, 1e-6),
            r: Vector3::new(1.0, 1.0, 1.0),
        };
        let c = LqrRateController::new(j, &motor(), &weights, GainSynthesis::Continuous).unwrap();
        // On the reference (ω̂ = ω_des, η̂ = η_ref) the output is η_ref itself.
        let sp = RateSetpoint { rate: Vector3::new(0.5, -1.0, 2.0), rate_derivative: Vector3::new(3.0, 1.0, -2.0) };
        let eta_ref = sp.rate.cross(&j.component_mul(&sp.rate)) + j.component_mul(&sp.rate_derivative);
        let out = c.torque(&sp, &sp.rate, &eta_ref);
        assert_relative_eq!(out, eta_ref, epsilon = 1e-15);
        // A rate error produces a restoring torque of the gain's sign.
        let sp0 = RateSetpoint { rate: Vector3::zeros(), rate_derivative: Vector3::zeros() };
        let out = c.torque(&sp0, &Vector3::new(0.1, 0.0, 0.0), &Vector3::zeros());
        assert!(out.x < 0.0);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let j = Vector3::new(2.5e-3, 2.5e-3, 4.0e-3);
        assert_eq!(MotorTimeConstants::new(0.0, 0.02).unwrap_err(), Error::InvalidTimeConstant);
        assert_eq!(MotorTimeConstants::new(f64::NAN, 0.02).unwrap_err(), Error::NonFiniteParameter);
        assert_eq!(validate_inertia(&Vector3::new(1e-3, -1e-3, 1e-3)), Err(Error::InvalidInertia));
        assert_eq!(validate_inertia(&Vector3::new(1e-3, 1e-3, 5e-3)), Err(Error::InvalidInertia));
        assert_eq!(ProportionalRateController::new(j, Vector3::new(1.0, 0.0, 1.0)).unwrap_err(), Error::InvalidGain);
        assert_eq!(TorqueEstimator::new(&motor(), 0.0, [0.0; 4]).unwrap_err(), Error::InvalidSampleTime);
    }
}
